//! Study profiles: which reading of the study a trial's world and learner follow. A profile
//! chooses the world ([`SimConfig`]) and the learner ([`PpoConfig`]); a sweep *preset*
//! (`paper`, `quick`) chooses the factors (curricula, balls, seeds, episodes). Any world or
//! PPO field given next to a profile overrides it. `docs/profiles.md` gives each value's source.

use serde::{Deserialize, Serialize};

use crate::ppo_config::InitScheme;
pub use crate::world::AUTHORS_LINK_MASS_KG;
use crate::{PpoConfig, SimConfig};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// The paper's text (specification §1–4): 10 ms control, 0.034 kg links, Table 3's PPO.
    #[default]
    Paper,
    /// The authors' released code as it ran (specification §8): 50 ms control, 0.068 kg links, joint
    /// friction, physical action units, large reset noise, PPO1_gamma's constructor defaults.
    Authors,
    /// The paper's world with the authors' link masses and a standard PPO learner (Adam 3e-4,
    /// no entropy bonus, λ 0.95, 10 epochs, value coefficient 0.5, gradient-norm clip 0.5,
    /// per-minibatch advantage normalisation, orthogonal init): the reading under which lift is
    /// learnt here (docs/reproduction.md). Not the paper's Table 3: a documented departure.
    Lift,
    /// `lift` with the observation and reward normalisation of SB3's standard MuJoCo setup
    /// (`VecNormalize`): running mean/variance of each observation, and the learner's rewards
    /// times 0.1. Of the learners screened, the one that learns to hold the ball on every seed
    /// (docs/reproduction.md §1.2); not the paper's Table 3: a documented departure.
    #[serde(rename = "lift-norm")]
    LiftNorm,
    /// `lift-norm` with four episodes (4,000 control steps) per PPO update instead of one: the
    /// same gradient steps per sample, each update's advantages from four episodes. The hold
    /// screen's candidate (docs/reproduction/hold/); not the paper's Table 3.
    #[serde(rename = "lift-batch")]
    LiftBatch,
    /// `lift-batch` with a limit on how far each update moves the policy (SB3's `target_kl`):
    /// 0.01 on the first 75 updates (episodes 1–300), 0.03 after. Of the learners screened, the
    /// one that holds the ball most often on fresh seeds (C1's lift-only half: 34 of 40
    /// No-tactile, 19 of 20 3D-force; docs/reproduction.md §1.11, §1.13) until `lift-wide`.
    /// Not the paper's Table 3.
    #[serde(rename = "lift-kl")]
    LiftKl,
    /// `lift-kl` with a wider start, σ₀ = e^0.3 ≈ 1.35 instead of 1, and the late KL limit 0.05
    /// instead of 0.03: screen S17's winner (C1's lift-only half on fresh seeds: 18 of 20
    /// No-tactile, then 19 of 20 No-tactile and 18 of 20 3D-force; docs/reproduction.md §1.16);
    /// the default learner. Not the paper's Table 3.
    #[serde(rename = "lift-wide")]
    LiftWide,
}

impl Profile {
    pub const ALL: [Profile; 7] =
        [Profile::Paper, Profile::Authors, Profile::Lift, Profile::LiftNorm, Profile::LiftBatch, Profile::LiftKl, Profile::LiftWide];

    pub fn as_str(self) -> &'static str {
        match self {
            Profile::Paper => "paper",
            Profile::Authors => "authors",
            Profile::Lift => "lift",
            Profile::LiftNorm => "lift-norm",
            Profile::LiftBatch => "lift-batch",
            Profile::LiftKl => "lift-kl",
            Profile::LiftWide => "lift-wide",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.as_str().eq_ignore_ascii_case(s))
    }

    /// The profile's world.
    pub fn world(self) -> SimConfig {
        let paper = SimConfig::default();
        match self {
            Profile::Paper => paper,
            Profile::Authors => SimConfig::authors(),
            Profile::Lift | Profile::LiftNorm | Profile::LiftBatch | Profile::LiftKl | Profile::LiftWide => {
                SimConfig { link_mass_kg: AUTHORS_LINK_MASS_KG, ..paper }
            }
        }
    }

    /// The profile's learner.
    pub fn ppo(self) -> PpoConfig {
        let paper = PpoConfig::default();
        match self {
            Profile::Paper => paper,
            // PPO1_gamma's constructor defaults (envs/algorithm/pposgd_gamma.py, the training
            // script passes none of them): 256-step rollouts across episode ends, Adam 1e-3,
            // λ 0.8, entropy 0.02, 8 epochs of 64, value coefficient 1; the LR multiplier is
            // fixed in samples (1 − t/1M, then 1 − t/2M); stable-baselines' MlpPolicy init.
            Profile::Authors => PpoConfig {
                learning_rate: 1e-3,
                lambda: 0.8,
                rollout_steps: 256,
                lr_phase_end_samples: vec![1_000_000, 2_000_000],
                init: InitScheme::Orthogonal,
                ..paper
            },
            Profile::Lift => PpoConfig {
                learning_rate: 3e-4,
                ent_coef: 0.0,
                lambda: 0.95,
                epochs: 10,
                vf_coef: 0.5,
                max_grad_norm: Some(0.5),
                minibatch_adv_norm: true,
                init: InitScheme::Orthogonal,
                ..paper
            },
            Profile::LiftNorm => PpoConfig { obs_norm: true, reward_scale: LIFT_NORM_REWARD_SCALE, ..Profile::Lift.ppo() },
            Profile::LiftBatch => PpoConfig { rollout_steps: LIFT_BATCH_ROLLOUT_STEPS, ..Profile::LiftNorm.ppo() },
            Profile::LiftKl => PpoConfig {
                target_kl: Some(LIFT_KL_EARLY),
                target_kl_updates: Some(LIFT_KL_EARLY_UPDATES),
                target_kl_after: Some(LIFT_KL_LATE),
                ..Profile::LiftBatch.ppo()
            },
            Profile::LiftWide => {
                PpoConfig { log_std_init: LIFT_WIDE_LOG_STD_INIT, target_kl_after: Some(LIFT_WIDE_KL_LATE), ..Profile::LiftKl.ppo() }
            }
        }
    }
}

