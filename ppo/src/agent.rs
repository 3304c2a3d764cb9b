//! The learner: policy net, log-std, value net, Adam and the sampling RNG, with the seeded
//! construction that makes a trial reproducible bit for bit.

use experiment::ppo_config::Backprop;
use experiment::PpoConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::adam::Adam;
use crate::checkpoint::{Reader, Writer, STATE_FORMAT};
use crate::error::PpoError;
use crate::fused::Workspace;
use crate::gaussian;
use crate::nets::{Mlp, ObsNorm};
use crate::policy::Policy;

/// RNG streams drawn from the one trial seed.
const INIT_STREAM: u64 = 0;
const SAMPLING_STREAM: u64 = 1;

/// Everything PPO learns and keeps between updates.
pub struct Agent {
    pub(crate) cfg: PpoConfig,
    pub(crate) obs_dim: usize,
    pub(crate) act_dim: usize,
    /// Master parameters (Adam updates these).
    pub(crate) pi: Mlp,
    pub(crate) log_std: Vec<f32>,
    pub(crate) vf: Mlp,
    pub(crate) adam: Adam,
    /// Action sampling and minibatch shuffles.
    pub(crate) rng: ChaCha8Rng,
    pub(crate) obs_norm: Option<ObsNorm>,
    /// Updates done so far.
    pub(crate) updates: u64,
    /// Which code takes the update's gradient, and the fused path's buffers.
    pub(crate) backprop: Backprop,
    pub(crate) work: Workspace,
    /// The episode's last noise draw z, per action dimension, when the noise is correlated
    /// (`action_noise_correlation` > 0); empty at an episode's start.
    noise: Vec<f64>,
}

