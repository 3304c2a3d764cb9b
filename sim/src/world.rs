//! Building the rapier world: floor, the hand on its slide, and the ball.
//!
//! Joints are rapier *impulse* joints (see the crate docs for why). The hand's bodies collide
//! only with the ball and the floor (the floor only where they can reach it), never with each other.

use rapier3d::prelude::*;

use crate::config::{BallDampingModel, Finger, JointFormulation, SimConfig};
use crate::ObjectSpec;

const HAND: Group = Group::GROUP_1;
const BALL: Group = Group::GROUP_2;
const FLOOR: Group = Group::GROUP_3;

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// Clearance kept between the hand's lowest reachable point and the floor before the hand–floor
/// pairs are left out: more than the slide limit's softness (< 2 mm, tested) and rapier's contact
/// prediction distance (0.02 × the length unit).
const FLOOR_CLEARANCE_M: f64 = 0.010;

/// Height of the lowest point any hand collider can reach: the palm at the bottom of its slide,
/// a finger hanging straight down (both links, the capsule's radius below the tip), or a knuckle
/// at the middle hinge.
pub fn hand_lowest_reach_m(config: &SimConfig) -> f64 {
    let palm_z = config.mount_height_m + config.slide_range_m[0];
    let palm_bottom = palm_z - 0.5 * config.palm_thickness_m;
    let lowest_hinge = config.finger_bases_m.iter().map(|b| palm_z + b[2]).fold(f64::INFINITY, f64::min);
    let tip = lowest_hinge - 2.0 * config.link_length_m - config.link_radius_m;
    let knuckle = if config.knuckle_radius_m > 0.0 { lowest_hinge - config.link_length_m - config.knuckle_radius_m } else { f64::INFINITY };
    palm_bottom.min(tip).min(knuckle)
}

/// Whether the hand can touch the floor at all. When it cannot (the specification's world: the fingertips
/// stop 25 mm above it), the hand's colliders leave the floor out of their filter, so the narrow
/// phase never tests those pairs: the same contacts, a tenth less physics time.
pub fn hand_can_reach_floor(config: &SimConfig) -> bool {
    hand_lowest_reach_m(config) < FLOOR_CLEARANCE_M
}

/// A joint of the hand, in whichever formulation the world uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandJoint {
    Impulse(ImpulseJointHandle),
    Multibody(MultibodyJointHandle),
}

/// One finger's bodies, hinges and its pad collider (the distal link's).
#[derive(Debug, Clone, Copy)]
pub struct FingerParts {
    pub finger: Finger,
    pub proximal: RigidBodyHandle,
    pub distal: RigidBodyHandle,
    pub q1: HandJoint,
    pub q2: HandJoint,
    pub distal_collider: ColliderHandle,
}

/// The rapier world and the handles of its parts.
pub struct World {
    pub physics: PhysicsWorld,
    pub palm: RigidBodyHandle,
    pub slide: HandJoint,
    pub fingers: [FingerParts; 3],
    pub ball: RigidBodyHandle,
    pub ball_collider: ColliderHandle,
}

/// Initial joint positions of the hand: slide (m), then q1, q2 per finger (rad, about +y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPose {
    pub slide_m: f64,
    pub q_rad: [[f64; 2]; 3],
}

/// Where a finger's links are for a hand pose: (proximal pose, distal pose), world frame.
/// Each link's body origin is at its hinge; the link hangs along its local −z.
fn finger_link_poses(config: &SimConfig, palm_z: f64, base: [f64; 3], q: [f64; 2]) -> (Pose, Pose) {
    let hinge1 = Vec3::new(base[0] as f32, base[1] as f32, (palm_z + base[2]) as f32);
    let rot1 = Rotation::from_rotation_y(q[0] as f32);
    let hinge2 = hinge1 + rot1 * Vec3::new(0.0, 0.0, -config.link_length_m as f32);
    let rot2 = Rotation::from_rotation_y((q[0] + q[1]) as f32);
    (Pose::from_parts(hinge1, rot1), Pose::from_parts(hinge2, rot2))
}

