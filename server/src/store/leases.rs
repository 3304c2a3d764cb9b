//! Leases: a worker's slot claims the next queued trial, keeps it by heartbeats and ends it
//! (complete, release, fail, refuse); a lease not renewed expires and its trial is requeued
//! with one more attempt, or failed after the maximum. A trial a worker refused (its build
//! cannot read the spec) is never leased to that worker again.

use std::fmt;

use experiment::protocol::{CheckpointInfo, ForkedFrom, LeaseEnd, LeaseGrant, LeaseInfo, LeasedTrial};
use experiment::TrialSpec;
use sqlx::SqliteConnection;

use super::ingest::stored_prefix;
use super::sweeps::FORK_WAITING;
use super::tokens::{new_token, same_token};
use super::{Store, StoreError, StoreResult, WriteTx};
use crate::model::{LeaseId, LeaseState, SweepId, SweepState, TrialChange, TrialId, TrialState};

/// A lease call's answer, and the sweep it touched (for the events, not sent to the worker).
#[derive(Debug, Clone)]
pub struct LeaseEnded {
    pub sweep_id: SweepId,
    pub reply: LeaseEnd,
}

/// Why a worker's call about a lease was refused: the lease is not current.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotCurrent {
    /// It ended: released, completed, failed, cancelled, or expired and requeued.
    Ended(LeaseState),
    /// Still active in the table but past its expiry (the next claim requeues its trial).
    Expired,
    /// The trial has been leased again since.
    Superseded,
    /// The token is not the lease's.
    WrongToken,
}

impl NotCurrent {
    /// As the refusal's `lease_state` says it (api.yaml): the lease's state when it ended.
    pub fn as_str(self) -> &'static str {
        match self {
            NotCurrent::Ended(state) => state.as_str(),
            NotCurrent::Expired => LeaseState::Expired.as_str(),
            NotCurrent::Superseded => "superseded",
            NotCurrent::WrongToken => "wrong_token",
        }
    }
}

impl fmt::Display for NotCurrent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The current lease, as checked at the start of every worker call.
pub(super) struct CurrentLease {
    pub id: LeaseId,
    pub trial_id: TrialId,
    pub sweep_id: SweepId,
    pub episodes: i64,
    pub point_every: i64,
    pub cell: i64,
    /// Unix seconds.
    pub expires_at: f64,
    /// The claiming worker's `X-Waddington-Build` ('' when it sent none).
    pub build: String,
}

#[derive(sqlx::FromRow)]
struct LeaseRecord {
    trial_id: TrialId,
    token: String,
    state: LeaseState,
    expires_at: f64,
    sweep_id: SweepId,
    episodes: i64,
    /// The trial's current lease.
    trial_lease: Option<LeaseId>,
    point_every: i64,
    cell: i64,
    build: Option<String>,
}

/// How a worker ends a lease other than by completing it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ending {
    Release,
    Fail,
    Refuse,
}

/// A heartbeat writes only when less than this share of the TTL is left on the lease.
const RENEWED_RECENTLY: f64 = 2.0 / 3.0;

/// An expired lease's reason, as its row and the trial's failure record it.
const EXPIRED_REASON: &str = "lease expired without heartbeat";

#[derive(sqlx::FromRow)]
struct QueuedTrial {
    id: TrialId,
    sweep_id: SweepId,
    attempts: i64,
    spec: String,
}

#[derive(sqlx::FromRow)]
struct HeldCheckpoint {
    episode: u32,
    bytes: i64,
    /// Set when the checkpoint is a fork's copy of its parent's.
    from_trial: Option<TrialId>,
    from_curriculum: Option<String>,
}

#[derive(sqlx::FromRow)]
struct ExpiredLease {
    id: LeaseId,
    trial_id: TrialId,
    worker: String,
}

#[derive(sqlx::FromRow)]
struct AttemptEnd {
    sweep_id: SweepId,
    state: TrialState,
    attempts: i64,
}

impl Store {
    /// [`Store::claim_as`] for a worker of this build's protocol that names no build.
    pub async fn claim(&self, worker: &str, slot: u32, now: f64) -> StoreResult<(Option<LeaseGrant>, Vec<TrialChange>)> {
        self.claim_as(worker, slot, experiment::protocol::PROTOCOL_VERSION, None, now).await
    }

