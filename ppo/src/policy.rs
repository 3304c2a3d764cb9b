//! A trained policy alone, run deterministically (the Gaussian's mean), for replay.

use std::path::Path;

use crate::checkpoint::{Reader, Writer, POLICY_FORMAT, STATE_FORMAT};
use crate::error::PpoError;
use crate::nets::{Mlp, ObsNorm};

/// The policy net, its log-std (kept for the record), the observation statistics it was
/// trained with, if any, and the trial it was trained in (a `TrialSpec` as JSON: world, ball,
/// tactile mode, episode length), so a replay needs no flags. Saved as safetensors, the spec in
/// the file's metadata (`trial_spec`).
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    pub(crate) pi: Mlp,
    pub(crate) log_std: Vec<f32>,
    pub(crate) obs_norm: Option<ObsNorm>,
    pub trial_spec: Option<String>,
}

/// The metadata key of the trial a policy was trained in.
pub const TRIAL_SPEC_KEY: &str = "trial_spec";

impl Policy {
    pub fn obs_dim(&self) -> usize {
        self.pi.n_in()
    }
    pub fn act_dim(&self) -> usize {
        self.pi.n_out()
    }
    pub fn log_std(&self) -> &[f32] {
        &self.log_std
    }

    /// The same policy, saying which trial it was trained in (`TrialSpec` JSON).
    pub fn with_trial_spec(self, spec_json: String) -> Self {
        Policy { trial_spec: Some(spec_json), ..self }
    }

    /// The mean action μ(obs), clipped to [−1, 1] as the environment would clip it.
    /// Panics if `obs` does not have [`Policy::obs_dim`] values.
    pub fn act_mean(&self, obs: &[f32]) -> Vec<f32> {
        assert_eq!(obs.len(), self.obs_dim(), "observation length");
        let y = match &self.obs_norm {
            Some(n) => self.pi.forward(&n.apply(obs)),
            None => self.pi.forward(obs),
        };
        y.into_iter().map(|v| v.clamp(-1.0, 1.0)).collect()
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.meta.insert("format".into(), POLICY_FORMAT.into());
        w.mlp("pi", &self.pi);
        w.f32("log_std", vec![self.log_std.len()], &self.log_std);
        w.obs_norm(&self.obs_norm);
        if let Some(spec) = &self.trial_spec {
            w.meta.insert(TRIAL_SPEC_KEY.into(), spec.clone());
        }
        w.finish()
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self, PpoError> {
        let r = Reader::new(bytes, POLICY_FORMAT)?;
        let pi = r.mlp("pi")?;
        let (_, log_std) = r.f32("log_std")?;
        let obs_norm = r.obs_norm()?;
        if log_std.len() != pi.n_out() || obs_norm.as_ref().is_some_and(|n| n.mean.len() != pi.n_in() || n.var.len() != pi.n_in()) {
            return Err(PpoError::Format("policy tensors do not match".into()));
        }
        Ok(Policy { pi, log_std, obs_norm, trial_spec: r.meta.get(TRIAL_SPEC_KEY).cloned() })
    }

    /// The policy part of a learner's training state ([`crate::Agent::state_bytes`]).
    pub fn from_training_state(bytes: &[u8]) -> Result<Self, PpoError> {
        let r = Reader::new(bytes, STATE_FORMAT)?;
        let (_, log_std) = r.f32("log_std")?;
        Ok(Policy { pi: r.mlp("pi")?, log_std, obs_norm: r.obs_norm()?, trial_spec: None })
    }

    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PpoError> {
        std::fs::write(path, self.to_bytes()).map_err(PpoError::Io)
    }

    pub fn load(path: impl AsRef<Path>) -> Result<Self, PpoError> {
        Self::from_bytes(&std::fs::read(path).map_err(PpoError::Io)?)
    }
}
