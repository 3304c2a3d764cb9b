//! PPO hyper-parameters (specification §4; the paper's Table 3). Every field has the specification's default, so a
//! sweep's `ppo` overrides may name only what they change.

use serde::{Deserialize, Serialize};

/// Weight initialisation of the MLPs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitScheme {
    /// Orthogonal weights (gain √2 hidden, 0.01 policy head, 1 value head), zero biases.
    Orthogonal,
    /// OpenAI Baselines' normalised-column init (std 1 hidden, 0.01 policy head, 1 value head).
    #[default]
    Normc,
}

/// Which code computes the update's forwards and the loss's gradient. The two give the same
/// update to float rounding (gradients within 1e-6, tested), not bit for bit, so a trial's
/// numbers depend on the choice; each is deterministic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Backprop {
    /// The hand-written batched forward and backward (`ppo/src/fused.rs`), ≈ 3× faster.
    #[default]
    Fused,
    /// candle's autograd (`ppo/src/reference.rs`): the reference, and the code every trial
    /// before the fused path ran (commit 7ee44ea and earlier), so it reproduces those trials.
    Candle,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Width of each of the two hidden tanh layers of both nets.
    pub hidden: usize,
    /// Discount γ.
    pub gamma: f64,
    /// GAE λ.
    pub lambda: f64,
    /// Optimisation epochs over each rollout.
    pub epochs: u32,
    /// Minibatch size.
    pub minibatch: usize,
    /// Clip range ε before scaling by the LR multiplier.
    pub clip: f64,
    /// Entropy bonus coefficient.
    pub ent_coef: f64,
    /// Value-loss coefficient.
    pub vf_coef: f64,
    /// Adam step size before scaling by the LR multiplier.
    pub learning_rate: f64,
    /// Adam ε.
    pub adam_eps: f64,
    /// Initial log standard deviation of the Gaussian policy.
    pub log_std_init: f64,
    pub init: InitScheme,
    // CleanRL-style extras, off by default (specification §4 does not use them).
    /// Normalise observations with running mean/variance.
    pub obs_norm: bool,
    /// Clip the global gradient norm to this value.
    pub max_grad_norm: Option<f64>,
    /// Normalise advantages per minibatch instead of per rollout.
    pub minibatch_adv_norm: bool,
    /// Clip value-function updates with the same range as the policy.
    pub clip_value: bool,
    /// Control steps per rollout (one update each); 0 means one episode per rollout (specification §4).
    /// Otherwise rollouts cross episode ends as PPO1's `traj_segment_generator` does: the value
    /// is bootstrapped at a cut and is 0 at the time limit.
    pub rollout_steps: u32,
    /// The LR multiplier's phase ends in samples, fixed (the authors' 1M, 2M); empty means the
    /// curriculum's phase ends scaled to the trial's length (specification §4).
    pub lr_phase_end_samples: Vec<u64>,
    /// Keep the policy's log σ within [low, high] (a remedy for σ growing without bound); none
    /// by default, as in PPO1.
    pub log_std_range: Option<[f64; 2]>,
    /// Stop an update's epochs early when a minibatch's approximate KL to the rollout's policy
    /// exceeds 1.5 × this (SB3's `target_kl`; the minibatch that crosses it takes no step);
    /// none by default, as in PPO1.
    pub target_kl: Option<f64>,
    /// Apply `target_kl` to the first this many updates only, then no limit (a limit on the
    /// early updates, where a policy can walk away from the ball before it finds a lift); none:
    /// every update.
    pub target_kl_updates: Option<u64>,
    /// The limit after the first `target_kl_updates` updates (a tight limit early, a looser one
    /// later); none: no limit after them.
    pub target_kl_after: Option<f64>,
    /// Correlation ρ of the sampling noise from one control step to the next, in [0, 1): the
    /// standard normal draw behind each action is z_t = ρ·z_{t−1} + √(1 − ρ²)·ξ_t (AR(1)),
    /// started afresh at each episode, so the fingers' exploration lasts longer than one step
    /// (ρ 0.95 at 10 ms: a correlation time of ≈ 0.2 s). Each z_t is still N(0, 1), and PPO's
    /// log-probability is the per-step Gaussian's, as in colored-noise PPO. 0 (the default):
    /// independent draws, as in PPO1.
    pub action_noise_correlation: f64,
    /// The learner sees each reward times this (the value targets and the value loss are in
    /// these units; episode metrics are not). 1 in specification §4; a fixed stand-in for SB3's
    /// `VecNormalize(norm_reward=True)`, which divides by the running s.d. of the discounted return.
    pub reward_scale: f64,
    /// The update's gradient code.
    pub backprop: Backprop,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            hidden: 64,
            gamma: 0.99,
            lambda: 0.85,
            epochs: 8,
            minibatch: 64,
            clip: 0.2,
            ent_coef: 0.02,
            vf_coef: 1.0,
            learning_rate: 1e-5,
            adam_eps: 1e-5,
            log_std_init: 0.0,
            init: InitScheme::Normc,
            obs_norm: false,
            max_grad_norm: None,
            minibatch_adv_norm: false,
            clip_value: false,
            rollout_steps: 0,
            lr_phase_end_samples: Vec::new(),
            log_std_range: None,
            target_kl: None,
            target_kl_updates: None,
            target_kl_after: None,
            action_noise_correlation: 0.0,
            reward_scale: 1.0,
            backprop: Backprop::Fused,
        }
    }
}

