//! Every physical and numerical parameter of the world (specification §1–2), with the specification's defaults, as
//! plain data: a sweep names any field under `"world"` and the simulator builds from it.
//! [`SimConfig::validate`] checks every value and names the field.

use serde::{Deserialize, Serialize};

/// Height of the palm disc above the finger hinges in the authors' XML (`palm` geom at z 0.01
/// in the hand body, the fingers' bodies at z 0).
pub const AUTHORS_PALM_ABOVE_HINGES_M: f64 = 0.010;
/// Regularisation of `frictionloss="2"` per joint class, calibrated so our step responses match
/// MuJoCo's (docs/profiles.md).
pub const AUTHORS_SLIDE_FRICTION_DAMPING_NS_PER_M: f64 = 413.0;
pub const AUTHORS_MCP_FRICTION_DAMPING_NMS_PER_RAD: f64 = 0.117;
pub const AUTHORS_PIP_FRICTION_DAMPING_NMS_PER_RAD: f64 = 0.017;
/// Mass of each finger link in the authors' XML (`MOhand_ball_*.xml`: 0.068 kg per capsule).
pub const AUTHORS_LINK_MASS_KG: f64 = 0.068;

/// Desired lift of the ball centre above its resting height is derived from this absolute
/// target height of the centre (specification §2: z_d = 0.060 m, i.e. 25 mm of lift for the 35 mm ball).
pub const DESIRED_CENTRE_HEIGHT_M: f64 = 0.060;
/// Half-width of the lift band counted as success (specification §5: ±4 mm).
pub const LIFT_BAND_HALF_WIDTH_MM: f64 = 4.0;
/// Scale of the lift penalty (specification §2: κ = 95 m⁻¹).
pub const LIFT_PENALTY_SCALE_PER_M: f64 = 95.0;

/// Which finger, in the order of the action and observation vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Finger {
    Index,
    Middle,
    Thumb,
}

impl Finger {
    pub const ALL: [Finger; 3] = [Finger::Index, Finger::Middle, Finger::Thumb];

    pub fn name(self) -> &'static str {
        match self {
            Finger::Index => "index",
            Finger::Middle => "middle",
            Finger::Thumb => "thumb",
        }
    }

    /// +1 when a positive hinge angle (about +y) swings the fingertip toward the palm centre.
    /// Index and middle sit at −x, so they close with negative angles; the thumb mirrors them.
    pub fn closing_sign(self) -> f64 {
        match self {
            Finger::Index | Finger::Middle => -1.0,
            Finger::Thumb => 1.0,
        }
    }
}

/// How the hand's slide and hinges are simulated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointFormulation {
    /// rapier impulse joints: constraints between free bodies, solved iteratively. Faster;
    /// links drift a fraction of a mm off their hinges and limits are soft (≈ 1–2°).
    Impulse,
    /// rapier multibody joints: reduced coordinates, exact hinges and limits, slower.
    Multibody,
}

/// How the ball's x spring and its three viscous dampings are integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BallDampingModel {
    /// As motors of a joint from a fixed anchor to the ball (spring and dampers on x, damper
    /// on z and on the y rotation), solved implicitly by rapier together with the contacts:
    /// stable for any coefficient, and exact in steady states (a ball driven at ω feels c·ω).
    SolverMotors,
    /// An exact exponential decay exp(−c/m·dt) of each velocity before every sub-step, and an
    /// explicit spring force: exact free decay, but a driven ball feels only
    /// (1 − e^{−c dt/m})/(dt/m) of the damping force.
    ExactDecay,
}

/// What the 7 numbers handed to `HandEnv::step` mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ActionMapping {
    /// specification §1: each action is clamped to [−1, 1] and mapped affinely onto its actuator's range
    /// (slide: −1 lowest, +1 highest; fingers: −1 open, +1 closed toward the palm centre).
    #[default]
    Normalized,
    /// The authors' code (specification §8): each action is the servo's control value in physical units,
    /// as MuJoCo's `ctrl` — the slide target in m, each finger joint's target in rad — clipped
    /// to the actuator's control range. As in the authors' XML the thumb's two actuators have
    /// gear −1: its joint target is −ctrl, so for every finger a negative ctrl closes the PIP and
    /// a positive one opens the MCP. Control ranges: `slide_range_m`, `q1_range_rad`,
    /// `q2_range_rad` (the index's, for every finger).
    Physical,
}

