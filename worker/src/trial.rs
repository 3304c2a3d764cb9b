//! The trial runner: one curriculum over one ball, one tactile mode and one seed (a
//! [`TrialSpec`]), on `sim` + `ppo`.
//!
//! Each episode is one PPO rollout of `spec.steps_per_episode` control steps followed by one
//! update. The reward of a step is `step.reward(c_R, c_L)` with the coefficients of the
//! episode's curriculum phase; the update's LR multiplier is the schedule's value at the sample
//! count *before* the episode's rollout (as PPO1 computes `lrmult` at the top of an iteration,
//! so the first update runs at 1). After every episode the SPEC §5 metrics go to the
//! [`TrialSink`]; after every `spec.checkpoint_every` episodes (and when the sink asks) a
//! [`Checkpoint`] does.
//!
//! Reproducibility: the learner's random numbers come from `spec.seed`; episode i's reset
//! noise from [`episode_seed`]`(seed, i)`. A checkpoint holds the whole learner (nets, log-std,
//! Adam moments, RNG position, counters), so a resumed trial emits exactly the metrics an
//! uninterrupted one would.

use std::time::{Duration, Instant};

use experiment::{EpisodeMetrics, TrialSpec};
use ppo::{Agent, Policy, Rollout, StepEnd};
use serde::{Deserialize, Serialize};
use sim::{HandEnv, ACTION_DIM};

/// What the sink wants the runner to do next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    Continue,
    /// Stop now, without a checkpoint.
    Stop,
    /// Emit a checkpoint now (through `on_checkpoint`), then stop.
    CheckpointAndStop,
}

/// Receives a trial's output as it is produced.
pub trait TrialSink {
    fn on_episode(&mut self, metrics: &EpisodeMetrics) -> Control;
    /// Any answer but `Continue` stops the trial (the checkpoint has just been taken).
    fn on_checkpoint(&mut self, checkpoint: &Checkpoint) -> Control;
}

const CHECKPOINT_FORMAT: &str = "waddington-trial-checkpoint/1";

/// The small JSON header of a checkpoint: where the trial is and what it belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Header {
    format: String,
    episodes_done: u32,
    samples_done: u64,
    seed: u64,
    curriculum: String,
    object: String,
    tactile: String,
    obs_dim: usize,
}

/// The full training state after `episodes_done` episodes, as one self-contained blob:
/// an 8-byte little-endian header length, the JSON header, then the learner's safetensors.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    header: Header,
    bytes: Vec<u8>,
}

impl Checkpoint {
    fn new(header: Header, agent_state: &[u8]) -> Self {
        let json = serde_json::to_vec(&header).expect("header serialises");
        let mut bytes = Vec::with_capacity(8 + json.len() + agent_state.len());
        bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&json);
        bytes.extend_from_slice(agent_state);
        Checkpoint { header, bytes }
    }

    /// Episodes 1..=k are done; resuming emits k+1.. exactly as an uninterrupted run would.
    pub fn episodes_done(&self) -> u32 {
        self.header.episodes_done
    }

    /// Control steps done so far.
    pub fn samples_done(&self) -> u64 {
        self.header.samples_done
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        self.bytes.clone()
    }

    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    pub fn from_bytes(b: &[u8]) -> Result<Self, TrialError> {
        let bad = |m: &str| TrialError::BadCheckpoint(m.to_string());
        let len = b.get(..8).ok_or_else(|| bad("shorter than its length prefix"))?;
        let len = u64::from_le_bytes(len.try_into().unwrap());
        let end = 8usize.checked_add(usize::try_from(len).map_err(|_| bad("header length"))?).filter(|&e| e <= b.len()).ok_or_else(|| bad("header longer than the blob"))?;
        let header: Header = serde_json::from_slice(&b[8..end]).map_err(|e| TrialError::BadCheckpoint(format!("header: {e}")))?;
        if header.format != CHECKPOINT_FORMAT {
            return Err(TrialError::BadCheckpoint(format!("unknown format {:?}", header.format)));
        }
        let ck = Checkpoint { header, bytes: b.to_vec() };
        // Check the learner's part now, so a corrupt blob is refused on arrival.
        ck.policy()?;
        Ok(ck)
    }

    fn agent_state(&self) -> &[u8] {
        let len = u64::from_le_bytes(self.bytes[..8].try_into().unwrap()) as usize;
        &self.bytes[8 + len..]
    }

    /// The policy as of this checkpoint (for saving or replay).
    pub fn policy(&self) -> Result<Policy, TrialError> {
        Ok(Policy::from_training_state(self.agent_state())?)
    }
}

/// How a trial ended.
#[derive(Debug, Clone)]
pub struct TrialEnd {
    /// True when every episode of the spec ran.
    pub completed: bool,
    /// Episodes done in total (including those before a resume); the last one emitted.
    pub episodes_done: u32,
    /// The policy after the last episode done.
    pub policy: Policy,
    /// Wall time in rollouts (simulation + acting) and in PPO updates, this run only.
    pub rollout_time: Duration,
    pub update_time: Duration,
}

#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    #[error("invalid trial spec: {0}")]
    InvalidSpec(String),
    #[error("bad checkpoint: {0}")]
    BadCheckpoint(String),
    #[error("checkpoint belongs to another trial: {0}")]
    CheckpointMismatch(String),
    #[error("ppo: {0}")]
    Ppo(#[from] ppo::PpoError),
}

