//! The diagonal Gaussian policy head with a state-independent, learned log-std (specification §4).

use candle_core::Tensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// One standard normal draw by Box–Muller (two uniforms per draw, the second angle discarded,
/// so the RNG's position alone is the sampler's state).
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// a = μ + σ·z, unclipped.
pub fn sample(mean: &[f32], log_std: &[f32], rng: &mut ChaCha8Rng) -> Vec<f32> {
    mean.iter().zip(log_std).map(|(&m, &ls)| m + ls.exp() * standard_normal(rng) as f32).collect()
}

/// log π(a|s) summed over action dimensions: `mean`, `actions` `[batch, A]`, `log_std` `[A]`;
/// returns `[batch]`.
pub fn log_prob(mean: &Tensor, log_std: &Tensor, actions: &Tensor) -> candle_core::Result<Tensor> {
    let a = mean.dim(1)? as f64;
    let z = actions.sub(mean)?.broadcast_div(&log_std.exp()?)?;
    let quad = (z.sqr()?.sum(1)? * -0.5)?;
    quad.broadcast_sub(&log_std.sum_all()?)? - 0.5 * a * LN_2PI
}

/// Entropy of the diagonal Gaussian, Σ (log σ + ½ ln 2πe); a scalar tensor.
pub fn entropy(log_std: &Tensor) -> candle_core::Result<Tensor> {
    let a = log_std.dim(0)? as f64;
    log_std.sum_all()? + 0.5 * a * (LN_2PI + 1.0)
}
