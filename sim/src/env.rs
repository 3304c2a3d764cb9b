//! The training environment: `reset(seed)`, `step(action) -> Step`, episode metrics.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use crate::config::{ActionMapping, BallDampingModel, Finger, SimConfig};
use crate::metrics::{EpisodeStats, MetricsAccumulator};
use crate::sensing::{self, PadForce};
use crate::world::{self, HandPose, World};
use crate::{ObjectSpec, TactileMode};

/// Number of actions: palm slide target, then q1, q2 of index, middle, thumb.
pub const ACTION_DIM: usize = 7;

/// What one control step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step (`TactileMode::obs_dim` values).
    pub obs: Vec<f32>,
    /// Rotation term of the reward before its coefficient: ω_y (rad/s), the ball's mean
    /// rotation rate over the control step (net angle turned / the control step, `control_dt_s`).
    pub rot_term: f64,
    /// Lift term of the reward before its coefficient: −κ·|z_b − z_d| (dimensionless),
    /// at the end of the step.
    pub lift_term: f64,
    /// True after the episode's last control step.
    pub done: bool,
}

impl Step {
    /// r = c_R·ω_y − c_L·κ·|z_b − z_d| (specification §2).
    pub fn reward(&self, c_r: f64, c_l: f64) -> f64 {
        c_r * self.rot_term + c_l * self.lift_term
    }
}

/// The ball's planar state: centre (x, z) in m, unwrapped y angle θ in rad, and velocities.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BallState {
    pub x_m: f64,
    pub z_m: f64,
    pub theta_rad: f64,
    pub vx_m_s: f64,
    pub vz_m_s: f64,
    pub wy_rad_s: f64,
}

/// The whole observable state after a control step, for traces and tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Time since reset (s).
    pub t_s: f64,
    pub ball: BallState,
    /// Palm height above the floor (m).
    pub palm_z_m: f64,
    /// Slide position (m) then q1, q2 of index, middle, thumb (rad, about +y).
    pub joint_pos: [f64; 7],
    pub joint_vel: [f64; 7],
    /// Pad forces, mean over the control step's sub-steps (index, middle, thumb).
    pub pads: [PadForce; 3],
    pub rot_term: f64,
    pub lift_term: f64,
}

/// The training environment: one hand, one ball.
pub struct HandEnv {
    config: SimConfig,
    object: ObjectSpec,
    tactile: TactileMode,
    world: World,
    steps: u32,
    /// Unwrapped ball angle about y, and the wrapped angle it was last read at.
    theta: f64,
    theta_wrapped: f64,
    /// θ at the start of the episode, so rotations count from there.
    theta_start: f64,
    pads: [PadForce; 3],
    rot_term: f64,
    lift_term: f64,
    metrics: MetricsAccumulator,
    /// Per-sub-step velocity decay factors of the ball's x, z and y-rotation dampings.
    decay: [f32; 3],
}

impl HandEnv {
    pub fn new(config: SimConfig, object: ObjectSpec, tactile: TactileMode) -> Self {
        let world = world::build(&config, &object, &start_pose(&config));
        let decay = damping_decay(&config, &object);
        let mut env = HandEnv {
            config,
            object,
            tactile,
            world,
            steps: 0,
            theta: 0.0,
            theta_wrapped: 0.0,
            theta_start: 0.0,
            pads: [PadForce::default(); 3],
            rot_term: 0.0,
            lift_term: 0.0,
            metrics: MetricsAccumulator::default(),
            decay,
        };
        env.reset(0);
        env
    }

    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    pub fn object(&self) -> &ObjectSpec {
        &self.object
    }

    pub fn tactile(&self) -> TactileMode {
        self.tactile
    }

    pub fn obs_dim(&self) -> usize {
        self.tactile.obs_dim()
    }

