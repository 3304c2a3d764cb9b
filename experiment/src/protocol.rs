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

/// The lease protocol's version: what this build's worker speaks and its coordinator answers.
/// It changes when a message of `/api/leases…` changes in a way the other side's build cannot
/// read (a new required field, a renamed one, a new meaning). A new optional field of a trial's
/// spec does not change it: a worker that cannot read a spec refuses that lease and goes on.
/// 1 is every build before versions were sent (no header). 3 added adaptive curricula: a
/// protocol-2 worker reads a phase's `until` without error (its phases took unknown keys) and
/// would run the phase at its full length, so such trials are leased only to protocol 3 and up
/// ([`spec_protocol`]); protocol-2 workers still run every other trial.
pub const PROTOCOL_VERSION: u32 = 3;

/// The oldest worker protocol this build's coordinator still leases to (a rolling upgrade
/// upgrades the coordinator first, then the workers).
pub const OLDEST_WORKER_PROTOCOL: u32 = 2;

/// The request header that carries the worker's [`PROTOCOL_VERSION`] on every lease call.
pub const PROTOCOL_HEADER: &str = "x-waddington-protocol";

/// Request headers a worker also sends on every lease call: its name (as in its claims) and
/// its build ([`Build`]), so the coordinator can list its workers (`GET /api/workers`) and
/// record, per trial, the builds that stored its rows (the claim's header is the lease's).
pub const WORKER_HEADER: &str = "x-waddington-worker";
pub const BUILD_HEADER: &str = "x-waddington-build";

/// A worker's build as its [`BUILD_HEADER`] names it: `<version>+<commit>` (semver build
/// metadata; the commit is git's, `-dirty` when the tree differed from it, "unknown" when built
/// without git), or the version alone from builds before the commit was sent. Both fields are
/// None when no header was sent (or the rows predate builds being recorded).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Build {
    pub version: Option<String>,
    pub commit: Option<String>,
}

impl Build {
    /// Reads a [`BUILD_HEADER`] value; the empty string is no header.
    pub fn parse(header: &str) -> Build {
        let known = |s: &str| Some(s.trim().to_string()).filter(|s| !s.is_empty() && s != "unknown");
        match header.split_once('+') {
            Some((version, commit)) => Build { version: known(version), commit: known(commit) },
            None => Build { version: known(header), commit: None },
        }
    }
}

/// Whether a coordinator of this build leases to a worker speaking `worker` (None: a worker
/// from before versions, which sends no header: protocol 1).
pub fn accepts_worker_protocol(worker: Option<u32>) -> bool {
    (OLDEST_WORKER_PROTOCOL..=PROTOCOL_VERSION).contains(&worker.unwrap_or(1))
}

/// The oldest worker protocol that runs `spec` as written: 3 for an adaptive curriculum, else
/// [`OLDEST_WORKER_PROTOCOL`].
pub fn spec_protocol(spec: &TrialSpec) -> u32 {
    if spec.curriculum.is_adaptive() {
        3
    } else {
        OLDEST_WORKER_PROTOCOL
    }
}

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

/// The part of a claim's answer every build can read, whatever its spec holds: enough to hand
/// an unreadable lease back ([`LeaseEnding::Refuse`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LeaseHead {
    pub lease: LeaseInfo,
    pub trial: LeasedTrial,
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
    /// Episodes after which the coordinator needs this trial's checkpoint (other trials fork
    /// from it there): the worker takes one and uploads it whatever its interval. A worker that
    /// ignores this loses nothing; the branches then run from their first episode.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub checkpoint_at: Vec<u32>,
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

/// A checkpoint's bytes: the 8-byte little-endian length of `header` (JSON), `header`, then the
/// learner's `state` — the layout [`checkpoint_episodes_done`] reads.
pub fn lay_out_checkpoint(header: &[u8], state: &[u8]) -> Vec<u8> {
    [&(header.len() as u64).to_le_bytes()[..], header, state].concat()
}

/// The largest checkpoint header [`checkpoint_episodes_done`] reads (a worker's is < 1 kB).
pub const MAX_CHECKPOINT_HEADER_BYTES: u64 = 1 << 20;

