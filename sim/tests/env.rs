//! The environment's contract: shapes, episode length, reward terms, metrics, controllers.

use experiment::Profile;
use sim::*;
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};

#[test]
fn observation_length_follows_the_tactile_mode() {
    for (mode, dim) in [(TactileMode::None, 14), (TactileMode::Force3d, 23), (TactileMode::Normal, 17), (TactileMode::Binary, 17)] {
        let mut env = HandEnv::new(SimConfig::default(), ObjectSpec::o1(), mode);
        assert_eq!(env.obs_dim(), dim);
        assert_eq!(env.reset(0).len(), dim);
        assert_eq!(env.step(&[0.0; 7]).obs.len(), dim);
    }
}

#[test]
fn tactile_observations_are_the_pad_forces_in_the_pad_frame() {
    let config = SimConfig::default();
    let object = ObjectSpec::o1();
    for mode in [TactileMode::Force3d, TactileMode::Normal] {
        let mut env = HandEnv::new(config.clone(), object.clone(), mode);
        let mut controller = Controller::lift(&config, &object);
        let mut obs = env.reset(1);
        for step in 0..300 {
            obs = env.step(&controller.act(step, &obs)).obs;
        }
        let pads = env.pad_forces();
        let want: Vec<f32> = match mode {
            TactileMode::Force3d => pads.iter().flat_map(|p| [p.t1 as f32, p.t2 as f32, p.n as f32]).collect(),
            _ => pads.iter().map(|p| p.n as f32).collect(),
        };
        assert_eq!(&obs[14..], &want[..]);
        assert!(pads.iter().all(|p| p.n > 0.0), "the grasp presses every pad: {pads:?}");
    }
}

#[test]
fn binary_touch_reads_one_exactly_when_a_pad_is_pressed() {
    let config = SimConfig::default();
    let object = ObjectSpec::o1();
    let mut env = HandEnv::new(config.clone(), object.clone(), TactileMode::Binary);
    let mut controller = Controller::lift(&config, &object);
    let mut obs = env.reset(1);
    let mut touched = 0;
    for step in 0..400 {
        obs = env.step(&controller.act(step, &obs)).obs;
        for (value, pad) in obs[14..].iter().zip(env.pad_forces()) {
            assert!(*value == 0.0 || *value == 1.0);
            assert_eq!(*value == 1.0, pad.touching);
            touched += usize::from(*value == 1.0);
        }
    }
    assert!(touched > 0, "the lift grasp never touched a pad");
}

#[test]
fn episode_is_done_after_steps_per_episode() {
    let config = SimConfig { steps_per_episode: 50, ..SimConfig::default() };
    let mut env = HandEnv::new(config, ObjectSpec::o2(), TactileMode::None);
    env.reset(0);
    for step in 1..=50 {
        assert_eq!(env.step(&[0.0; 7]).done, step == 50);
    }
    assert_eq!(env.episode_stats().steps, 50);
}

#[test]
fn default_episode_is_1000_steps_of_10_ms() {
    let config = SimConfig::default();
    assert_eq!(config.steps_per_episode, 1000);
    assert_eq!(config.control_dt_s, 0.010);
    assert!(config.dt_s() <= 0.002);
}

#[test]
fn resting_ball_earns_the_lift_penalty_of_its_distance_to_z_d() {
    // −κ·|z_b − z_d| = −95 · |0.035 − 0.060| = −2.375 for O1 on the floor (±1 mm of z).
    let mut env = HandEnv::new(SimConfig::default(), ObjectSpec::o1(), TactileMode::None);
    env.reset(0);
    let step = env.step(&[1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]);
    assert!((step.lift_term + 2.375).abs() < 95.0 * 1e-3, "{}", step.lift_term);
    assert!(step.rot_term.abs() < 0.05, "{}", step.rot_term);
    assert_eq!(step.reward(0.51, 0.49), 0.51 * step.rot_term + 0.49 * step.lift_term);
}

