//! Replays: each checkpoint's evaluation episode of a trial (as JSON text, validated on the
//! way in), and the final policy stored with the trial's last replay.

use experiment::replay::{CheckedFrames, Replay, ReplayListing};
use experiment::sweep::FieldError;

use super::{Store, StoreError, StoreResult};
use crate::model::{LeaseId, TrialId};

#[derive(sqlx::FromRow)]
struct ListingRow {
    episode: i64,
    lift_success_pct: f64,
    rotations: f64,
    mean_lift_mm: f64,
    frames: i64,
    has_policy: bool,
}

/// The factors of a trial, as its columns hold them (what a policy's `trial_spec` must match).
#[derive(sqlx::FromRow)]
struct TrialNames {
    curriculum: String,
    tactile: String,
    object: String,
    seed: i64,
    variant: String,
    lr_schedule: String,
}

#[derive(sqlx::FromRow)]
struct PolicyRow {
    episode: i64,
    policy: Vec<u8>,
}

impl Store {
    /// Stores (or replaces with the same, since replays are deterministic) the lease's trial's
    /// replay of `replay.episode`; `json` is the replay as received. A policy already stored
    /// with it is kept.
    pub async fn put_replay(&self, lease_id: LeaseId, token: &str, replay: &Replay<CheckedFrames>, json: &str, now: f64) -> StoreResult<()> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let steps_per_episode: Option<i64> = sqlx::query_scalar("SELECT json_extract(spec, '$.steps_per_episode') FROM trials WHERE id = ?")
            .bind(lease.trial_id)
            .fetch_one(&mut *tx)
            .await?;
        let mut errors = replay.validate(lease.episodes as u32);
        // A replay records one of the trial's episodes: no more steps than they have.
        if let Some(limit) = steps_per_episode.filter(|&n| replay.steps as i64 > n) {
            errors.push(FieldError { field: "steps".into(), message: format!("the trial's episodes have {limit} steps, got {}", replay.steps) });
        }
        if !errors.is_empty() {
            return Err(StoreError::Invalid(errors));
        }
        sqlx::query(
            "INSERT INTO replays (trial_id, episode, lift_success_pct, rotations, mean_lift_mm, frames, replay, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?)
             ON CONFLICT (trial_id, episode) DO UPDATE SET lift_success_pct = excluded.lift_success_pct,
                 rotations = excluded.rotations, mean_lift_mm = excluded.mean_lift_mm, frames = excluded.frames,
                 replay = excluded.replay",
        )
        .bind(lease.trial_id)
        .bind(replay.episode as i64)
        .bind(replay.lift_success_pct)
        .bind(replay.rotations)
        .bind(replay.mean_lift_mm)
        .bind(replay.frames.0 as i64)
        .bind(json)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        self.fork_replay(&mut tx, lease.trial_id, replay.episode, now).await?;
        self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(())
    }

    /// Stores the policy that played the replay of `episode` (which must be stored already).
    /// Stores the final policy with the trial's last replay. `named` is the trial the file's
    /// metadata names (from [`check_policy_file`]); it must be the lease's.
    pub async fn put_policy(
        &self,
        lease_id: LeaseId,
        token: &str,
        episode: u32,
        policy: &[u8],
        named: Option<&PolicyTrial>,
        now: f64,
    ) -> StoreResult<()> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        if episode as i64 != lease.episodes {
            return Err(StoreError::field(
                "episode",
                format!("a policy goes with the trial's last replay, episode {}; got {episode}", lease.episodes),
            ));
        }
        if let Some(named) = named {
            let t: TrialNames = sqlx::query_as("SELECT curriculum, tactile, object, seed, variant, lr_schedule FROM trials WHERE id = ?")
                .bind(lease.trial_id)
                .fetch_one(&mut *tx)
                .await?;
            let ours = PolicyTrial {
                curriculum: Some(t.curriculum),
                tactile: Some(t.tactile),
                object: Some(t.object),
                seed: u64::try_from(t.seed).ok(),
                variant: Some(t.variant).filter(|v| !v.is_empty()),
                lr_schedule: Some(t.lr_schedule),
            };
            if *named != ours {
                return Err(StoreError::field(
                    "body",
                    format!("the policy's trial_spec is another trial's ({}), not this lease's ({})", named.describe(), ours.describe()),
                ));
            }
        }
        let r = sqlx::query("UPDATE replays SET policy = ? WHERE trial_id = ? AND episode = ?")
            .bind(policy)
            .bind(lease.trial_id)
            .bind(episode as i64)
            .execute(&mut *tx)
            .await?;
        if r.rows_affected() == 0 {
            return Err(StoreError::NotFound(format!("replay of episode {episode} of trial {} (upload the replay first)", lease.trial_id)));
        }
        self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(())
    }

    /// The trial's replays, by episode (404 when the trial does not exist).
    pub async fn replays_of(&self, trial: TrialId) -> StoreResult<Vec<ReplayListing>> {
        self.trial_exists(trial).await?;
        let rows: Vec<ListingRow> = sqlx::query_as(
            "SELECT episode, lift_success_pct, rotations, mean_lift_mm, frames, policy IS NOT NULL AS has_policy
             FROM replays WHERE trial_id = ? ORDER BY episode",
        )
        .bind(trial)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(|r| ReplayListing {
                episode: r.episode as u32,
                lift_success_pct: r.lift_success_pct,
                rotations: r.rotations,
                mean_lift_mm: r.mean_lift_mm,
                frames: r.frames as u32,
                has_policy: r.has_policy,
            })
            .collect())
    }

    /// One replay, as the JSON text the worker sent.
    pub async fn replay(&self, trial: TrialId, episode: u32) -> StoreResult<String> {
        self.trial_exists(trial).await?;
        let json: Option<String> = sqlx::query_scalar("SELECT replay FROM replays WHERE trial_id = ? AND episode = ?")
            .bind(trial)
            .bind(episode as i64)
            .fetch_optional(&self.pool)
            .await?;
        json.ok_or_else(|| StoreError::NotFound(format!("replay of episode {episode} of trial {trial}")))
    }

    /// The trial's final policy: (episode, safetensors bytes) of its latest replay with one.
    pub async fn final_policy(&self, trial: TrialId) -> StoreResult<(u32, Vec<u8>)> {
        self.trial_exists(trial).await?;
        let row: Option<PolicyRow> =
            sqlx::query_as("SELECT episode, policy FROM replays WHERE trial_id = ? AND policy IS NOT NULL ORDER BY episode DESC LIMIT 1")
                .bind(trial)
                .fetch_optional(&self.pool)
                .await?;
        row.map(|r| (r.episode as u32, r.policy))
            .ok_or_else(|| StoreError::NotFound(format!("final policy of trial {trial} (the trial has not finished)")))
    }

    async fn trial_exists(&self, trial: TrialId) -> StoreResult<()> {
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM trials WHERE id = ?").bind(trial).fetch_optional(&self.pool).await?;
        exists.map(|_| ()).ok_or_else(|| StoreError::NotFound(format!("trial {trial}")))
    }
}

