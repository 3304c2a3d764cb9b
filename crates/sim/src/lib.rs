//! The hand–ball world of SPEC §1–2 in rapier3d.
//!
//! **Architecture Invariant:** no I/O, no serde_json, no HTTP: plain structs in, plain structs out.
//!
//! SKELETON: the signatures below are the contract the trial runner codes against; the bodies
//! are being written.

pub use experiment::{ObjectSpec, TactileMode};

/// Every physical parameter of the world, with SPEC defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {}
    }
}

/// What one control step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step (`TactileMode::obs_dim` values).
    pub obs: Vec<f32>,
    /// Rotation term of the reward before its coefficient: ω_y (rad/s).
    pub rot_term: f64,
    /// Lift term of the reward before its coefficient: −κ·|z_b − z_d| (dimensionless).
    pub lift_term: f64,
    /// True after the episode's last control step.
    pub done: bool,
}

impl Step {
    /// r = c_R·ω_y − c_L·κ·|z_b − z_d| (SPEC §2).
    pub fn reward(&self, c_r: f64, c_l: f64) -> f64 {
        c_r * self.rot_term + c_l * self.lift_term
    }
}

/// Episode metrics computed from the simulated state (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeStats {
    pub steps: u32,
    pub mean_lift_mm: f64,
    pub max_lift_mm: f64,
    pub lift_success_pct: f64,
    pub rotations: f64,
    pub contact_pct: f64,
}

/// The training environment: one hand, one ball.
pub struct HandEnv {}

impl HandEnv {
    pub fn new(_config: SimConfig, _object: ObjectSpec, _tactile: TactileMode) -> Self {
        todo!("sim skeleton")
    }
    pub fn obs_dim(&self) -> usize {
        todo!("sim skeleton")
    }
    /// Starts a new episode; the reset noise comes from `seed`.
    pub fn reset(&mut self, _seed: u64) -> Vec<f32> {
        todo!("sim skeleton")
    }
    /// Applies 7 actions in [−1, 1] for one control step.
    pub fn step(&mut self, _action: &[f32]) -> Step {
        todo!("sim skeleton")
    }
    /// Metrics of the episode so far.
    pub fn episode_stats(&self) -> EpisodeStats {
        todo!("sim skeleton")
    }
}
