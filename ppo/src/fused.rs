//! The PPO loss on one minibatch and its gradient, by hand: a batched forward of both MLPs
//! that keeps their hidden activations, and the backward through their three dense layers.
//! It computes what candle's autograd computes for the same loss (`reference.rs`, the update's
//! path under [`crate::Backprop::Candle`], against which the tests hold this one) without
//! tensors, a graph or allocation: the buffers live in a [`Workspace`] reused by every
//! minibatch.
//!
//! Symbols, once (B rows, A action dimensions, σ = exp(log σ), ε the scaled clip range):
//!
//!   forward   h1 = tanh(x·W1 + b1),  h2 = tanh(h1·W2 + b2),  y = h2·W3 + b3   (μ or V)
//!   policy    z = (a − μ)/σ,  log π = −½Σ_j z_j² − Σ_j log σ_j − ½A·ln 2π,  r = exp(log π − log π_old)
//!   loss      L = −(1/B)Σ m·r·Â − c_ent·Σ_j log σ_j + c_vf·(1/B)Σ ℓ
//!             m = 1 where r·Â ≤ clip(r, 1 ± ε)·Â, else 0 (loss.rs's mask trick);
//!             ℓ = (V − R)², or with clip_value max((V − R)², (V_c − R)²),
//!             V_c = V_old + clamp(V − V_old, −ε, ε)
//!   backward  g = ∂L/∂log π = −m·r·Â/B;  ∂L/∂μ_j = g·z_j/σ_j;
//!             ∂L/∂log σ_j = Σ_rows g·z_j² − Σ_rows g − c_ent;  ∂L/∂V = (c_vf/B)·∂ℓ/∂V;
//!             a layer y = x·W + b with upstream δ: ∂W = xᵀ·δ, ∂b = Σ_rows δ, ∂x = δ·Wᵀ;
//!             tanh: ∂pre = ∂h·(1 − h²), the derivative the candle op uses too.
//!
//! Where max or clamp meet a tie, the gradient splits in halves, as candle's maximum/minimum
//! backward splits it. Sums run in f32 over rows in order, as candle's kernels sum; the loops'
//! inner dimension is a layer's contiguous outputs, which the compiler vectorises, and the
//! order of every sum is fixed, so a run gives the same bits every time.

use crate::gaussian::LN_2PI;
use crate::loss::{ratio_stats, surrogate_mask, LossCoefs, Samples, UpdateStats};
use crate::nets::{fast_tanh, Dense, Mlp};

/// An MLP's activations on a batch: both hidden layers (kept for the backward) and the output.
#[derive(Debug, Default)]
struct Tape {
    h1: Vec<f32>,
    h2: Vec<f32>,
    y: Vec<f32>,
    head: Transposed,
}

/// A narrow layer's input and output, transposed.
#[derive(Debug, Default)]
struct Transposed {
    x_t: Vec<f32>,
    y_t: Vec<f32>,
}

/// Every buffer the fused step needs, sized on first use and reused afterwards.
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    pi: Tape,
    vf: Tape,
    sigma: Vec<f32>,
    z: Vec<f32>,
    logp: Vec<f32>,
    log_ratio: Vec<f32>,
    ratio: Vec<f32>,
    masked_adv: Vec<f32>,
    d_mean: Vec<f32>,
    d_value: Vec<f32>,
    d_h1: Vec<f32>,
    d_h2: Vec<f32>,
    /// A transposed weight or weight gradient.
    t: Vec<f32>,
    /// ∂L for the 13 parameter arrays, in the agent's order (policy w1 b1 w2 b2 w3 b3, log σ,
    /// value w1 … b3).
    pub grads: Vec<Vec<f32>>,
}

impl Workspace {
    pub fn new(param_sizes: &[usize]) -> Self {
        Workspace { grads: param_sizes.iter().map(|&n| vec![0.0; n]).collect(), ..Workspace::default() }
    }
}

