//! The trial runner: one curriculum over one ball, one tactile mode and one seed (a
//! [`TrialSpec`]), on `sim` + `ppo`.
//!
//! Each episode is one PPO rollout of `spec.steps_per_episode` control steps followed by one
//! update. The reward of a step is `step.reward(c_R, c_L)` with the coefficients of the
//! episode's curriculum phase; the update's LR multiplier is the schedule's value at the sample
//! count *before* the episode's rollout (as PPO1 computes `lrmult` at the top of an iteration,
//! so the first update runs at 1). After every episode the specification §5 metrics go to the
//! [`TrialSink`]; after every `spec.checkpoint_every` episodes (and when the sink asks) a
//! [`Checkpoint`] does.
//!
//! When the sink [`TrialSink::wants_replays`], every `spec.replay_every` episodes (and the trial's end) also
//! runs one evaluation episode of the current policy ([`evaluate`]) in a world of its own, and
//! hands the [`Replay`] to the sink: it touches neither the learner's RNG nor the training
//! environment, so the metrics are the same with or without replays.
//!
//! Reproducibility: the learner's random numbers come from `spec.seed`; episode i's reset
//! noise from [`episode_seed`]`(seed, i)`. A checkpoint holds the whole learner (nets, log-std,
//! Adam moments, RNG position, counters), so a resumed trial emits exactly the metrics an
//! uninterrupted one would.

use std::time::{Duration, Instant};

use experiment::curriculum::PhaseTracker;
use experiment::replay::{frame_steps, Replay, ReplayGeometry, EVAL_SEED, REPLAY_COLUMNS, REPLAY_EVERY_STEPS};
use experiment::world::Finger;
use experiment::{EpisodeMetrics, TrialSpec};
use ppo::{Agent, Policy, Rollout, StepEnd, UpdateStats};
use serde::{Deserialize, Serialize};
use sim::{HandEnv, ACTION_DIM, TRACE_COLUMNS};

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
    /// Whether to run an evaluation episode at each checkpoint and at the end (it costs one
    /// episode of simulation each time).
    fn wants_replays(&self) -> bool {
        false
    }
    /// The evaluation episode after `replay.episode` training episodes, and the policy that
    /// played it. Any answer but `Continue` stops the trial.
    fn on_replay(&mut self, _replay: &Replay, _policy: &Policy) -> Control {
        Control::Continue
    }
    /// Whether a checkpoint is wanted after `episodes_done` episodes besides those every
    /// `spec.checkpoint_every` (a fork's boundary, where other trials start from this one's).
    fn checkpoint_wanted(&self, _episodes_done: u32) -> bool {
        false
    }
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
    /// With rollouts that cross episode ends (`ppo.rollout_steps` > 0): the steps gathered
    /// since the last update, and what that update reported, so a resumed trial goes on exactly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pending: Option<Pending>,
    /// Where an adaptive curriculum stands (its switches so far and its criterion's recent
    /// values); absent for a fixed curriculum, whose place follows from `episodes_done`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    phase: Option<PhaseTracker>,
}

/// A partial rollout and the latest update's figures, as exact bit patterns.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
struct Pending {
    obs: Vec<u32>,
    actions: Vec<u32>,
    rewards: Vec<u32>,
    /// Steps of the partial rollout that ended an episode (the others continue).
    terminal: Vec<bool>,
    /// lr_mult, policy_loss, value_loss, entropy, approx_kl, clip_frac of the latest update.
    last_update: [u64; 6],
    /// Its minibatch steps; absent in checkpoints of builds that did not record them (the
    /// rows up to the next update then leave the column unmeasured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    last_minibatch_steps: Option<u32>,
}

impl Pending {
    fn capture(rollout: &Rollout, last: &LastUpdate) -> Self {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect();
        Pending {
            obs: bits(&rollout.obs),
            actions: bits(&rollout.actions),
            rewards: bits(&rollout.rewards),
            terminal: rollout.ends.iter().map(|&e| e == StepEnd::Terminal).collect(),
            last_update: [
                last.lr_mult,
                last.stats.policy_loss,
                last.stats.value_loss,
                last.stats.entropy,
                last.stats.approx_kl,
                last.stats.clip_frac,
            ]
            .map(f64::to_bits),
            last_minibatch_steps: last.minibatch_steps(),
        }
    }