/// The episodes a checkpoint says it was taken after. A checkpoint is laid out as the worker
/// writes it (`worker::trial::Checkpoint`): an 8-byte little-endian length, a JSON header of
/// that length with `episodes_done` among its fields, then the learner's state. The coordinator
/// reads only this, to refuse a checkpoint uploaded under another episode than its own (a
/// worker resuming from it would skip or repeat episodes). None when `bytes` is not so laid out.
pub fn checkpoint_episodes_done(bytes: &[u8]) -> Option<u32> {
    #[derive(Deserialize)]
    struct Peek {
        episodes_done: u32,
    }
    let len = u64::from_le_bytes(bytes.get(..8)?.try_into().ok()?);
    if len > MAX_CHECKPOINT_HEADER_BYTES {
        return None;
    }
    let header = bytes.get(8..8 + len as usize)?;
    serde_json::from_slice::<Peek>(header).ok().map(|p| p.episodes_done)
}

/// The trial's latest checkpoint, to resume from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckpointInfo {
    pub episode: u32,
    pub bytes: i64,
    pub url: String,
    /// Set when the checkpoint is another trial's, taken at the boundary where this trial forks
    /// from it: that trial's id and curriculum (the checkpoint's header names it, not this
    /// trial's). A worker that ignores this finds the checkpoint foreign and starts over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forked_from: Option<ForkedFrom>,
}

/// The trial a fork's checkpoint was taken by.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForkedFrom {
    pub trial_id: TrialId,
    pub curriculum: String,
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
    /// This worker cannot run the trial (its build cannot read the spec): one more attempt
    /// counted, requeued for other workers, never leased to this worker again.
    Refuse,
}

impl LeaseEnding {
    /// The last segment of the ending's path.
    pub fn as_str(self) -> &'static str {
        match self {
            LeaseEnding::Complete => "complete",
            LeaseEnding::Release => "release",
            LeaseEnding::Fail => "fail",
            LeaseEnding::Refuse => "refuse",
        }
    }
}

impl fmt::Display for LeaseEnding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `POST /api/leases/{id}/fail` and `…/refuse`.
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
    fn this_build_accepts_its_own_protocol_and_not_the_unversioned_one() {
        assert!(accepts_worker_protocol(Some(PROTOCOL_VERSION)));
        assert!(!accepts_worker_protocol(None));
        assert!(!accepts_worker_protocol(Some(PROTOCOL_VERSION + 1)));
    }

    #[test]
    fn a_build_header_names_its_version_and_commit_and_an_old_one_its_version_alone() {
        let some = |s: &str| Some(s.to_string());
        assert_eq!(Build::parse("0.1.0+4f6d3a8d-dirty"), Build { version: some("0.1.0"), commit: some("4f6d3a8d-dirty") });
        assert_eq!(Build::parse("0.1.0"), Build { version: some("0.1.0"), commit: None }, "a worker from before commits were sent");
        assert_eq!(Build::parse("0.1.0+unknown"), Build { version: some("0.1.0"), commit: None }, "built without git");
        assert_eq!(Build::parse(""), Build { version: None, commit: None }, "no header");
    }

    #[test]
    fn a_grant_with_a_spec_this_build_cannot_read_still_yields_its_head() {
        let grant = serde_json::json!({
            "lease": {"id": 7, "token": "t", "ttl_s": 30.0, "expires_at": 1.0},
            "trial": {"id": 3, "sweep_id": 1, "attempt": 1},
            "spec": {"world": {"a_field_from_a_newer_build": 1}},
            "checkpoint": null, "episodes_stored": 0, "something_newer": true
        });
        assert!(serde_json::from_value::<LeaseGrant>(grant.clone()).is_err());
        let head: LeaseHead = serde_json::from_value(grant).unwrap();
        assert_eq!((head.lease.id, head.trial.id), (LeaseId(7), TrialId(3)));
    }

    #[test]
    fn trial_state_reads_the_same_in_json_as_in_its_text() {
        for state in TrialState::ALL {
            assert_eq!(serde_json::to_value(state).unwrap(), state.as_str());
            assert_eq!(serde_json::from_value::<TrialState>(state.as_str().into()).unwrap(), state);
        }
    }
}