/// log π_old and V_old of every row of `obs` / `actions`, with the very forward
/// [`loss_gradient`] runs, so that r = 1 exactly until the first Adam step.
pub(crate) fn log_probs_and_values(pi: &Mlp, log_std: &[f32], vf: &Mlp, obs: &[f32], actions: &[f32], w: &mut Workspace) -> (Vec<f32>, Vec<f32>) {
    forward(pi, obs, &mut w.pi);
    log_probs(&w.pi.y, actions, log_std, &mut w.sigma, &mut w.z, &mut w.logp);
    (w.logp.clone(), values(vf, obs, w))
}

/// V of every row of `obs`.
pub(crate) fn values(vf: &Mlp, obs: &[f32], w: &mut Workspace) -> Vec<f32> {
    forward(vf, obs, &mut w.vf);
    w.vf.y.clone()
}

/// The loss on `b` and its gradient, left in `w.grads`; returns the minibatch's statistics.
pub(crate) fn loss_gradient(pi: &Mlp, log_std: &[f32], vf: &Mlp, b: &Samples, c: LossCoefs, w: &mut Workspace) -> UpdateStats {
    let (rows, a) = (b.rows(), log_std.len());
    let inv_rows = 1.0 / rows as f32;
    let (pi_grads, rest) = w.grads.split_at_mut(6);
    let (log_std_grad, vf_grads) = rest.split_first_mut().expect("13 gradient arrays");

    // Policy: log π, the ratio and the surrogate's mask, then ∂L/∂μ and ∂L/∂log σ.
    forward(pi, &b.obs, &mut w.pi);
    log_probs(&w.pi.y, &b.actions, log_std, &mut w.sigma, &mut w.z, &mut w.logp);
    resize(&mut w.log_ratio, rows);
    resize(&mut w.ratio, rows);
    resize(&mut w.masked_adv, rows);
    for i in 0..rows {
        w.log_ratio[i] = w.logp[i] - b.old_logp[i];
        w.ratio[i] = w.log_ratio[i].exp();
    }
    let surrogate = surrogate_mask(&w.ratio, &b.adv, c.eps, &mut w.masked_adv);
    resize(&mut w.d_mean, rows * a);
    let mut sum_g = 0f32;
    log_std_grad.fill(0.0);
    for i in 0..rows {
        let g = -w.masked_adv[i] * w.ratio[i] * inv_rows;
        sum_g += g;
        let (z, d_mean) = (&w.z[i * a..(i + 1) * a], &mut w.d_mean[i * a..(i + 1) * a]);
        for j in 0..a {
            d_mean[j] = g * z[j] / w.sigma[j];
            log_std_grad[j] += g * z[j] * z[j];
        }
    }
    log_std_grad.iter_mut().for_each(|x| *x -= sum_g + c.ent_coef as f32);
    backward(pi, &b.obs, &w.pi, &w.d_mean, pi_grads, &mut w.d_h1, &mut w.d_h2, &mut w.t);

    // Value: ℓ and ∂L/∂V per row, then the value net's backward.
    forward(vf, &b.obs, &mut w.vf);
    resize(&mut w.d_value, rows);
    let scale = c.vf_coef as f32 * inv_rows;
    let mut value_loss = 0f64;
    for i in 0..rows {
        let (l, dl) = value_term(w.vf.y[i], b.ret[i], b.old_v[i], c.eps as f32, c.clip_value);
        value_loss += l as f64;
        w.d_value[i] = scale * dl;
    }
    backward(vf, &b.obs, &w.vf, &w.d_value, vf_grads, &mut w.d_h1, &mut w.d_h2, &mut w.t);

    let (approx_kl, clip_frac) = ratio_stats(&w.log_ratio, &w.ratio, c.eps);
    UpdateStats {
        policy_loss: -surrogate / rows as f64,
        value_loss: value_loss / rows as f64,
        entropy: log_std.iter().map(|&x| x as f64).sum::<f64>() + 0.5 * a as f64 * (LN_2PI + 1.0),
        approx_kl,
        clip_frac,
        minibatch_steps: 1,
    }
}

