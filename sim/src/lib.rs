//! The hand–ball world of specification §1–2 (docs/specification.md) in rapier3d, as a training
//! environment.
//!
//! - [`config`]: [`SimConfig`], every physical and numerical parameter with the specification's defaults.
//! - [`world`]: builds the rapier world (floor, hand on its slide, ball) for any [`ObjectSpec`].
//! - [`env`]: [`HandEnv`], `reset(seed)` / `step(action) -> Step`, state accessors.
//! - [`sensing`]: contact forces on the fingertip pads, read back from rapier's solver.
//! - [`metrics`]: [`EpisodeStats`] (specification §5), from the state, not from the reward.
//! - [`controllers`]: scripted controllers (idle, random, lift).
//! - [`trace`]: the per-control-step trace columns of `waddington sim`.
//! - [`response`]: joint step responses (time to 63 % / 95 % of a commanded step).
//!
//! Conventions: z up, SI units; hinge angles about +y (index and middle close with negative
//! angles, the thumb with positive ones; actions are mapped so +1 closes every finger). Pad
//! forces are what the pad exerts on what it touches, in the pad frame (t1 along the distal
//! link toward its tip, t2 along the hinge axis, n the inward normal, positive when pressing),
//! averaged over the control step's sub-steps.
//!
//! Joint formulation: rapier *impulse* joints by default ([`JointFormulation`]), the hand held
//! in its plane by per-body axis locks (`SimConfig::planar_body_locks`, on since commit 12c3b54):
//! with the random controller on O1 (one thread, 2 ms sub-steps, 3 solver iterations) ≈ 15 µs
//! per sub-step, 0.3 mm of hinge-anchor drift, no limit overshoot; with joint rows alone
//! ≈ 20 µs and 0.36 mm. Multibody joints keep hinges and limits exact but cost ≈ 35 µs per
//! sub-step (≈ 5,600 control steps/s), and the scripted grasp tuned on impulse joints does not
//! transfer to them.
//!
//! The ball's x spring and three dampings are, by default, motors of a joint from a fixed
//! origin ([`BallDampingModel::SolverMotors`]), solved implicitly by rapier with the contacts:
//! stable for any coefficient, static and steady states exact, free spin-down rate low by
//! 6 % (O1) to 15 % (O4) at this sub-step while the angle it turns is within 2 %.
//!
//! The authors' world (`SimConfig::authors()`, specification §8, docs/profiles.md) adds knuckle
//! cylinders, pad masses, joint friction and physical action units; all are 0 / off in the
//! specification's world, which is unchanged. MuJoCo's soft `frictionloss="2"` is a regularised Coulomb friction
//! here: on the hinges, where the cap exceeds any servo torque, a viscous term in the servo's own
//! damping (MCP 0.117, PIP 0.017 N·m·s/rad); on the slide a 413 N·s/m velocity motor capped at
//! 2 N. Measured step responses, 63 % (MuJoCo with the ball truly away in brackets): thumb MCP
//! 0.48 s (0.48), index/middle MCP 0.56–0.60 s (0.48), PIP 0.08 s (0.08), palm never in 3 s (never);
//! without friction MCP 0.05 s (0.05), PIP 0.02 s (0.02), palm 0.19 s (0.18). It runs 25 × 2 ms
//! sub-steps × 8 solver iterations: ≈ 40 µs per sub-step, ≈ 1.0 ms per 50 ms control step
//! (the closed-form tests alone would allow 10 sub-steps, 0.43 ms; the friction calibration does
//! not).
//!
//! **Architecture Invariant:** no I/O, no serde_json, no HTTP: plain structs in, plain structs out.

pub mod config;
pub mod controllers;
pub mod env;
pub mod metrics;
pub mod response;
pub mod sensing;
pub mod trace;
pub mod world;

pub use config::{ActionMapping, BallDampingModel, Finger, JointFormulation, SimConfig};
pub use controllers::Controller;
pub use env::{BallState, HandEnv, State, Step, ACTION_DIM};
pub use experiment::{ObjectSpec, TactileMode};
pub use metrics::EpisodeStats;
pub use response::{step_response, JointResponse};
pub use sensing::PadForce;
pub use trace::TRACE_COLUMNS;