impl PpoConfig {
    /// Checks every value; returns (field, reason) pairs.
    pub fn validate(&self) -> Vec<(&'static str, String)> {
        let mut errors = Vec::new();
        let mut range = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if !v.is_finite() || v < lo || v > hi {
                errors.push((field, format!("must be a finite number in [{lo}, {hi}], got {v}")));
            }
        };
        range("gamma", self.gamma, 0.0, 1.0);
        range("lambda", self.lambda, 0.0, 1.0);
        range("clip", self.clip, 0.0, 10.0);
        range("ent_coef", self.ent_coef, 0.0, 10.0);
        range("vf_coef", self.vf_coef, 0.0, 100.0);
        range("learning_rate", self.learning_rate, 0.0, 1.0);
        range("adam_eps", self.adam_eps, 1e-12, 1.0);
        range("log_std_init", self.log_std_init, -10.0, 5.0);
        range("reward_scale", self.reward_scale, 1e-6, 1e6);
        if let Some(g) = self.max_grad_norm {
            range("max_grad_norm", g, 1e-9, 1e6);
        }
        if let Some(kl) = self.target_kl {
            range("target_kl", kl, 1e-9, 10.0);
        }
        match (self.target_kl, self.target_kl_updates) {
            (_, Some(0)) => errors.push(("target_kl_updates", "must be at least 1 (none: every update)".to_string())),
            (None, Some(_)) => errors.push(("target_kl_updates", "needs target_kl (the limit it applies)".to_string())),
            _ => {}
        }
        match (self.target_kl_after, self.target_kl_updates) {
            (Some(_), None) => errors.push(("target_kl_after", "needs target_kl_updates (after which it applies)".to_string())),
            (Some(kl), Some(_)) if !kl.is_finite() || !(1e-9..=10.0).contains(&kl) => {
                errors.push(("target_kl_after", format!("must be a finite number in [1e-9, 10], got {kl}")))
            }
            _ => {}
        }
        if !self.action_noise_correlation.is_finite() || !(0.0..1.0).contains(&self.action_noise_correlation) {
            errors.push(("action_noise_correlation", format!("must be a finite number in [0, 1), got {}", self.action_noise_correlation)));
        }
        if !(1..=1024).contains(&self.hidden) {
            errors.push(("hidden", format!("must be 1 to 1024, got {}", self.hidden)));
        }
        if !(1..=100).contains(&self.epochs) {
            errors.push(("epochs", format!("must be 1 to 100, got {}", self.epochs)));
        }
        if self.rollout_steps > 1_000_000 {
            errors.push(("rollout_steps", format!("must be 0 (one episode) to 1000000, got {}", self.rollout_steps)));
        }
        if self.lr_phase_end_samples.len() > 16
            || self.lr_phase_end_samples.windows(2).any(|w| w[0] >= w[1])
            || self.lr_phase_end_samples.first() == Some(&0)
        {
            errors.push(("lr_phase_end_samples", "must be at most 16 increasing positive sample counts".to_string()));
        }
        if let Some([lo, hi]) = self.log_std_range {
            if !lo.is_finite() || !hi.is_finite() || lo >= hi || lo < -20.0 || hi > 5.0 {
                errors.push(("log_std_range", format!("must be [low, high] with -20 <= low < high <= 5, got [{lo}, {hi}]")));
            }
        }
        if !(1..=100_000).contains(&self.minibatch) {
            errors.push(("minibatch", format!("must be 1 to 100000, got {}", self.minibatch)));
        }
        errors
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_correlation_is_in_0_to_1_and_a_definition_without_it_reads_as_off() {
        let with = |rho| PpoConfig { action_noise_correlation: rho, ..PpoConfig::default() };
        for bad in [-0.1, 1.0, f64::NAN] {
            assert_eq!(with(bad).validate().iter().map(|e| e.0).collect::<Vec<_>>(), ["action_noise_correlation"], "{bad}");
        }
        assert!(with(0.95).validate().is_empty());
        // Definitions stored before the option existed read as independent draws.
        let old: PpoConfig = serde_json::from_str(r#"{"gamma": 0.99}"#).unwrap();
        assert_eq!(old.action_noise_correlation, 0.0);
        let back: PpoConfig = serde_json::from_str(&serde_json::to_string(&with(0.95)).unwrap()).unwrap();
        assert_eq!(back.action_noise_correlation, 0.95);
    }
}