impl Agent {
    /// A fresh learner; every random number it will ever draw follows from `seed`.
    pub fn new(obs_dim: usize, act_dim: usize, cfg: PpoConfig, seed: u64) -> Result<Self, PpoError> {
        let errors = cfg.validate();
        if !errors.is_empty() {
            return Err(PpoError::Config(format!("{errors:?}")));
        }
        let mut init = ChaCha8Rng::seed_from_u64(seed);
        init.set_stream(INIT_STREAM);
        // Heads as in Baselines: policy mean 0.01 (near-zero initial actions), value 1.
        let pi = Mlp::init(obs_dim, cfg.hidden, act_dim, cfg.init, 0.01, &mut init);
        let vf = Mlp::init(obs_dim, cfg.hidden, 1, cfg.init, 1.0, &mut init);
        let log_std = vec![cfg.log_std_init as f32; act_dim];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(SAMPLING_STREAM);
        let obs_norm = cfg.obs_norm.then(|| ObsNorm::new(obs_dim));
        Self::assemble(cfg, pi, log_std, vf, None, rng, obs_norm, 0)
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn assemble(
        cfg: PpoConfig,
        pi: Mlp,
        log_std: Vec<f32>,
        vf: Mlp,
        adam: Option<Adam>,
        rng: ChaCha8Rng,
        obs_norm: Option<ObsNorm>,
        updates: u64,
    ) -> Result<Self, PpoError> {
        let mut agent = Agent {
            obs_dim: pi.n_in(),
            act_dim: pi.n_out(),
            adam: Adam::new(&[], cfg.adam_eps),
            backprop: cfg.backprop,
            cfg,
            pi,
            log_std,
            vf,
            rng,
            obs_norm,
            updates,
            work: Workspace::default(),
            noise: Vec::new(),
        };
        agent.work = Workspace::new(&agent.param_sizes());
        agent.adam = match adam {
            Some(a) => a,
            None => Adam::new(&agent.param_sizes(), agent.cfg.adam_eps),
        };
        Ok(agent)
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }
    /// PPO updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// An action sampled from π(·|obs), *unclipped*: clip it to [−1, 1] before the environment
    /// sees it, and store it unclipped in the rollout (its log-prob is the one PPO needs).
    pub fn act(&mut self, obs: &[f32]) -> Vec<f32> {
        let mean = self.mean_action(obs);
        let rho = self.cfg.action_noise_correlation;
        if rho == 0.0 {
            return gaussian::sample(&mean, &self.log_std, &mut self.rng);
        }
        let fresh = (1.0 - rho * rho).sqrt();
        let first = self.noise.is_empty();
        self.noise.resize(mean.len(), 0.0);
        for z in &mut self.noise {
            let xi = gaussian::standard_normal(&mut self.rng);
            *z = if first { xi } else { rho * *z + fresh * xi };
        }
        mean.iter().zip(&self.log_std).zip(&self.noise).map(|((&m, &ls), &z)| m + ls.exp() * z as f32).collect()
    }

    /// Starts a new episode's sampling noise (call at each reset; it matters only when the
    /// noise is correlated). A checkpoint falls between episodes, so it carries no noise.
    pub fn begin_episode(&mut self) {
        self.noise.clear();
    }

    /// The policy mean μ(obs), unclipped (hand-written forward).
    pub fn mean_action(&self, obs: &[f32]) -> Vec<f32> {
        match &self.obs_norm {
            Some(n) => self.pi.forward(&n.apply(obs)),
            None => self.pi.forward(obs),
        }
    }

    /// The state value V(obs) (hand-written forward).
    pub fn value(&self, obs: &[f32]) -> f32 {
        match &self.obs_norm {
            Some(n) => self.vf.forward(&n.apply(obs))[0],
            None => self.vf.forward(obs)[0],
        }
    }

    /// The deterministic policy alone, for saving and replay.
    pub fn policy(&self) -> Policy {
        Policy { pi: self.pi.clone(), log_std: self.log_std.clone(), obs_norm: self.obs_norm.clone(), trial_spec: None }
    }

    /// Sizes of the 13 parameter arrays: policy (w1 b1 w2 b2 w3 b3), log-std, value (6).
    pub(crate) fn param_sizes(&self) -> Vec<usize> {
        let mut s: Vec<usize> = self.pi.params().iter().map(|(p, _)| p.len()).collect();
        s.push(self.log_std.len());
        s.extend(self.vf.params().iter().map(|(p, _)| p.len()));
        s
    }

    pub(crate) fn params_mut(&mut self) -> Vec<&mut Vec<f32>> {
        let mut p = self.pi.params_mut();
        p.push(&mut self.log_std);
        p.extend(self.vf.params_mut());
        p
    }

    /// Observations as the nets see them (normalised when that option is on).
    pub(crate) fn prepare_obs(&self, obs: &[f32]) -> Vec<f32> {
        match &self.obs_norm {
            Some(n) => obs.chunks(self.obs_dim).flat_map(|o| n.apply(o)).collect(),
            None => obs.to_vec(),
        }
    }
}

impl Agent {
    /// The full training state (both nets, log-std, Adam moments and step, RNG position,
    /// observation statistics, update count). The `PpoConfig` is not stored: the caller owns it
    /// (it is part of the trial spec) and passes it back to [`Agent::from_state_bytes`].
    pub fn state_bytes(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.meta.insert("format".into(), STATE_FORMAT.into());
        w.mlp("pi", &self.pi);
        w.f32("log_std", vec![self.log_std.len()], &self.log_std);
        w.mlp("vf", &self.vf);
        for (k, (m, v)) in self.adam.m.iter().zip(&self.adam.v).enumerate() {
            w.f32(&format!("adam.m{k:02}"), vec![m.len()], m);
            w.f32(&format!("adam.v{k:02}"), vec![v.len()], v);
        }
        w.obs_norm(&self.obs_norm);
        let pos = self.rng.get_word_pos();
        w.u64("adam.t", &[self.adam.t]);
        w.u64("updates", &[self.updates]);
        w.u8("rng.seed", &self.rng.get_seed());
        w.u64("rng.stream", &[self.rng.get_stream()]);
        w.u64("rng.word_pos", &[pos as u64, (pos >> 64) as u64]);
        w.finish()
    }