/// ℓ and ∂ℓ/∂V for one row (see the module header).
fn value_term(v: f32, ret: f32, old_v: f32, eps: f32, clip_value: bool) -> (f32, f32) {
    let d = v - ret;
    if !clip_value {
        return (d * d, 2.0 * d);
    }
    // clamp(x, −ε, ε) is min(max(x, −ε), ε), each with candle's tie rule.
    let x = v - old_v;
    let lo = x.max(-eps);
    let clamped = lo.min(eps);
    let d_clamped = tie_share(lo, x, -eps) * tie_share(clamped, lo, eps);
    let dc = old_v + clamped - ret;
    let (u, uc) = (d * d, dc * dc);
    let l = u.max(uc);
    (l, tie_share(l, u, uc) * 2.0 * d + tie_share(l, uc, u) * 2.0 * dc * d_clamped)
}

/// The share of ∂ max(p, q) (or min) that goes to `p`: 1 if it was chosen, ½ at a tie, 0 else.
fn tie_share(result: f32, p: f32, q: f32) -> f32 {
    match (result == p, result == q) {
        (true, true) => 0.5,
        (true, false) => 1.0,
        _ => 0.0,
    }
}

/// σ, z and log π of every row.
fn log_probs(mean: &[f32], actions: &[f32], log_std: &[f32], sigma: &mut Vec<f32>, z: &mut Vec<f32>, logp: &mut Vec<f32>) {
    let a = log_std.len();
    let rows = mean.len() / a;
    sigma.clear();
    sigma.extend(log_std.iter().map(|&x| x.exp()));
    resize(z, rows * a);
    resize(logp, rows);
    let sum_log_std: f32 = log_std.iter().sum();
    let constant = (0.5 * a as f64 * LN_2PI) as f32;
    for i in 0..rows {
        let mut quad = 0f32;
        for j in 0..a {
            let zij = (actions[i * a + j] - mean[i * a + j]) / sigma[j];
            z[i * a + j] = zij;
            quad += zij * zij;
        }
        logp[i] = -0.5 * quad - sum_log_std - constant;
    }
}

/// The batched forward of `mlp` on the rows of `x`, keeping the hidden activations.
fn forward(mlp: &Mlp, x: &[f32], tape: &mut Tape) {
    let [l1, l2, l3] = &mlp.layers;
    dense_forward(l1, x, &mut tape.h1, true, &mut tape.head);
    dense_forward(l2, &tape.h1, &mut tape.h2, true, &mut tape.head);
    dense_forward(l3, &tape.h2, &mut tape.y, false, &mut tape.head);
}

/// y = x·W + b on every row of `x`, then tanh (option). A narrow layer (the heads) computes
/// yᵀ = Wᵀ·xᵀ instead, whose rows are the batch's: the same sums, the same bits, but blocks
/// wide enough to vectorise.
fn dense_forward(layer: &Dense, x: &[f32], y: &mut Vec<f32>, tanh: bool, t: &mut Transposed) {
    let (n_in, n_out) = (layer.n_in, layer.n_out);
    let rows = x.len() / n_in;
    resize(y, rows * n_out);
    if n_out >= n_in {
        y.chunks_exact_mut(n_out).for_each(|row| row.copy_from_slice(&layer.b));
        gemm(x, (n_in, 1), &layer.w, y, n_out);
    } else {
        resize(&mut t.x_t, n_in * rows);
        transpose(x, rows, n_in, &mut t.x_t);
        resize(&mut t.y_t, n_out * rows);
        t.y_t.chunks_exact_mut(rows).zip(&layer.b).for_each(|(row, &b)| row.fill(b));
        gemm(&layer.w, (1, n_out), &t.x_t, &mut t.y_t, rows);
        transpose(&t.y_t, n_out, rows, y);
    }
    if tanh {
        tanh_in_place(y);
    }
}

/// The six gradient arrays of `mlp` (w1 b1 w2 b2 w3 b3) from ∂L/∂y, given the forward's tape
/// on input `x`; `d_h1`, `d_h2` and `t` are scratch.
#[allow(clippy::too_many_arguments)]
fn backward(mlp: &Mlp, x: &[f32], tape: &Tape, d_y: &[f32], grads: &mut [Vec<f32>], d_h1: &mut Vec<f32>, d_h2: &mut Vec<f32>, t: &mut Vec<f32>) {
    let [l1, l2, l3] = &mlp.layers;
    let [g_w1, g_b1, g_w2, g_b2, g_w3, g_b3] = grads else { panic!("an MLP has six parameter arrays") };
    dense_backward(l3, &tape.h2, d_y, g_w3, g_b3, t);
    dense_input_grad(l3, d_y, d_h2, t);
    tanh_backward(&tape.h2, d_h2);
    dense_backward(l2, &tape.h1, d_h2, g_w2, g_b2, t);
    dense_input_grad(l2, d_h2, d_h1, t);
    tanh_backward(&tape.h1, d_h1);
    dense_backward(l1, x, d_h1, g_w1, g_b1, t);
}