impl World {
    /// Sets a hand joint's position servo (`axis` is LinX for the slide, AngX for a hinge).
    pub fn set_servo(&mut self, joint: HandJoint, axis: JointAxis, target: f32, stiffness: f32, damping: f32) {
        let physics = &mut self.physics;
        match joint {
            HandJoint::Impulse(h) => {
                if let Some(j) = physics.impulse_joints.get_mut(h, true) {
                    j.data.set_motor_position(axis, target, stiffness, damping);
                }
            }
            HandJoint::Multibody(h) => {
                if let Some((mb, link)) = physics.multibody_joints.get_mut(h) {
                    if let Some(link) = mb.link_mut(link) {
                        link.joint.data.set_motor_position(axis, target, stiffness, damping);
                    }
                }
            }
        }
    }
}

fn insert_joint(
    physics: &mut PhysicsWorld,
    formulation: JointFormulation,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    joint: GenericJoint,
) -> HandJoint {
    match formulation {
        JointFormulation::Impulse => HandJoint::Impulse(physics.impulse_joints.insert(parent, child, joint, true)),
        JointFormulation::Multibody => {
            let h = physics.multibody_joints.insert(parent, child, joint, true).expect("the hand is a tree");
            // rapier gives every multibody DOF a hidden 0.1 N·m·s/rad damping: clear it, the
            // servos carry the specification's damping.
            if let Some((mb, _)) = physics.multibody_joints.get_mut(h) {
                mb.damping_mut().fill(0.0);
            }
            HandJoint::Multibody(h)
        }
    }
}

/// Damping of each servo class (slide, MCP, PIP) as the solver sees it: the servo's own, plus
/// the joint friction's regularisation where that friction can never saturate.
///
/// MuJoCo's soft dry friction (`frictionloss`) acts, below its cap, as a viscous force (its
/// regularisation); above, as a constant force. When the cap exceeds the largest force the servo
/// can exert (stiffness × range: 0.43 N·m for a finger against the authors' 2 N·m), the friction
/// stays below it and is exactly a viscous damper: it joins the servo's damping, one implicit
/// motor, exact at any solver iteration count. (As a second motor on the same axis, Gauss–Seidel
/// with 3 iterations applied only about a third of it: MCP 63 % in 0.17 s for 0.17 N·m·s/rad.)
/// Otherwise (the slide: 60 N/m × 0.185 m = 11 N against 2 N) it is a capped motor on a second
/// joint ([`insert_friction`]).
pub fn servo_dampings(config: &SimConfig) -> [f64; 3] {
    let span = |r: [f64; 2]| r[1] - r[0];
    let folds = |cap: f64, stiffness: f64, range: [f64; 2]| cap > 0.0 && cap >= stiffness * span(range);
    let slide_extra = if folds(config.slide_frictionloss_n, config.palm_stiffness_n_per_m, config.slide_range_m) {
        config.slide_friction_damping_ns_per_m
    } else {
        0.0
    };
    let finger = |damping: f64, range: [f64; 2]| {
        if folds(config.finger_frictionloss_nm, config.finger_stiffness_nm_per_rad, range) {
            damping
        } else {
            0.0
        }
    };
    [
        config.palm_damping_ns_per_m + slide_extra,
        config.finger_damping_nms_per_rad + finger(config.mcp_friction_damping_nms_per_rad, config.q1_range_rad),
        config.finger_damping_nms_per_rad + finger(config.pip_friction_damping_nms_per_rad, config.q2_range_rad),
    ]
}

