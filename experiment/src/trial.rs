//! Tactile modes and the specification of one trial: a curriculum over one ball, one tactile
//! mode and one seed.

use serde::{Deserialize, Serialize};

use crate::{Curriculum, LrSchedule, ObjectSpec, PpoConfig, Profile, SimConfig};

/// What the policy senses at the fingertips, beyond the 14 joint positions and velocities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TactileMode {
    /// No tactile sensing (14 observations).
    #[serde(rename = "none")]
    None,
    /// The contact force on each pad in the pad's frame: two tangential, one normal (23).
    #[serde(rename = "3d")]
    Force3d,
    /// Normal force only, per pad (17). A variant of the authors' code.
    #[serde(rename = "normal")]
    Normal,
    /// 1 if the pad touches anything, else 0, per pad (17). A variant of the authors' code.
    #[serde(rename = "binary")]
    Binary,
}

impl TactileMode {
    pub const ALL: [TactileMode; 4] = [TactileMode::None, TactileMode::Force3d, TactileMode::Normal, TactileMode::Binary];

    pub fn as_str(self) -> &'static str {
        match self {
            TactileMode::None => "none",
            TactileMode::Force3d => "3d",
            TactileMode::Normal => "normal",
            TactileMode::Binary => "binary",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.as_str().eq_ignore_ascii_case(s))
    }

    /// Tactile values per pad.
    pub fn values_per_pad(self) -> usize {
        match self {
            TactileMode::None => 0,
            TactileMode::Force3d => 3,
            TactileMode::Normal | TactileMode::Binary => 1,
        }
    }

    /// Length of the observation vector: 7 joint positions, 7 velocities, then 3 pads' values.
    pub fn obs_dim(self) -> usize {
        14 + 3 * self.values_per_pad()
    }
}

/// Everything a worker needs to run one trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSpec {
    pub curriculum: Curriculum,
    pub tactile: TactileMode,
    pub object: ObjectSpec,
    pub seed: u64,
    /// Number of episodes (= the curriculum's total).
    pub episodes: u32,
    /// Control steps per episode (specification §1: 1,000 of 10 ms); one PPO rollout per episode.
    pub steps_per_episode: u32,
    pub ppo: PpoConfig,
    pub lr_schedule: LrSchedule,
    /// A checkpoint is taken after every this many episodes (0: never).
    pub checkpoint_every: u32,
    /// An evaluation replay is recorded after every this many episodes and at the end (0: at
    /// the end only; None: at every checkpoint, as specs stored before the field had it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_every: Option<u32>,
    /// Scale of the piecewise LR scheduler in each curriculum phase (the paper's φ, η, …);
    /// missing entries, and an empty list, mean 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lr_phase_scales: Vec<f64>,
    /// The profile the world and learner started from (for display; `world` and `ppo` are
    /// what runs).
    #[serde(default)]
    pub profile: Profile,
    /// The sweep variant this trial belongs to ("" when the sweep has none).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub variant: String,
    /// The world's parameters; `steps_per_episode` above wins over the world's own.
    #[serde(default)]
    pub world: SimConfig,
}

impl TrialSpec {
    /// A paper trial: preset curriculum over `episodes`, 1,000 steps per episode, the specification's PPO.
    pub fn paper(curriculum: &str, tactile: TactileMode, object: ObjectSpec, seed: u64, episodes: u32) -> Option<Self> {
        Some(Self::of(Curriculum::preset(curriculum, episodes)?, tactile, object, seed, episodes))
    }

    /// A trial of any curriculum (its phases should add up to `episodes`) with the paper's
    /// other defaults, as [`TrialSpec::paper`].
    pub fn of(curriculum: Curriculum, tactile: TactileMode, object: ObjectSpec, seed: u64, episodes: u32) -> Self {
        TrialSpec {
            curriculum,
            tactile,
            object,
            seed,
            episodes,
            steps_per_episode: 1000,
            ppo: PpoConfig::default(),
            lr_schedule: LrSchedule::Piecewise,
            checkpoint_every: 10,
            replay_every: None,
            lr_phase_scales: Vec::new(),
            profile: Profile::Paper,
            variant: String::new(),
            world: SimConfig::default(),
        }
    }

    /// The same trial under another profile's world and learner.
    pub fn with_profile(mut self, profile: Profile) -> Self {
        self.profile = profile;
        self.world = profile.world();
        self.ppo = profile.ppo();
        self
    }

