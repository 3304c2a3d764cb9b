//! The hand–ball world of SPEC §1–2 in rapier3d, as a training environment.
//!
//! - [`config`]: [`SimConfig`], every physical and numerical parameter with SPEC defaults.
//! - [`world`]: builds the rapier world (floor, hand on its slide, ball) for any [`ObjectSpec`].
//! - [`env`]: [`HandEnv`], `reset(seed)` / `step(action) -> Step`, state accessors.
//! - [`sensing`]: contact forces on the fingertip pads, read back from rapier's solver.
//! - [`metrics`]: [`EpisodeStats`] (SPEC §5), from the state, not from the reward.
//! - [`controllers`]: scripted controllers (idle, random, lift).
//! - [`trace`]: the per-control-step trace columns of `waddington sim`.
//!
//! Joint formulation: rapier *impulse* joints (not the reduced-coordinate multibody). They are
//! about twice as fast per sub-step in this scene, and the ball's y translation can be locked
//! with `LockedAxes` without the sideways grip loss multibody joints show. The price: joint
//! error is corrected iteratively, so links drift a little from their hinges and limits can be
//! overshot by a few degrees under load (measured in the tests and the crate report).
//!
//! **Architecture Invariant:** no I/O, no serde_json, no HTTP: plain structs in, plain structs out.

pub mod config;
pub mod controllers;
pub mod env;
pub mod metrics;
pub mod sensing;
pub mod trace;
pub mod world;

pub use config::{BallDampingModel, Finger, JointFormulation, SimConfig};
pub use controllers::Controller;
pub use env::{BallState, HandEnv, State, Step, ACTION_DIM};
pub use experiment::{ObjectSpec, TactileMode};
pub use metrics::EpisodeStats;
pub use sensing::PadForce;
pub use trace::TRACE_COLUMNS;