#[test]
fn rotations_count_the_unwrapped_angle_and_rot_term_is_its_rate() {
    // An undamped ball spun at 5 turns/s in free air turns 1.5 turns in 0.3 s (±0.5 %).
    let object = ObjectSpec { id: "spin".into(), x_stiffness_n_per_m: 0.0, rot_damping_nms_per_rad: 0.0, ..ObjectSpec::o1() };
    let mut env = HandEnv::new(SimConfig::default(), object, TactileMode::None);
    env.reset(0);
    let w = std::f64::consts::TAU * 5.0;
    env.set_ball_state(&BallState { x_m: 0.2, z_m: 1.0, wy_rad_s: w, ..Default::default() });
    let mut mean_rate = 0.0;
    for _ in 0..30 {
        mean_rate += env.step(&[1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]).rot_term / 30.0;
    }
    let turns = env.episode_stats().rotations;
    assert!((turns - 1.5).abs() < 0.0075, "{turns} turns");
    assert!((env.ball_state().theta_rad - 3.0 * std::f64::consts::PI).abs() < 0.05);
    assert!((mean_rate / w - 1.0).abs() < 0.005, "mean rot_term {mean_rate}, ω {w}");
}

#[test]
fn actions_map_from_open_to_closed_for_every_finger() {
    let c = SimConfig::default();
    let deg = std::f64::consts::PI / 180.0;
    // Index and middle close with negative angles, the thumb with positive ones.
    assert!((c.joint_target_rad(Finger::Index, 1, 1.0) + 90.0 * deg).abs() < 1e-12);
    assert!((c.joint_target_rad(Finger::Index, 1, -1.0)).abs() < 1e-12);
    assert!((c.joint_target_rad(Finger::Thumb, 1, 1.0) - 90.0 * deg).abs() < 1e-12);
    assert!((c.joint_target_rad(Finger::Middle, 0, 1.0) + 45.0 * deg).abs() < 1e-12);
    assert!((c.joint_target_rad(Finger::Thumb, 0, -1.0) + 45.0 * deg).abs() < 1e-12);
    assert!((c.slide_target_m(-1.0) + 0.170).abs() < 1e-12 && (c.slide_target_m(1.0) - 0.015).abs() < 1e-12);
    assert!((c.slide_action(c.slide_target_m(0.3)) - 0.3).abs() < 1e-12);
}

#[test]
fn physical_actions_are_servo_targets_clipped_to_the_control_range() {
    // The authors' mapping: slide target in m, finger targets in rad, the thumb's with gear −1.
    let c = Profile::Authors.world();
    assert_eq!(c.action_mapping, ActionMapping::Physical);
    let encoded = c.encode_action(&[1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0]);
    assert!((encoded[0] - 0.015).abs() < 1e-6, "{encoded:?}");
    // Closing index (q1 → −45°, q2 → −90°) is ctrl −0.785, −1.571; the thumb closes with the
    // same negative ctrl values (gear −1).
    assert!((encoded[1] + FRAC_PI_4).abs() < 1e-4 && (encoded[2] + FRAC_PI_2).abs() < 1e-4, "{encoded:?}");
    assert!((encoded[5] + FRAC_PI_4).abs() < 1e-4 && (encoded[6] + FRAC_PI_2).abs() < 1e-4, "{encoded:?}");
    // Unclipped values are clipped by the env: a raw ctrl of ±50 acts as the range's end.
    let run = |action: [f32; 7]| {
        let mut env = HandEnv::new(c.clone(), ObjectSpec::o1(), TactileMode::None);
        env.reset(0);
        for _ in 0..20 {
            env.step(&action);
        }
        env.state().joint_pos
    };
    assert_eq!(run([50.0, -50.0, -50.0, 50.0, 50.0, -50.0, -50.0]), run([0.015, -FRAC_PI_4, -FRAC_PI_2, FRAC_PI_4, 0.0, -FRAC_PI_4, -FRAC_PI_2]));
}

#[test]
fn normalized_actions_are_clamped_by_the_env() {
    let run = |action: [f32; 7]| {
        let mut env = HandEnv::new(SimConfig::default(), ObjectSpec::o1(), TactileMode::None);
        env.reset(0);
        for _ in 0..20 {
            env.step(&action);
        }
        env.state().joint_pos
    };
    assert_eq!(run([3.0, -7.0, 2.0, -1.5, 1.5, 9.0, -9.0]), run([1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0]));
}