/// The `lift-batch` learner's rollout: four of the paper's 1,000-step episodes per update.
pub const LIFT_BATCH_ROLLOUT_STEPS: u32 = 4000;

/// The `lift-kl` learner's KL limits: `target_kl` 0.01 on the first 75 updates (300 episodes at
/// four per update), where a large step leaves the ball on the floor, then 0.03, where a
/// tighter one makes the climb to the hold too slow (screens S11 and S12, docs/reproduction.md).
pub const LIFT_KL_EARLY: f64 = 0.01;
pub const LIFT_KL_EARLY_UPDATES: u64 = 75;
pub const LIFT_KL_LATE: f64 = 0.03;

/// The `lift-wide` learner's start and late limit: log σ₀ = 0.3 (σ₀ ≈ 1.35 in the action's
/// units, where actions are clipped to [−1, 1]) and `target_kl_after` 0.05 (screen S17).
pub const LIFT_WIDE_LOG_STD_INIT: f64 = 0.3;
pub const LIFT_WIDE_KL_LATE: f64 = 0.05;

/// The `lift-norm` learner's reward scale: returns at rest are ≈ −116 (1.16 per step over
/// γ = 0.99's horizon), so its value targets are ≈ −12, of the order of its normalised
/// observations.
pub const LIFT_NORM_REWARD_SCALE: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_parse_by_name_and_paper_is_the_spec() {
        for p in Profile::ALL {
            assert_eq!(Profile::parse(p.as_str()), Some(p));
        }
        assert_eq!(Profile::parse("nope"), None);
        assert_eq!(Profile::Paper.world(), SimConfig::default());
        assert_eq!(Profile::Paper.ppo(), PpoConfig::default());
    }

    #[test]
    fn every_profile_is_valid_and_they_differ() {
        for p in Profile::ALL {
            assert!(p.world().validate().is_empty(), "{p:?}: {:?}", p.world().validate());
            assert!(p.ppo().validate().is_empty(), "{p:?}: {:?}", p.ppo().validate());
        }
        assert_ne!(Profile::Authors.world(), Profile::Paper.world());
        assert_ne!(Profile::Lift.ppo(), Profile::Paper.ppo());
        assert_eq!(Profile::LiftNorm.world(), Profile::Lift.world());
    }

    #[test]
    fn lift_norm_is_lift_with_observation_and_reward_normalisation_only() {
        // The screen and study of docs/reproduction.md ran as `lift` with exactly these two
        // overrides; this keeps them reproducible under the profile's name.
        let lift = Profile::Lift.ppo();
        assert_eq!(Profile::LiftNorm.ppo(), PpoConfig { obs_norm: true, reward_scale: 0.1, ..lift });
        assert!(!lift.obs_norm && lift.reward_scale == 1.0);
    }

    #[test]
    fn lift_batch_is_lift_norm_with_four_episode_rollouts_only() {
        // The hold screen ran as `lift-norm` with this one override; this keeps it reproducible
        // under the profile's name.
        assert_eq!(Profile::LiftBatch.ppo(), PpoConfig { rollout_steps: 4000, ..Profile::LiftNorm.ppo() });
        assert_eq!(Profile::LiftBatch.world(), Profile::LiftNorm.world());
    }

    #[test]
    fn lift_kl_is_lift_batch_with_the_screened_kl_limits_only() {
        // Screen S12 ran as `lift-batch` with exactly these three overrides; this keeps it
        // reproducible under the profile's name.
        let screened = PpoConfig { target_kl: Some(0.01), target_kl_updates: Some(75), target_kl_after: Some(0.03), ..Profile::LiftBatch.ppo() };
        assert_eq!(Profile::LiftKl.ppo(), screened);
        assert_eq!(Profile::LiftKl.world(), Profile::LiftBatch.world());
    }

    #[test]
    fn lift_wide_is_lift_kl_with_the_screened_start_and_late_limit_only() {
        // Screen S17 ran as `lift-kl` with exactly these two overrides (its W2); this keeps it
        // reproducible under the profile's name.
        let screened = PpoConfig { log_std_init: 0.3, target_kl_after: Some(0.05), ..Profile::LiftKl.ppo() };
        assert_eq!(Profile::LiftWide.ppo(), screened);
        assert_eq!(Profile::LiftWide.world(), Profile::LiftKl.world());
    }
}
