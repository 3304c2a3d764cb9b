//! The simulation against closed-form physics, each with a stated tolerance.

use sim::*;

const OPEN_TOP: [f32; 7] = [1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0];

fn env(object: ObjectSpec) -> HandEnv {
    HandEnv::new(SimConfig::default(), object, TactileMode::Force3d)
}

/// A ball with no x spring, so it can fly free beside the hand.
fn springless_o1() -> ObjectSpec {
    ObjectSpec { id: "free".into(), x_stiffness_n_per_m: 0.0, ..ObjectSpec::o1() }
}

#[test]
fn ball_rests_on_floor_at_its_radius_within_1mm() {
    for object in ObjectSpec::presets() {
        let mut env = env(object.clone());
        env.reset(3);
        for _ in 0..200 {
            env.step(&OPEN_TOP);
            let ball = env.ball_state();
            let penetration_mm = (object.radius_m - ball.z_m) * 1000.0;
            assert!(penetration_mm.abs() < 1.0, "{}: centre {} m, radius {}", object.id, ball.z_m, object.radius_m);
            assert!(ball.x_m.abs() < 1e-4, "{}: resting ball drifted to x = {}", object.id, ball.x_m);
        }
    }
}

#[test]
fn free_falling_ball_follows_closed_form_with_z_damping() {
    // m·z'' = −m·g − c·z', from rest: z(t) = z0 − (g/b)·t + (g/b²)·(1 − e^{−bt}), b = c/m.
    // Tolerance 0.5 mm over a 0.35 m fall (measured ≈ 0.1 mm: the damping is solved implicitly
    // in rapier's four 0.5 ms solver sub-steps).
    let object = springless_o1();
    let (g, b) = (9.81, object.z_damping_ns_per_m / object.mass_kg);
    let mut env = env(object);
    env.reset(0);
    let z0 = 0.6;
    env.set_ball_state(&BallState { x_m: 0.2, z_m: z0, ..Default::default() });
    for step in 1..=40 {
        env.step(&OPEN_TOP);
        let t = step as f64 * 0.01;
        let want = z0 - g / b * t + g / (b * b) * (1.0 - (-b * t).exp());
        let got = env.ball_state().z_m;
        assert!((got - want).abs() < 0.5e-3, "t = {t}: z = {got}, closed form {want}");
    }
}

#[test]
fn free_spin_decays_at_rate_c_over_i() {
    // I·ω' = −c·ω: ω(t) = ω0·e^{−(c/I)t}; for O1, c/I = 204 s⁻¹ (τ ≈ 4.9 ms). The rate fitted
    // over the first 10 ms must be within 8 % of c/I (measured: 5 % slow, the implicit
    // damper's error at 0.5 ms solver sub-steps), and the spin must never change sign.
    let object = ObjectSpec::o1();
    let rate = object.rot_damping_nms_per_rad / object.inertia_kg_m2();
    let config = SimConfig { control_dt_s: 0.002, substeps: 1, ..SimConfig::default() };
    let mut env = HandEnv::new(config, springless_o1(), TactileMode::None);
    env.reset(0);
    let w0 = 20.0;
    env.set_ball_state(&BallState { x_m: 0.2, z_m: 0.6, wy_rad_s: w0, ..Default::default() });
    let mut w = w0;
    for _ in 0..5 {
        env.step(&OPEN_TOP);
        let next = env.ball_state().wy_rad_s;
        assert!(next > 0.0 && next < w, "spin must decay monotonically: {w} -> {next}");
        w = next;
    }
    let fitted = (w0 / w).ln() / 0.010;
    assert!((fitted / rate - 1.0).abs() < 0.08, "fitted decay rate {fitted} s⁻¹, c/I = {rate} s⁻¹");
}

#[test]
fn spun_ball_turns_omega0_times_i_over_c_before_stopping_on_every_object() {
    // ∫ω dt = ω0·I/c for a free spin-down. The implicit damper's rate is low by 6–15 % on
    // the stiffest balls (O3, O4: c/I = 408, 556 s⁻¹ at 0.67 ms solver sub-steps), but the
    // angle turned, which is what rotations count, must be within 3 %.
    for object in ObjectSpec::presets() {
        let want = 20.0 * object.inertia_kg_m2() / object.rot_damping_nms_per_rad;
        let free = ObjectSpec { x_stiffness_n_per_m: 0.0, ..object.clone() };
        let mut env = HandEnv::new(SimConfig::default(), free, TactileMode::None);
        env.reset(0);
        env.set_ball_state(&BallState { x_m: 0.2, z_m: 0.6, wy_rad_s: 20.0, ..Default::default() });
        for _ in 0..10 {
            env.step(&OPEN_TOP);
        }
        let turned = env.ball_state().theta_rad;
        assert!((turned / want - 1.0).abs() < 0.03, "{}: turned {turned} rad, ω0·I/c = {want} rad", object.id);
    }
}