/// Every physical parameter of the world, with the specification's defaults. Lengths in m, masses in kg,
/// angles in rad, times in s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    pub gravity_m_s2: f64,
    /// Sliding friction of the floor, the fingers, the palm and the ball (rapier averages pairs).
    pub friction: f64,

    pub palm_radius_m: f64,
    pub palm_thickness_m: f64,
    pub palm_mass_kg: f64,
    /// Height of the slide's zero above the floor; palm height = mount + slide.
    pub mount_height_m: f64,
    /// Travel of the vertical slide, relative to the mount.
    pub slide_range_m: [f64; 2],
    /// Slide position at the start of an episode (palm at 0.200 m).
    pub slide_start_m: f64,
    pub palm_stiffness_n_per_m: f64,
    pub palm_damping_ns_per_m: f64,

    pub link_length_m: f64,
    pub link_radius_m: f64,
    pub link_mass_kg: f64,
    /// Hinge of each finger's base link in the palm frame: index, middle, thumb.
    pub finger_bases_m: [[f64; 3]; 3],
    /// Base ("MCP") hinge range, the same for every finger.
    pub q1_range_rad: [f64; 2],
    /// Middle ("PIP") hinge range of index and middle; the thumb's is mirrored.
    pub q2_range_rad: [f64; 2],
    pub finger_stiffness_nm_per_rad: f64,
    pub finger_damping_nms_per_rad: f64,
    /// The pad is the distal link from this distance from its hinge to the tip.
    pub pad_start_m: f64,
    /// Radius of the knuckle cylinder at every hinge (axis along the hinge, carried by the link
    /// below it, colliding like the links); 0 = no knuckles. Authors' XML: 0.010 m.
    pub knuckle_radius_m: f64,
    /// Length of each knuckle cylinder along its hinge. Authors' XML: 0.010 m (half-size 0.005).
    pub knuckle_length_m: f64,
    /// Mass of each knuckle cylinder. Authors' XML: none given, so MuJoCo's density 1000 kg/m³
    /// gives π·0.01²·0.01·1000 = 3.14 g.
    pub knuckle_mass_kg: f64,
    /// Extra mass of each pad (the authors' `PIP*_FS` capsule, radius 4.5 mm over the pad's
    /// 20 mm: 1.65 g at density 1000), added at the pad's centre; the pad's shape is the link's.
    pub pad_mass_kg: f64,

    /// Dry friction of the slide (MuJoCo `frictionloss`, N): the largest force it can apply.
    /// 0 = none. With [`SimConfig::slide_friction_damping_ns_per_m`] it is a regularised Coulomb
    /// friction: a viscous force c·v capped at this value, as MuJoCo's soft friction behaves.
    pub slide_frictionloss_n: f64,
    /// Regularisation of the slide's dry friction (N·s/m): the viscous slope below the cap.
    pub slide_friction_damping_ns_per_m: f64,
    /// Dry friction of every finger hinge (MuJoCo `frictionloss`, N·m); 0 = none.
    pub finger_frictionloss_nm: f64,
    /// Regularisation of the base ("MCP") hinges' friction (N·m·s/rad).
    pub mcp_friction_damping_nms_per_rad: f64,
    /// Regularisation of the middle ("PIP") hinges' friction (N·m·s/rad).
    pub pip_friction_damping_nms_per_rad: f64,

    pub joints: JointFormulation,
    /// The hand moves in x–z planes (every hinge turns about y, the slide runs along z): with
    /// impulse joints, hold the palm to its slide and the links to turns about y by rapier's
    /// per-body axis locks (exact, and no solver rows) instead of by the joints' rows (soft,
    /// rebuilt and solved at every internal sub-step). Each hinge keeps its 3 translation rows
    /// of 5, the slide none: 22 % fewer instructions per control step, 24 % more samples per
    /// second. The links' translations stay on the joints' rows: rapier's 3D Coulomb friction
    /// leaves out the coupling of the two tangent directions through an anisotropic inverse
    /// mass (a translation lock), and with locked pads the scripted grasp loses the ball.
    /// No effect with multibody joints. On in every profile since commit 12c3b54: the `lift-norm`
    /// screen (C1's lift-only half, 30 seeds per world, docs/reproduction.md §3.1) learned the
    /// hold as often with it as with the joint rows. A stored world that predates this field
    /// (a trial spec in the coordinator's database or a `--trial-spec` file) reads as `false`,
    /// the world it ran in.
    #[serde(default)]
    pub planar_body_locks: bool,
    /// With multibody joints only: the ball's y is held by this spring (critically damped)
    /// instead of a lock.
    pub ball_y_spring_n_per_m: f64,
    pub control_dt_s: f64,
    /// Physics sub-steps per control step (dt = control_dt / substeps).
    pub substeps: u32,
    /// rapier's `num_solver_iterations` per sub-step.
    pub solver_iterations: u32,
    /// rapier's `num_internal_stabilization_iterations` (position-error passes per sub-step).
    pub stabilization_iterations: u32,
    /// rapier's `num_internal_pgs_iterations`: velocity passes within each of its internal
    /// sub-steps (which rebuild every joint's rows; these passes do not).
    pub pgs_iterations: u32,
    /// rapier's `warmstart_joints`: start each joint solve from the last sub-step's impulses.
    pub warmstart_joints: bool,
    /// rapier's length unit: its tolerances (allowed penetration 0.005·unit, contact prediction
    /// 0.02·unit) scale with it; 1 m would allow 5 mm of penetration, too coarse for this hand.
    pub length_unit_m: f64,
    pub ball_damping: BallDampingModel,
    /// rapier's continuous collision detection for fast bodies (off: nothing here moves a
    /// collider's size in one 2 ms sub-step).
    pub continuous_collision: bool,
    pub steps_per_episode: u32,
    /// What an action means: the specification's [−1, 1] (default) or the authors' physical units.
    pub action_mapping: ActionMapping,

    /// Uniform reset noise: ± this on every finger joint.
    pub reset_joint_noise_rad: f64,
    /// Uniform reset noise: ± this on the slide.
    pub reset_slide_noise_m: f64,
    /// Uniform reset noise: ± this on the ball's x and z (z only upward of resting: see
    /// `HandEnv::reset`).
    pub reset_ball_noise_m: f64,
    /// Uniform reset noise: ± this on the ball's angle about y.
    pub reset_ball_angle_noise_rad: f64,
    /// Gaussian reset velocity: this × N(0, 1) on the slide (m/s) and the ball's x and z (m/s).
    pub reset_linear_velocity_noise_m_s: f64,
    /// Gaussian reset velocity: this × N(0, 1) on every finger hinge and the ball's spin (rad/s).
    pub reset_angular_velocity_noise_rad_s: f64,

    /// z_d: desired ball-centre height (specification §2).
    pub desired_centre_height_m: f64,
    /// κ: scale of the lift penalty (m⁻¹).
    pub lift_penalty_scale_per_m: f64,
    /// Half-width of the lift band counted as success (mm).
    pub lift_band_half_width_mm: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        SimConfig {
            gravity_m_s2: 9.81,
            friction: 1.0,
            palm_radius_m: 0.060,
            palm_thickness_m: 0.002,
            palm_mass_kg: 0.100,
            mount_height_m: 0.300,
            slide_range_m: [-0.170, 0.015],
            slide_start_m: -0.100,
            palm_stiffness_n_per_m: 60.0,
            palm_damping_ns_per_m: 1.1,
            link_length_m: 0.050,
            link_radius_m: 0.005,
            link_mass_kg: 0.034,
            finger_bases_m: [[-0.040, 0.025, 0.0], [-0.040, -0.025, 0.0], [0.040, 0.0, 0.0]],
            q1_range_rad: [-45.0 * deg, 45.0 * deg],
            q2_range_rad: [-90.0 * deg, 0.0],
            finger_stiffness_nm_per_rad: 0.275,
            finger_damping_nms_per_rad: 0.0055,
            pad_start_m: 0.030,
            knuckle_radius_m: 0.0,
            knuckle_length_m: 0.0,
            knuckle_mass_kg: 0.0,
            pad_mass_kg: 0.0,
            slide_frictionloss_n: 0.0,
            slide_friction_damping_ns_per_m: 0.0,
            finger_frictionloss_nm: 0.0,
            mcp_friction_damping_nms_per_rad: 0.0,
            pip_friction_damping_nms_per_rad: 0.0,
            joints: JointFormulation::Impulse,
            planar_body_locks: true,
            ball_y_spring_n_per_m: 2000.0,
            control_dt_s: 0.010,
            substeps: 5,
            solver_iterations: 3,
            stabilization_iterations: 1,
            pgs_iterations: 1,
            warmstart_joints: false,
            length_unit_m: 0.1,
            ball_damping: BallDampingModel::SolverMotors,
            continuous_collision: false,
            steps_per_episode: 1000,
            action_mapping: ActionMapping::Normalized,
            reset_joint_noise_rad: 0.01,
            reset_slide_noise_m: 0.002,
            reset_ball_noise_m: 0.0,
            reset_ball_angle_noise_rad: 0.0,
            reset_linear_velocity_noise_m_s: 0.0,
            reset_angular_velocity_noise_rad_s: 0.0,
            desired_centre_height_m: DESIRED_CENTRE_HEIGHT_M,
            lift_penalty_scale_per_m: LIFT_PENALTY_SCALE_PER_M,
            lift_band_half_width_mm: LIFT_BAND_HALF_WIDTH_MM,
        }
    }
}