    /// Claims the next queued trial for `worker`'s `slot` (skipping trials this worker refused
    /// and those that need a newer lease protocol than the worker's `protocol`), or None when
    /// nothing is queued; the lease keeps the worker's `build` (its `X-Waddington-Build`), which
    /// the rows it stores are recorded under. Leases that expired meanwhile are requeued first;
    /// their changes come back too.
    pub async fn claim_as(
        &self,
        worker: &str,
        slot: u32,
        protocol: u32,
        build: Option<&str>,
        now: f64,
    ) -> StoreResult<(Option<LeaseGrant>, Vec<TrialChange>)> {
        let mut tx = self.begin_immediate().await?;
        let changes = self.expire_stale_in(&mut tx, now).await?;
        let next: Option<QueuedTrial> = sqlx::query_as(
            "SELECT id, sweep_id, attempts, spec FROM trials t WHERE state = ?
               AND (fork_state IS NULL OR fork_state <> ?)
               AND NOT EXISTS (SELECT 1 FROM leases l WHERE l.refused = 1 AND l.worker = ? AND l.trial_id = t.id)
               AND needs_protocol <= ?
             ORDER BY sweep_id, idx LIMIT 1",
        )
        .bind(TrialState::Queued)
        .bind(FORK_WAITING)
        .bind(worker)
        .bind(protocol as i64)
        .fetch_optional(&mut *tx)
        .await?;
        let Some(t) = next else {
            tx.commit().await?;
            return Ok((None, changes));
        };
        let token = new_token();
        let expires_at = now + self.policy.ttl_s;
        let lease_id: LeaseId = sqlx::query_scalar(
            "INSERT INTO leases (trial_id, token, worker, slot, state, created_at, expires_at, build) VALUES (?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(t.id)
        .bind(&token)
        .bind(worker)
        .bind(slot as i64)
        .bind(LeaseState::Active)
        .bind(now)
        .bind(expires_at)
        .bind(build)
        .fetch_one(&mut *tx)
        .await?;
        sqlx::query("UPDATE trials SET state = ?, lease_id = ?, worker = ?, slot = ?, updated_at = ? WHERE id = ?")
            .bind(TrialState::Running)
            .bind(lease_id)
            .bind(worker)
            .bind(slot as i64)
            .bind(now)
            .bind(t.id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("UPDATE sweeps SET state = ? WHERE id = ? AND state = ?")
            .bind(SweepState::Running)
            .bind(t.sweep_id)
            .bind(SweepState::Queued)
            .execute(&mut *tx)
            .await?;
        // A checkpoint past the contiguous run of stored episodes would make the worker skip
        // the missing ones, and its completion be refused: it is dropped, never offered.
        let episodes_stored = stored_prefix(&mut tx, t.id).await?;
        sqlx::query("DELETE FROM checkpoints WHERE trial_id = ? AND episode > ?").bind(t.id).bind(episodes_stored).execute(&mut *tx).await?;
        let held: Option<HeldCheckpoint> = sqlx::query_as(
            "SELECT c.episode, length(c.bytes) AS bytes, c.from_trial, coalesce(c.from_curriculum, p.curriculum) AS from_curriculum
             FROM checkpoints c LEFT JOIN trials p ON p.id = c.from_trial WHERE c.trial_id = ?",
        )
        .bind(t.id)
        .fetch_optional(&mut *tx)
        .await?;
        // Branches waiting for this trial's checkpoint at their boundary.
        let checkpoint_at: Vec<i64> =
            sqlx::query_scalar("SELECT DISTINCT fork_episode FROM trials WHERE fork_parent = ? AND fork_state = ? ORDER BY fork_episode")
                .bind(t.id)
                .bind(FORK_WAITING)
                .fetch_all(&mut *tx)
                .await?;
        tx.commit().await?;
        let checkpoint = held.map(|h| CheckpointInfo {
            episode: h.episode,
            bytes: h.bytes,
            url: format!("/api/leases/{lease_id}/checkpoint"),
            forked_from: h.from_trial.zip(h.from_curriculum).map(|(trial_id, curriculum)| ForkedFrom { trial_id, curriculum }),
        });
        let spec: TrialSpec = serde_json::from_str(&t.spec).map_err(|e| StoreError::Corrupt(format!("stored spec: {e}")))?;
        let grant = LeaseGrant {
            lease: LeaseInfo { id: lease_id, token, ttl_s: self.policy.ttl_s, expires_at },
            trial: LeasedTrial { id: t.id, sweep_id: t.sweep_id, attempt: t.attempts + 1 },
            spec,
            checkpoint,
            episodes_stored: episodes_stored as u32,
            checkpoint_at: checkpoint_at.into_iter().map(|e| e as u32).collect(),
        };
        Ok((Some(grant), changes))
    }

    /// Checks that `lease_id` is current and `token` is its token (inside a write transaction,
    /// or on a read connection).
    pub(super) async fn current_lease(&self, conn: &mut SqliteConnection, lease_id: LeaseId, token: &str, now: f64) -> StoreResult<CurrentLease> {
        let row: Option<LeaseRecord> = sqlx::query_as(
            "SELECT l.trial_id, l.token, l.state, l.expires_at, l.build, t.sweep_id, t.episodes, t.lease_id AS trial_lease, s.point_every, t.cell
             FROM leases l JOIN trials t ON t.id = l.trial_id JOIN sweeps s ON s.id = t.sweep_id WHERE l.id = ?",
        )
        .bind(lease_id)
        .fetch_optional(&mut *conn)
        .await?;
        let Some(l) = row else {
            return Err(StoreError::NotFound(format!("lease {lease_id}")));
        };
        let not_current = |state| Err(StoreError::LeaseNotCurrent { lease_id: lease_id.0, state });
        if !same_token(&l.token, token) {
            return not_current(NotCurrent::WrongToken);
        }
        if l.state != LeaseState::Active {
            return not_current(NotCurrent::Ended(l.state));
        }
        if l.expires_at < now {
            return not_current(NotCurrent::Expired);
        }
        if l.trial_lease != Some(lease_id) {
            return not_current(NotCurrent::Superseded);
        }
        Ok(CurrentLease {
            id: lease_id,
            trial_id: l.trial_id,
            sweep_id: l.sweep_id,
            episodes: l.episodes,
            point_every: l.point_every,
            cell: l.cell,
            expires_at: l.expires_at,
            build: l.build.unwrap_or_default(),
        })
    }

    /// Gives the lease a full TTL from `now`; returns its new expiry.
    pub(super) async fn renew(&self, tx: &mut WriteTx, lease: &CurrentLease, now: f64) -> StoreResult<f64> {
        let expires_at = now + self.policy.ttl_s;
        sqlx::query("UPDATE leases SET expires_at = ? WHERE id = ?").bind(expires_at).bind(lease.id).execute(&mut **tx).await?;
        Ok(expires_at)
    }

    /// Whether the lease is current and `token` is its, from a read (before an upload's body
    /// is read).
    pub async fn check_lease(&self, lease_id: LeaseId, token: &str, now: f64) -> StoreResult<()> {
        let mut conn = self.lease_reads.acquire().await?;
        self.current_lease(&mut conn, lease_id, token, now).await.map(|_| ())
    }

    /// The worker name lease `lease_id` was claimed under, if there is such a lease.
    pub async fn lease_worker(&self, lease_id: LeaseId) -> StoreResult<Option<String>> {
        let mut conn = self.lease_reads.acquire().await?;
        Ok(sqlx::query_scalar("SELECT worker FROM leases WHERE id = ?").bind(lease_id).fetch_optional(&mut *conn).await?)
    }

    /// Renews the lease unless it has more than [`RENEWED_RECENTLY`] of its TTL left (a batch
    /// every second need not write the lease row every second); returns its expiry.
    pub(super) async fn renew_if_due(&self, tx: &mut WriteTx, lease: &CurrentLease, now: f64) -> StoreResult<f64> {
        if lease.expires_at - now >= self.policy.ttl_s * RENEWED_RECENTLY {
            return Ok(lease.expires_at);
        }
        self.renew(tx, lease, now).await
    }

    /// Renews the lease; returns its new expiry. A lease that a batch or checkpoint renewed in
    /// the last third of the TTL is answered from a read, without a write transaction: with
    /// batches flowing, heartbeats cost the writer nothing (`bench fleet`).
    pub async fn heartbeat(&self, lease_id: LeaseId, token: &str, now: f64) -> StoreResult<f64> {
        {
            let mut conn = self.lease_reads.acquire().await?;
            let lease = self.current_lease(&mut conn, lease_id, token, now).await?;
            if lease.expires_at - now >= self.policy.ttl_s * RENEWED_RECENTLY {
                return Ok(lease.expires_at);
            }
        }
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let expires_at = self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(expires_at)
    }

    /// The trial is finished. Refused while some episode is missing, and then the attempt
    /// ends (counted; the trial is requeued, or failed after the maximum).
    pub async fn complete(&self, lease_id: LeaseId, token: &str, now: f64) -> StoreResult<LeaseEnded> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let stored: i64 = sqlx::query_scalar("SELECT episodes_done FROM trials WHERE id = ?").bind(lease.trial_id).fetch_one(&mut *tx).await?;
        if stored < lease.episodes {
            // The worker believes it finished, yet rows are missing: this attempt is over and
            // counts, so a worker that keeps doing this cannot lease the trial forever.
            let reason = format!("completion refused with {stored} of {} episodes stored", lease.episodes);
            sqlx::query("UPDATE leases SET state = ?, ended_at = ?, end_reason = ? WHERE id = ?")
                .bind(LeaseState::Failed)
                .bind(now)
                .bind(&reason)
                .bind(lease.id)
                .execute(&mut *tx)
                .await?;
            let change = self
                .end_attempt(&mut tx, lease.id, lease.trial_id, true, &reason, now)
                .await?
                .ok_or_else(|| StoreError::Corrupt("lease and trial disagree".into()))?;
            tx.commit().await?;
            return Err(StoreError::IncompleteTrial { stored, total: lease.episodes, change });
        }
        sqlx::query("UPDATE leases SET state = ?, ended_at = ? WHERE id = ?")
            .bind(LeaseState::Completed)
            .bind(now)
            .bind(lease.id)
            .execute(&mut *tx)
            .await?;
        let attempts: i64 = sqlx::query_scalar("UPDATE trials SET state = ?, lease_id = NULL, updated_at = ? WHERE id = ? RETURNING attempts")
            .bind(TrialState::Done)
            .bind(now)
            .bind(lease.trial_id)
            .fetch_one(&mut *tx)
            .await?;
        // A branch still waiting missed the boundary's checkpoint (an older worker): it runs whole.
        self.fork_fallback(&mut tx, lease.trial_id, None).await?;
        self.finish_sweep_if_done(&mut tx, lease.sweep_id, now).await?;
        tx.commit().await?;
        Ok(LeaseEnded { sweep_id: lease.sweep_id, reply: LeaseEnd { trial_id: lease.trial_id, trial_state: TrialState::Done, attempts } })
    }

    /// The worker gives the trial back (shutting down): requeued, no attempt counted.
    pub async fn release(&self, lease_id: LeaseId, token: &str, now: f64) -> StoreResult<LeaseEnded> {
        self.end_lease(lease_id, token, Ending::Release, "", now).await
    }

    /// The trial failed on the worker: one more attempt; failed after the maximum.
    pub async fn fail(&self, lease_id: LeaseId, token: &str, reason: &str, now: f64) -> StoreResult<LeaseEnded> {
        let reason = if reason.is_empty() { "the worker reported a failure" } else { reason };
        self.end_lease(lease_id, token, Ending::Fail, reason, now).await
    }

    /// The worker cannot run the trial (its build cannot read the spec): one more attempt,
    /// requeued for other workers and never leased to this one again; failed after the maximum.
    pub async fn refuse(&self, lease_id: LeaseId, token: &str, reason: &str, now: f64) -> StoreResult<LeaseEnded> {
        let reason = format!("refused: {}", if reason.is_empty() { "the worker cannot run this trial" } else { reason });
        self.end_lease(lease_id, token, Ending::Refuse, &reason, now).await
    }

    /// Ends a current lease (a failure or refusal counts an attempt, a release does not).
    async fn end_lease(&self, lease_id: LeaseId, token: &str, ending: Ending, reason: &str, now: f64) -> StoreResult<LeaseEnded> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let (state, refused) = match ending {
            Ending::Release => (LeaseState::Released, false),
            Ending::Fail => (LeaseState::Failed, false),
            Ending::Refuse => (LeaseState::Failed, true),
        };
        sqlx::query("UPDATE leases SET state = ?, ended_at = ?, end_reason = NULLIF(?, ''), refused = ? WHERE id = ?")
            .bind(state)
            .bind(now)
            .bind(reason)
            .bind(refused)
            .bind(lease.id)
            .execute(&mut *tx)
            .await?;
        let counts = ending != Ending::Release;
        let change = self
            .end_attempt(&mut tx, lease.id, lease.trial_id, counts, reason, now)
            .await?
            .ok_or_else(|| StoreError::Corrupt("lease and trial disagree".into()))?;
        tx.commit().await?;
        Ok(LeaseEnded {
            sweep_id: change.sweep_id,
            reply: LeaseEnd { trial_id: change.trial_id, trial_state: change.state, attempts: change.attempts },
        })
    }