/// The reset seed of 0-based episode `episode` in a trial with seed `trial_seed`
/// (SplitMix64 of both, so neighbouring seeds and episodes give unrelated noise).
pub fn episode_seed(trial_seed: u64, episode: u32) -> u64 {
    fn splitmix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    splitmix(splitmix(trial_seed) ^ episode as u64)
}

fn validate(spec: &TrialSpec) -> Result<(), TrialError> {
    let errors = spec.validate();
    if errors.is_empty() {
        Ok(())
    } else {
        Err(TrialError::InvalidSpec(errors.join("; ")))
    }
}

/// Runs `spec` from the start, or from `resume`, handing metrics and checkpoints to `sink`.
pub fn run_trial(spec: &TrialSpec, resume: Option<&Checkpoint>, sink: &mut dyn TrialSink) -> Result<TrialEnd, TrialError> {
    validate(spec)?;
    let mut env = HandEnv::new(spec.sim_config(), spec.object.clone(), spec.tactile);
    let obs_dim = env.obs_dim();
    let header_of = |episodes_done: u32, samples_done: u64| Header {
        format: CHECKPOINT_FORMAT.to_string(),
        episodes_done,
        samples_done,
        seed: spec.seed,
        curriculum: spec.curriculum.id.clone(),
        object: spec.object.id.clone(),
        tactile: spec.tactile.as_str().to_string(),
        obs_dim,
    };

    let (mut agent, mut episodes_done, mut samples_done) = match resume {
        None => (Agent::new(obs_dim, ACTION_DIM, spec.ppo.clone(), spec.seed)?, 0, 0),
        Some(ck) => {
            let h = &ck.header;
            let want = header_of(h.episodes_done, h.samples_done);
            if *h != want || h.episodes_done > spec.episodes {
                return Err(TrialError::CheckpointMismatch(format!("checkpoint {h:?}, trial {want:?}")));
            }
            (Agent::from_state_bytes(ck.agent_state(), spec.ppo.clone())?, h.episodes_done, h.samples_done)
        }
    };

    let phase_ends = spec.phase_end_samples();
    let scales = spec.lr_scales();
    let mut rollout = Rollout::new(obs_dim, ACTION_DIM);
    let (mut rollout_time, mut update_time) = (Duration::ZERO, Duration::ZERO);
    let mut clipped = [0f32; ACTION_DIM];

    while episodes_done < spec.episodes {
        let episode = episodes_done; // 0-based
        let phase = spec.curriculum.at(episode);

        // Rollout: one episode.
        let t0 = Instant::now();
        rollout.clear();
        let mut obs = env.reset(episode_seed(spec.seed, episode));
        let (mut reward_rot, mut reward_lift) = (0.0, 0.0);
        for k in 0..spec.steps_per_episode {
            let action = agent.act(&obs);
            for (c, a) in clipped.iter_mut().zip(&action) {
                *c = a.clamp(-1.0, 1.0);
            }
            let step = env.step(&clipped);
            reward_rot += phase.c_r * step.rot_term;
            reward_lift += phase.c_l * step.lift_term;
            let last = step.done || k + 1 == spec.steps_per_episode;
            let end = if last { StepEnd::Terminal } else { StepEnd::Continue };
            rollout.push(&obs, &action, step.reward(phase.c_r, phase.c_l) as f32, end, &[]);
            obs = step.obs;
            if last {
                break;
            }
        }
        let stats = env.episode_stats();
        let t1 = Instant::now();

        // Update.
        let lr_mult = spec.lr_schedule.multiplier(samples_done, &phase_ends, &scales);
        let upd = agent.update(&rollout, lr_mult)?;
        let t2 = Instant::now();
        rollout_time += t1 - t0;
        update_time += t2 - t1;
        samples_done += rollout.len() as u64;
        episodes_done += 1;

        let metrics = EpisodeMetrics {
            episode: episodes_done,
            c_r: phase.c_r,
            c_l: phase.c_l,
            lr_mult,
            cumulative_reward: reward_rot + reward_lift,
            reward_rot,
            reward_lift,
            mean_lift_mm: stats.mean_lift_mm,
            max_lift_mm: stats.max_lift_mm,
            lift_success_pct: stats.lift_success_pct,
            rotations: stats.rotations,
            contact_pct: stats.contact_pct,
            policy_loss: upd.policy_loss,
            value_loss: upd.value_loss,
            entropy: upd.entropy,
            approx_kl: upd.approx_kl,
            clip_frac: upd.clip_frac,
        };
        let mut control = sink.on_episode(&metrics);
        let due = spec.checkpoint_every > 0 && episodes_done % spec.checkpoint_every == 0;
        if due || control == Control::CheckpointAndStop {
            let ck = Checkpoint::new(header_of(episodes_done, samples_done), &agent.state_bytes());
            let after = sink.on_checkpoint(&ck);
            if control == Control::Continue {
                control = after;
            }
        }
        if control != Control::Continue {
            break;
        }
    }
    Ok(TrialEnd { completed: episodes_done == spec.episodes, episodes_done, policy: agent.policy(), rollout_time, update_time })
}
