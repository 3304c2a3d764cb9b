//! The simulation against closed-form physics, each with a stated tolerance, in both study
//! worlds: the paper's (10 ms control, 5 × 2 ms sub-steps) and the authors' (50 ms control,
//! joint friction, knuckles, MuJoCo's reset noise). Where a tolerance differs by profile the
//! test says both and what was measured.

use experiment::Profile;
use sim::*;

const OPEN_TOP: [f32; 7] = [1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0];
const PROFILES: [Profile; 2] = [Profile::Paper, Profile::Authors];

fn env_in(profile: Profile, object: ObjectSpec) -> HandEnv {
    HandEnv::new(profile.world(), object, TactileMode::Force3d)
}

fn env(object: ObjectSpec) -> HandEnv {
    env_in(Profile::Paper, object)
}

/// Control steps covering `seconds` in `config`'s control step.
fn steps_for(config: &SimConfig, seconds: f64) -> u32 {
    (seconds / config.control_dt_s).round() as u32
}

/// A ball with no x spring, so it can fly free beside the hand.
fn springless_o1() -> ObjectSpec {
    ObjectSpec { id: "free".into(), x_stiffness_n_per_m: 0.0, ..ObjectSpec::o1() }
}

#[test]
fn ball_rests_on_floor_at_its_radius_within_1mm() {
    for (profile, object) in PROFILES.into_iter().flat_map(|p| ObjectSpec::presets().into_iter().map(move |o| (p, o))) {
        let mut env = env_in(profile, object.clone());
        env.reset(3);
        env.set_ball_state(&BallState { z_m: object.radius_m, ..Default::default() });
        let config = env.config().clone();
        for _ in 0..steps_for(&config, 2.0) {
            env.step_normalized(&OPEN_TOP);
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
    for profile in PROFILES {
        let object = springless_o1();
        let mut env = env_in(profile, object.clone());
        let config = env.config().clone();
        let (g, b) = (config.gravity_m_s2, object.z_damping_ns_per_m / object.mass_kg);
        env.reset(0);
        let z0 = 0.6;
        env.set_ball_state(&BallState { x_m: 0.2, z_m: z0, ..Default::default() });
        for step in 1..=steps_for(&config, 0.4) {
            env.step_normalized(&OPEN_TOP);
            let t = step as f64 * config.control_dt_s;
            let want = z0 - g / b * t + g / (b * b) * (1.0 - (-b * t).exp());
            let got = env.ball_state().z_m;
            assert!((got - want).abs() < 0.5e-3, "{profile:?} t = {t}: z = {got}, closed form {want}");
        }
    }
}

#[test]
fn free_spin_decays_at_rate_c_over_i() {
    // I·ω' = −c·ω: ω(t) = ω0·e^{−(c/I)t}; for O1, c/I = 204 s⁻¹ (τ ≈ 4.9 ms). The rate fitted
    // over the first 10 ms must be within 8 % of c/I (measured: 5 % slow, the implicit
    // damper's error at 0.5 ms solver sub-steps), and the spin must never change sign.
    let object = ObjectSpec::o1();
    let rate = object.rot_damping_nms_per_rad / object.inertia_kg_m2();
    // Sampled at every sub-step of each profile (2 ms in both).
    for profile in PROFILES {
        let world = profile.world();
        let dt = world.dt_s();
        let config = SimConfig { control_dt_s: dt, substeps: 1, ..world };
        let mut env = HandEnv::new(config, springless_o1(), TactileMode::None);
        env.reset(0);
        let w0 = 20.0;
        env.set_ball_state(&BallState { x_m: 0.2, z_m: 0.6, wy_rad_s: w0, ..Default::default() });
        let mut w = w0;
        let n = (0.010 / dt).round() as u32;
        for _ in 0..n {
            env.step_normalized(&OPEN_TOP);
            let next = env.ball_state().wy_rad_s;
            assert!(next > 0.0 && next < w, "spin must decay monotonically: {w} -> {next}");
            w = next;
        }
        let fitted = (w0 / w).ln() / (n as f64 * dt);
        assert!((fitted / rate - 1.0).abs() < 0.08, "{profile:?}: fitted decay rate {fitted} s⁻¹, c/I = {rate} s⁻¹");
    }
}

#[test]
fn spun_ball_turns_omega0_times_i_over_c_before_stopping_on_every_object() {
    // ∫ω dt = ω0·I/c for a free spin-down. The implicit damper's rate is low by 6–15 % on
    // the stiffest balls (O3, O4: c/I = 408, 556 s⁻¹ at 0.67 ms solver sub-steps), but the
    // angle turned, which is what rotations count, must be within 3 %.
    for (profile, object) in PROFILES.into_iter().flat_map(|p| ObjectSpec::presets().into_iter().map(move |o| (p, o))) {
        let want = 20.0 * object.inertia_kg_m2() / object.rot_damping_nms_per_rad;
        let free = ObjectSpec { x_stiffness_n_per_m: 0.0, ..object.clone() };
        let mut env = HandEnv::new(profile.world(), free, TactileMode::None);
        env.reset(0);
        env.set_ball_state(&BallState { x_m: 0.2, z_m: 0.6, wy_rad_s: 20.0, ..Default::default() });
        for _ in 0..steps_for(&profile.world(), 0.1) {
            env.step_normalized(&OPEN_TOP);
        }
        let turned = env.ball_state().theta_rad;
        assert!((turned / want - 1.0).abs() < 0.03, "{profile:?} {}: turned {turned} rad, ω0·I/c = {want} rad", object.id);
    }
}

#[test]
fn exact_decay_option_spins_down_exactly() {
    // The alternative damping model: ω(t) = ω0·e^{−(c/I)t} to 1e-4 (f32 rounding).
    let object = ObjectSpec::o1();
    let rate = object.rot_damping_nms_per_rad / object.inertia_kg_m2();
    for profile in PROFILES {
        let config = SimConfig { ball_damping: BallDampingModel::ExactDecay, ..profile.world() };
        let dt = config.control_dt_s;
        let mut env = HandEnv::new(config, springless_o1(), TactileMode::None);
        env.reset(0);
        env.set_ball_state(&BallState { x_m: 0.2, z_m: 0.6, wy_rad_s: 20.0, ..Default::default() });
        for step in 1..=3 {
            env.step_normalized(&OPEN_TOP);
            let want = 20.0 * (-rate * dt * step as f64).exp();
            let got = env.ball_state().wy_rad_s;
            // Relative to ω0 (the authors' 50 ms steps decay ω by e^{-10} per step: f32 floor).
            assert!((got - want).abs() < 1e-4 * 20.0, "{profile:?} step {step}: ω = {got}, want {want}");
        }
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
    for profile in PROFILES {
        let mut env = env_in(profile, object.clone());
        let config = env.config().clone();
        env.reset(0);
        let x0 = 0.02;
        env.set_ball_state(&BallState { x_m: x0, z_m: 1.2, ..Default::default() });
        for step in 1..=steps_for(&config, 0.3) {
            env.step_normalized(&OPEN_TOP);
            let t = step as f64 * config.control_dt_s;
            let want = x0 * (-zeta * w0 * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
            let got = env.ball_state().x_m;
            assert!((got - want).abs() < 0.3e-3, "{profile:?} t = {t}: x = {got}, closed form {want}");
        }
    }
}

#[test]
fn palm_servo_sags_by_hand_weight_over_stiffness() {
    // Steady state of the slide servo: k·(target − s) = M·g, so s = target − M·g/k (≈ 49.7 mm).
    // Tolerance 1 mm after 8 s (the servo's damping ratio is ≈ 0.13, so it settles slowly).
    // The authors' hand (0.532 kg) sags 87 mm. Their slide friction stops the palm short of the
    // closed form (measured: −0.1475 m against −0.1644 m after 40 s; MuJoCo's palm too stays
    // 10 mm off its sag line in the step response of specification §8), so there the closed form is checked
    // with the joint friction off: the hand's mass and the servo.
    for profile in PROFILES {
        let config = SimConfig { slide_frictionloss_n: 0.0, finger_frictionloss_nm: 0.0, ..profile.world() };
        let seconds = 8.0;
        let sag = config.hand_mass_kg() * config.gravity_m_s2 / config.palm_stiffness_n_per_m;
        let target = config.slide_target_m(0.0);
        let mut env = HandEnv::new(config.clone(), ObjectSpec::o1(), TactileMode::None);
        env.reset(0);
        let action = [0.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0];
        for _ in 0..steps_for(&config, seconds) {
            env.step_normalized(&action);
        }
        let slide = env.state().joint_pos[0];
        assert!((slide - (target - sag)).abs() < 1e-3, "{profile:?}: slide {slide} m, want {} m (sag {sag} m)", target - sag);
    }
}

#[test]
fn joints_stay_within_limits_and_on_their_hinges_under_random_actions() {
    // Impulse joints are solved iteratively, so limits are soft and links drift: allowed are
    // 3° of hinge-limit overshoot, 2 mm on the slide's limits and 1 mm of anchor separation,
    // over three random episodes (measured at 3 solver iterations: 1.5°, < 0.1 mm, 0.5 mm).
    for profile in PROFILES {
        let config = profile.world();
        let mut worst_deg: f64 = 0.0;
        let mut worst_slide_mm: f64 = 0.0;
        let mut worst_drift_mm: f64 = 0.0;
        for seed in 0..3 {
            let mut env = HandEnv::new(config.clone(), ObjectSpec::o1(), TactileMode::None);
            let mut controller = Controller::random(seed);
            let mut obs = env.reset(seed);
            // The authors' reset may start a joint up to 0.1 beyond its limit's noise-free clamp:
            // measured from the first step on, as in the paper world.
            for step in 0..1000 {
                obs = env.step_normalized(&controller.act(step, &obs)).obs;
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
        eprintln!("{profile:?}: hinge limit overshoot {worst_deg:.2}°, slide {worst_slide_mm:.3} mm, anchors {worst_drift_mm:.3} mm");
        assert!(worst_deg < 3.0, "{profile:?}: hinge limit overshoot {worst_deg}°");
        assert!(worst_slide_mm < 2.0, "{profile:?}: slide limit overshoot {worst_slide_mm} mm");
        assert!(worst_drift_mm < 1.0, "{profile:?}: joint anchors {worst_drift_mm} mm apart");
    }
}

#[test]
fn pad_forces_are_zero_when_nothing_touches_the_pads() {
    for profile in PROFILES {
        let mut env = env_in(profile, ObjectSpec::o1());
        env.reset(5);
        for _ in 0..300 {
            let step = env.step_normalized(&OPEN_TOP);
            assert!(step.obs[14..].iter().all(|&v| v == 0.0), "{profile:?}: tactile values {:?}", &step.obs[14..]);
        }
        assert_eq!(env.episode_stats().contact_pct, 0.0);
    }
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
    let mut worst: f64 = 0.0;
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
        worst = worst.max((pad_z - weight).abs() / weight);
        assert!(pads.iter().all(|p| p.n >= 0.0), "a pad pulls: {pads:?}");
        assert!((pad_z - weight).abs() < 0.02 * weight, "step {step}: pads lift {pad_z} N, weight {weight} N");
    }
    eprintln!("pads carry the weight within {:.3} % over {checked} still steps", 100.0 * worst);
    assert!(checked >= 100, "only {checked} still, pad-only holding steps");
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    for profile in PROFILES {
        let run = |seed: u64| {
            let mut env = env_in(profile, ObjectSpec::o1());
            let mut controller = Controller::random(seed);
            let mut obs = env.reset(seed);
            let mut trace = Vec::new();
            for step in 0..400 {
                let s = env.step_normalized(&controller.act(step, &obs));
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
}

#[test]
fn reset_starts_every_episode_afresh() {
    for profile in PROFILES {
        let mut env = env_in(profile, ObjectSpec::o1());
        let mut controller = Controller::random(1);
        let first = env.reset(11);
        let mut obs = first.clone();
        for step in 0..200 {
            obs = env.step_normalized(&controller.act(step, &obs)).obs;
        }
        assert_eq!(env.reset(11), first);
        assert_eq!(env.steps(), 0);
        assert_eq!(env.episode_stats().steps, 0);
    }
}

#[test]
fn random_episodes_stay_finite_on_every_object() {
    for (profile, object) in PROFILES.into_iter().flat_map(|p| ObjectSpec::presets().into_iter().map(move |o| (p, o))) {
        for seed in 0..2 {
            let mut env = env_in(profile, object.clone());
            let mut controller = Controller::random(100 + seed);
            let mut obs = env.reset(seed);
            for step in 0..1000 {
                let s = env.step_normalized(&controller.act(step, &obs));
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
        ObjectSpec {
            id: "tiny".into(),
            mass_kg: 1e-4,
            radius_m: 0.01,
            x_stiffness_n_per_m: 1e3,
            x_damping_ns_per_m: 1e2,
            z_damping_ns_per_m: 1e2,
            rot_damping_nms_per_rad: 1.0,
        },
        ObjectSpec {
            id: "huge".into(),
            mass_kg: 1.0,
            radius_m: 0.055,
            x_stiffness_n_per_m: 0.0,
            x_damping_ns_per_m: 0.0,
            z_damping_ns_per_m: 0.0,
            rot_damping_nms_per_rad: 0.0,
        },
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

#[test]
fn authors_reset_spreads_ball_and_velocities_and_never_starts_the_ball_in_the_floor() {
    // HandManipulate.py's reset_model: uniform ±0.1 on every qpos, 0.1·N(0, 1) on every qvel.
    // Here the ball's z noise only lifts it off the floor (z ≥ radius).
    let object = ObjectSpec::o1();
    let mut env = HandEnv::new(Profile::Authors.world(), object.clone(), TactileMode::None);
    let (mut xs, mut lifted, mut moving) = (Vec::new(), 0, 0);
    for seed in 0..200 {
        env.reset(seed);
        let b = env.ball_state();
        assert!(b.z_m >= object.radius_m - 1e-6 && b.z_m <= object.radius_m + 0.1 + 1e-6, "seed {seed}: z {}", b.z_m);
        assert!(b.x_m.abs() <= 0.1 + 1e-6 && b.theta_rad.abs() <= 0.1 + 1e-6);
        xs.push(b.x_m);
        lifted += usize::from(b.z_m > object.radius_m + 1e-3);
        moving += usize::from(b.vx_m_s.abs() > 1e-3 && env.state().joint_vel.iter().any(|v| v.abs() > 1e-3));
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
    // Uniform ±0.1: s.d. 0.0577 (±15 % over 200 draws).
    assert!((sd / 0.0577 - 1.0).abs() < 0.15, "x s.d. {sd}");
    assert!(lifted > 150 && moving > 180, "lifted {lifted}, moving {moving} of 200");
}

#[test]
fn planar_body_locks_keep_the_hand_in_its_plane_on_its_hinges_and_in_its_limits() {
    // The option's physics in both hands: under random actions the palm stays on its slide's
    // axis, every link turns about y only, the hinge anchors hold (measured 0.29 mm paper,
    // 0.08 mm authors) and no limit is overshot; and the scripted grasp still lifts O1.
    for profile in PROFILES {
        let config = SimConfig { planar_body_locks: true, ..profile.world() };
        let mut env = HandEnv::new(config.clone(), ObjectSpec::o1(), TactileMode::None);
        let mut controller = Controller::random(3);
        let mut obs = env.reset(3);
        let (mut drift_mm, mut overshoot_deg, mut off_plane): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for step in 0..1000 {
            obs = env.step_normalized(&controller.act(step, &obs)).obs;
            drift_mm = drift_mm.max(env.joint_drift_m() * 1000.0);
            let q = env.state().joint_pos;
            for finger in Finger::ALL {
                for joint in 0..2 {
                    let [lo, hi] = config.joint_range_rad(finger, joint);
                    let v = q[1 + 2 * finger as usize + joint];
                    overshoot_deg = overshoot_deg.max((lo - v).max(v - hi).to_degrees());
                }
            }
            let world = env.world();
            let bodies = &world.physics.bodies;
            let palm = bodies[world.palm].translation();
            off_plane = off_plane.max(palm.x.abs().max(palm.y.abs()) as f64);
            for parts in world.fingers {
                for body in [parts.proximal, parts.distal] {
                    let r = bodies[body].rotation();
                    off_plane = off_plane.max(r.x.abs().max(r.z.abs()) as f64);
                }
            }
        }
        assert!(drift_mm < 1.0, "{profile:?}: anchors {drift_mm} mm apart");
        assert!(overshoot_deg < 0.5, "{profile:?}: hinge limit overshoot {overshoot_deg}°");
        assert!(off_plane < 1e-3, "{profile:?}: the hand left its plane by {off_plane}");
    }
    let config = SimConfig { planar_body_locks: true, ..SimConfig::default() };
    let object = ObjectSpec::o1();
    let mut env = HandEnv::new(config.clone(), object.clone(), TactileMode::None);
    let mut controller = Controller::lift(&config, &object);
    let mut obs = env.reset(1);
    for step in 0..1000 {
        obs = env.step(&controller.act(step, &obs)).obs;
    }
    let stats = env.episode_stats();
    assert!(stats.lift_success_pct >= 50.0, "{stats:?}");
}