/// The joint's dry friction where its cap can bind, as MuJoCo's soft `frictionloss` behaves: a velocity motor toward
/// rest with slope `damping` (the regularisation), its force capped at `frictionloss`, on a
/// second, otherwise free impulse joint between the same bodies (rapier allows one motor per
/// axis, and the servo holds the first joint's). `free` carries the joint's frames. Nothing is
/// added when either value is 0, so the specification's world is unchanged; callers skip it where the
/// friction folds into the servo's damping ([`servo_dampings`]).
fn insert_friction(
    physics: &mut PhysicsWorld,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    mut free: GenericJoint,
    axis: JointAxis,
    frictionloss: f64,
    damping: f64,
) {
    if !(frictionloss > 0.0 && damping > 0.0) {
        return;
    }
    free.locked_axes = JointAxesMask::empty();
    free.limit_axes = JointAxesMask::empty();
    free.set_motor_model(axis, MotorModel::ForceBased);
    free.set_motor_velocity(axis, 0.0, damping as f32);
    free.set_motor_max_force(axis, frictionloss as f32);
    physics.impulse_joints.insert(parent, child, free, true);
}

pub fn build(config: &SimConfig, object: &ObjectSpec, pose: &HandPose) -> World {
    let mut physics = PhysicsWorld::new();
    physics.gravity = Vec3::new(0.0, 0.0, -config.gravity_m_s2 as f32);
    let params = &mut physics.integration_parameters;
    params.dt = config.dt_s() as f32;
    params.num_solver_iterations = config.solver_iterations.max(1) as usize;
    params.num_internal_stabilization_iterations = config.stabilization_iterations as usize;
    params.num_internal_pgs_iterations = config.pgs_iterations.max(1) as usize;
    params.warmstart_joints = config.warmstart_joints;
    params.length_unit = config.length_unit_m as f32;
    // Coulomb friction writes the tangential impulses the 3D pad sensors read.
    params.friction_model = FrictionModel::Coulomb;
    if !config.continuous_collision {
        params.max_ccd_substeps = 0;
    }
    physics.physics_pipeline.counters.disable();
    let friction = config.friction as f32;
    let hand_filter = if hand_can_reach_floor(config) { BALL | FLOOR } else { BALL };
    // Planar locks (see `SimConfig::planar_body_locks`): the palm keeps only its slide's axis;
    // the links keep their translations (the hinges' rows hold those) and the turn about y.
    // Gyroscopic forces are off on those bodies: rapier's gyroscopic pass ignores axis locks,
    // and for a turn about y, a principal axis of every link, the gyroscopic torque is zero.
    let planar = config.planar_body_locks && config.joints == JointFormulation::Impulse;
    let (palm_locks, link_locks) = if planar {
        (
            LockedAxes::TRANSLATION_LOCKED_X | LockedAxes::TRANSLATION_LOCKED_Y | LockedAxes::ROTATION_LOCKED,
            LockedAxes::ROTATION_LOCKED_X | LockedAxes::ROTATION_LOCKED_Z,
        )
    } else {
        (LockedAxes::empty(), LockedAxes::empty())
    };

    // Floor: the plane z = 0.
    let floor = physics.bodies.insert(RigidBodyBuilder::fixed());
    physics.colliders.insert_with_parent(
        ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vec3::Z)).friction(friction).collision_groups(groups(FLOOR, HAND | BALL)),
        floor,
        &mut physics.bodies,
    );

    // A collider-less fixed anchor carries the slide.
    let mount_z = config.mount_height_m as f32;
    let anchor = physics.bodies.insert(RigidBodyBuilder::fixed().translation(Vec3::new(0.0, 0.0, mount_z)));
    let palm_z = config.mount_height_m + pose.slide_m;
    let palm = physics.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vec3::new(0.0, 0.0, palm_z as f32))
            .locked_axes(palm_locks)
            .gyroscopic_forces_enabled(!planar)
            .can_sleep(false),
    );
    // Parry cylinders run along y: turn the disc so its axis is z.
    physics.colliders.insert_with_parent(
        ColliderBuilder::cylinder(0.5 * config.palm_thickness_m as f32, config.palm_radius_m as f32)
            .rotation(Vec3::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
            .mass(config.palm_mass_kg as f32)
            .friction(friction)
            .collision_groups(groups(HAND, hand_filter)),
        palm,
        &mut physics.bodies,
    );
    let [slide_lo, slide_hi] = config.slide_range_m;
    let [slide_damping, mcp_damping, pip_damping] = servo_dampings(config);
    let slide_folded = slide_damping != config.palm_damping_ns_per_m;
    let slide_joint = PrismaticJointBuilder::new(Vec3::Z)
        .limits([slide_lo as f32, slide_hi as f32])
        .motor_model(MotorModel::ForceBased)
        .motor_position(pose.slide_m as f32, config.palm_stiffness_n_per_m as f32, slide_damping as f32)
        .contacts_enabled(false);
    let mut slide_joint: GenericJoint = slide_joint.build().into();
    if planar {
        // The palm's own locks leave it only the slide's axis: no rows needed.
        slide_joint.locked_axes = JointAxesMask::empty();
    }
    let slide = insert_joint(&mut physics, config.joints, anchor, palm, slide_joint);
    let slide_free: GenericJoint = PrismaticJointBuilder::new(Vec3::Z).contacts_enabled(false).build().into();
    if !slide_folded {
        let (cap, slope) = (config.slide_frictionloss_n, config.slide_friction_damping_ns_per_m);
        insert_friction(&mut physics, anchor, palm, slide_free, JointAxis::LinX, cap, slope);
    }

    let link = |physics: &mut PhysicsWorld, pose: Pose| {
        let body =
            physics.bodies.insert(RigidBodyBuilder::dynamic().pose(pose).locked_axes(link_locks).gyroscopic_forces_enabled(!planar).can_sleep(false));
        let half = 0.5 * config.link_length_m as f32;
        let collider = physics.colliders.insert_with_parent(
            ColliderBuilder::capsule_z(half, config.link_radius_m as f32)
                .translation(Vec3::new(0.0, 0.0, -half))
                .mass(config.link_mass_kg as f32)
                .friction(friction)
                .collision_groups(groups(HAND, hand_filter)),
            body,
            &mut physics.bodies,
        );
        // The authors' knuckle: a cylinder along the hinge (parry's cylinders run along y).
        if config.knuckle_radius_m > 0.0 {
            physics.colliders.insert_with_parent(
                ColliderBuilder::cylinder(0.5 * config.knuckle_length_m as f32, config.knuckle_radius_m as f32)
                    .mass(config.knuckle_mass_kg as f32)
                    .friction(friction)
                    .collision_groups(groups(HAND, hand_filter)),
                body,
                &mut physics.bodies,
            );
        }
        (body, collider)
    };
    let hinge = |physics: &mut PhysicsWorld, parent, child, anchor: Vec3, range: [f64; 2], q0: f64, friction_damping: f64, servo_damping: f64| {
        let folded = servo_damping != config.finger_damping_nms_per_rad;
        let free: GenericJoint =
            RevoluteJointBuilder::new(Vec3::Y).local_anchor1(anchor).local_anchor2(Vec3::ZERO).contacts_enabled(false).build().into();
        if !folded {
            insert_friction(physics, parent, child, free, JointAxis::AngX, config.finger_frictionloss_nm, friction_damping);
        }
        let joint = RevoluteJointBuilder::new(Vec3::Y)
            .local_anchor1(anchor)
            .local_anchor2(Vec3::ZERO)
            .limits([range[0] as f32, range[1] as f32])
            .motor_model(MotorModel::ForceBased)
            .motor_position(q0 as f32, config.finger_stiffness_nm_per_rad as f32, servo_damping as f32)
            .contacts_enabled(false);
        let mut joint: GenericJoint = joint.build().into();
        if planar {
            // The joint frame's x is the hinge (world y); the links' own locks hold the turns
            // about the two other axes, so only the three translation rows remain.
            joint.locked_axes = JointAxesMask::LIN_AXES;
        }
        insert_joint(physics, config.joints, parent, child, joint)
    };

    let fingers = Finger::ALL.map(|finger| {
        let i = finger as usize;
        let base = config.finger_bases_m[i];
        let (pose1, pose2) = finger_link_poses(config, palm_z, base, pose.q_rad[i]);
        let (proximal, _) = link(&mut physics, pose1);
        let (distal, distal_collider) = link(&mut physics, pose2);
        let base_local = Vec3::new(base[0] as f32, base[1] as f32, base[2] as f32);
        let q1 = hinge(
            &mut physics,
            palm,
            proximal,
            base_local,
            config.joint_range_rad(finger, 0),
            pose.q_rad[i][0],
            config.mcp_friction_damping_nms_per_rad,
            mcp_damping,
        );
        let tip = Vec3::new(0.0, 0.0, -config.link_length_m as f32);
        let q2 = hinge(
            &mut physics,
            proximal,
            distal,
            tip,
            config.joint_range_rad(finger, 1),
            pose.q_rad[i][1],
            config.pip_friction_damping_nms_per_rad,
            pip_damping,
        );
        if config.pad_mass_kg > 0.0 {
            // The pad's own mass (a capsule over the pad, colliding with nothing: the link is its shape).
            let half = 0.5 * (config.link_length_m - config.pad_start_m) as f32;
            physics.colliders.insert_with_parent(
                ColliderBuilder::capsule_z(half.max(1e-4), config.link_radius_m as f32)
                    .translation(Vec3::new(0.0, 0.0, -(config.pad_start_m as f32 + half)))
                    .mass(config.pad_mass_kg as f32)
                    .collision_groups(InteractionGroups::none()),
                distal,
                &mut physics.bodies,
            );
        }
        FingerParts { finger, proximal, distal, q1, q2, distal_collider }
    });

    // The ball: x and z translation and y rotation only. Against a multibody hand a locked y
    // wastes grip friction sideways and grasps fail, so there a stiff y spring holds it instead.
    let radius = object.radius_m as f32;
    let y_spring = config.joints == JointFormulation::Multibody;
    let mut locked = LockedAxes::ROTATION_LOCKED_X | LockedAxes::ROTATION_LOCKED_Z;
    if !y_spring {
        locked |= LockedAxes::TRANSLATION_LOCKED_Y;
    }
    let ball = physics.bodies.insert(RigidBodyBuilder::dynamic().translation(Vec3::new(0.0, 0.0, radius)).locked_axes(locked).can_sleep(false));
    let ball_collider = physics.colliders.insert_with_parent(
        ColliderBuilder::ball(radius).mass(object.mass_kg as f32).friction(friction).collision_groups(groups(BALL, HAND | FLOOR)),
        ball,
        &mut physics.bodies,
    );

    // The ball's spring and dampers (and, against a multibody hand, its y spring) as motors of
    // one joint from a fixed origin; a motor with zero coefficients would be a rigid lock in
    // rapier, so such axes stay free.
    let solver_motors = config.ball_damping == BallDampingModel::SolverMotors;
    if solver_motors || y_spring {
        let f = |v: f64| v as f32;
        let mut joint = GenericJointBuilder::new(JointAxesMask::empty()).contacts_enabled(false);
        if y_spring {
            let k = config.ball_y_spring_n_per_m;
            let c = 2.0 * (k * object.mass_kg).sqrt(); // critically damped
            joint = joint.motor_model(JointAxis::LinY, MotorModel::ForceBased).motor_position(JointAxis::LinY, 0.0, f(k), f(c));
        }
        if solver_motors {
            let (k, cx) = (f(object.x_stiffness_n_per_m), f(object.x_damping_ns_per_m));
            if k > 0.0 || cx > 0.0 {
                joint = joint.motor_model(JointAxis::LinX, MotorModel::ForceBased).motor_position(JointAxis::LinX, 0.0, k, cx);
            }
            for (axis, c) in [(JointAxis::LinZ, object.z_damping_ns_per_m), (JointAxis::AngY, object.rot_damping_nms_per_rad)] {
                if c > 0.0 {
                    joint = joint.motor_model(axis, MotorModel::ForceBased).motor_velocity(axis, 0.0, f(c));
                }
            }
        }
        let origin = physics.bodies.insert(RigidBodyBuilder::fixed());
        physics.impulse_joints.insert(origin, ball, joint, true);
    }

    World { physics, palm, slide, fingers, ball, ball_collider }
}