/// ∂W = xᵀ·δ and ∂b = Σ_rows δ for y = x·W + b. A narrow layer (the heads) takes ∂Wᵀ = δᵀ·x,
/// whose rows are wider, and transposes it through `t`: the same sums, the same bits.
fn dense_backward(layer: &Dense, x: &[f32], d_y: &[f32], g_w: &mut [f32], g_b: &mut [f32], t: &mut Vec<f32>) {
    let (n_in, n_out) = (layer.n_in, layer.n_out);
    g_b.fill(0.0);
    for row in d_y.chunks_exact(n_out) {
        for (g, &d) in g_b.iter_mut().zip(row) {
            *g += d;
        }
    }
    if n_out >= n_in {
        g_w.fill(0.0);
        gemm(x, (1, n_in), d_y, g_w, n_out);
    } else {
        resize(t, n_out * n_in);
        t.fill(0.0);
        gemm(d_y, (1, n_out), x, t, n_in);
        transpose(t, n_out, n_in, g_w);
    }
}

/// ∂x = δ·Wᵀ, through Wᵀ (`w_t`, `[out, in]`) so that the product's rows are the inputs.
fn dense_input_grad(layer: &Dense, d_y: &[f32], d_x: &mut Vec<f32>, w_t: &mut Vec<f32>) {
    let (n_in, n_out) = (layer.n_in, layer.n_out);
    resize(w_t, n_in * n_out);
    transpose(&layer.w, n_in, n_out, w_t);
    resize(d_x, d_y.len() / n_out * n_in);
    d_x.fill(0.0);
    gemm(d_y, (n_out, 1), w_t, d_x, n_in);
}

/// ∂pre = ∂h·(1 − h²) in place.
fn tanh_backward(h: &[f32], d: &mut [f32]) {
    for (di, &hi) in d.iter_mut().zip(h) {
        *di *= 1.0 - hi * hi;
    }
}

/// `dst` `[cols, rows]` = `src` `[rows, cols]` transposed.
fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    for r in 0..rows {
        for c in 0..cols {
            dst[c * rows + r] = src[r * cols + c];
        }
    }
}

/// Defines `fn $name(args)` running `$body` compiled for AVX-512F or AVX2 when the CPU has them
/// (checked at run time), else for the baseline. The wider sets only widen the vectors: every
/// element goes through the same operations in the same order, so the bits are the same on
/// every x86-64 CPU (none of these sets contracts a multiply and an add into one rounding).
macro_rules! widest_simd {
    ($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),*) $body:block) => {
        $(#[$doc])*
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                fn avx512($($arg: $ty),*) $body
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $body
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has the one feature `avx512` is compiled for.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: as above, for AVX2.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $body
        }
    };
}

widest_simd! {
    /// C[r, :] += Σ_k A(r, k)·B[k, :], with A(r, k) = `a[r·rs + k·cs]` (the strides make a
    /// transposed view free), B `[K, n]` and C `[M, n]` row-major. Every element of C sums its
    /// products in ascending k from its initial value, whichever block computes it.
    fn gemm(a: &[f32], strides: (usize, usize), b: &[f32], c: &mut [f32], n: usize) {
        gemm_blocks(a, strides, b, c, n)
    }
}

widest_simd! {
    /// [`fast_tanh`] in place.
    fn tanh_in_place(y: &mut [f32]) {
        y.iter_mut().for_each(|v| *v = fast_tanh(*v))
    }
}

