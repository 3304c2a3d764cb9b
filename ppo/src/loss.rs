//! What the update hands its two gradient codes (the hand-written `fused.rs` and candle's
//! `reference.rs`) and what they hand back: the minibatch's [`Samples`], the loss's
//! [`LossCoefs`], the [`UpdateStats`], and the arithmetic of the clipped surrogate both share.
//! The update (`update.rs`) and both gradient codes build on this module; it needs none of them.

/// Per-sample arrays of a rollout, or of one minibatch gathered from it: `obs` `[B, d]`,
/// `actions` `[B, A]`, and per row Â, R, log π_old and V_old.
#[derive(Debug, Clone, Default)]
pub(crate) struct Samples {
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub adv: Vec<f32>,
    pub ret: Vec<f32>,
    pub old_logp: Vec<f32>,
    pub old_v: Vec<f32>,
}

impl Samples {
    pub fn rows(&self) -> usize {
        self.adv.len()
    }

    /// Rows `idx` of `all`, into this buffer (which keeps its capacity between minibatches).
    pub fn gather(&mut self, all: &Samples, idx: &[usize]) {
        let n = all.rows();
        let rows = |dst: &mut Vec<f32>, src: &[f32]| {
            let w = src.len() / n;
            dst.clear();
            idx.iter().for_each(|&i| dst.extend_from_slice(&src[i * w..(i + 1) * w]));
        };
        rows(&mut self.obs, &all.obs);
        rows(&mut self.actions, &all.actions);
        rows(&mut self.adv, &all.adv);
        rows(&mut self.ret, &all.ret);
        rows(&mut self.old_logp, &all.old_logp);
        rows(&mut self.old_v, &all.old_v);
    }
}

/// The loss's coefficients for one minibatch step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LossCoefs {
    /// ε·lrmult, for the ratio and (option) the value clip.
    pub eps: f64,
    pub ent_coef: f64,
    pub vf_coef: f64,
    pub clip_value: bool,
}

/// What an update reports, averaged over its minibatch steps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// E[(r − 1) − ln r], the low-variance KL estimator CleanRL logs.
    pub approx_kl: f64,
    /// Fraction of samples whose ratio left [1 − ε, 1 + ε].
    pub clip_frac: f64,
    pub minibatch_steps: u32,
}

/// min(r·Â, clip(r)·Â) is r·Â where that term is the smaller one and a constant elsewhere, so
/// its gradient is that of mean(m·r·Â) with m = 1 there and 0 elsewhere. Choosing the mask from
/// the ratio's values (rather than with candle's clamp/minimum ops, whose backward is a dozen
/// ops each) gives the same gradient, including at ties. Writes m·Â per row into `masked_adv`
/// and returns Σ min(r·Â, clip(r)·Â).
pub(crate) fn surrogate_mask(r: &[f32], adv: &[f32], eps: f64, masked_adv: &mut [f32]) -> f64 {
    let mut surrogate = 0f64;
    for ((&r, &a), m) in r.iter().zip(adv).zip(masked_adv) {
        let (unclipped, clipped) = (r * a, r.clamp(1.0 - eps as f32, 1.0 + eps as f32) * a);
        surrogate += unclipped.min(clipped) as f64;
        *m = if unclipped <= clipped { a } else { 0.0 };
    }
    surrogate
}

/// approx_kl and clip_frac of a minibatch from its log r and r.
pub(crate) fn ratio_stats(log_ratio: &[f32], r: &[f32], eps: f64) -> (f64, f64) {
    let m = log_ratio.len() as f64;
    let approx_kl = log_ratio.iter().map(|&x| (x as f64).exp() - 1.0 - x as f64).sum::<f64>() / m;
    let clip_frac = r.iter().filter(|&&x| (x as f64 - 1.0).abs() > eps).count() as f64 / m;
    (approx_kl, clip_frac)
}
