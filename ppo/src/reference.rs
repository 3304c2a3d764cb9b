//! The update's forwards and the minibatch loss's gradient by candle's autograd: the reference
//! that the hand-written path (`fused.rs`) is tested against, and the update's path under
//! [`Backprop::Candle`](crate::Backprop). It builds candle variables from the master parameters
//! on every call, as a reference may; it is several times slower than the fused path.
//!
//! Its products run on the calling thread ([`init_single_thread`]): each worker slot is a thread
//! of its own, and the results must not depend on how many there are.

use candle_core::{Device, Tensor, Var, D};

use crate::error::PpoError;
use crate::gaussian;
use crate::loss::{ratio_stats, surrogate_mask, LossCoefs, Samples, UpdateStats};
use crate::nets::{Mlp, MlpVars};

/// Keeps candle's matrix products on the calling thread, without touching the environment.
///
/// candle 0.11 reads `RAYON_NUM_THREADS` on every product and, unless it says 1, asks gemm for
/// rayon parallelism; gemm then splits a product across threads once its work (m·n·k) passes
/// gemm's threading threshold, as the update's batched forwards over a 1,000-step rollout do.
/// Raising that threshold out of reach (an atomic inside gemm, safe to set from any thread at
/// any time) keeps every product on one thread whatever the environment says. Elementwise ops
/// on tensors of 64 Ki elements or more (rollouts of over 1,024 steps) may still use candle's
/// own thread pool; their results are the same on any number of threads.
pub fn init_single_thread() {
    gemm::set_threading_threshold(usize::MAX);
}

/// log π_old and V_old of every row of `obs` / `actions`, in one batched candle forward.
pub(crate) fn log_probs_and_values(pi: &Mlp, log_std: &[f32], vf: &Mlp, obs: &[f32], actions: &[f32]) -> Result<(Vec<f32>, Vec<f32>), PpoError> {
    init_single_thread();
    let dev = Device::Cpu;
    let (n, a) = (actions.len() / log_std.len(), log_std.len());
    let obs_t = Tensor::from_slice(obs, (n, obs.len() / n), &dev)?;
    let act_t = Tensor::from_slice(actions, (n, a), &dev)?;
    let mean = MlpVars::new(pi, &dev)?.forward(&obs_t)?;
    let logp = gaussian::log_prob(&mean, &Tensor::from_slice(log_std, a, &dev)?, &act_t)?.to_vec1()?;
    Ok((logp, values(vf, obs)?))
}

/// V of every row of `obs`.
pub(crate) fn values(vf: &Mlp, obs: &[f32]) -> Result<Vec<f32>, PpoError> {
    init_single_thread();
    let dev = Device::Cpu;
    let t = Tensor::from_slice(obs, (obs.len() / vf.n_in(), vf.n_in()), &dev)?;
    Ok(MlpVars::new(vf, &dev)?.forward(&t)?.squeeze(1)?.to_vec1()?)
}

/// The loss on `b` and its gradient for the 13 parameter arrays (policy w1 … b3, log σ,
/// value w1 … b3), with the minibatch's statistics.
pub(crate) fn loss_gradient(pi: &Mlp, log_std: &[f32], vf: &Mlp, b: &Samples, c: LossCoefs) -> Result<(Vec<Vec<f32>>, UpdateStats), PpoError> {
    init_single_thread();
    let dev = Device::Cpu;
    let (rows, a) = (b.rows(), log_std.len());
    let pi_vars = MlpVars::new(pi, &dev)?;
    let vf_vars = MlpVars::new(vf, &dev)?;
    let log_std_var = Var::from_tensor(&Tensor::from_slice(log_std, a, &dev)?)?;
    let log_std = log_std_var.as_tensor();
    let vec = |v: &[f32]| Tensor::from_slice(v, rows, &dev);
    let obs = Tensor::from_slice(&b.obs, (rows, b.obs.len() / rows), &dev)?;
    let actions = Tensor::from_slice(&b.actions, (rows, a), &dev)?;
    let (ret, old_v) = (vec(&b.ret)?, vec(&b.old_v)?);

    // Clipped surrogate, its gradient through the mask (loss.rs).
    let mean = pi_vars.forward(&obs)?;
    let logp = gaussian::log_prob(&mean, log_std, &actions)?;
    let log_ratio = (&logp - &vec(&b.old_logp)?)?;
    let ratio = log_ratio.exp()?;
    let r: Vec<f32> = ratio.to_vec1()?;
    let mut masked_adv = vec![0f32; rows];
    let surrogate = surrogate_mask(&r, &b.adv, c.eps, &mut masked_adv);
    let policy_loss_grad = (&ratio * &vec(&masked_adv)?)?.mean_all()?.neg()?;

    let entropy = gaussian::entropy(log_std)?;

    // Value MSE, optionally clipped around the old values.
    let v = vf_vars.forward(&obs)?.squeeze(D::Minus1)?;
    let value_loss = if c.clip_value {
        let v_clipped = (&old_v + (&v - &old_v)?.clamp(-c.eps, c.eps)?)?;
        (&v - &ret)?.sqr()?.maximum(&(&v_clipped - &ret)?.sqr()?)?.mean_all()?
    } else {
        (&v - &ret)?.sqr()?.mean_all()?
    };

    // The differentiable loss; its value differs from L only by the constant clipped terms.
    let loss = ((&policy_loss_grad - (&entropy * c.ent_coef)?)? + (&value_loss * c.vf_coef)?)?;
    let grads = loss.backward()?;
    let vars = pi_vars.vars.iter().chain([&log_std_var]).chain(&vf_vars.vars);
    let g = vars
        .map(|var| match grads.get(var.as_tensor()) {
            Some(t) => t.flatten_all()?.to_vec1(),
            None => Ok(vec![0.0; var.elem_count()]),
        })
        .collect::<candle_core::Result<Vec<_>>>()?;

    let (approx_kl, clip_frac) = ratio_stats(&log_ratio.to_vec1()?, &r, c.eps);
    let stats = UpdateStats {
        policy_loss: -surrogate / rows as f64,
        value_loss: value_loss.to_scalar::<f32>()? as f64,
        entropy: entropy.to_scalar::<f32>()? as f64,
        approx_kl,
        clip_frac,
        minibatch_steps: 1,
    };
    Ok((g, stats))
}
