//! The world's parameters are plain data in `experiment::world` (so a sweep can name and validate
//! them without linking rapier); this module re-exports them under the simulator's names.

pub use experiment::world::{ActionMapping, BallDampingModel, Finger, JointFormulation, SimConfig};