    fn restore(&self, rollout: &mut Rollout) -> Result<LastUpdate, TrialError> {
        let floats = |v: &[u32]| -> Vec<f32> { v.iter().map(|&b| f32::from_bits(b)).collect() };
        let n = self.rewards.len();
        if self.obs.len() != n * rollout.obs_dim || self.actions.len() != n * rollout.act_dim || self.terminal.len() != n {
            return Err(TrialError::BadCheckpoint("partial rollout has inconsistent lengths".into()));
        }
        let (obs, actions, rewards) = (floats(&self.obs), floats(&self.actions), floats(&self.rewards));
        for t in 0..n {
            let end = if self.terminal[t] { StepEnd::Terminal } else { StepEnd::Continue };
            rollout.push(
                &obs[t * rollout.obs_dim..(t + 1) * rollout.obs_dim],
                &actions[t * rollout.act_dim..(t + 1) * rollout.act_dim],
                rewards[t],
                end,
                &[],
            );
        }
        let [lr_mult, policy_loss, value_loss, entropy, approx_kl, clip_frac] = self.last_update.map(f64::from_bits);
        let minibatch_steps = self.last_minibatch_steps.unwrap_or(0);
        let stats = UpdateStats { policy_loss, value_loss, entropy, approx_kl, clip_frac, minibatch_steps };
        Ok(LastUpdate { lr_mult, stats, steps_unrecorded: self.last_minibatch_steps.is_none() })
    }
}

/// The multiplier and figures of the most recent update (what an episode's row reports).
#[derive(Debug, Clone, Copy, Default)]
struct LastUpdate {
    lr_mult: f64,
    stats: UpdateStats,
    /// True only after resuming from a checkpoint that did not record the minibatch steps.
    steps_unrecorded: bool,
}

impl LastUpdate {
    /// The update's minibatch steps as a row reports them (0 before the first update).
    fn minibatch_steps(&self) -> Option<u32> {
        (!self.steps_unrecorded).then_some(self.stats.minibatch_steps)
    }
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
        Checkpoint { header, bytes: experiment::protocol::lay_out_checkpoint(&json, agent_state) }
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
        let end = 8usize
            .checked_add(usize::try_from(len).map_err(|_| bad("header length"))?)
            .filter(|&e| e <= b.len())
            .ok_or_else(|| bad("header longer than the blob"))?;
        let header: Header = serde_json::from_slice(&b[8..end]).map_err(|e| TrialError::BadCheckpoint(format!("header: {e}")))?;
        if header.format != CHECKPOINT_FORMAT {
            return Err(TrialError::BadCheckpoint(format!("unknown format {:?}", header.format)));
        }
        let ck = Checkpoint { header, bytes: b.to_vec() };
        // Check the learner's part now, so a corrupt blob is refused on arrival.
        ck.policy()?;
        Ok(ck)
    }

    /// Makes another trial's checkpoint, taken at the boundary where `curriculum` forks from
    /// `parent_curriculum`, this trial's: the two computed the same episodes up to here, so
    /// only the header's curriculum differs. Refused when the header names another parent.
    pub fn adopt_fork(&mut self, parent_curriculum: &str, curriculum: &str) -> Result<(), TrialError> {
        if self.header.curriculum != parent_curriculum {
            return Err(TrialError::CheckpointMismatch(format!(
                "a fork of curriculum {parent_curriculum:?}, but the checkpoint is of {:?}",
                self.header.curriculum
            )));
        }
        let mut header = self.header.clone();
        header.curriculum = curriculum.to_string();
        *self = Checkpoint::new(header, self.agent_state());
        Ok(())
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
    /// Where this run's wall time went (not counting time before a resume).
    pub times: TrialTimes,
}

/// Wall time of a trial by stage. `physics` is `HandEnv::step` (rapier, sensing, reward terms),
/// `policy` the agent's action sampling, `update` the PPO updates, `other` the rest of the loop
/// (resets, rollout bookkeeping, metrics, checkpoints, replays and the sink's uploads).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrialTimes {
    pub physics: Duration,
    pub policy: Duration,
    pub update: Duration,
    pub other: Duration,
}