    /// Puts the trials of leases that expired before `now` back in the queue with one more
    /// attempt, or fails them after `max_attempts`.
    pub async fn expire_stale(&self, now: f64) -> StoreResult<Vec<TrialChange>> {
        let mut tx = self.begin_immediate().await?;
        let changes = self.expire_stale_in(&mut tx, now).await?;
        tx.commit().await?;
        Ok(changes)
    }

    async fn expire_stale_in(&self, tx: &mut WriteTx, now: f64) -> StoreResult<Vec<TrialChange>> {
        let expired: Vec<ExpiredLease> = sqlx::query_as(
            "UPDATE leases SET state = ?, ended_at = ?, end_reason = ? WHERE state = ? AND expires_at < ? RETURNING id, trial_id, worker",
        )
        .bind(LeaseState::Expired)
        .bind(now)
        .bind(EXPIRED_REASON)
        .bind(LeaseState::Active)
        .bind(now)
        .fetch_all(&mut **tx)
        .await?;
        let mut changes = Vec::new();
        for lease in expired {
            let reason = format!("{EXPIRED_REASON} (worker {})", lease.worker);
            if let Some(c) = self.end_attempt(tx, lease.id, lease.trial_id, true, &reason, now).await? {
                changes.push(c);
            }
        }
        Ok(changes)
    }