    /// Whether a replay is due after `episodes_done` episodes (the last one always is).
    pub fn replay_due(&self, episodes_done: u32) -> bool {
        let every = self.replay_every.unwrap_or(self.checkpoint_every);
        episodes_done == self.episodes || (every > 0 && episodes_done.is_multiple_of(every))
    }

    /// The world the simulator builds: `world` with this trial's episode length.
    pub fn sim_config(&self) -> SimConfig {
        SimConfig { steps_per_episode: self.steps_per_episode, ..self.world.clone() }
    }

    /// Checks the whole spec (the worker runs this before a trial, the coordinator before it
    /// stores one); one "field: reason" per problem.
    pub fn validate(&self) -> Vec<String> {
        let mut errors: Vec<String> = Vec::new();
        errors.extend(self.curriculum.validate().into_iter().map(|(f, r)| format!("curriculum.{f}: {r}")));
        errors.extend(self.object.validate().into_iter().map(|(f, r)| format!("object.{f}: {r}")));
        errors.extend(self.ppo.validate().into_iter().map(|(f, r)| format!("ppo.{f}: {r}")));
        errors.extend(self.world.validate().into_iter().map(|(f, r)| format!("world.{f}: {r}")));
        if self.episodes == 0 {
            errors.push("episodes: must be at least 1".into());
        }
        if self.curriculum.total_episodes() != self.episodes {
            errors.push(format!("episodes: {} but the curriculum has {}", self.episodes, self.curriculum.total_episodes()));
        }
        if self.steps_per_episode == 0 {
            errors.push("steps_per_episode: must be at least 1".into());
        }
        errors
    }

    /// The piecewise scheduler's scale for each phase (1 where none is given).
    pub fn lr_scales(&self) -> Vec<f64> {
        (0..self.curriculum.phases.len()).map(|k| self.lr_phase_scales.get(k).copied().unwrap_or(1.0)).collect()
    }

    /// Cumulative sample counts at the end of each LR phase (T_1, …, T): the curriculum's phase
    /// ends, or the learner's fixed ones (`ppo.lr_phase_end_samples`, the authors' code).
    pub fn phase_end_samples(&self) -> Vec<u64> {
        self.phase_end_samples_after(&[])
    }

    /// [`TrialSpec::phase_end_samples`] once the trial has made `switches` (episodes done at
    /// each, as `curriculum::PhaseTracker` keeps them): the ended phases end where they did, the
    /// others at their full lengths from there, and the last at the trial's end. So the piecewise
    /// scheduler follows an adaptive switch: the update at the switch runs at 0 and the next
    /// phase's schedule starts there.
    pub fn phase_end_samples_after(&self, switches: &[u32]) -> Vec<u64> {
        if !self.ppo.lr_phase_end_samples.is_empty() {
            return self.ppo.lr_phase_end_samples.clone();
        }
        let steps = self.steps_per_episode as u64;
        let n = self.curriculum.phases.len();
        let mut end = 0u64;
        let mut ends: Vec<u64> = self
            .curriculum
            .phases
            .iter()
            .enumerate()
            .map(|(k, p)| {
                end = match switches.get(k) {
                    Some(&s) => s as u64 * steps,
                    None => end + p.episodes as u64 * steps,
                };
                end
            })
            .collect();
        // The last phase takes what is left (the same as its length when nothing switched early).
        if let Some(last) = ends.get_mut(n.wrapping_sub(1)) {
            *last = self.episodes as u64 * steps;
        }
        ends
    }
}

/// The reason a trial of `episodes` × `steps_per_episode` steps never updates its policy with
/// rollouts of `rollout_steps` (0: one episode each), or None when it updates at least once.
/// The sweep's checks and `train` refuse such a trial; the worker and `sim` still run stored
/// ones (not part of [`TrialSpec::validate`]).
pub fn rollout_longer_than_trial(rollout_steps: u32, episodes: u32, steps_per_episode: u32) -> Option<String> {
    let trial_steps = episodes as u64 * steps_per_episode as u64;
    (rollout_steps as u64 > trial_steps).then(|| {
        format!(
            "is {rollout_steps} steps per update, more than the trial's {trial_steps} ({episodes} episodes × {steps_per_episode} steps): \
             its policy would never be updated; give at most {trial_steps}, or 0 for one update per episode"
        )
    })
}