impl TrialTimes {
    pub fn total(&self) -> Duration {
        self.physics + self.policy + self.update + self.other
    }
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

/// What every episode of a trial reads, worked out once from the spec.
struct Plan<'a> {
    spec: &'a TrialSpec,
    obs_dim: usize,
    /// None: one rollout per episode (specification §4). Some(n): PPO1's segments of n steps that cross
    /// episode ends; a step that ends an episode bootstraps from 0 (the time limit is treated
    /// as terminal, as PPO1 does), the last step of a segment cut mid-episode from V(next obs).
    /// Each episode's row reports the latest update's figures. A trial's last partial segment
    /// is not trained on (the trial is over).
    horizon: Option<usize>,
    scales: Vec<f64>,
}

impl<'a> Plan<'a> {
    fn new(spec: &'a TrialSpec, obs_dim: usize) -> Self {
        let horizon = (spec.ppo.rollout_steps > 0).then_some(spec.ppo.rollout_steps as usize);
        Plan { spec, obs_dim, horizon, scales: spec.lr_scales() }
    }

    /// The checkpoint header of this trial at this point.
    fn header(&self, episodes_done: u32, samples_done: u64, pending: Option<Pending>, phase: Option<PhaseTracker>) -> Header {
        Header {
            format: CHECKPOINT_FORMAT.to_string(),
            episodes_done,
            samples_done,
            seed: self.spec.seed,
            curriculum: self.spec.curriculum.id.clone(),
            object: self.spec.object.id.clone(),
            tactile: self.spec.tactile.as_str().to_string(),
            obs_dim: self.obs_dim,
            pending,
            phase,
        }
    }
}

/// The learner and where the trial is: everything a checkpoint holds.
struct Learner {
    agent: Agent,
    /// Steps gathered since the last update.
    rollout: Rollout,
    last: LastUpdate,
    episodes_done: u32,
    samples_done: u64,
    /// The curriculum's phase, and the LR phase ends (samples) that follow from its switches.
    tracker: PhaseTracker,
    phase_ends: Vec<u64>,
}

impl Learner {
    /// A new learner seeded with `spec.seed`, or the one `resume` holds once it is checked to
    /// belong to this trial.
    fn start(plan: &Plan, resume: Option<&Checkpoint>) -> Result<Self, TrialError> {
        let spec = plan.spec;
        let mut rollout = Rollout::new(plan.obs_dim, ACTION_DIM);
        let Some(ck) = resume else {
            let agent = Agent::new(plan.obs_dim, ACTION_DIM, spec.ppo.clone(), spec.seed)?;
            let tracker = PhaseTracker::default();
            let phase_ends = spec.phase_end_samples();
            return Ok(Learner { agent, rollout, last: LastUpdate::default(), episodes_done: 0, samples_done: 0, tracker, phase_ends });
        };
        let h = &ck.header;
        let want = plan.header(h.episodes_done, h.samples_done, h.pending.clone(), h.phase.clone());
        if *h != want || h.episodes_done > spec.episodes || h.pending.is_some() != plan.horizon.is_some() {
            return Err(TrialError::CheckpointMismatch(format!("checkpoint {h:?}, trial {want:?}")));
        }
        // A checkpoint taken in fixed phases (a fork's parent may be a fixed curriculum) carries
        // no tracker: its place follows from the episode count.
        let tracker = match &h.phase {
            Some(t) if t.switches.windows(2).all(|w| w[0] < w[1]) && t.switches.iter().all(|&s| s <= h.episodes_done) => t.clone(),
            Some(t) => return Err(TrialError::BadCheckpoint(format!("phase switches {:?} after {} episodes", t.switches, h.episodes_done))),
            None => spec.curriculum.fixed_tracker(h.episodes_done),
        };
        let phase_ends = spec.phase_end_samples_after(&tracker.switches);
        let last = match &h.pending {
            Some(p) => p.restore(&mut rollout)?,
            None => LastUpdate::default(),
        };
        let agent = Agent::from_state_bytes(ck.agent_state(), spec.ppo.clone())?;
        Ok(Learner { agent, rollout, last, episodes_done: h.episodes_done, samples_done: h.samples_done, tracker, phase_ends })
    }