    /// Ends the trial's current attempt on `lease_id`: requeued (one more attempt if
    /// `counts`), or failed once attempts reach the maximum, with every ended lease's reason.
    async fn end_attempt(
        &self,
        tx: &mut WriteTx,
        lease_id: LeaseId,
        trial_id: TrialId,
        counts: bool,
        reason: &str,
        now: f64,
    ) -> StoreResult<Option<TrialChange>> {
        // Every attempt's reason, oldest first, as "worker: reason" (the one ending now included).
        let reasons: Option<String> = sqlx::query_scalar(
            "SELECT group_concat(worker || ': ' || end_reason, '; ') FROM
               (SELECT worker, end_reason FROM leases WHERE trial_id = ? AND end_reason IS NOT NULL ORDER BY id)",
        )
        .bind(trial_id)
        .fetch_one(&mut **tx)
        .await?;
        let reason = match reasons {
            Some(all) if !all.is_empty() => all.chars().take(4000).collect::<String>(),
            _ => reason.to_string(),
        };
        let row: Option<AttemptEnd> = sqlx::query_as(
            "UPDATE trials SET
                 attempts = attempts + ?1,
                 state = CASE WHEN attempts + ?1 >= ?2 THEN ?7 ELSE ?8 END,
                 fail_reason = CASE WHEN attempts + ?1 >= ?2 THEN 'failed after ' || (attempts + ?1) || ' attempts: ' || ?3 ELSE fail_reason END,
                 lease_id = NULL, worker = NULL, slot = NULL, updated_at = ?4
             WHERE id = ?5 AND lease_id = ?6
             RETURNING sweep_id, state, attempts",
        )
        .bind(counts as i64)
        .bind(self.policy.max_attempts)
        .bind(&reason)
        .bind(now)
        .bind(trial_id)
        .bind(lease_id)
        .bind(TrialState::Failed)
        .bind(TrialState::Queued)
        .fetch_optional(&mut **tx)
        .await?;
        let Some(end) = row else { return Ok(None) };
        if end.state == TrialState::Failed {
            self.fork_fallback(tx, trial_id, None).await?;
            self.finish_sweep_if_done(tx, end.sweep_id, now).await?;
        }
        Ok(Some(TrialChange { sweep_id: end.sweep_id, trial_id, state: end.state, attempts: end.attempts }))
    }
}