    /// Restores a learner saved by [`Agent::state_bytes`]; it continues exactly where that one
    /// stopped.
    pub fn from_state_bytes(bytes: &[u8], cfg: PpoConfig) -> Result<Self, PpoError> {
        let r = Reader::new(bytes, STATE_FORMAT)?;
        let pi = r.mlp("pi")?;
        let vf = r.mlp("vf")?;
        let (_, log_std) = r.f32("log_std")?;
        if log_std.len() != pi.n_out() || vf.n_out() != 1 || vf.n_in() != pi.n_in() {
            return Err(PpoError::Format("nets do not match each other".into()));
        }
        let mut adam = Adam::new(&[], cfg.adam_eps);
        adam.t = r.scalar_u64("adam.t")?;
        for k in 0..13 {
            adam.m.push(r.f32(&format!("adam.m{k:02}"))?.1);
            adam.v.push(r.f32(&format!("adam.v{k:02}"))?.1);
        }
        let seed: [u8; 32] = r.u8("rng.seed")?.try_into().map_err(|_| PpoError::Format("rng.seed: expected 32 bytes".into()))?;
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(r.scalar_u64("rng.stream")?);
        let pos = match r.u64("rng.word_pos")?[..] {
            [lo, hi] => lo as u128 | (hi as u128) << 64,
            _ => return Err(PpoError::Format("rng.word_pos: expected two words".into())),
        };
        rng.set_word_pos(pos);
        let obs_norm = r.obs_norm()?;
        if cfg.obs_norm != obs_norm.is_some() || pi.layers[0].n_out != cfg.hidden {
            return Err(PpoError::Format("checkpoint does not match the PPO config".into()));
        }
        let agent = Agent::assemble(cfg, pi, log_std, vf, Some(adam), rng, obs_norm, r.scalar_u64("updates")?)?;
        let sizes = agent.param_sizes();
        if agent.adam.m.iter().map(Vec::len).ne(sizes.iter().copied()) || agent.adam.v.iter().map(Vec::len).ne(sizes.iter().copied()) {
            return Err(PpoError::Format("Adam moments do not match the nets".into()));
        }
        Ok(agent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draws(agent: &mut Agent, steps: usize) -> Vec<f64> {
        // With a zero policy mean (obs 0, biases 0) and σ 1, an action is its noise draw.
        (0..steps).map(|_| agent.act(&[0.0; 3])[0] as f64).collect()
    }

    #[test]
    fn correlated_noise_is_ar1_with_unit_variance_and_restarts_each_episode() {
        let cfg = PpoConfig { action_noise_correlation: 0.9, ..PpoConfig::default() };
        let mut agent = Agent::new(3, 1, cfg, 7).unwrap();
        let mean = agent.mean_action(&[0.0; 3])[0] as f64;
        assert!(mean.abs() < 1e-9, "{mean}");
        let z = draws(&mut agent, 200_000);
        let var = z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64;
        let lag1 = z.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (z.len() - 1) as f64;
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        assert!((lag1 - 0.9).abs() < 0.02, "lag-1 correlation {lag1}");
        // A new episode starts afresh: its first draw does not lean on the last one.
        let mut pairs = 0.0;
        for _ in 0..20_000 {
            let last = draws(&mut agent, 1)[0];
            agent.begin_episode();
            pairs += last * draws(&mut agent, 1)[0];
        }
        assert!((pairs / 20_000.0).abs() < 0.05, "across episodes {}", pairs / 20_000.0);
    }

    #[test]
    fn uncorrelated_noise_is_the_plain_sampler() {
        let mut a = Agent::new(3, 2, PpoConfig::default(), 7).unwrap();
        let mut rng = a.rng.clone();
        let mean = a.mean_action(&[0.1, 0.2, 0.3]);
        let want = gaussian::sample(&mean, &a.log_std, &mut rng);
        assert_eq!(a.act(&[0.1, 0.2, 0.3]), want);
    }
}