    /// The update, at the schedule's multiplier for the sample count before the rollout (PPO1
    /// computes lrmult at the top of an iteration, so the first update runs at 1).
    fn update(&mut self, plan: &Plan, time: &mut Duration) -> Result<(), TrialError> {
        let t = Instant::now();
        let before = self.samples_done - self.rollout.len() as u64;
        let lr_mult = plan.spec.lr_schedule.multiplier(before, &self.phase_ends, &plan.scales);
        let stats = self.agent.update(&self.rollout, lr_mult)?;
        self.rollout.clear();
        *time += t.elapsed();
        self.last = LastUpdate { lr_mult, stats, steps_unrecorded: false };
        Ok(())
    }

    /// The next episode: its rollout, its update(s), and its row.
    fn run_episode(&mut self, plan: &Plan, env: &mut HandEnv, times: &mut TrialTimes) -> Result<EpisodeMetrics, TrialError> {
        let spec = plan.spec;
        let episode = self.episodes_done; // 0-based
        let phase = self.tracker.current(&spec.curriculum);

        let mut obs = env.reset(episode_seed(spec.seed, episode));
        self.agent.begin_episode();
        let (mut reward_rot, mut reward_lift) = (0.0, 0.0);
        for k in 0..spec.steps_per_episode {
            // The unclipped sample: the environment clips it to its action range ([−1, 1], or
            // the actuators' control ranges with physical actions); PPO keeps it unclipped.
            let t0 = Instant::now();
            let action = self.agent.act(&obs);
            let t1 = Instant::now();
            let step = env.step(&action);
            times.policy += t1 - t0;
            times.physics += t1.elapsed();
            reward_rot += phase.c_r * step.rot_term;
            reward_lift += phase.c_l * step.lift_term;
            let ends = step.done || k + 1 == spec.steps_per_episode;
            let end = if ends { StepEnd::Terminal } else { StepEnd::Continue };
            self.rollout.push(&obs, &action, step.reward(phase.c_r, phase.c_l) as f32, end, &[]);
            self.samples_done += 1;
            obs = step.obs;
            if plan.horizon == Some(self.rollout.len()) {
                if !ends {
                    self.rollout.last_obs = Some(obs.clone());
                }
                self.update(plan, &mut times.update)?;
            }
            if ends {
                break;
            }
        }
        let stats = env.episode_stats();
        if plan.horizon.is_none() {
            self.update(plan, &mut times.update)?;
        }
        self.episodes_done += 1;

        let upd = self.last.stats;
        let row = EpisodeMetrics {
            episode: self.episodes_done,
            c_r: phase.c_r,
            c_l: phase.c_l,
            lr_mult: self.last.lr_mult,
            cumulative_reward: reward_rot + reward_lift,
            reward_rot,
            reward_lift,
            mean_lift_mm: stats.mean_lift_mm,
            max_lift_mm: stats.max_lift_mm,
            lift_success_pct: stats.lift_success_pct,
            rotations: stats.rotations,
            contact_pct: stats.contact_pct,
            grasp_pct: Some(stats.grasp_pct),
            policy_loss: upd.policy_loss,
            value_loss: upd.value_loss,
            entropy: upd.entropy,
            approx_kl: upd.approx_kl,
            clip_frac: upd.clip_frac,
            minibatch_steps: self.last.minibatch_steps(),
        };
        if self.tracker.after_episode(&spec.curriculum, self.episodes_done, &row) {
            self.phase_ends = spec.phase_end_samples_after(&self.tracker.switches);
        }
        Ok(row)
    }

    /// Hands an episode's row to the sink, then a checkpoint and a replay when they are due
    /// (or the sink asks); returns what the sink wants next.
    fn report(&self, plan: &Plan, metrics: &EpisodeMetrics, sink: &mut dyn TrialSink) -> Control {
        let spec = plan.spec;
        let mut control = sink.on_episode(metrics);
        let due =
            (spec.checkpoint_every > 0 && self.episodes_done.is_multiple_of(spec.checkpoint_every)) || sink.checkpoint_wanted(self.episodes_done);
        if due || control == Control::CheckpointAndStop {
            let pending = plan.horizon.map(|_| Pending::capture(&self.rollout, &self.last));
            let phase = spec.curriculum.is_adaptive().then(|| self.tracker.clone());
            let ck = Checkpoint::new(plan.header(self.episodes_done, self.samples_done, pending, phase), &self.agent.state_bytes());
            let after = sink.on_checkpoint(&ck);
            if control == Control::Continue {
                control = after;
            }
        }
        if sink.wants_replays() && (spec.replay_due(self.episodes_done) || control == Control::CheckpointAndStop) && control != Control::Stop {
            let policy = described(self.agent.policy(), spec);
            let after = sink.on_replay(&evaluate(spec, &policy, self.episodes_done), &policy);
            if control == Control::Continue {
                control = after;
            }
        }
        control
    }
}

