//! PPO (specification §4, docs/specification.md) on the CPU, with a hand-written backward;
//! candle's autograd is its reference.
//!
//! - [`Agent`]: separate policy and value MLPs (64, 64, tanh), a diagonal Gaussian with a
//!   learned state-independent log-std, Adam; [`Agent::act`] samples, [`Agent::update`] runs
//!   the PPO update on a [`Rollout`] (see `update.rs`, which reads top to bottom).
//! - [`Agent::state_bytes`] / [`Agent::from_state_bytes`]: the full training state, so a
//!   resumed run continues bit for bit.
//! - [`Policy`]: a trained policy alone, run deterministically with [`Policy::act_mean`].
//! - [`pendulum`]: Pendulum-v1 swing-up, the proof that the learner learns.
//!
//! Determinism: every random number (initialisation, action noise, minibatch shuffles) comes
//! from ChaCha8 streams of the one seed; kernels run on one thread (see [`init_single_thread`]).
//!
//! Speed (paper settings, 23 observations, 7 actions): acting is a hand-written forward over
//! the master parameters (≈ 2.5 µs per step with sampling). The update is hand-written too
//! (`fused.rs`): a batched forward that keeps both hidden layers, the backward through the
//! three dense layers of each net, in f32 blocks the compiler vectorises (AVX-512 or AVX2
//! chosen at run time, the same bits on every x86-64 CPU), no allocation per minibatch. It is
//! held to candle's autograd (`reference.rs`, [`Backprop::Candle`]) within 1e-6 per gradient
//! element. A minibatch step of 64 costs ≈ 0.12 ms against candle's ≈ 0.33 ms (measured on a
//! loaded machine); the update ≈ 14 µs per sample at 8 epochs against ≈ 45 µs. Both use
//! [`nets::fast_tanh`] (libm's scalar `tanhf` was two thirds of a candle minibatch step) and
//! take the clipped surrogate's gradient through a mask computed from the ratio (`loss.rs`).
//!
//! Modules, each using only those before it: `error`, `gaussian`, `adam`, `gae`, `rollout`, `nets`;
//! `checkpoint` (the file formats); `policy`; `loss` (what the update and its gradient codes
//! exchange); `fused` and `reference` (the two gradient codes); `agent`; `update`; `pendulum`.
//!
//! **Architecture Invariant:** no I/O except reading and writing policy files; no serde_json.

pub mod adam;
pub mod agent;
pub mod checkpoint;
mod error;
mod fused;
pub mod gae;
pub mod gaussian;
mod loss;
pub mod nets;
pub mod pendulum;
pub mod policy;
mod reference;
pub mod rollout;
pub mod update;

pub use agent::Agent;
pub use error::PpoError;
pub use policy::Policy;
pub use reference::init_single_thread;
pub use rollout::{Rollout, StepEnd};
pub use update::{Backprop, UpdateStats};
