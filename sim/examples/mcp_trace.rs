//! Scratch: MCP1 and MCP3 during the step-response protocol (every 0.25 s).
use sim::*;
fn main() {
    let c = SimConfig { control_dt_s: 0.002, substeps: 1, reset_joint_noise_rad: 0.0, reset_slide_noise_m: 0.0, reset_ball_noise_m: 0.0, reset_ball_angle_noise_rad: 0.0, reset_linear_velocity_noise_m_s: 0.0, reset_angular_velocity_noise_rad_s: 0.0, steps_per_episode: u32::MAX, knuckle_radius_m: std::env::var("KR").map(|v| v.parse().unwrap()).unwrap_or(0.01), pad_mass_kg: std::env::var("PM").map(|v| v.parse().unwrap()).unwrap_or(0.00165), slide_frictionloss_n: std::env::var("SF").map(|v| v.parse().unwrap()).unwrap_or(2.0), ..SimConfig::authors() };
    let o = ObjectSpec { x_stiffness_n_per_m: 0.0, ..ObjectSpec::o1() };
    let mut env = HandEnv::new(c, o, TactileMode::None);
    env.reset(0);
    env.set_ball_state(&BallState { x_m: 5.0, z_m: 0.035, ..Default::default() });
    let mut cmd = [0.0f32; 7];
    for k in 0..2500 {
        if k == 1000 { cmd[1] = -1.0; cmd[5] = -1.0; }
        env.step_normalized(&cmd);
        if k % 125 == 0 { let s = env.state(); println!("t {:.2} q {:?}", k as f64 * 0.002, s.joint_pos.map(|v| (v * 1000.0).round() / 1000.0)); }
    }
}