/// Runs `spec` from the start, or from `resume`, handing metrics and checkpoints to `sink`.
pub fn run_trial(spec: &TrialSpec, resume: Option<&Checkpoint>, sink: &mut dyn TrialSink) -> Result<TrialEnd, TrialError> {
    validate(spec)?;
    let mut env = HandEnv::new(spec.sim_config(), spec.object.clone(), spec.tactile);
    let plan = Plan::new(spec, env.obs_dim());
    let mut learner = Learner::start(&plan, resume)?;
    let mut times = TrialTimes::default();
    let run_start = Instant::now();
    while learner.episodes_done < spec.episodes {
        let metrics = learner.run_episode(&plan, &mut env, &mut times)?;
        if learner.report(&plan, &metrics, sink) != Control::Continue {
            break;
        }
    }
    times.other = run_start.elapsed().saturating_sub(times.physics + times.policy + times.update);
    let episodes_done = learner.episodes_done;
    Ok(TrialEnd { completed: episodes_done == spec.episodes, episodes_done, policy: described(learner.agent.policy(), spec), times })
}

/// The policy with the trial it was trained in, so `sim --controller policy` replays it in
/// that trial's world, ball, tactile mode and episode length without flags.
fn described(policy: Policy, spec: &TrialSpec) -> Policy {
    policy.with_trial_spec(serde_json::to_string(spec).expect("a trial spec serialises"))
}

/// One evaluation episode of `policy` (its mean action, clipped to [−1, 1] as training clips
/// its samples) in a fresh world of the spec's, reset with [`EVAL_SEED`]: the replay of the
/// policy after `episode` training episodes. `waddington sim --controller policy --trial-spec
/// … --seed EVAL_SEED` plays the same episode.
pub fn evaluate(spec: &TrialSpec, policy: &Policy, episode: u32) -> Replay {
    let config = spec.sim_config();
    let mut env = HandEnv::new(config.clone(), spec.object.clone(), spec.tactile);
    let index = |name: &str| TRACE_COLUMNS.iter().position(|c| *c == name).expect("replay columns are trace columns");
    let picks: Vec<usize> = REPLAY_COLUMNS.iter().map(|c| index(c)).collect();
    let steps = spec.steps_per_episode;
    let mut keep = frame_steps(steps, REPLAY_EVERY_STEPS).peekable();
    let mut frames = Vec::with_capacity(steps as usize / REPLAY_EVERY_STEPS as usize + 1);
    let mut obs = env.reset(EVAL_SEED);
    for k in 1..=steps {
        let step = env.step(&policy.act_mean(&obs));
        obs = step.obs;
        if keep.next_if_eq(&k).is_some() {
            let values = env.state().trace_values(0.0, 0.0);
            frames.push(picks.iter().map(|&i| values[i] as f32).collect());
        }
        if step.done {
            break;
        }
    }
    let stats = env.episode_stats();
    let radius = spec.object.radius_m;
    let half_band = config.lift_band_half_width_mm / 1000.0;
    Replay {
        episode,
        eval_seed: EVAL_SEED,
        steps,
        control_dt_s: config.control_dt_s,
        every: REPLAY_EVERY_STEPS,
        lift_success_pct: stats.lift_success_pct,
        rotations: stats.rotations,
        mean_lift_mm: stats.mean_lift_mm,
        geometry: ReplayGeometry {
            palm_radius_m: config.palm_radius_m,
            palm_thickness_m: config.palm_thickness_m,
            link_length_m: config.link_length_m,
            link_radius_m: config.link_radius_m,
            pad_start_m: config.pad_start_m,
            finger_bases_m: config.finger_bases_m.map(|b| [b[0], b[2]]),
            closing_sign: Finger::ALL.map(Finger::closing_sign),
            ball_radius_m: radius,
            lift_band_z_m: [config.desired_centre_height_m - half_band, config.desired_centre_height_m + half_band],
        },
        columns: REPLAY_COLUMNS.iter().map(|c| c.to_string()).collect(),
        frames,
    }
}
