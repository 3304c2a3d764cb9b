//! Contact forces read back from rapier's solver: the three fingertip pads and the ball.
//!
//! rapier stores, per contact point, the normal impulse and (with Coulomb friction) two
//! tangential impulses, all applied to the pair's *first* body, along `dir1 = −normal` and the
//! tangent basis the solver derives from `dir1`. Dividing by the sub-step gives forces.

use rapier3d::prelude::*;
use rapier3d::utils::OrthonormalBasis;

use crate::config::{Finger, SimConfig};
use crate::world::{FingerParts, World};

/// Force one pad exerts on whatever it touches, in the pad's frame (N):
/// `t1` along the distal link toward its tip, `t2` along the hinge axis (+y of the link),
/// `n` along the pad's inward normal (positive when pressing).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PadForce {
    pub t1: f64,
    pub t2: f64,
    pub n: f64,
    /// The same force in the world frame.
    pub world: [f64; 3],
    /// True when any pad contact point carries an impulse.
    pub touching: bool,
    /// True when the pad touches the ball (not just the floor).
    pub touching_ball: bool,
}

impl PadForce {
    pub(crate) fn add_scaled(&mut self, other: &PadForce, scale: f64) {
        self.t1 += other.t1 * scale;
        self.t2 += other.t2 * scale;
        self.n += other.n * scale;
        for k in 0..3 {
            self.world[k] += other.world[k] * scale;
        }
        self.touching |= other.touching;
        self.touching_ball |= other.touching_ball;
    }
}

/// The world-frame force that a contact point applies to the pair's first body, times dt.
fn impulse_on_first(normal: Vec3, point_impulse: f32, tangent: [f32; 2]) -> Vec3 {
    let dir1 = -normal;
    let t1 = dir1.orthonormal_vector();
    let t2 = dir1.cross(t1);
    dir1 * point_impulse + t1 * tangent[0] + t2 * tangent[1]
}

/// Where on its own collider a contact point lies, and the impulse this collider's body
/// receives from it: (local point, impulse on this body).
fn contacts_on(world: &World, collider: ColliderHandle) -> impl Iterator<Item = (ColliderHandle, Vec3, Vec3)> + '_ {
    world.physics.narrow_phase.contact_pairs_with(collider).flat_map(move |pair| {
        let first = pair.collider1 == collider;
        let other = if first { pair.collider2 } else { pair.collider1 };
        pair.solver_manifolds().iter().flat_map(move |manifold| {
            let normal = manifold.data.normal;
            manifold.points.iter().filter(|p| p.data.impulse != 0.0 || p.data.tangent_impulse.norm_squared() != 0.0).map(move |p| {
                let t = p.data.tangent_impulse;
                let on_first = impulse_on_first(normal, p.data.impulse, [t.x, t.y]);
                let (local, on_this) = if first { (p.local_p1, on_first) } else { (p.local_p2, -on_first) };
                (other, local, on_this)
            })
        })
    })
}

/// Direction of a finger's inward pad normal in its distal link's local frame (±x).
fn inward_sign(finger: Finger) -> f32 {
    -finger.closing_sign() as f32
}

/// The force each pad exerts during the last sub-step. Only contacts on the pad count: the
/// distal link from `pad_start_m` to the tip, on its inner half.
pub fn pad_force(config: &SimConfig, world: &World, parts: &FingerParts) -> PadForce {
    let inv_dt = 1.0 / world.physics.integration_parameters.dt;
    let half = 0.5 * config.link_length_m as f32;
    let pad_start = config.pad_start_m as f32;
    let inward = inward_sign(parts.finger);
    let mut on_pad = Vec3::ZERO;
    let mut touching = false;
    let mut touching_ball = false;
    for (other, local, on_this) in contacts_on(world, parts.distal_collider) {
        // Collider frame: the capsule's centre, axis z; the hinge is at +half.
        let along = half - local.z;
        if along < pad_start || local.x * inward < 0.0 {
            continue;
        }
        on_pad += on_this;
        touching = true;
        touching_ball |= other == world.ball_collider;
    }
    // Force by the pad on what it touches = −force on the pad.
    let f = -on_pad * inv_dt;
    let rot = *world.physics.bodies[parts.distal].rotation();
    let t1 = rot * Vec3::new(0.0, 0.0, -1.0);
    let t2 = rot * Vec3::Y;
    let n = rot * Vec3::new(inward, 0.0, 0.0);
    PadForce { t1: f.dot(t1) as f64, t2: f.dot(t2) as f64, n: f.dot(n) as f64, world: [f.x as f64, f.y as f64, f.z as f64], touching, touching_ball }
}