impl SimConfig {
    /// The authors' world as their released code ran it (specification §8; `docs/profiles.md` gives each
    /// value's source in pojaghi/In-hand-manipulation): MuJoCo's 0.01 s timestep × frame_skip 5
    /// = 50 ms control steps, 0.068 kg links with 10 mm knuckle cylinders (hand 0.532 kg),
    /// `frictionloss="2"` on the slide and the six hinges (as regularised friction, calibrated
    /// to MuJoCo's step responses), actions in physical units, the palm disc 10 mm above the
    /// finger hinges, the slide starting at 0 and MuJoCo's reset noise.
    pub fn authors() -> Self {
        let paper = SimConfig::default();
        let [index, middle, thumb] = paper.finger_bases_m;
        let below_palm = |b: [f64; 3]| [b[0], b[1], b[2] - AUTHORS_PALM_ABOVE_HINGES_M];
        SimConfig {
            gravity_m_s2: 9.8,
            mount_height_m: paper.mount_height_m + AUTHORS_PALM_ABOVE_HINGES_M,
            finger_bases_m: [below_palm(index), below_palm(middle), below_palm(thumb)],
            slide_start_m: 0.0,
            link_mass_kg: AUTHORS_LINK_MASS_KG,
            knuckle_radius_m: 0.010,
            knuckle_length_m: 0.010,
            knuckle_mass_kg: 1000.0 * std::f64::consts::PI * 0.010 * 0.010 * 0.010,
            pad_mass_kg: 1000.0 * std::f64::consts::PI * 0.0045 * 0.0045 * (0.020 + 4.0 / 3.0 * 0.0045),
            slide_frictionloss_n: 2.0,
            slide_friction_damping_ns_per_m: AUTHORS_SLIDE_FRICTION_DAMPING_NS_PER_M,
            finger_frictionloss_nm: 2.0,
            mcp_friction_damping_nms_per_rad: AUTHORS_MCP_FRICTION_DAMPING_NMS_PER_RAD,
            pip_friction_damping_nms_per_rad: AUTHORS_PIP_FRICTION_DAMPING_NMS_PER_RAD,
            control_dt_s: 0.050,
            // 2 ms sub-steps × 8 solver iterations: the closed-form tests alone hold from 10
            // sub-steps (5 ms; at 5 the spin decay is 11 % slow and hinge anchors part 1.02 mm),
            // but the friction's large servo damping needs 2 ms and 8 Gauss–Seidel passes for the
            // index and middle MCP to creep like the thumb's (at 3 passes they stall; at 5 ms and 8
            // they stall too). ≈ 1.0 ms per control step (docs/profiles.md).
            substeps: 25,
            solver_iterations: 8,
            action_mapping: ActionMapping::Physical,
            reset_joint_noise_rad: 0.1,
            reset_slide_noise_m: 0.1,
            reset_ball_noise_m: 0.1,
            reset_ball_angle_noise_rad: 0.1,
            reset_linear_velocity_noise_m_s: 0.1,
            reset_angular_velocity_noise_rad_s: 0.1,
            ..paper
        }
    }