#[test]
fn exact_decay_option_spins_down_exactly() {
    // The alternative damping model: ω(t) = ω0·e^{−(c/I)t} to 1e-4 (f32 rounding).
    let object = ObjectSpec::o1();
    let rate = object.rot_damping_nms_per_rad / object.inertia_kg_m2();
    let config = SimConfig { ball_damping: BallDampingModel::ExactDecay, ..SimConfig::default() };
    let mut env = HandEnv::new(config, springless_o1(), TactileMode::None);
    env.reset(0);
    env.set_ball_state(&BallState { x_m: 0.2, z_m: 0.6, wy_rad_s: 20.0, ..Default::default() });
    for step in 1..=3 {
        env.step(&OPEN_TOP);
        let want = 20.0 * (-rate * 0.01 * step as f64).exp();
        let got = env.ball_state().wy_rad_s;
        assert!((got / want - 1.0).abs() < 1e-4, "step {step}: ω = {got}, want {want}");
    }
}

#[test]
fn x_spring_restores_the_ball_as_a_damped_oscillator() {
    // m·x'' = −k·x − c·x' from x0 at rest (the ball in free air, falling beside nothing):
    // x(t) = x0·e^{−ζω0 t}·(cos ωd t + ζ/√(1−ζ²)·sin ωd t). Tolerance 0.3 mm on x0 = 20 mm.
    let object = ObjectSpec::o1();
    let (m, k, c) = (object.mass_kg, object.x_stiffness_n_per_m, object.x_damping_ns_per_m);
    let w0 = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let mut env = env(object);
    env.reset(0);
    let x0 = 0.02;
    env.set_ball_state(&BallState { x_m: x0, z_m: 1.2, ..Default::default() });
    for step in 1..=30 {
        env.step(&OPEN_TOP);
        let t = step as f64 * 0.01;
        let want = x0 * (-zeta * w0 * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
        let got = env.ball_state().x_m;
        assert!((got - want).abs() < 0.3e-3, "t = {t}: x = {got}, closed form {want}");
    }
}

#[test]
fn palm_servo_sags_by_hand_weight_over_stiffness() {
    // Steady state of the slide servo: k·(target − s) = M·g, so s = target − M·g/k (≈ 49.7 mm).
    // Tolerance 1 mm after 8 s (the servo's damping ratio is ≈ 0.13, so it settles slowly).
    let config = SimConfig::default();
    let sag = config.hand_mass_kg() * config.gravity_m_s2 / config.palm_stiffness_n_per_m;
    let target = config.slide_target_m(0.0);
    let mut env = HandEnv::new(config, ObjectSpec::o1(), TactileMode::None);
    env.reset(0);
    let action = [0.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0];
    for _ in 0..800 {
        env.step(&action);
    }
    let slide = env.state().joint_pos[0];
    assert!((slide - (target - sag)).abs() < 1e-3, "slide {slide} m, want {} m (sag {sag} m)", target - sag);
}

#[test]
fn joints_stay_within_limits_and_on_their_hinges_under_random_actions() {
    // Impulse joints are solved iteratively, so limits are soft and links drift: allowed are
    // 3° of hinge-limit overshoot, 2 mm on the slide's limits and 1 mm of anchor separation,
    // over three random episodes (measured at 3 solver iterations: 1.5°, < 0.1 mm, 0.5 mm).
    let config = SimConfig::default();
    let mut worst_deg: f64 = 0.0;
    let mut worst_slide_mm: f64 = 0.0;
    let mut worst_drift_mm: f64 = 0.0;
    for seed in 0..3 {
        let mut env = HandEnv::new(config.clone(), ObjectSpec::o1(), TactileMode::None);
        let mut controller = Controller::random(seed);
        let mut obs = env.reset(seed);
        for step in 0..1000 {
            obs = env.step(&controller.act(step, &obs)).obs;
            worst_drift_mm = worst_drift_mm.max(env.joint_drift_m() * 1000.0);
            let q = env.state().joint_pos;
            let [lo, hi] = config.slide_range_m;
            worst_slide_mm = worst_slide_mm.max((lo - q[0]).max(q[0] - hi) * 1000.0);
            for finger in Finger::ALL {
                for joint in 0..2 {
                    let [lo, hi] = config.joint_range_rad(finger, joint);
                    let v = q[1 + 2 * finger as usize + joint];
                    worst_deg = worst_deg.max((lo - v).max(v - hi).to_degrees());
                }
            }
        }
    }
    assert!(worst_deg < 3.0, "hinge limit overshoot {worst_deg}°");
    assert!(worst_slide_mm < 2.0, "slide limit overshoot {worst_slide_mm} mm");
    assert!(worst_drift_mm < 1.0, "joint anchors {worst_drift_mm} mm apart");
}

#[test]
fn pad_forces_are_zero_when_nothing_touches_the_pads() {
    let mut env = env(ObjectSpec::o1());
    env.reset(5);
    for _ in 0..300 {
        let step = env.step(&OPEN_TOP);
        assert!(step.obs[14..].iter().all(|&v| v == 0.0), "tactile values {:?}", &step.obs[14..]);
    }
    assert_eq!(env.episode_stats().contact_pct, 0.0);
}

#[test]
fn pads_carry_the_ball_weight_while_the_hand_holds_it_still() {
    // While the ball hangs nearly still in the grasp, touched only by the pads, the pads'
    // vertical forces on it must add up to its weight. "Nearly still": |v_z| < 5 mm/s and
    // |Δv_z| < 0.5 mm/s over the step, so damping (c·v_z) and inertia (m·Δv_z/dt) are each
    // under 0.5 % of m·g. Tolerance 2 % of m·g.
    let object = ObjectSpec::o1();
    let config = SimConfig::default();
    let weight = object.mass_kg * config.gravity_m_s2;
    let mut env = HandEnv::new(config.clone(), object.clone(), TactileMode::Force3d);
    let mut controller = Controller::lift(&config, &object);
    let mut obs = env.reset(1);
    let mut checked = 0;
    let mut vz_before = 0.0;
    for step in 0..1000 {
        obs = env.step(&controller.act(step, &obs)).obs;
        let ball = env.ball_state();
        let dvz = ball.vz_m_s - vz_before;
        vz_before = ball.vz_m_s;
        let lift_mm = (ball.z_m - object.radius_m) * 1000.0;
        if lift_mm < 10.0 || ball.vz_m_s.abs() > 5e-3 || dvz.abs() > 5e-4 {
            continue;
        }
        let pads = env.pad_forces();
        let pad_z: f64 = pads.iter().map(|p| p.world[2]).sum();
        let all = env.ball_contact_force();
        if (all[2] - pad_z).abs() > 0.01 * weight {
            continue; // something other than a pad touches the ball
        }
        checked += 1;
        assert!(pads.iter().all(|p| p.n >= 0.0), "a pad pulls: {pads:?}");
        assert!((pad_z - weight).abs() < 0.02 * weight, "step {step}: pads lift {pad_z} N, weight {weight} N");
    }
    assert!(checked >= 100, "only {checked} still, pad-only holding steps");
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    let run = |seed: u64| {
        let mut env = env(ObjectSpec::o1());
        let mut controller = Controller::random(seed);
        let mut obs = env.reset(seed);
        let mut trace = Vec::new();
        for step in 0..400 {
            let s = env.step(&controller.act(step, &obs));
            obs = s.obs.clone();
            trace.extend(s.obs.iter().map(|v| v.to_bits() as u64));
            trace.push(s.rot_term.to_bits());
            trace.push(s.lift_term.to_bits());
        }
        trace
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
}

#[test]
fn reset_starts_every_episode_afresh() {
    let mut env = env(ObjectSpec::o1());
    let mut controller = Controller::random(1);
    let first = env.reset(11);
    let mut obs = first.clone();
    for step in 0..200 {
        obs = env.step(&controller.act(step, &obs)).obs;
    }
    assert_eq!(env.reset(11), first);
    assert_eq!(env.steps(), 0);
    assert_eq!(env.episode_stats().steps, 0);
}

#[test]
fn random_episodes_stay_finite_on_every_object() {
    for object in ObjectSpec::presets() {
        for seed in 0..2 {
            let mut env = env(object.clone());
            let mut controller = Controller::random(100 + seed);
            let mut obs = env.reset(seed);
            for step in 0..1000 {
                let s = env.step(&controller.act(step, &obs));
                assert!(s.obs.iter().all(|v| v.is_finite()), "{} seed {seed} step {step}: {:?}", object.id, s.obs);
                assert!(s.rot_term.is_finite() && s.lift_term.is_finite());
                obs = s.obs;
            }
            let stats = env.episode_stats();
            let values = [stats.mean_lift_mm, stats.max_lift_mm, stats.lift_success_pct, stats.rotations, stats.contact_pct];
            assert!(values.iter().all(|v| v.is_finite()), "{}: {stats:?}", object.id);
        }
    }
}

#[test]
fn extreme_user_balls_within_validation_ranges_stay_finite() {
    // The corners ObjectSpec::validate accepts: the lightest, smallest ball with the largest
    // dampings (c/I ≈ 2.5e8 s⁻¹), and the heaviest, largest one with none.
    let corners = [
        ObjectSpec { id: "tiny".into(), mass_kg: 1e-4, radius_m: 0.01, x_stiffness_n_per_m: 1e3, x_damping_ns_per_m: 1e2, z_damping_ns_per_m: 1e2, rot_damping_nms_per_rad: 1.0 },
        ObjectSpec { id: "huge".into(), mass_kg: 1.0, radius_m: 0.055, x_stiffness_n_per_m: 0.0, x_damping_ns_per_m: 0.0, z_damping_ns_per_m: 0.0, rot_damping_nms_per_rad: 0.0 },
    ];
    for object in corners {
        assert!(object.validate().is_empty());
        let mut env = env(object.clone());
        let mut controller = Controller::random(9);
        let mut obs = env.reset(9);
        for step in 0..500 {
            obs = env.step(&controller.act(step, &obs)).obs;
            let b = env.ball_state();
            assert!(obs.iter().all(|v| v.is_finite()), "{} step {step}", object.id);
            assert!(b.z_m.is_finite() && b.z_m > 0.0 && b.z_m < 1.0 && b.x_m.abs() < 1.0, "{} step {step}: {b:?}", object.id);
        }
    }
}
