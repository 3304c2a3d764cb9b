//! PPO (SPEC §4) in candle on the CPU.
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
//! the master parameters (≈ 2.5 µs per step with sampling); the update is candle with two
//! changes that keep its results deterministic: a vectorisable tanh as a custom op (libm's
//! scalar `tanhf` was two thirds of a minibatch step) and the clipped surrogate's gradient
//! taken through a mask computed from the ratio (candle's clamp/minimum backward is a dozen
//! ops each). A minibatch step of 64 costs ≈ 0.4 ms, ≈ 40–55 µs per sample at 8 epochs.
//!
//! **Architecture Invariant:** no I/O except reading and writing policy files; no serde_json.

pub mod adam;
pub mod agent;
pub mod checkpoint;
pub mod gae;
pub mod gaussian;
pub mod nets;
pub mod pendulum;
pub mod policy;
pub mod rollout;
pub mod update;

pub use agent::Agent;
pub use policy::Policy;
pub use rollout::{Rollout, StepEnd};
pub use update::UpdateStats;

#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    #[error("invalid PPO config: {0}")]
    Config(String),
    #[error("empty rollout")]
    EmptyRollout,
    #[error("tensor: {0}")]
    Candle(#[from] candle_core::Error),
    #[error("bad model file: {0}")]
    Format(String),
    #[error("io: {0}")]
    Io(std::io::Error),
}

/// Makes candle's matmul single-threaded (it reads `RAYON_NUM_THREADS` on every call, and hands
/// tiny matmuls to rayon otherwise, which is ten times slower here). Sets the variable once, if
/// the user has not set it; call it early (the agent calls it on construction).
pub fn init_single_thread() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("RAYON_NUM_THREADS").is_none() {
            std::env::set_var("RAYON_NUM_THREADS", "1");
        }
    });
}
