//! Study profiles: which reading of the study a trial's world and learner follow. A profile
//! chooses the world ([`SimConfig`]) and the learner ([`PpoConfig`]); a sweep *preset*
//! (`paper`, `quick`) chooses the factors (curricula, balls, seeds, episodes). Any world or
//! PPO field given next to a profile overrides it. `docs/profiles.md` gives each value's source.

use serde::{Deserialize, Serialize};

use crate::ppo_config::InitScheme;
use crate::{PpoConfig, SimConfig};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// The paper's text (SPEC §1–4): 10 ms control, 0.034 kg links, Table 3's PPO.
    #[default]
    Paper,
    /// The authors' released code as it ran (SPEC §8): 50 ms control, 0.068 kg links, joint
    /// friction, physical action units, large reset noise, PPO1_gamma's constructor defaults.
    Authors,
    /// The paper's world with the authors' link masses and a standard PPO learner (Adam 3e-4,
    /// no entropy bonus, λ 0.95, 10 epochs, value coefficient 0.5, gradient-norm clip 0.5,
    /// per-minibatch advantage normalisation, orthogonal init): the reading under which lift is
    /// learnt here (docs/reproduction.md). Not the paper's Table 3: a documented departure.
    Lift,
}

impl Profile {
    pub const ALL: [Profile; 3] = [Profile::Paper, Profile::Authors, Profile::Lift];

    pub fn as_str(self) -> &'static str {
        match self {
            Profile::Paper => "paper",
            Profile::Authors => "authors",
            Profile::Lift => "lift",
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
            Profile::Lift => SimConfig { link_mass_kg: AUTHORS_LINK_MASS_KG, ..paper },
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
        }
    }
}

/// Mass of each finger link in the authors' XML (`MOhand_ball_*.xml`: 0.068 kg per capsule).
pub const AUTHORS_LINK_MASS_KG: f64 = 0.068;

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
    }
}