/// Blocks of 64, 32, 8, 4 and 1 columns, each block's sums held in registers over k (64 keeps
/// both floating-point ports busy with AVX-512; AVX2 needs 32).
#[inline(always)]
fn gemm_blocks(a: &[f32], (rs, cs): (usize, usize), b: &[f32], c: &mut [f32], n: usize) {
    for (r, c_row) in c.chunks_exact_mut(n).enumerate() {
        let a_row = &a[r * rs..];
        let mut j = column_blocks::<64>(a_row, cs, b, c_row, 0);
        j = column_blocks::<32>(a_row, cs, b, c_row, j);
        j = column_blocks::<8>(a_row, cs, b, c_row, j);
        j = column_blocks::<4>(a_row, cs, b, c_row, j);
        column_blocks::<1>(a_row, cs, b, c_row, j);
    }
}

/// C_row[j..] += Σ_k a_row[k·cs]·B[k, j..] in blocks of `W` columns while they fit; returns
/// the first column left.
#[inline(always)]
fn column_blocks<const W: usize>(a_row: &[f32], cs: usize, b: &[f32], c_row: &mut [f32], mut j: usize) -> usize {
    let n = c_row.len();
    while j + W <= n {
        let mut acc: [f32; W] = c_row[j..j + W].try_into().expect("W columns");
        for (k, b_row) in b.chunks_exact(n).enumerate() {
            let x = a_row[k * cs];
            for (s, &bv) in acc.iter_mut().zip(&b_row[j..j + W]) {
                *s += x * bv;
            }
        }
        c_row[j..j + W].copy_from_slice(&acc);
        j += W;
    }
    j
}

/// Sets `v`'s length (contents are overwritten by the caller); allocates only when it grows.
fn resize(v: &mut Vec<f32>, n: usize) {
    v.resize(n, 0.0);
}

#[cfg(test)]
mod tests {
    use experiment::ppo_config::InitScheme;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::gaussian::standard_normal;
    use crate::reference;

    const OBS: usize = 23;
    const ACT: usize = 7;
    const ROWS: usize = 64;

