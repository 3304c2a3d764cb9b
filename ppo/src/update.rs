//! The PPO update (SPEC §4), top to bottom, after one rollout.
//!
//! Symbols, once: γ discount, λ GAE parameter, Â advantage, R return target, ε clip range,
//! lrmult the schedule's multiplier (it scales both ε and Adam's step α, as in OpenAI
//! Baselines' PPO1), r_t(θ) = π_θ(a|s) / π_θold(a|s) the probability ratio.
//!
//!   L(θ, φ) = −E[min(r·Â, clip(r, 1−ε·lrmult, 1+ε·lrmult)·Â)] − c_ent·S[π_θ] + c_vf·E[(V_φ(s) − R)²]

use candle_core::{Tensor, D};
use rand::Rng;

use crate::agent::Agent;
use crate::gae::gae;
use crate::gaussian;
use crate::rollout::{Rollout, StepEnd};
use crate::PpoError;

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

/// One minibatch, gathered from the rollout.
struct Batch {
    obs: Tensor,
    actions: Tensor,
    adv: Tensor,
    ret: Tensor,
    old_logp: Tensor,
    old_v: Tensor,
}

impl Agent {
    /// Optimises on `rollout` with the schedule's multiplier `lr_mult` for this update.
    pub fn update(&mut self, rollout: &Rollout, lr_mult: f64) -> Result<UpdateStats, PpoError> {
        let n = rollout.len();
        if n == 0 {
            return Err(PpoError::EmptyRollout);
        }
        let (d, a) = (self.obs_dim, self.act_dim);
        let cfg = self.cfg.clone();

        // 1. Observation statistics first (option), so old and new policies see the same inputs.
        if let Some(norm) = &mut self.obs_norm {
            norm.update(&rollout.obs, d);
        }
        let obs = self.prepare_obs(&rollout.obs);

        // 2. The old policy's log-probs and values, in one batched candle forward.
        let obs_t = Tensor::from_slice(&obs, (n, d), &self.dev)?;
        let act_t = Tensor::from_slice(&rollout.actions, (n, a), &self.dev)?;
        let mean = self.pi_vars.forward(&obs_t)?;
        let old_logp: Vec<f32> = gaussian::log_prob(&mean, self.log_std_var.as_tensor(), &act_t)?.to_vec1()?;
        let values: Vec<f32> = self.vf_vars.forward(&obs_t)?.squeeze(1)?.to_vec1()?;

        // 3. What each step bootstraps from: V(s_{t+1}), V(next obs) after a truncation, 0 after
        //    a terminal; the rollout's last step bootstraps from V(last_obs).
        let mut boot_obs = rollout.truncated_next_obs.clone();
        if let Some(last) = &rollout.last_obs {
            boot_obs.extend_from_slice(last);
        }
        let boot_v: Vec<f32> = if boot_obs.is_empty() {
            Vec::new()
        } else {
            let b = self.prepare_obs(&boot_obs);
            let t = Tensor::from_slice(&b, (b.len() / d, d), &self.dev)?;
            self.vf_vars.forward(&t)?.squeeze(1)?.to_vec1()?
        };
        let mut boot = boot_v.into_iter();
        let mut next_values = vec![0f32; n];
        let mut ended = vec![false; n];
        for t in 0..n {
            (next_values[t], ended[t]) = match rollout.ends[t] {
                StepEnd::Terminal => (0.0, true),
                StepEnd::Truncated => (boot.next().unwrap_or(0.0), true),
                StepEnd::Continue if t + 1 < n => (values[t + 1], false),
                StepEnd::Continue => (boot.next().unwrap_or(0.0), true),
            };
        }

        // 4. GAE(γ, λ): Â and the value targets R = Â + V.
        let (mut adv, ret) = gae(&rollout.rewards, &values, &next_values, &ended, cfg.gamma, cfg.lambda);
        if !cfg.minibatch_adv_norm {
            normalise(&mut adv);
        }

        // 5. Epochs of shuffled minibatches. Like PPO1's Dataset, a remainder smaller than a
        //    minibatch is skipped each epoch (a rollout smaller than one minibatch is one batch).
        let eps = cfg.clip * lr_mult;
        let alpha = cfg.learning_rate * lr_mult;
        let mb = cfg.minibatch.min(n);
        let mut order: Vec<usize> = (0..n).collect();
        let mut sums = UpdateStats::default();
        for _epoch in 0..cfg.epochs {
            shuffle(&mut order, &mut self.rng);
            for chunk in order.chunks_exact(mb) {
                let mut batch_adv: Vec<f32> = chunk.iter().map(|&i| adv[i]).collect();
                if cfg.minibatch_adv_norm {
                    normalise(&mut batch_adv);
                }
                let gather = |src: &[f32], w: usize| -> Vec<f32> { chunk.iter().flat_map(|&i| &src[i * w..(i + 1) * w]).copied().collect() };
                let b = Batch {
                    obs: Tensor::from_vec(gather(&obs, d), (mb, d), &self.dev)?,
                    actions: Tensor::from_vec(gather(&rollout.actions, a), (mb, a), &self.dev)?,
                    adv: Tensor::from_vec(batch_adv, mb, &self.dev)?,
                    ret: Tensor::from_vec(gather(&ret, 1), mb, &self.dev)?,
                    old_logp: Tensor::from_vec(gather(&old_logp, 1), mb, &self.dev)?,
                    old_v: Tensor::from_vec(gather(&values, 1), mb, &self.dev)?,
                };
                let s = self.minibatch_step(&b, eps, alpha)?;
                sums.policy_loss += s.policy_loss;
                sums.value_loss += s.value_loss;
                sums.entropy += s.entropy;
                sums.approx_kl += s.approx_kl;
                sums.clip_frac += s.clip_frac;
                sums.minibatch_steps += 1;
            }
        }
        self.updates += 1;
        let k = sums.minibatch_steps.max(1) as f64;
        Ok(UpdateStats {
            policy_loss: sums.policy_loss / k,
            value_loss: sums.value_loss / k,
            entropy: sums.entropy / k,
            approx_kl: sums.approx_kl / k,
            clip_frac: sums.clip_frac / k,
            minibatch_steps: sums.minibatch_steps,
        })
    }

