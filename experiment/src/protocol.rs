//! The lease protocol's messages (api.yaml, `/api/leases…`): what a worker sends the
//! coordinator and what it hears back. Both `server` and `worker` use these types, so the two
//! sides cannot drift apart. Serde only, no I/O.
//!
//! With the `sqlx` feature (turned on by the server), the ids and [`TrialState`] also derive
//! `sqlx::Type`, so the store reads and writes them as they are stored: integers, and TEXT in
//! lower case as the migrations' CHECK constraints list them.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::{EpisodeMetrics, TrialSpec};

macro_rules! id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[cfg_attr(feature = "sqlx", derive(sqlx::Type), sqlx(transparent))]
        #[serde(transparent)]
        pub struct $name(pub i64);

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

id!(
    /// A sweep, as numbered by the coordinator.
    SweepId
);
id!(
    /// A trial, as numbered by the coordinator.
    TrialId
);
id!(
    /// One lease of a trial to a worker's slot; a re-leased trial gets a new one.
    LeaseId
);

/// Where a trial is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "sqlx", derive(sqlx::Type), sqlx(type_name = "TEXT", rename_all = "lowercase"))]
#[serde(rename_all = "lowercase")]
pub enum TrialState {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

impl TrialState {
    pub const ALL: [TrialState; 5] = [TrialState::Queued, TrialState::Running, TrialState::Done, TrialState::Failed, TrialState::Cancelled];

    /// The state's text: in SQL (`trials.state`, bound as a parameter), in JSON and in logs.
    pub fn as_str(self) -> &'static str {
        match self {
            TrialState::Queued => "queued",
            TrialState::Running => "running",
            TrialState::Done => "done",
            TrialState::Failed => "failed",
            TrialState::Cancelled => "cancelled",
        }
    }
}

impl fmt::Display for TrialState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `POST /api/leases`: a slot asks for the next queued trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimRequest {
    pub worker: String,
    pub slot: u32,
}

/// The answer to a claim (201): the lease, the trial and where to resume from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LeaseGrant {
    pub lease: LeaseInfo,
    pub trial: LeasedTrial,
    pub spec: TrialSpec,
    pub checkpoint: Option<CheckpointInfo>,
    /// Episodes 1..=this are already stored; the worker need not send them again.
    pub episodes_stored: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LeaseInfo {
    pub id: LeaseId,
    /// Sent back as `X-Lease-Token` on every call about this lease.
    pub token: String,
    pub ttl_s: f64,
    /// Unix seconds.
    pub expires_at: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LeasedTrial {
    pub id: TrialId,
    pub sweep_id: SweepId,
    /// 1 for the first lease of the trial.
    pub attempt: i64,
}

/// The trial's latest checkpoint, to resume from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckpointInfo {
    pub episode: u32,
    pub bytes: i64,
    pub url: String,
}

/// `PUT /api/leases/{id}/checkpoint?episode=N`'s answer: whether the checkpoint is now the
/// trial's resume point, and if not, why.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckpointReply {
    pub episode: u32,
    pub bytes: u64,
    pub stored: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ignored: Option<CheckpointIgnored>,
}

/// Why a checkpoint was answered but not kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckpointIgnored {
    /// This lease already stored a checkpoint after more episodes.
    Older,
    /// Some episode up to the checkpoint's is not stored: resuming from it would skip rows.
    AheadOfEpisodes,
}

/// `PUT /api/leases/{id}/replays/{episode}`'s answer: the replay as stored.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReplayReply {
    pub episode: u32,
    pub frames: u64,
    /// Size of the stored JSON.
    pub bytes: u64,
}

/// `PUT /api/leases/{id}/replays/{episode}/policy`'s answer: the policy as stored.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PolicyReply {
    pub episode: u32,
    /// Size of the stored safetensors.
    pub bytes: u64,
}

/// `POST /api/leases/{id}/heartbeat`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct HeartbeatRequest {
    /// Last episode the worker finished (informational).
    pub episode: Option<u32>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HeartbeatReply {
    pub expires_at: f64,
    pub ttl_s: f64,
}

/// `POST /api/leases/{id}/episodes`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeBatch {
    pub episodes: Vec<EpisodeMetrics>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IngestReply {
    pub inserted: u64,
    /// Rows the coordinator already held (a re-sent batch).
    pub duplicates: u64,
    pub episodes_stored: i64,
}

/// How a worker ends a lease; each is `POST /api/leases/{id}/{ending}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeaseEnding {
    /// Every episode is stored: the trial is done.
    Complete,
    /// Given back (shutting down): requeued, no attempt counted.
    Release,
    /// Failed on the worker: one more attempt counted.
    Fail,
}

impl LeaseEnding {
    /// The last segment of the ending's path.
    pub fn as_str(self) -> &'static str {
        match self {
            LeaseEnding::Complete => "complete",
            LeaseEnding::Release => "release",
            LeaseEnding::Fail => "fail",
        }
    }
}

impl fmt::Display for LeaseEnding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `POST /api/leases/{id}/fail`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailRequest {
    #[serde(default)]
    pub reason: String,
}

/// The trial's state after its lease ended (complete, release, fail).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LeaseEnd {
    pub trial_id: TrialId,
    pub trial_state: TrialState,
    pub attempts: i64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_state_reads_the_same_in_json_as_in_its_text() {
        for state in TrialState::ALL {
            assert_eq!(serde_json::to_value(state).unwrap(), state.as_str());
            assert_eq!(serde_json::from_value::<TrialState>(state.as_str().into()).unwrap(), state);
        }
    }
}
