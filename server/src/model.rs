//! The coordinator's own vocabulary, shared by the store (which fills it in) and the summary
//! and events (which read it): states as enums stored as lower-case TEXT, and the plain rows
//! a summary is computed from. The ids and the trial state are the lease protocol's
//! ([`experiment::protocol`]).

use std::fmt;

use experiment::sweep::FieldError;
use experiment::EpisodeMetrics;
use serde::{Deserialize, Serialize};

pub use experiment::protocol::{LeaseId, SweepId, TrialId, TrialState};

/// Where a sweep is in its life (`sweeps.state`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, sqlx::Type)]
#[sqlx(type_name = "TEXT", rename_all = "lowercase")]
#[serde(rename_all = "lowercase")]
pub enum SweepState {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

impl SweepState {
    pub fn as_str(self) -> &'static str {
        match self {
            SweepState::Queued => "queued",
            SweepState::Running => "running",
            SweepState::Done => "done",
            SweepState::Failed => "failed",
            SweepState::Cancelled => "cancelled",
        }
    }

    /// Queued or running: trials may still be leased and figures show "data so far".
    pub fn is_open(self) -> bool {
        matches!(self, SweepState::Queued | SweepState::Running)
    }

    /// The state of this name (as `as_str` spells it).
    pub fn parse(name: &str) -> Option<Self> {
        [SweepState::Queued, SweepState::Running, SweepState::Done, SweepState::Failed, SweepState::Cancelled]
            .into_iter()
            .find(|s| s.as_str() == name)
    }
}

impl fmt::Display for SweepState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Where a lease is in its life (`leases.state`). Only `Active` is current; the others say
/// how it ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, sqlx::Type)]
#[sqlx(type_name = "TEXT", rename_all = "lowercase")]
#[serde(rename_all = "lowercase")]
pub enum LeaseState {
    Active,
    Expired,
    Released,
    Completed,
    Failed,
    Cancelled,
}

impl LeaseState {
    pub fn as_str(self) -> &'static str {
        match self {
            LeaseState::Active => "active",
            LeaseState::Expired => "expired",
            LeaseState::Released => "released",
            LeaseState::Completed => "completed",
            LeaseState::Failed => "failed",
            LeaseState::Cancelled => "cancelled",
        }
    }
}

/// The metrics a summary describes, in the summary's order ([`SummaryMetrics::NAMES`]): four
/// every row carries, then the grasp, which rows of older workers lack.
#[derive(Debug, Clone, Copy, PartialEq, Default, sqlx::FromRow)]
pub struct SummaryMetrics {
    pub lift_success_pct: f64,
    pub mean_lift_mm: f64,
    /// Completed rotations (signed where read from a row; clipped at 0 where summed).
    pub rotations: f64,
    pub cumulative_reward: f64,
    /// Steps in the band with at least two fingers on the ball (%); None where not measured
    /// (NULL in the store; in sums, None when no row summed measured it).
    pub grasp_pct: Option<f64>,
}