    /// Control steps taken since the last reset.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Starts a new episode; the reset noise comes from `seed`. The world is rebuilt from
    /// scratch, so an episode depends only on (config, object, seed, actions).
    pub fn reset(&mut self, seed: u64) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pose = start_pose(&self.config);
        let slide_noise = self.config.reset_slide_noise_m;
        let joint_noise = self.config.reset_joint_noise_rad;
        let [lo, hi] = self.config.slide_range_m;
        pose.slide_m = (pose.slide_m + uniform(&mut rng, slide_noise)).clamp(lo, hi);
        for finger in Finger::ALL {
            for joint in 0..2 {
                let [lo, hi] = self.config.joint_range_rad(finger, joint);
                let q = &mut pose.q_rad[finger as usize][joint];
                *q = (*q + uniform(&mut rng, joint_noise)).clamp(lo, hi);
            }
        }
        self.world = world::build(&self.config, &self.object, &pose);
        self.steps = 0;
        self.theta = 0.0;
        self.theta_wrapped = 0.0;
        self.theta_start = 0.0;
        self.pads = [PadForce::default(); 3];
        self.metrics = MetricsAccumulator::default();
        self.rot_term = 0.0;
        self.perturb_ball_and_velocities(&mut rng, &pose);
        self.lift_term = self.lift_term_now();
        self.observe()
    }

    /// The rest of the authors' reset (`HandEnvRot*.reset_model`: uniform ±0.1 on every qpos,
    /// 0.1·N(0, 1) on every qvel), after the hand's joint noise: the ball's x, z and angle, then
    /// the velocities of slide, hinges and ball. Draws nothing when the noise fields are 0 (the
    /// the specification's world). MuJoCo starts the ball's centre at z = 0 ± 0.1, i.e. up to fully inside the
    /// floor, and lets the soft contact push it out; here the ball starts resting (z = radius)
    /// plus |noise| upward, so it is never inside the floor, and no higher than leaves it clear
    /// of the hanging hand.
    fn perturb_ball_and_velocities(&mut self, rng: &mut ChaCha8Rng, pose: &HandPose) {
        let c = &self.config;
        let (ball_noise, angle_noise) = (c.reset_ball_noise_m, c.reset_ball_angle_noise_rad);
        let (lin_noise, ang_noise) = (c.reset_linear_velocity_noise_m_s, c.reset_angular_velocity_noise_rad_s);
        if ball_noise <= 0.0 && angle_noise <= 0.0 && lin_noise <= 0.0 && ang_noise <= 0.0 {
            return;
        }
        let r = self.object.radius_m;
        let lowest_hinge = c.mount_height_m + pose.slide_m + c.finger_bases_m.iter().map(|b| b[2]).fold(f64::INFINITY, f64::min);
        let highest_centre = (lowest_hinge - 2.0 * c.link_length_m - c.link_radius_m - r).max(r);
        let ball = BallState {
            x_m: uniform(rng, ball_noise),
            z_m: (r + uniform(rng, ball_noise).abs()).min(highest_centre),
            theta_rad: uniform(rng, angle_noise),
            ..BallState::default()
        };
        let slide_v = gaussian(rng, lin_noise);
        let hinge_w: [[f64; 2]; 3] = std::array::from_fn(|_| [gaussian(rng, ang_noise), gaussian(rng, ang_noise)]);
        let ball = BallState { vx_m_s: gaussian(rng, lin_noise), vz_m_s: gaussian(rng, lin_noise), wy_rad_s: gaussian(rng, ang_noise), ..ball };
        self.set_ball_state(&ball);

        // Hand velocities, consistent with the joints: the palm slides, each link turns about
        // its hinge on a parent that moves; rapier's linear velocity is the centre of mass's.
        let physics = &mut self.world.physics;
        let palm_v = Vec3::new(0.0, 0.0, slide_v as f32);
        physics.bodies[self.world.palm].set_linvel(palm_v, true);
        for parts in self.world.fingers {
            let [w1, w2] = hinge_w[parts.finger as usize];
            let omega1 = Vec3::new(0.0, w1 as f32, 0.0);
            let omega2 = Vec3::new(0.0, (w1 + w2) as f32, 0.0);
            let hinge1 = physics.bodies[parts.proximal].translation();
            let hinge2 = physics.bodies[parts.distal].translation();
            let v_hinge2 = palm_v + omega1.cross(hinge2 - hinge1);
            for (body, v_hinge, omega, hinge) in [(parts.proximal, palm_v, omega1, hinge1), (parts.distal, v_hinge2, omega2, hinge2)] {
                let b = &mut physics.bodies[body];
                b.recompute_mass_properties_from_colliders(&physics.colliders);
                let com = b.center_of_mass();
                b.set_linvel(v_hinge + omega.cross(com - hinge), true);
                b.set_angvel(omega, true);
            }
        }
    }

    /// Puts the ball in a given state (call right after `reset`, before the first step).
    pub fn set_ball_state(&mut self, ball: &BallState) {
        let body = &mut self.world.physics.bodies[self.world.ball];
        let pose = Pose::from_parts(Vec3::new(ball.x_m as f32, 0.0, ball.z_m as f32), Rotation::from_rotation_y(ball.theta_rad as f32));
        body.set_position(pose, true);
        body.set_linvel(Vec3::new(ball.vx_m_s as f32, 0.0, ball.vz_m_s as f32), true);
        body.set_angvel(Vec3::new(0.0, ball.wy_rad_s as f32, 0.0), true);
        self.theta = ball.theta_rad;
        self.theta_start = ball.theta_rad;
        self.theta_wrapped = hinge_angle(*body.rotation());
        self.lift_term = self.lift_term_now();
    }

    /// Applies 7 actions for one control step, in the units of the world's `action_mapping`:
    /// the specification's [−1, 1] (values outside are clamped) or the servos' control values in m and rad
    /// (clipped to the control ranges, as MuJoCo clips `ctrl`). Either way the env does the
    /// clipping, so a learner may pass its raw sample. NaN is read as 0. Panics if `action`
    /// does not hold 7 values.
    pub fn step(&mut self, action: &[f32]) -> Step {
        assert_eq!(action.len(), ACTION_DIM, "HandEnv::step takes {ACTION_DIM} actions");
        let a: [f64; ACTION_DIM] = std::array::from_fn(|i| {
            let v = action[i] as f64;
            if v.is_nan() {
                0.0
            } else {
                v
            }
        });
        match self.config.action_mapping {
            ActionMapping::Normalized => self.set_targets(&a.map(|v| v.clamp(-1.0, 1.0))),
            ActionMapping::Physical => self.set_physical_targets(&a),
        }
        self.advance()
    }

    /// One control step commanded in the specification's [−1, 1], whatever the world's `action_mapping`
    /// (for scripted controllers and tests): [`SimConfig::encode_action`], then [`HandEnv::step`].
    pub fn step_normalized(&mut self, action: &[f32; ACTION_DIM]) -> Step {
        let encoded = self.config.encode_action(action);
        self.step(&encoded)
    }

    fn advance(&mut self) -> Step {
        let theta_before = self.theta;
        let substeps = self.config.substeps.max(1);
        let mut pads = [PadForce::default(); 3];
        for _ in 0..substeps {
            self.substep();
            for (sum, parts) in pads.iter_mut().zip(&self.world.fingers) {
                sum.add_scaled(&sensing::pad_force(&self.config, &self.world, parts), 1.0 / substeps as f64);
            }
        }
        self.pads = pads;
        self.steps += 1;
        self.rot_term = (self.theta - theta_before) / self.config.control_dt_s;
        self.lift_term = self.lift_term_now();

        let ball = self.ball_state();
        let lift_mm = (ball.z_m - self.object.radius_m) * 1000.0;
        let (band_lo, band_hi) = self.lift_band_mm();
        let pad_contact = pads.iter().any(|p| p.touching_ball);
        let fingers = sensing::fingers_touching_ball(&self.world);
        self.metrics.record(lift_mm, band_lo, band_hi, pad_contact, fingers, self.theta - self.theta_start);

        Step { obs: self.observe(), rot_term: self.rot_term, lift_term: self.lift_term, done: self.steps >= self.config.steps_per_episode }
    }

    /// Metrics of the episode so far, from the simulated state (specification §5).
    pub fn episode_stats(&self) -> EpisodeStats {
        self.metrics.stats()
    }

    /// The lift band counted as success, in mm of lift (desired ± half-width).
    pub fn lift_band_mm(&self) -> (f64, f64) {
        let desired = (self.config.desired_centre_height_m - self.object.radius_m) * 1000.0;
        let w = self.config.lift_band_half_width_mm;
        (desired - w, desired + w)
    }

    pub fn ball_state(&self) -> BallState {
        let body = &self.world.physics.bodies[self.world.ball];
        let p = body.translation();
        let v = body.linvel();
        BallState {
            x_m: p.x as f64,
            z_m: p.z as f64,
            theta_rad: self.theta,
            vx_m_s: v.x as f64,
            vz_m_s: v.z as f64,
            wy_rad_s: body.angvel().y as f64,
        }
    }

    /// Pad forces, mean over the last control step (index, middle, thumb).
    pub fn pad_forces(&self) -> [PadForce; 3] {
        self.pads
    }

    /// Everything observable after the last control step.
    pub fn state(&self) -> State {
        let (joint_pos, joint_vel) = self.joints();
        State {
            t_s: self.steps as f64 * self.config.control_dt_s,
            ball: self.ball_state(),
            palm_z_m: self.world.physics.bodies[self.world.palm].translation().z as f64,
            joint_pos,
            joint_vel,
            pads: self.pads,
            rot_term: self.rot_term,
            lift_term: self.lift_term,
        }
    }

    /// The rapier world, read-only (for tests and diagnostics).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The largest separation of a hand joint's two anchors (m): how far the iterative impulse
    /// joints have let a link drift off its hinge (or the palm off its slide axis).
    pub fn joint_drift_m(&self) -> f64 {
        let bodies = &self.world.physics.bodies;
        let at = |body: RigidBodyHandle, local: Vec3| *bodies[body].position() * local;
        let palm = bodies[self.world.palm].translation();
        // The slide: the palm's centre off the vertical through the mount.
        let mut worst = (palm.x.hypot(palm.y)) as f64;
        let tip = Vec3::new(0.0, 0.0, -self.config.link_length_m as f32);
        for parts in &self.world.fingers {
            let b = self.config.finger_bases_m[parts.finger as usize];
            let base = Vec3::new(b[0] as f32, b[1] as f32, b[2] as f32);
            let q1 = at(self.world.palm, base) - at(parts.proximal, Vec3::ZERO);
            let q2 = at(parts.proximal, tip) - at(parts.distal, Vec3::ZERO);
            worst = worst.max(q1.length() as f64).max(q2.length() as f64);
        }
        worst
    }

    /// Total contact force on the ball in the last sub-step, world frame (N).
    pub fn ball_contact_force(&self) -> [f64; 3] {
        sensing::ball_contact_force(&self.world)
    }

    /// What touched the ball in the last sub-step, by part, and its deepest overlap.
    pub fn ball_contacts(&self) -> sensing::BallContacts {
        sensing::ball_contacts(&self.world)
    }

    fn set_targets(&mut self, a: &[f64; ACTION_DIM]) {
        let c = &self.config;
        let slide = c.slide_target_m(a[0]);
        let targets: [[f64; 2]; 3] = std::array::from_fn(|i| {
            let finger = Finger::ALL[i];
            std::array::from_fn(|joint| c.joint_target_rad(finger, joint, a[1 + 2 * i + joint]))
        });
        self.set_servo_targets(slide, &targets);
    }

    fn set_servo_targets(&mut self, slide_m: f64, targets_rad: &[[f64; 2]; 3]) {
        let c = &self.config;
        let [cp, c_mcp, c_pip] = world::servo_dampings(c).map(|v| v as f32);
        let (kp, kf) = (c.palm_stiffness_n_per_m as f32, c.finger_stiffness_nm_per_rad as f32);
        let slide = slide_m as f32;
        let targets = targets_rad.map(|t| t.map(|v| v as f32));
        let world = &mut self.world;
        // The joint frames put the slide's travel on its local x and each hinge about its x.
        world.set_servo(world.slide, JointAxis::LinX, slide, kp, cp);
        for (parts, [q1, q2]) in world.fingers.into_iter().zip(targets) {
            world.set_servo(parts.q1, JointAxis::AngX, q1, kf, c_mcp);
            world.set_servo(parts.q2, JointAxis::AngX, q2, kf, c_pip);
        }
    }

    /// Servo targets from physical control values, clipped to the control ranges.
    fn set_physical_targets(&mut self, ctrl: &[f64; ACTION_DIM]) {
        let c = &self.config;
        let [lo, hi] = c.slide_range_m;
        let slide = ctrl[0].clamp(lo, hi);
        let targets: [[f64; 2]; 3] = std::array::from_fn(|i| {
            let finger = Finger::ALL[i];
            std::array::from_fn(|joint| {
                let [lo, hi] = c.ctrl_range_rad(joint);
                c.joint_target_from_ctrl_rad(finger, ctrl[1 + 2 * i + joint].clamp(lo, hi))
            })
        });
        self.set_servo_targets(slide, &targets);
    }

    /// One physics sub-step: the ball's spring and dampings, then rapier.
    fn substep(&mut self) {
        if self.config.ball_damping == BallDampingModel::ExactDecay {
            self.decay_ball_velocities();
        }
        self.world.physics.step();

        // Unwrap: the ball turns far less than π per 2 ms sub-step.
        let wrapped = hinge_angle(*self.world.physics.bodies[self.world.ball].rotation());
        self.theta += wrap_to_pi(wrapped - self.theta_wrapped);
        self.theta_wrapped = wrapped;
    }

    fn decay_ball_velocities(&mut self) {
        let [ex, ez, etheta] = self.decay;
        let k = self.object.x_stiffness_n_per_m as f32;
        let body = &mut self.world.physics.bodies[self.world.ball];
        // Dampings as an exact exponential decay over the sub-step, applied before rapier
        // integrates gravity and contacts: stable however stiff (O1's spin: τ ≈ 5 ms), exact
        // for a free spin-down, and static contact forces stay exact (no damping at rest).
        let v = body.linvel();
        let w = body.angvel();
        body.set_linvel(Vec3::new(v.x * ex, 0.0, v.z * ez), false);
        body.set_angvel(Vec3::new(0.0, w.y * etheta, 0.0), false);
        body.reset_forces(false);
        let x = body.translation().x;
        body.add_force(Vec3::new(-k * x, 0.0, 0.0), false);
    }

    fn lift_term_now(&self) -> f64 {
        let z = self.world.physics.bodies[self.world.ball].translation().z as f64;
        -self.config.lift_penalty_scale_per_m * (z - self.config.desired_centre_height_m).abs()
    }

    /// Joint positions and velocities: slide, then q1, q2 per finger.
    fn joints(&self) -> ([f64; 7], [f64; 7]) {
        let bodies = &self.world.physics.bodies;
        let palm = &bodies[self.world.palm];
        let mut pos = [0.0; 7];
        let mut vel = [0.0; 7];
        pos[0] = palm.translation().z as f64 - self.config.mount_height_m;
        vel[0] = palm.linvel().z as f64;
        for parts in &self.world.fingers {
            let i = parts.finger as usize;
            let links = [self.world.palm, parts.proximal, parts.distal];
            for joint in 0..2 {
                let parent = &bodies[links[joint]];
                let child = &bodies[links[joint + 1]];
                let rel = parent.rotation().inverse() * *child.rotation();
                pos[1 + 2 * i + joint] = hinge_angle(rel);
                let axis = *parent.rotation() * Vec3::Y;
                vel[1 + 2 * i + joint] = (child.angvel() - parent.angvel()).dot(axis) as f64;
            }
        }
        (pos, vel)
    }

    fn observe(&self) -> Vec<f32> {
        let (pos, vel) = self.joints();
        let mut obs = Vec::with_capacity(self.obs_dim());
        obs.extend(pos.iter().map(|&v| v as f32));
        obs.extend(vel.iter().map(|&v| v as f32));
        for pad in &self.pads {
            match self.tactile {
                TactileMode::None => {}
                TactileMode::Force3d => obs.extend([pad.t1 as f32, pad.t2 as f32, pad.n as f32]),
                TactileMode::Normal => obs.push(pad.n as f32),
                TactileMode::Binary => obs.push(if pad.touching { 1.0 } else { 0.0 }),
            }
        }
        obs
    }
}

