//! The PPO update (specification §4), top to bottom, after one rollout.
//!
//! Symbols, once: γ discount, λ GAE parameter, Â advantage, R return target, ε clip range,
//! lrmult the schedule's multiplier (it scales both ε and Adam's step α, as in OpenAI
//! Baselines' PPO1), r_t(θ) = π_θ(a|s) / π_θold(a|s) the probability ratio.
//!
//!   L(θ, φ) = −E[min(r·Â, clip(r, 1−ε·lrmult, 1+ε·lrmult)·Â)] − c_ent·S[π_θ] + c_vf·E[(V_φ(s) − R)²]

use rand::Rng;

use crate::adam::Adam;
use crate::agent::Agent;
use crate::error::PpoError;
use crate::fused;
use crate::gae::gae;
pub use crate::loss::UpdateStats;
use crate::loss::{LossCoefs, Samples};
use crate::reference;
use crate::rollout::{Rollout, StepEnd};

pub use experiment::ppo_config::Backprop;

impl Agent {
    /// Chooses the update's gradient code (the config's `backprop` unless told otherwise).
    pub fn set_backprop(&mut self, backprop: Backprop) {
        self.backprop = backprop;
    }

    /// Optimises on `rollout` with the schedule's multiplier `lr_mult` for this update.
    pub fn update(&mut self, rollout: &Rollout, lr_mult: f64) -> Result<UpdateStats, PpoError> {
        let n = rollout.len();
        if n == 0 {
            return Err(PpoError::EmptyRollout);
        }
        let d = self.obs_dim;
        let cfg = self.cfg.clone();

        // 1. Observation statistics first (option), so old and new policies see the same inputs.
        if let Some(norm) = &mut self.obs_norm {
            norm.update(&rollout.obs, d);
        }
        let obs = self.prepare_obs(&rollout.obs);

        // 2. The old policy's log-probs and values, in one batched forward.
        let (old_logp, values) = match self.backprop {
            Backprop::Fused => fused::log_probs_and_values(&self.pi, &self.log_std, &self.vf, &obs, &rollout.actions, &mut self.work),
            Backprop::Candle => reference::log_probs_and_values(&self.pi, &self.log_std, &self.vf, &obs, &rollout.actions)?,
        };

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
            match self.backprop {
                Backprop::Fused => fused::values(&self.vf, &b, &mut self.work),
                Backprop::Candle => reference::values(&self.vf, &b)?,
            }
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
        let scaled: Vec<f32>;
        let rewards = if cfg.reward_scale == 1.0 {
            &rollout.rewards
        } else {
            scaled = rollout.rewards.iter().map(|&r| (r as f64 * cfg.reward_scale) as f32).collect();
            &scaled
        };
        let (mut adv, ret) = gae(rewards, &values, &next_values, &ended, cfg.gamma, cfg.lambda);
        if !cfg.minibatch_adv_norm {
            normalise(&mut adv);
        }
        let all = Samples { obs, actions: rollout.actions.clone(), adv, ret, old_logp, old_v: values };

        // 5. Epochs of shuffled minibatches. Like PPO1's Dataset, a remainder smaller than a
        //    minibatch is skipped each epoch (a rollout smaller than one minibatch is one batch).
        let eps = cfg.clip * lr_mult;
        let alpha = cfg.learning_rate * lr_mult;
        let mb = cfg.minibatch.min(n);
        let mut order: Vec<usize> = (0..n).collect();
        let mut batch = Samples::default();
        let mut sums = UpdateStats::default();
        // Option: SB3's target_kl. The minibatch's KL is of the parameters before its step, so
        // the one that crosses the limit takes no step and the epochs end there.
        // `target_kl_updates` keeps the limit to the first updates only; `target_kl_after`, if
        // given, is the limit from then on.
        let early = cfg.target_kl_updates.is_none_or(|n| self.updates < n);
        let kl_limit = if early { cfg.target_kl } else { cfg.target_kl_after }.map(|kl| 1.5 * kl);
        'epochs: for _epoch in 0..cfg.epochs {
            shuffle(&mut order, &mut self.rng);
            for chunk in order.chunks_exact(mb) {
                batch.gather(&all, chunk);
                if cfg.minibatch_adv_norm {
                    normalise(&mut batch.adv);
                }
                let Some(s) = self.minibatch_step(&batch, eps, alpha, kl_limit)? else {
                    break 'epochs;
                };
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

    /// The loss on one minibatch, its gradient, and one Adam step of size α; no step (None)
    /// when the minibatch's approximate KL exceeds `kl_limit`.
    fn minibatch_step(&mut self, b: &Samples, eps: f64, alpha: f64, kl_limit: Option<f64>) -> Result<Option<UpdateStats>, PpoError> {
        let c = LossCoefs { eps, ent_coef: self.cfg.ent_coef, vf_coef: self.cfg.vf_coef, clip_value: self.cfg.clip_value };
        let stats = match self.backprop {
            Backprop::Fused => fused::loss_gradient(&self.pi, &self.log_std, &self.vf, b, c, &mut self.work),
            Backprop::Candle => {
                let (g, stats) = reference::loss_gradient(&self.pi, &self.log_std, &self.vf, b, c)?;
                self.work.grads = g;
                stats
            }
        };
        if kl_limit.is_some_and(|limit| stats.approx_kl > limit) {
            return Ok(None);
        }
        let mut g = std::mem::take(&mut self.work.grads);
        if let Some(max_norm) = self.cfg.max_grad_norm {
            let norm = g.iter().flatten().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt();
            if norm > max_norm {
                let s = (max_norm / (norm + 1e-6)) as f32;
                g.iter_mut().flatten().for_each(|x| *x *= s);
            }
        }
        let mut adam = std::mem::replace(&mut self.adam, Adam::new(&[], 0.0));
        adam.step(&mut self.params_mut(), &g, alpha);
        self.adam = adam;
        self.work.grads = g;
        // Option: project log σ back into its range after the step (a remedy for σ growing
        // without bound when the entropy bonus outweighs a flat reward; off in every profile).
        if let Some([lo, hi]) = self.cfg.log_std_range {
            self.log_std.iter_mut().for_each(|x| *x = x.clamp(lo as f32, hi as f32));
        }
        Ok(Some(stats))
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

#[cfg(test)]
mod tests {
    use experiment::ppo_config::InitScheme;
    use experiment::PpoConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::nets::Mlp;

    /// A rollout of random observations and actions with a truncation and a cut at the end.
    fn random_rollout(seed: u64) -> Rollout {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut r = Rollout::new(23, 7);
        for t in 0..300 {
            let obs: Vec<f32> = (0..23).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
            let act: Vec<f32> = (0..7).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
            let end = if t == 150 { StepEnd::Truncated } else { StepEnd::Continue };
            r.push(&obs, &act, obs[0] - act[0].abs(), end, &obs);
        }
        r.last_obs = Some(vec![0.5; 23]);
        r
    }

    fn max_diff(a: &Mlp, b: &Mlp) -> f32 {
        a.params().iter().zip(b.params()).flat_map(|((x, _), (y, _))| x.iter().zip(y).map(|(p, q)| (p - q).abs())).fold(0.0, f32::max)
    }

    #[test]
    fn target_kl_ends_the_epochs_at_the_first_minibatch_past_the_limit() {
        // 300 samples: 4 minibatches of 64 per epoch, 8 epochs; a step of 1e-2 moves the policy
        // far within one update.
        let cfg = |target_kl| PpoConfig { learning_rate: 1e-2, target_kl, ..PpoConfig::default() };
        let r = random_rollout(3);
        let full = Agent::new(23, 7, cfg(None), 5).unwrap().update(&r, 1.0).unwrap();
        assert_eq!(full.minibatch_steps, 32);
        let mut capped = Agent::new(23, 7, cfg(Some(1e-4)), 5).unwrap();
        let before = capped.pi.clone();
        let stats = capped.update(&r, 1.0).unwrap();
        assert!((1..32).contains(&stats.minibatch_steps), "{stats:?}");
        assert!(stats.approx_kl <= 1.5e-4, "every step taken was under the limit: {stats:?}");
        assert!(max_diff(&before, &capped.pi) > 0.0, "the first minibatch (KL 0) takes its step");
        let loose = Agent::new(23, 7, cfg(Some(10.0)), 5).unwrap().update(&r, 1.0).unwrap();
        assert_eq!(loose, full, "a limit never reached changes nothing");
    }

    #[test]
    fn target_kl_updates_limits_the_first_updates_only() {
        let cfg = |target_kl, target_kl_updates| PpoConfig { learning_rate: 1e-2, target_kl, target_kl_updates, ..PpoConfig::default() };
        let r = random_rollout(3);
        let mut early = Agent::new(23, 7, cfg(Some(1e-4), Some(2)), 5).unwrap();
        let mut always = Agent::new(23, 7, cfg(Some(1e-4), None), 5).unwrap();
        for update in 0..2 {
            let (a, b) = (early.update(&r, 1.0).unwrap(), always.update(&r, 1.0).unwrap());
            assert_eq!(a, b, "update {update}: inside the first two, as target_kl alone");
            assert!(a.minibatch_steps < 32, "update {update}: the limit acts: {a:?}");
        }
        let third = early.update(&r, 1.0).unwrap();
        assert_eq!(third.minibatch_steps, 32, "the third update runs every epoch: {third:?}");
        assert!(always.update(&r, 1.0).unwrap().minibatch_steps < 32);
    }

    #[test]
    fn target_kl_after_is_the_limit_once_the_first_updates_are_done() {
        let cfg = |target_kl_after| PpoConfig {
            learning_rate: 1e-2,
            target_kl: Some(1e-4),
            target_kl_updates: Some(1),
            target_kl_after,
            ..PpoConfig::default()
        };
        let r = random_rollout(3);
        let mut free = Agent::new(23, 7, cfg(None), 5).unwrap();
        let mut tight_then_loose = Agent::new(23, 7, cfg(Some(2e-4)), 5).unwrap();
        let (a, b) = (free.update(&r, 1.0).unwrap(), tight_then_loose.update(&r, 1.0).unwrap());
        assert_eq!(a, b, "the first update is under target_kl in both");
        assert_eq!(free.update(&r, 1.0).unwrap().minibatch_steps, 32, "no limit after the first");
        assert!(tight_then_loose.update(&r, 1.0).unwrap().minibatch_steps < 32, "the later limit acts");
        let fields = |c: PpoConfig| c.validate().into_iter().map(|(f, _)| f).collect::<Vec<_>>();
        assert_eq!(fields(PpoConfig { target_kl: Some(0.01), target_kl_after: Some(0.02), ..PpoConfig::default() }), ["target_kl_after"]);
        assert_eq!(fields(PpoConfig { target_kl_after: Some(-1.0), ..cfg(None) }), ["target_kl_after"]);
    }

    #[test]
    fn target_kl_updates_needs_a_limit_and_a_positive_count() {
        let fields = |c: PpoConfig| c.validate().into_iter().map(|(f, _)| f).collect::<Vec<_>>();
        assert_eq!(fields(PpoConfig { target_kl_updates: Some(5), ..PpoConfig::default() }), ["target_kl_updates"]);
        assert_eq!(fields(PpoConfig { target_kl: Some(0.01), target_kl_updates: Some(0), ..PpoConfig::default() }), ["target_kl_updates"]);
        assert!(fields(PpoConfig { target_kl: Some(0.01), target_kl_updates: Some(75), ..PpoConfig::default() }).is_empty());
    }

    #[test]
    fn fused_updates_track_the_candle_updates() {
        let base = PpoConfig { learning_rate: 1e-3, epochs: 4, ..PpoConfig::default() };
        let lift = PpoConfig {
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: Some(0.5),
            minibatch_adv_norm: true,
            init: InitScheme::Orthogonal,
            clip_value: true,
            obs_norm: true,
            ..base.clone()
        };
        for cfg in [base, lift] {
            let mut fused = Agent::new(23, 7, cfg.clone(), 9).unwrap();
            let mut candle = Agent::new(23, 7, cfg.clone(), 9).unwrap();
            candle.set_backprop(Backprop::Candle);
            for k in 0..3 {
                let r = random_rollout(k);
                let (a, b) = (fused.update(&r, 1.0).unwrap(), candle.update(&r, 1.0).unwrap());
                assert!(
                    (a.policy_loss - b.policy_loss).abs() < 1e-4 && (a.value_loss - b.value_loss).abs() < 1e-4 * b.value_loss.max(1.0),
                    "{a:?} vs {b:?}"
                );
            }
            // 3 updates of 4 epochs: 48 Adam steps of at most ~1e-3 each.
            let log_std = fused.log_std.iter().zip(&candle.log_std).map(|(p, q)| (p - q).abs()).fold(0.0, f32::max);
            let (pi, vf) = (max_diff(&fused.pi, &candle.pi), max_diff(&fused.vf, &candle.vf));
            eprintln!("after 3 updates, max |fused − candle|: policy {pi:e}, log σ {log_std:e}, value {vf:e}");
            assert!(pi < 1e-5 && log_std < 1e-5 && vf < 1e-5, "policy {pi}, log σ {log_std}, value {vf}");
        }
    }
}
