//! Joint step responses: how fast each actuated joint follows a commanded step, measured as
//! docs/specification.md §8 measures the authors' MuJoCo model: every actuator commanded to
//! the middle of its range for 2 s, then one actuator stepped to the open end of its range (the
//! palm to the top), and the time until the joint has covered 63 % and 95 % of the way from
//! where it settled to the commanded target. The ball is kept out of reach (no x spring, 5 m
//! away on the floor). Sampled at every physics sub-step.

use crate::{BallState, HandEnv, ObjectSpec, SimConfig, TactileMode};

/// Joint names in action order.
pub const JOINT_NAMES: [&str; 7] = ["palm", "MCP1", "PIP1", "MCP2", "PIP2", "MCP3", "PIP3"];

/// One joint's step response.
#[derive(Debug, Clone, PartialEq)]
pub struct JointResponse {
    pub name: &'static str,
    /// Where the joint settled before the step, and where it is at the end (m or rad).
    pub start: f64,
    pub end: f64,
    /// The commanded target (m or rad, about +y).
    pub target: f64,
    /// Time to cover 63 % and 95 % of (target − start), if reached within the window (s).
    pub t63_s: Option<f64>,
    pub t95_s: Option<f64>,
}

/// The step response of every joint of `config`'s hand over `seconds` after the step.
pub fn step_response(config: &SimConfig, seconds: f64) -> Vec<JointResponse> {
    (0..7).map(|j| joint_step(config, j, seconds)).collect()
}

fn joint_step(config: &SimConfig, joint: usize, seconds: f64) -> JointResponse {
    // Sample every physics sub-step: one sub-step per control step, same physics.
    let dt = config.dt_s();
    let config = SimConfig {
        control_dt_s: dt,
        substeps: 1,
        reset_joint_noise_rad: 0.0,
        reset_slide_noise_m: 0.0,
        reset_ball_noise_m: 0.0,
        reset_ball_angle_noise_rad: 0.0,
        reset_linear_velocity_noise_m_s: 0.0,
        reset_angular_velocity_noise_rad_s: 0.0,
        steps_per_episode: u32::MAX,
        ..config.clone()
    };
    let object = ObjectSpec { id: "away".into(), x_stiffness_n_per_m: 0.0, ..ObjectSpec::o1() };
    let radius = object.radius_m;
    let mut env = HandEnv::new(config.clone(), object, TactileMode::None);
    env.reset(0);
    env.set_ball_state(&BallState { x_m: 5.0, z_m: radius, ..BallState::default() });
    let mut command = [0.0f32; 7]; // the middle of every range
    for _ in 0..(2.0 / dt).round() as u32 {
        env.step_normalized(&command);
    }
    // The open end of a finger's range (as the anchor script's upper ctrl end), the palm's top.
    command[joint] = if joint == 0 { 1.0 } else { -1.0 };
    let target = if joint == 0 {
        config.slide_target_m(1.0)
    } else {
        let finger = crate::Finger::ALL[(joint - 1) / 2];
        config.joint_target_rad(finger, (joint - 1) % 2, -1.0)
    };
    let start = env.state().joint_pos[joint];
    let (mut t63, mut t95) = (None, None);
    let steps = (seconds / dt).round() as u32;
    for k in 1..=steps {
        env.step_normalized(&command);
        let q = env.state().joint_pos[joint];
        let frac = (q - start) / (target - start);
        let t = k as f64 * dt;
        if t63.is_none() && frac >= 0.63 {
            t63 = Some(t);
        }
        if t95.is_none() && frac >= 0.95 {
            t95 = Some(t);
        }
    }
    JointResponse { name: JOINT_NAMES[joint], start, end: env.state().joint_pos[joint], target, t63_s: t63, t95_s: t95 }
}