    /// The loss on one minibatch, its gradient, and one Adam step of size α.
    fn minibatch_step(&mut self, b: &Batch, eps: f64, alpha: f64) -> Result<UpdateStats, PpoError> {
        let log_std = self.log_std_var.as_tensor();

        // Clipped surrogate.
        let mean = self.pi_vars.forward(&b.obs)?;
        let logp = gaussian::log_prob(&mean, log_std, &b.actions)?;
        let log_ratio = (&logp - &b.old_logp)?;
        let ratio = log_ratio.exp()?;
        // min(r·Â, clip(r)·Â) is r·Â where that term is the smaller one and a constant
        // elsewhere, so its gradient is that of mean(mask·r·Â). Choosing the mask from the
        // ratio's values (rather than with candle's clamp/minimum ops, whose backward is a
        // dozen ops each) gives the same gradient, including at ties, at a fraction of the cost.
        let (r, adv): (Vec<f32>, Vec<f32>) = (ratio.to_vec1()?, b.adv.to_vec1()?);
        let mut surrogate = 0f64;
        let masked_adv: Vec<f32> = r
            .iter()
            .zip(&adv)
            .map(|(&r, &a)| {
                let (unclipped, clipped) = (r * a, r.clamp(1.0 - eps as f32, 1.0 + eps as f32) * a);
                surrogate += unclipped.min(clipped) as f64;
                if unclipped <= clipped { a } else { 0.0 }
            })
            .collect();
        let masked_adv = Tensor::from_vec(masked_adv, r.len(), &self.dev)?;
        let policy_loss_grad = (&ratio * &masked_adv)?.mean_all()?.neg()?;
        let policy_loss = -surrogate / r.len() as f64;

        // Entropy bonus S (state-independent for a fixed-variance-per-dimension Gaussian).
        let entropy = gaussian::entropy(log_std)?;

        // Value MSE, optionally clipped around the old values.
        let v = self.vf_vars.forward(&b.obs)?.squeeze(D::Minus1)?;
        let value_loss = if self.cfg.clip_value {
            let v_clipped = (&b.old_v + (&v - &b.old_v)?.clamp(-eps, eps)?)?;
            (&v - &b.ret)?.sqr()?.maximum(&(&v_clipped - &b.ret)?.sqr()?)?.mean_all()?
        } else {
            (&v - &b.ret)?.sqr()?.mean_all()?
        };

        // The differentiable loss; its value differs from L only by the constant clipped terms.
        let loss = ((&policy_loss_grad - (&entropy * self.cfg.ent_coef)?)? + (&value_loss * self.cfg.vf_coef)?)?;
        let grads = loss.backward()?;
        let mut g: Vec<Vec<f32>> = Vec::with_capacity(13);
        for var in self.vars() {
            g.push(match grads.get(var.as_tensor()) {
                Some(t) => t.flatten_all()?.to_vec1()?,
                None => vec![0.0; var.elem_count()],
            });
        }
        if let Some(max_norm) = self.cfg.max_grad_norm {
            let norm = g.iter().flatten().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt();
            if norm > max_norm {
                let s = (max_norm / (norm + 1e-6)) as f32;
                g.iter_mut().flatten().for_each(|x| *x *= s);
            }
        }
        let mut adam = std::mem::replace(&mut self.adam, crate::adam::Adam::new(&[], 0.0));
        adam.step(&mut self.params_mut(), &g, alpha);
        self.adam = adam;
        // Option: project log σ back into its range after the step (a remedy for σ growing
        // without bound when the entropy bonus outweighs a flat reward; off in every profile).
        if let Some([lo, hi]) = self.cfg.log_std_range {
            self.log_std.iter_mut().for_each(|x| *x = x.clamp(lo as f32, hi as f32));
        }
        self.sync_vars()?;

        let lr: Vec<f32> = log_ratio.to_vec1()?;
        let m = lr.len() as f64;
        let approx_kl = lr.iter().map(|&x| (x as f64).exp() - 1.0 - x as f64).sum::<f64>() / m;
        let clip_frac = r.iter().filter(|&&x| (x as f64 - 1.0).abs() > eps).count() as f64 / m;
        Ok(UpdateStats {
            policy_loss,
            value_loss: value_loss.to_scalar::<f32>()? as f64,
            entropy: entropy.to_scalar::<f32>()? as f64,
            approx_kl,
            clip_frac,
            minibatch_steps: 1,
        })
    }
}

/// (x − mean) / (std + 1e-8) in place.
fn normalise(x: &mut [f32]) {
    let n = x.len() as f64;
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    let std = (x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
    x.iter_mut().for_each(|v| *v = ((*v as f64 - mean) / (std + 1e-8)) as f32);
}

/// Fisher–Yates with the agent's RNG.
fn shuffle(v: &mut [usize], rng: &mut rand_chacha::ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}