impl SummaryMetrics {
    pub const NAMES: [&'static str; 5] = ["lift_success_pct", "mean_lift_mm", "rotations", "cumulative_reward", "grasp_pct"];

    /// An episode's summary metrics (rotations as recorded, signed).
    pub fn of(m: &EpisodeMetrics) -> Self {
        SummaryMetrics {
            lift_success_pct: m.lift_success_pct,
            mean_lift_mm: m.mean_lift_mm,
            rotations: m.rotations,
            cumulative_reward: m.cumulative_reward,
            grasp_pct: m.grasp_pct,
        }
    }

    /// The values in [`SummaryMetrics::NAMES`] order; None only for a grasp not measured.
    pub fn values(&self) -> [Option<f64>; 5] {
        [Some(self.lift_success_pct), Some(self.mean_lift_mm), Some(self.rotations), Some(self.cumulative_reward), self.grasp_pct]
    }
}

/// What a sweep's summary needs to know about it.
#[derive(Debug, Clone)]
pub struct SweepMeta {
    pub id: SweepId,
    pub name: String,
    pub state: SweepState,
    pub episodes: u32,
    pub point_every: u32,
    pub switch_after: Vec<u32>,
}

impl SweepMeta {
    /// The summary's default checkpoint interval: about an eighth of the trial (250 for the
    /// paper's 2,000 episodes), a multiple of `point_every` so it is read from trial_points.
    pub fn default_every(&self) -> u32 {
        let pe = self.point_every.max(1);
        pe * ((self.episodes / 8) / pe).max(1)
    }
}

/// Checkpoint episodes: every multiple of `every` up to `total`, and `total`.
pub fn checkpoints(every: u32, total: u32) -> Vec<u32> {
    let mut out: Vec<u32> = (1..=total / every.max(1)).map(|k| k * every).collect();
    if out.last() != Some(&total) {
        out.push(total);
    }
    out
}

/// A trial's metrics at one checkpoint episode.
#[derive(Debug, Clone, Copy, PartialEq, sqlx::FromRow)]
pub struct PointRow {
    pub trial_id: TrialId,
    pub episode: u32,
    #[sqlx(flatten)]
    pub metrics: SummaryMetrics,
}

/// Where a trial stands in its sweep's grid: what it is grouped and drawn by.
#[derive(Debug, Clone, PartialEq, Serialize, sqlx::FromRow)]
pub struct TrialFactors {
    /// The sweep variant ("" when the sweep lists none).
    pub variant: String,
    pub curriculum: String,
    pub tactile: String,
    pub object: String,
    pub seed: i64,
    pub lr_schedule: String,
    pub desired_lift_mm: f64,
}

impl TrialFactors {
    /// The trial at one episode, as the figures (and the summary's finals) take it.
    pub fn point(&self, trial_id: TrialId, episode: u32, m: SummaryMetrics) -> figures::TrialPoint {
        figures::TrialPoint {
            trial_id: trial_id.0,
            variant: self.variant.clone(),
            curriculum: self.curriculum.clone(),
            tactile: self.tactile.clone(),
            object: self.object.clone(),
            seed: self.seed as u64,
            lr_schedule: self.lr_schedule.clone(),
            episode,
            cumulative_reward: m.cumulative_reward,
            mean_lift_mm: m.mean_lift_mm,
            lift_success_pct: m.lift_success_pct,
            rotations: m.rotations,
            grasp_pct: m.grasp_pct,
            desired_lift_mm: self.desired_lift_mm,
        }
    }
}

/// One trial's factors and its latest episode's summary metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialFinal {
    pub id: TrialId,
    pub cell: i64,
    pub factors: TrialFactors,
    pub last_episode: u32,
    /// At `last_episode`; None before the first episode is stored.
    pub latest: Option<SummaryMetrics>,
}

/// Sums over one cell's trials at one episode, rotations clipped at 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSums {
    pub cell: i64,
    pub episode: u32,
    pub count: u64,
    /// Σx of each metric (the grasp's over the trials where it was measured).
    pub sum: SummaryMetrics,
    /// Σx² of each metric.
    pub sum_sq: SummaryMetrics,
    /// Trials whose grasp was measured (the grasp's own count).
    pub grasp_count: u64,
}

/// A trial whose state changed (a lease was claimed, ended or expired).
#[derive(Debug, Clone)]
pub struct TrialChange {
    pub sweep_id: SweepId,
    pub trial_id: TrialId,
    pub state: TrialState,
    pub attempts: i64,
}

/// `field: message; …`, for a message that names every bad field.
pub fn describe_fields(fields: &[FieldError]) -> String {
    let shown = fields.iter().take(MAX_REPORTED_FIELDS).map(|f| format!("{}: {}", f.field, f.message)).collect::<Vec<_>>().join("; ");
    match fields.len().saturating_sub(MAX_REPORTED_FIELDS) {
        0 => shown,
        more => format!("{shown}; and {more} more"),
    }
}

/// A 422 names at most this many fields (and counts them all in `fields_total`): an answer
/// stays small however many entries of a long list are wrong.
pub const MAX_REPORTED_FIELDS: usize = 100;