#[test]
fn rot_term_is_the_rate_over_the_profiles_control_step() {
    // The authors' 50 ms step: an undamped ball at 5 turns/s turns 1.5 turns in 0.3 s (6 steps).
    let object = ObjectSpec { id: "spin".into(), x_stiffness_n_per_m: 0.0, rot_damping_nms_per_rad: 0.0, ..ObjectSpec::o1() };
    let mut env = HandEnv::new(Profile::Authors.world(), object, TactileMode::None);
    env.reset(0);
    let w = std::f64::consts::TAU * 5.0;
    env.set_ball_state(&BallState { x_m: 0.2, z_m: 1.0, wy_rad_s: w, ..Default::default() });
    let mut mean_rate = 0.0;
    for _ in 0..6 {
        mean_rate += env.step_normalized(&[1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]).rot_term / 6.0;
    }
    assert!((env.episode_stats().rotations - 1.5).abs() < 0.0075);
    assert!((mean_rate / w - 1.0).abs() < 0.005, "mean rot_term {mean_rate}, ω {w}");
    assert!((env.state().t_s - 0.3).abs() < 1e-9);
}

#[test]
fn idle_hand_never_touches_the_ball() {
    let mut env = HandEnv::new(SimConfig::default(), ObjectSpec::o1(), TactileMode::None);
    let mut controller = Controller::idle();
    let mut obs = env.reset(2);
    for step in 0..1000 {
        obs = env.step(&controller.act(step, &obs)).obs;
    }
    let stats = env.episode_stats();
    assert_eq!(stats.contact_pct, 0.0);
    assert_eq!(stats.grasp_pct, 0.0);
    assert!(stats.max_lift_mm.abs() < 1.0 && stats.rotations.abs() < 1e-3, "{stats:?}");
}

#[test]
fn scripted_lift_holds_o1_in_the_band_for_half_an_episode() {
    // Proof that the task is physically possible: ≥ 50 % of steps with the lift in 21–29 mm.
    let config = SimConfig::default();
    let object = ObjectSpec::o1();
    for seed in 1..=3 {
        let mut env = HandEnv::new(config.clone(), object.clone(), TactileMode::None);
        let mut controller = Controller::lift(&config, &object);
        let mut obs = env.reset(seed);
        for step in 0..1000 {
            obs = env.step(&controller.act(step, &obs)).obs;
        }
        let stats = env.episode_stats();
        assert!(stats.lift_success_pct >= 50.0, "seed {seed}: {stats:?}");
        // The script holds the ball between its pads: the band's steps are grasp steps.
        assert!(stats.grasp_pct <= stats.lift_success_pct && stats.grasp_pct >= 0.9 * stats.lift_success_pct, "seed {seed}: {stats:?}");
    }
}

#[test]
fn scripted_lift_in_the_authors_world_grasps_a_centred_ball_but_holds_it_too_high() {
    // Measured, not a target: the script was tuned for the paper's world. In the authors' world
    // (50 ms steps, joint friction, 0.532 kg hand) it grasps a ball started under the palm and
    // lifts it (contact ≈ 88 %), but the palm's friction leaves it ≈ 10 mm above the band (mean
    // lift ≈ 35 mm, success ≈ 3 %); from the authors' ±0.1 m ball noise it usually misses.
    let config = Profile::Authors.world();
    let object = ObjectSpec::o1();
    let mut env = HandEnv::new(config.clone(), object.clone(), TactileMode::None);
    let mut controller = Controller::lift(&config, &object);
    let mut obs = env.reset(1);
    env.set_ball_state(&BallState { z_m: object.radius_m, ..Default::default() });
    for step in 0..1000 {
        obs = env.step_normalized(&controller.act(step, &obs)).obs;
    }
    let stats = env.episode_stats();
    assert!(stats.contact_pct > 80.0 && stats.mean_lift_mm > 25.0 && stats.mean_lift_mm < 45.0, "{stats:?}");
}

#[test]
fn environments_run_on_worker_threads() {
    fn assert_send<T: Send>() {}
    assert_send::<HandEnv>();
    let handle = std::thread::spawn(|| {
        let mut env = HandEnv::new(SimConfig::default(), ObjectSpec::o3(), TactileMode::Force3d);
        env.reset(4);
        env.step(&[0.0; 7]).obs.len()
    });
    assert_eq!(handle.join().unwrap(), 23);
}

#[test]
fn trace_row_has_a_value_per_column_in_si_units() {
    let mut env = HandEnv::new(SimConfig::default(), ObjectSpec::o1(), TactileMode::None);
    env.reset(0);
    env.step(&[1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]);
    let state = env.state();
    let row = state.trace_values(0.5, 0.25);
    assert_eq!(row.len(), TRACE_COLUMNS.len());
    assert_eq!(TRACE_COLUMNS[0], "t");
    assert!((row[0] - 0.01).abs() < 1e-12);
    assert_eq!(row[2], state.ball.z_m);
    assert_eq!(row[24], 0.25 * state.lift_term);
}