/// The hand at the start of an episode, before noise: slide at its start, fingers hanging.
fn start_pose(config: &SimConfig) -> HandPose {
    HandPose { slide_m: config.slide_start_m, q_rad: [[0.0; 2]; 3] }
}

fn uniform(rng: &mut ChaCha8Rng, half_width: f64) -> f64 {
    if half_width > 0.0 {
        rng.random_range(-half_width..=half_width)
    } else {
        0.0
    }
}

/// sd · N(0, 1) by Box–Muller (two uniform draws); draws nothing when sd is 0.
fn gaussian(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    if sd > 0.0 {
        let u1: f64 = 1.0 - rng.random::<f64>(); // in (0, 1]
        let u2: f64 = rng.random();
        sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    } else {
        0.0
    }
}

/// exp(−c/m·dt) for x and z, exp(−c_θ/I·dt) for the y rotation.
fn damping_decay(config: &SimConfig, object: &ObjectSpec) -> [f32; 3] {
    let dt = config.dt_s();
    let m = object.mass_kg;
    let i = object.inertia_kg_m2();
    [
        (-object.x_damping_ns_per_m / m * dt).exp() as f32,
        (-object.z_damping_ns_per_m / m * dt).exp() as f32,
        (-object.rot_damping_nms_per_rad / i * dt).exp() as f32,
    ]
}

/// The angle about y of a rotation that is (nearly) about y, in (−π, π].
fn hinge_angle(rot: Rotation) -> f64 {
    wrap_to_pi(2.0 * (rot.y as f64).atan2(rot.w as f64))
}

fn wrap_to_pi(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if angle > PI {
        angle - TAU
    } else if angle <= -PI {
        angle + TAU
    } else {
        angle
    }
}