/// Total contact force on the ball during the last sub-step (world frame, N), from everything.
pub fn ball_contact_force(world: &World) -> [f64; 3] {
    let inv_dt = 1.0 / world.physics.integration_parameters.dt;
    let mut total = Vec3::ZERO;
    for (_, _, on_ball) in contacts_on(world, world.ball_collider) {
        total += on_ball;
    }
    let f = total * inv_dt;
    [f.x as f64, f.y as f64, f.z as f64]
}

/// What held the ball during the last sub-step, for telling a grasp from a bat: the size of
/// the contact force on the ball from each part of the hand and from the floor (N), and the
/// deepest overlap of the ball with anything (m; 0 when nothing overlaps). Pad forces are the
/// distal links' share that lands on their pads ([`pad_force`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BallContacts {
    pub from_palm_n: f64,
    pub from_proximal_n: f64,
    pub from_distal_n: f64,
    pub from_floor_n: f64,
    pub penetration_m: f64,
}

/// How many fingers touch the ball (any of their links, pads included) in the last sub-step:
/// with two or more the hand holds the ball; a ball batted or juggled meets one at a time.
pub fn fingers_touching_ball(world: &World) -> usize {
    let mut touching = [false; 3];
    for (other, _, _) in contacts_on(world, world.ball_collider) {
        if let HandPart::Proximal(i) | HandPart::Distal(i) = hand_part(world, other) {
            touching[i] = true;
        }
    }
    touching.iter().filter(|t| **t).count()
}

/// Which part of the hand a collider belongs to (by its body); `Other` is the floor or anything
/// that is not the hand. Finger parts carry the finger's index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum HandPart {
    Palm,
    Proximal(usize),
    Distal(usize),
    Other,
}

fn hand_part(world: &World, collider: ColliderHandle) -> HandPart {
    let Some(body) = world.physics.colliders.get(collider).and_then(|c| c.parent()) else {
        return HandPart::Other;
    };
    if body == world.palm {
        return HandPart::Palm;
    }
    for (i, f) in world.fingers.iter().enumerate() {
        if body == f.proximal {
            return HandPart::Proximal(i);
        }
        if body == f.distal {
            return HandPart::Distal(i);
        }
    }
    HandPart::Other
}

pub fn ball_contacts(world: &World) -> BallContacts {
    let inv_dt = 1.0 / world.physics.integration_parameters.dt;
    let mut parts = [Vec3::ZERO; 4]; // palm, proximal, distal, floor (anything else)
    for (other, _, on_ball) in contacts_on(world, world.ball_collider) {
        let part = match hand_part(world, other) {
            HandPart::Palm => 0,
            HandPart::Proximal(_) => 1,
            HandPart::Distal(_) => 2,
            HandPart::Other => 3,
        };
        parts[part] += on_ball;
    }
    let mut penetration_m = 0.0f64;
    for pair in world.physics.narrow_phase.contact_pairs_with(world.ball_collider) {
        for manifold in pair.manifolds() {
            for p in &manifold.points {
                penetration_m = penetration_m.max(-p.dist as f64);
            }
        }
    }
    let n = |v: Vec3| (v * inv_dt).length() as f64;
    BallContacts { from_palm_n: n(parts[0]), from_proximal_n: n(parts[1]), from_distal_n: n(parts[2]), from_floor_n: n(parts[3]), penetration_m }
}
