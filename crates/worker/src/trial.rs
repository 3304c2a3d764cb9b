//! The trial runner: one curriculum over one ball, one tactile mode and one seed (a
//! [`TrialSpec`]), on `sim` + `ppo`. One PPO rollout per episode, one update after it, the
//! SPEC §5 metrics handed to a [`TrialSink`] after every episode, and a [`Checkpoint`] every
//! `spec.checkpoint_every` episodes.
//!
//! CONTRACT FIRST: bodies are being written.

use experiment::{EpisodeMetrics, TrialSpec};

/// What the sink wants the runner to do next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
    /// Emit a checkpoint now (through `on_checkpoint`), then stop.
    CheckpointAndStop,
}

/// Receives a trial's output as it is produced.
pub trait TrialSink {
    fn on_episode(&mut self, metrics: &EpisodeMetrics) -> Control;
    fn on_checkpoint(&mut self, checkpoint: &Checkpoint) -> Control;
}

/// The full training state after `episodes_done` episodes, as one self-contained blob.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    episodes_done: u32,
    bytes: Vec<u8>,
}

impl Checkpoint {
    /// Episodes 1..=k are done; resuming emits k+1.. exactly as an uninterrupted run would.
    pub fn episodes_done(&self) -> u32 {
        self.episodes_done
    }
    pub fn to_bytes(&self) -> Vec<u8> {
        self.bytes.clone()
    }
    pub fn from_bytes(b: &[u8]) -> Result<Self, TrialError> {
        let _ = b;
        todo!("trial runner being written")
    }
}

/// How a trial ended.
#[derive(Debug, Clone)]
pub struct TrialEnd {
    /// True when every episode of the spec ran.
    pub completed: bool,
    /// Episodes done in total (including those before a resume).
    pub episodes_done: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    #[error("invalid trial spec: {0}")]
    InvalidSpec(String),
    #[error("bad checkpoint: {0}")]
    BadCheckpoint(String),
}

/// Runs `spec` from the start, or from `resume`, handing metrics and checkpoints to `sink`.
pub fn run_trial(spec: &TrialSpec, resume: Option<&Checkpoint>, sink: &mut dyn TrialSink) -> Result<TrialEnd, TrialError> {
    let _ = (spec, resume, sink);
    todo!("trial runner being written")
}