    /// Random nets and log σ, and a minibatch whose ratios and values fall on both sides of
    /// their clip ranges (ε = 0.2).
    fn fixture(seed: u64, scheme: InitScheme) -> (Mlp, Vec<f32>, Mlp, Samples) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut normal = |s: f64| (s * standard_normal(&mut rng)) as f32;
        // A policy head of gain 1 rather than 0.01, so that μ depends on the observation.
        let pi = Mlp::init(OBS, 64, ACT, scheme, 1.0, &mut ChaCha8Rng::seed_from_u64(seed + 100));
        let vf = Mlp::init(OBS, 64, 1, scheme, 1.0, &mut ChaCha8Rng::seed_from_u64(seed + 200));
        let log_std: Vec<f32> = (0..ACT).map(|_| -0.5 + normal(0.3)).collect();
        let obs: Vec<f32> = (0..ROWS * OBS).map(|_| normal(1.0)).collect();
        let actions: Vec<f32> =
            obs.chunks(OBS).flat_map(|o| pi.forward(o)).zip(log_std.iter().cycle()).map(|(m, &ls)| m + ls.exp() * normal(1.0)).collect();
        let (logp, v) = log_probs_and_values(&pi, &log_std, &vf, &obs, &actions, &mut Workspace::default());
        let b = Samples {
            adv: (0..ROWS).map(|_| normal(1.0)).collect(),
            ret: v.iter().map(|&v| v + normal(1.0)).collect(),
            old_logp: logp.iter().map(|&l| l + normal(0.3)).collect(),
            old_v: v.iter().map(|&v| v + normal(0.3)).collect(),
            obs,
            actions,
        };
        (pi, log_std, vf, b)
    }

    fn param_sizes(pi: &Mlp, log_std: &[f32], vf: &Mlp) -> Vec<usize> {
        let mut s: Vec<usize> = pi.params().iter().map(|(p, _)| p.len()).collect();
        s.push(log_std.len());
        s.extend(vf.params().iter().map(|(p, _)| p.len()));
        s
    }

    #[test]
    fn fused_gradient_matches_candles_autograd_to_1e_6_for_every_loss_option() {
        let (mut worst_abs, mut worst_scaled) = (0f32, 0f32);
        for (seed, scheme) in [(1, InitScheme::Normc), (2, InitScheme::Orthogonal), (3, InitScheme::Normc)] {
            let (pi, log_std, vf, b) = fixture(seed, scheme);
            let mut w = Workspace::new(&param_sizes(&pi, &log_std, &vf));
            for clip_value in [false, true] {
                for (ent_coef, vf_coef) in [(0.0, 1.0), (0.02, 0.5), (5.0, 3.0)] {
                    let c = LossCoefs { eps: 0.2, ent_coef, vf_coef, clip_value };
                    let (want, want_stats) = reference::loss_gradient(&pi, &log_std, &vf, &b, c).unwrap();
                    let got_stats = loss_gradient(&pi, &log_std, &vf, &b, c, &mut w);
                    assert!(want_stats.clip_frac > 0.2 && want_stats.clip_frac < 0.8, "the fixture must clip some ratios: {want_stats:?}");
                    for (k, (got, want)) in w.grads.iter().zip(&want).enumerate() {
                        for (&g, &c) in got.iter().zip(want) {
                            let err = (g - c).abs();
                            // Absolute below 1, relative above: f32 sums of 64 rows.
                            assert!(err <= 1e-6 * c.abs().max(1.0), "array {k}, {clip_value} {ent_coef}: fused {g} vs candle {c}");
                            worst_abs = worst_abs.max(err);
                            worst_scaled = worst_scaled.max(err / c.abs().max(1.0));
                        }
                    }
                    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1.0);
                    let (g, s) = (got_stats, want_stats);
                    assert!(
                        close(g.policy_loss, s.policy_loss)
                            && close(g.value_loss, s.value_loss)
                            && close(g.entropy, s.entropy)
                            && close(g.approx_kl, s.approx_kl),
                        "{g:?} vs {s:?}"
                    );
                    assert_eq!(g.clip_frac, s.clip_frac);
                }
            }
        }
        eprintln!("fused vs candle gradients: max |Δ| {worst_abs:e}, max |Δ|/max(1, |candle|) {worst_scaled:e}");
    }

    #[test]
    fn batched_forward_gives_the_rollout_forwards_bits() {
        let (pi, _, vf, b) = fixture(5, InitScheme::Normc);
        let mut w = Workspace::default();
        let v = values(&vf, &b.obs, &mut w);
        forward(&pi, &b.obs, &mut w.pi);
        for ((x, &v), mean) in b.obs.chunks(OBS).zip(&v).zip(w.pi.y.chunks(ACT)) {
            assert_eq!(pi.forward(x), mean);
            assert_eq!(vf.forward(x), [v]);
        }
    }

    #[test]
    fn value_clip_takes_candles_tie_shares_at_the_clip_edges() {
        // Outside the range: only the unclipped term's gradient passes if it is the larger.
        assert_eq!(value_term(1.0, 0.0, 0.0, 0.2, true), (1.0, 2.0));
        // V_c wins: the clamp blocks the gradient.
        assert_eq!(value_term(1.0, 2.0, 0.0, 0.2, true).1, 0.0);
        // Inside the range V_c = V and the two terms tie: the halves add back to 2(V − R).
        assert_eq!(value_term(0.1, 0.5, 0.0, 0.2, true).1, 2.0 * (0.1f32 - 0.5));
        // Exactly at the edge the clamp passes half.
        let (_, d) = value_term(0.25, 1.0, 0.0, 0.25, true);
        assert_eq!(d, 0.5 * 2.0 * -0.75 + 0.5 * 2.0 * -0.75 * 0.5);
    }

    #[test]
    fn old_log_probs_repeat_bit_for_bit_so_the_first_ratio_is_exactly_one() {
        let (pi, log_std, vf, mut b) = fixture(4, InitScheme::Orthogonal);
        let mut w = Workspace::new(&param_sizes(&pi, &log_std, &vf));
        (b.old_logp, b.old_v) = log_probs_and_values(&pi, &log_std, &vf, &b.obs, &b.actions, &mut w);
        let s = loss_gradient(&pi, &log_std, &vf, &b, LossCoefs { eps: 0.2, ent_coef: 0.0, vf_coef: 1.0, clip_value: true }, &mut w);
        assert!(w.ratio.iter().all(|&r| r == 1.0));
        assert_eq!((s.approx_kl, s.clip_frac), (0.0, 0.0));
    }
}