/// What a policy file's `trial_spec` metadata says of its trial: enough to tell one trial
/// of a sweep from another.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyTrial {
    curriculum: Option<String>,
    tactile: Option<String>,
    object: Option<String>,
    seed: Option<u64>,
    variant: Option<String>,
    lr_schedule: Option<String>,
}

impl PolicyTrial {
    fn of(spec: &serde_json::Value) -> Self {
        let text = |v: &serde_json::Value| v.as_str().map(str::to_string);
        PolicyTrial {
            curriculum: text(&spec["curriculum"]["id"]),
            tactile: text(&spec["tactile"]),
            object: text(&spec["object"]["id"]),
            seed: spec["seed"].as_u64(),
            variant: text(&spec["variant"]).filter(|v| !v.is_empty()),
            lr_schedule: text(&spec["lr_schedule"]),
        }
    }

    fn describe(&self) -> String {
        let s = |v: &Option<String>| v.clone().unwrap_or_else(|| "?".into());
        format!(
            "{} {} {} seed {} {}{}",
            s(&self.curriculum),
            s(&self.tactile),
            s(&self.object),
            self.seed.map_or("?".into(), |n| n.to_string()),
            s(&self.lr_schedule),
            self.variant.as_ref().map_or(String::new(), |v| format!(" variant {v}"))
        )
    }
}

/// The largest safetensors header a policy may have: a policy's names its few tensors and its
/// trial (a few kB); a larger one is not a policy, and is refused before it is parsed.
const MAX_POLICY_HEADER_BYTES: u64 = 1 << 20;

/// The coordinator does not link the learner, so it checks only the container: a safetensors
/// file (an 8-byte little-endian header length, a JSON object header of at most
/// [`MAX_POLICY_HEADER_BYTES`], tensors whose offsets lie inside the data). Returns the trial
/// its `trial_spec` metadata names, when it has one. Run outside any transaction.
pub fn check_policy_file(bytes: &[u8]) -> StoreResult<Option<PolicyTrial>> {
    let bad = |m: &str| Err(StoreError::field("body", format!("not a safetensors policy: {m}")));
    let Some(len) = bytes.get(..8).map(|b| u64::from_le_bytes(b.try_into().unwrap())) else {
        return bad("shorter than its header length");
    };
    if len > MAX_POLICY_HEADER_BYTES {
        return bad(&format!("a header of {len} bytes; a policy's is at most {MAX_POLICY_HEADER_BYTES}"));
    }
    let Some(end) = usize::try_from(len).ok().and_then(|l| l.checked_add(8)).filter(|&e| e <= bytes.len()) else {
        return bad("header longer than the file");
    };
    let Ok(serde_json::Value::Object(header)) = serde_json::from_slice(&bytes[8..end]) else {
        return bad("header is not a JSON object");
    };
    let data = (bytes.len() - end) as u64;
    let mut tensors = 0;
    for (name, t) in header.iter().filter(|(k, _)| *k != "__metadata__") {
        let offsets = t.get("data_offsets").and_then(|o| o.as_array()).map(|o| o.iter().filter_map(|v| v.as_u64()).collect::<Vec<_>>());
        match offsets.as_deref() {
            Some([a, b]) if a <= b && *b <= data => tensors += 1,
            _ => return bad(&format!("tensor {name:?} has no data_offsets inside the data")),
        }
    }
    if tensors == 0 {
        return bad("no tensors");
    }
    match header.get("__metadata__").and_then(|m| m.get(POLICY_TRIAL_SPEC_KEY)) {
        None => Ok(None),
        Some(serde_json::Value::String(spec)) => match serde_json::from_str::<serde_json::Value>(spec) {
            Ok(v) if v.is_object() => Ok(Some(PolicyTrial::of(&v))),
            _ => bad("its trial_spec metadata is not a trial spec's JSON"),
        },
        Some(_) => bad("its trial_spec metadata is not a string"),
    }
}

/// The metadata key the learner writes a policy's trial under: `ppo::policy::TRIAL_SPEC_KEY`
/// (the coordinator does not link the learner; a test holds the two equal).
pub const POLICY_TRIAL_SPEC_KEY: &str = "trial_spec";
