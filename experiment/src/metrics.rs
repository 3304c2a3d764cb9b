//! What is recorded for every episode (specification §5).

use serde::{Deserialize, Serialize};

/// One episode's metrics. Ball quantities come from the simulated state, not from the reward.
/// With the `sqlx` feature, the coordinator reads it from a row by [`EpisodeMetrics::COLUMNS`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "sqlx", derive(sqlx::FromRow))]
pub struct EpisodeMetrics {
    /// 1-based episode number within the trial.
    pub episode: u32,
    /// Coefficients in force during the episode.
    pub c_r: f64,
    pub c_l: f64,
    /// LR multiplier used by the update that followed this episode's rollout.
    pub lr_mult: f64,
    /// Sum of the per-step reward over the episode.
    pub cumulative_reward: f64,
    /// The rotation part of it: Σ c_R·ω_y.
    pub reward_rot: f64,
    /// The lift part of it: Σ −c_L·κ·|z_b − z_d| (never positive).
    pub reward_lift: f64,
    /// Mean over steps of the ball centre height minus its radius, in mm.
    pub mean_lift_mm: f64,
    /// Largest lift reached, in mm.
    pub max_lift_mm: f64,
    /// Percentage of steps with the lift inside the desired band (desired ± 4 mm).
    pub lift_success_pct: f64,
    /// Net rotation about y over the episode divided by 2π (signed; figures clip at 0).
    pub rotations: f64,
    /// Percentage of steps with any pad touching the ball.
    pub contact_pct: f64,
    /// Percentage of steps with the lift inside the band *and* at least two fingers touching the
    /// ball (any of their links, pads included): the ball held. A ball batted or juggled with
    /// the links passes through the band meeting one finger at a time, so it scores lift
    /// success but little grasp.
    /// `None` in rows of builds that did not measure it (a worker older than the measure).
    #[serde(default)]
    pub grasp_pct: Option<f64>,
    /// PPO statistics of the update after this episode.
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_frac: f64,
    /// Adam steps (minibatches) the update after this episode took: epochs × ⌊rollout /
    /// minibatch⌋, or fewer when a KL limit (`ppo.target_kl`) ended its epochs early. With
    /// rollouts of several episodes, the rows between two updates repeat the latest one's.
    /// `None` in rows of builds that did not record it.
    #[serde(default)]
    pub minibatch_steps: Option<u32>,
}

impl EpisodeMetrics {
    /// Column names, in CSV order, matching [`EpisodeMetrics::values`].
    pub const COLUMNS: [&'static str; 19] = [
        "episode",
        "c_r",
        "c_l",
        "lr_mult",
        "cumulative_reward",
        "reward_rot",
        "reward_lift",
        "mean_lift_mm",
        "max_lift_mm",
        "lift_success_pct",
        "rotations",
        "contact_pct",
        "grasp_pct",
        "policy_loss",
        "value_loss",
        "entropy",
        "approx_kl",
        "clip_frac",
        "minibatch_steps",
    ];

    /// The values in [`EpisodeMetrics::COLUMNS`] order (the episode as a float; a
    /// column that was not measured as NaN).
    pub fn values(&self) -> [f64; 19] {
        [
            self.episode as f64,
            self.c_r,
            self.c_l,
            self.lr_mult,
            self.cumulative_reward,
            self.reward_rot,
            self.reward_lift,
            self.mean_lift_mm,
            self.max_lift_mm,
            self.lift_success_pct,
            self.rotations,
            self.contact_pct,
            self.grasp_pct.unwrap_or(f64::NAN),
            self.policy_loss,
            self.value_loss,
            self.entropy,
            self.approx_kl,
            self.clip_frac,
            self.minibatch_steps.map_or(f64::NAN, f64::from),
        ]
    }

    /// Whether the named column was left unmeasured: `grasp_pct` and `minibatch_steps` may be,
    /// in rows of builds older than the measure (NaN in [`EpisodeMetrics::values`], NULL in the
    /// database, an empty CSV field).
    pub fn unmeasured(&self, column: &str) -> bool {
        match column {
            "grasp_pct" => self.grasp_pct.is_none(),
            "minibatch_steps" => self.minibatch_steps.is_none(),
            _ => false,
        }
    }

    /// True when every value is finite (an optional column that was not measured is no value).
    pub fn is_finite(&self) -> bool {
        self.values().iter().zip(Self::COLUMNS).all(|(v, c)| v.is_finite() || self.unmeasured(c))
    }
}