    /// Checks every value; returns (field, reason) pairs. Ranges are wide (a researcher may
    /// explore), but exclude what the simulator cannot build or would step unstably.
    pub fn validate(&self) -> Vec<(&'static str, String)> {
        let mut errors = Vec::new();
        let mut range = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if !v.is_finite() || v < lo || v > hi {
                errors.push((field, format!("must be a finite number in [{lo}, {hi}], got {v}")));
            }
        };
        range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0);
        range("friction", self.friction, 0.0, 10.0);
        range("palm_radius_m", self.palm_radius_m, 0.01, 0.5);
        range("palm_thickness_m", self.palm_thickness_m, 0.0005, 0.1);
        range("palm_mass_kg", self.palm_mass_kg, 1e-4, 100.0);
        range("mount_height_m", self.mount_height_m, 0.05, 2.0);
        range("slide_range_m[0]", self.slide_range_m[0], -2.0, 2.0);
        range("slide_range_m[1]", self.slide_range_m[1], -2.0, 2.0);
        range("slide_start_m", self.slide_start_m, -2.0, 2.0);
        range("palm_stiffness_n_per_m", self.palm_stiffness_n_per_m, 0.0, 1e6);
        range("palm_damping_ns_per_m", self.palm_damping_ns_per_m, 0.0, 1e4);
        range("link_length_m", self.link_length_m, 0.005, 0.5);
        range("link_radius_m", self.link_radius_m, 0.001, 0.1);
        range("link_mass_kg", self.link_mass_kg, 1e-4, 10.0);
        for base in &self.finger_bases_m {
            for &c in base {
                range("finger_bases_m", c, -0.5, 0.5);
            }
        }
        let pi = std::f64::consts::PI;
        range("q1_range_rad[0]", self.q1_range_rad[0], -pi, pi);
        range("q1_range_rad[1]", self.q1_range_rad[1], -pi, pi);
        range("q2_range_rad[0]", self.q2_range_rad[0], -pi, pi);
        range("q2_range_rad[1]", self.q2_range_rad[1], -pi, pi);
        range("finger_stiffness_nm_per_rad", self.finger_stiffness_nm_per_rad, 0.0, 1e4);
        range("finger_damping_nms_per_rad", self.finger_damping_nms_per_rad, 0.0, 1e3);
        range("pad_start_m", self.pad_start_m, 0.0, self.link_length_m.max(0.0));
        range("knuckle_radius_m", self.knuckle_radius_m, 0.0, 0.1);
        range("knuckle_length_m", self.knuckle_length_m, 0.0, 0.1);
        range("knuckle_mass_kg", self.knuckle_mass_kg, 0.0, 10.0);
        range("pad_mass_kg", self.pad_mass_kg, 0.0, 10.0);
        range("slide_frictionloss_n", self.slide_frictionloss_n, 0.0, 1e4);
        range("slide_friction_damping_ns_per_m", self.slide_friction_damping_ns_per_m, 0.0, 1e5);
        range("finger_frictionloss_nm", self.finger_frictionloss_nm, 0.0, 1e3);
        range("mcp_friction_damping_nms_per_rad", self.mcp_friction_damping_nms_per_rad, 0.0, 1e3);
        range("pip_friction_damping_nms_per_rad", self.pip_friction_damping_nms_per_rad, 0.0, 1e3);
        range("ball_y_spring_n_per_m", self.ball_y_spring_n_per_m, 0.0, 1e7);
        range("control_dt_s", self.control_dt_s, 1e-4, 1.0);
        range("length_unit_m", self.length_unit_m, 1e-3, 10.0);
        range("reset_joint_noise_rad", self.reset_joint_noise_rad, 0.0, 1.0);
        range("reset_slide_noise_m", self.reset_slide_noise_m, 0.0, 0.5);
        range("reset_ball_noise_m", self.reset_ball_noise_m, 0.0, 0.5);
        range("reset_ball_angle_noise_rad", self.reset_ball_angle_noise_rad, 0.0, std::f64::consts::PI);
        range("reset_linear_velocity_noise_m_s", self.reset_linear_velocity_noise_m_s, 0.0, 10.0);
        range("reset_angular_velocity_noise_rad_s", self.reset_angular_velocity_noise_rad_s, 0.0, 100.0);
        range("desired_centre_height_m", self.desired_centre_height_m, 0.0, 1.0);
        range("lift_penalty_scale_per_m", self.lift_penalty_scale_per_m, 0.0, 1e4);
        range("lift_band_half_width_mm", self.lift_band_half_width_mm, 0.0, 1000.0);
        let mut ordered = |field: &'static str, r: [f64; 2]| {
            if r[0] >= r[1] {
                errors.push((field, format!("must be [low, high] with low < high, got {r:?}")));
            }
        };
        ordered("slide_range_m", self.slide_range_m);
        ordered("q1_range_rad", self.q1_range_rad);
        ordered("q2_range_rad", self.q2_range_rad);
        if !(1..=1000).contains(&self.substeps) {
            errors.push(("substeps", format!("must be 1 to 1000, got {}", self.substeps)));
        } else if self.dt_s() > 0.01 {
            errors.push(("substeps", format!("the physics sub-step control_dt_s / substeps must be at most 0.01 s, got {} s", self.dt_s())));
        }
        if !(1..=100).contains(&self.solver_iterations) {
            errors.push(("solver_iterations", format!("must be 1 to 100, got {}", self.solver_iterations)));
        }
        if !(1..=100).contains(&self.pgs_iterations) {
            errors.push(("pgs_iterations", format!("must be 1 to 100, got {}", self.pgs_iterations)));
        }
        if self.stabilization_iterations > 100 {
            errors.push(("stabilization_iterations", format!("must be 0 to 100, got {}", self.stabilization_iterations)));
        }
        if self.knuckle_radius_m > 0.0 && self.knuckle_length_m.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            errors.push(("knuckle_length_m", "must be positive when knuckle_radius_m is".to_string()));
        }
        if !(self.slide_range_m[0]..=self.slide_range_m[1]).contains(&self.slide_start_m) {
            errors.push(("slide_start_m", format!("must lie in slide_range_m {:?}, got {}", self.slide_range_m, self.slide_start_m)));
        }
        errors
    }

    /// Physics sub-step (s).
    pub fn dt_s(&self) -> f64 {
        self.control_dt_s / self.substeps.max(1) as f64
    }

    /// Mass of the moving hand: palm, three fingers of two links (each with its knuckle) and
    /// three pads.
    pub fn hand_mass_kg(&self) -> f64 {
        self.palm_mass_kg + 6.0 * (self.link_mass_kg + self.knuckle_mass_kg) + 3.0 * self.pad_mass_kg
    }

    /// Control range of a finger joint's actuator in [`ActionMapping::Physical`] (the index's
    /// joint range, for every finger: the thumb's actuators have gear −1).
    pub fn ctrl_range_rad(&self, joint: usize) -> [f64; 2] {
        if joint == 0 {
            self.q1_range_rad
        } else {
            self.q2_range_rad
        }
    }

    /// The joint angle a physical control value commands (gear −1 on the thumb).
    pub fn joint_target_from_ctrl_rad(&self, finger: Finger, ctrl: f64) -> f64 {
        -finger.closing_sign() * ctrl
    }

    /// The 7 values `HandEnv::step` expects for a command given in [−1, 1] (the specification's mapping):
    /// the same values in [`ActionMapping::Normalized`], the servo targets' control values in
    /// [`ActionMapping::Physical`]. Scripted controllers think in [−1, 1] and go through this.
    pub fn encode_action(&self, normalized: &[f32; 7]) -> [f32; 7] {
        match self.action_mapping {
            ActionMapping::Normalized => *normalized,
            ActionMapping::Physical => std::array::from_fn(|i| {
                let a = (normalized[i] as f64).clamp(-1.0, 1.0);
                if i == 0 {
                    return self.slide_target_m(a) as f32;
                }
                let finger = Finger::ALL[(i - 1) / 2];
                let q = self.joint_target_rad(finger, (i - 1) % 2, a);
                (-finger.closing_sign() * q) as f32
            }),
        }
    }

    /// Hinge range of one finger's joint (`joint` 0 = q1, 1 = q2), as [lo, hi] about +y.
    pub fn joint_range_rad(&self, finger: Finger, joint: usize) -> [f64; 2] {
        if joint == 0 {
            return self.q1_range_rad;
        }
        match finger {
            Finger::Index | Finger::Middle => self.q2_range_rad,
            Finger::Thumb => [-self.q2_range_rad[1], -self.q2_range_rad[0]],
        }
    }

    /// Servo target of one finger joint for an action in [−1, 1]: −1 is the open end of the
    /// range, +1 the closed end (toward the palm centre), so positive actions close every finger.
    pub fn joint_target_rad(&self, finger: Finger, joint: usize, action: f64) -> f64 {
        let [lo, hi] = self.joint_range_rad(finger, joint);
        let (open, closed) = if finger.closing_sign() > 0.0 { (lo, hi) } else { (hi, lo) };
        open + (closed - open) * 0.5 * (action + 1.0)
    }

    /// Servo target of the slide for an action in [−1, 1]: −1 lowest, +1 highest.
    pub fn slide_target_m(&self, action: f64) -> f64 {
        let [lo, hi] = self.slide_range_m;
        lo + (hi - lo) * 0.5 * (action + 1.0)
    }

    /// The action that commands a slide target (inverse of [`SimConfig::slide_target_m`]).
    pub fn slide_action(&self, target_m: f64) -> f64 {
        let [lo, hi] = self.slide_range_m;
        (2.0 * (target_m - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
    }
}
