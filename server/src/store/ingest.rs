//! Ingestion: a lease's episode rows, stored exactly once per (trial, episode) with the
//! trial's checkpoint points (the summary's inputs), and its checkpoints.
//!
//! **Group commit.** With `synchronous=FULL` every commit waits for an fsync, so one
//! transaction per worker batch caps ingestion near 40,000 rows/s at batches of 100. Batches
//! are therefore handed to one writer task, which takes every batch waiting when it starts a
//! transaction (up to [`MAX_GROUP`]), stores each inside its own savepoint — a batch that is
//! refused rolls back alone, exactly as if it had had its own transaction — and commits once.
//! Each caller is answered after that commit, so a 2xx still means "on disk". Should the group
//! transaction itself fail (begin, a savepoint or the commit), nothing of it was stored and each
//! batch is retried in a transaction of its own, so every caller gets its own real answer.

use std::collections::HashSet;

use experiment::protocol::{CheckpointIgnored, CheckpointReply, IngestReply};
use experiment::sweep::FieldError;
use experiment::EpisodeMetrics;
use sqlx::{QueryBuilder, Sqlite};
use tokio::sync::{mpsc, oneshot};

use super::trials::episode_columns;
use super::{Store, StoreError, StoreResult, WriteTx};
use crate::model::{LeaseId, SweepId, TrialId};

/// Most episode rows in one ingestion batch.
pub const MAX_BATCH: usize = 10_000;
/// Rows per multi-row INSERT (18 parameters each, well under SQLite's limit).
const INSERT_CHUNK: usize = 100;

/// Most batches committed in one transaction by the group writer.
pub const MAX_GROUP: usize = 64;
/// Batches that may wait for the group writer before callers wait to queue.
pub(super) const QUEUE_DEPTH: usize = 256;

/// One worker batch waiting for the group writer.
pub struct IngestJob {
    pub lease_id: LeaseId,
    pub token: String,
    pub batch: Vec<EpisodeMetrics>,
    pub now: f64,
}

/// The group writer's queue: a job and where to send its answer.
pub(super) type IngestQueue = mpsc::Sender<(IngestJob, oneshot::Sender<StoreResult<Ingested>>)>;
type IngestInbox = mpsc::Receiver<(IngestJob, oneshot::Sender<StoreResult<Ingested>>)>;

/// An ingestion's answer, and where the rows went (for the events, not sent to the worker).
#[derive(Debug, Clone)]
pub struct Ingested {
    pub sweep_id: SweepId,
    pub trial_id: TrialId,
    pub reply: IngestReply,
}

/// The group writer: runs until every [`Store`] handle holding the queue is dropped. `store`
/// is a handle without a queue (it writes directly).
pub(super) async fn group_writer(store: Store, mut inbox: IngestInbox) {
    let mut jobs = Vec::with_capacity(MAX_GROUP);
    while let Some(first) = inbox.recv().await {
        jobs.push(first);
        while jobs.len() < MAX_GROUP {
            match inbox.try_recv() {
                Ok(job) => jobs.push(job),
                Err(_) => break,
            }
        }
        let (group, replies): (Vec<IngestJob>, Vec<_>) = jobs.drain(..).unzip();
        let results = store.ingest_group(&group).await;
        for (reply, result) in replies.into_iter().zip(results) {
            // A caller that went away (its connection closed) needs no answer.
            let _ = reply.send(result);
        }
    }
}

impl Store {
    /// Stores a batch of episode rows, exactly once per (trial, episode), and the trial's
    /// checkpoint points with them. A bad row refuses the whole batch. Answers once the rows
    /// are committed, in a group commit with whatever other batches were waiting.
    pub async fn ingest(&self, lease_id: LeaseId, token: &str, batch: &[EpisodeMetrics], now: f64) -> StoreResult<Ingested> {
        if batch.len() > MAX_BATCH {
            return Err(StoreError::field("episodes", format!("at most {MAX_BATCH} episodes per batch, got {}", batch.len())));
        }
        let job = IngestJob { lease_id, token: token.to_string(), batch: batch.to_vec(), now };
        let Some(queue) = &self.ingests else {
            return self.ingest_alone(&job).await;
        };
        let (reply, answer) = oneshot::channel();
        match queue.send((job, reply)).await {
            Ok(()) => answer.await.map_err(|_| StoreError::Corrupt("the ingestion writer stopped with this batch unanswered".into()))?,
            // The writer is gone (it panicked): store this batch on its own.
            Err(mpsc::error::SendError((job, _))) => self.ingest_alone(&job).await,
        }
    }

    /// Stores `jobs` in one transaction, each inside its own savepoint; one answer per job, in
    /// order. Falls back to a transaction per job when the group transaction fails.
    pub async fn ingest_group(&self, jobs: &[IngestJob]) -> Vec<StoreResult<Ingested>> {
        if jobs.len() > 1 {
            if let Ok(results) = self.try_ingest_group(jobs).await {
                return results;
            }
            tracing::warn!(batches = jobs.len(), "group commit failed; storing each batch on its own");
        }
        let mut results = Vec::with_capacity(jobs.len());
        for job in jobs {
            results.push(self.ingest_alone(job).await);
        }
        results
    }

    /// The group transaction. Err: the transaction failed as a whole and nothing was stored.
    async fn try_ingest_group(&self, jobs: &[IngestJob]) -> StoreResult<Vec<StoreResult<Ingested>>> {
        let mut tx = self.begin_immediate().await?;
        let mut results = Vec::with_capacity(jobs.len());
        for job in jobs {
            sqlx::query("SAVEPOINT batch").execute(&mut *tx).await?;
            let result = self.ingest_in(&mut tx, job).await;
            if result.is_err() {
                sqlx::query("ROLLBACK TO batch").execute(&mut *tx).await?;
            }
            sqlx::query("RELEASE batch").execute(&mut *tx).await?;
            results.push(result);
        }
        tx.commit().await?;
        Ok(results)
    }

    async fn ingest_alone(&self, job: &IngestJob) -> StoreResult<Ingested> {
        let mut tx = self.begin_immediate().await?;
        let ingested = self.ingest_in(&mut tx, job).await?;
        tx.commit().await?;
        Ok(ingested)
    }

    /// One batch's writes inside `tx` (the caller commits).
    async fn ingest_in(&self, tx: &mut WriteTx, job: &IngestJob) -> StoreResult<Ingested> {
        let (batch, now) = (&job.batch[..], job.now);
        let lease = self.current_lease(tx, job.lease_id, &job.token, now).await?;
        validate_batch(batch, lease.episodes as u32)?;

        let (mut inserted, mut first_inserted) = (0u64, None::<i64>);
        let insert_episodes = format!("INSERT INTO episodes (trial_id, {}) ", episode_columns());
        for chunk in batch.chunks(INSERT_CHUNK) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(&insert_episodes);
            q.push_values(chunk, |mut b, m| {
                b.push_bind(lease.trial_id).push_bind(m.episode as i64);
                for v in &m.values()[1..] {
                    // NaN is only ever an unmeasured column (validated below): stored as NULL.
                    b.push_bind(Some(*v).filter(|v| !v.is_nan()));
                }
            });
            q.push(" ON CONFLICT DO NOTHING RETURNING episode");
            let new: Vec<i64> = q.build_query_scalar().fetch_all(&mut **tx).await?;
            inserted += new.len() as u64;
            first_inserted = new.into_iter().chain(first_inserted).min();
        }

        if let Some(first) = first_inserted {
            // The lease's build stored rows of this trial; the first time, from `first` on.
            sqlx::query("INSERT INTO trial_builds (trial_id, build, first_episode) VALUES (?, ?, ?) ON CONFLICT DO NOTHING")
                .bind(lease.trial_id)
                .bind(&lease.build)
                .bind(first)
                .execute(&mut **tx)
                .await?;
        }

        let every = lease.point_every.max(1) as u32;
        let total = lease.episodes as u32;
        let points: Vec<&EpisodeMetrics> = batch.iter().filter(|m| m.episode % every == 0 || m.episode == total).collect();
        for chunk in points.chunks(INSERT_CHUNK) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(
                "INSERT INTO trial_points (sweep_id, trial_id, cell, episode, cumulative_reward, mean_lift_mm, lift_success_pct, rotations, grasp_pct) ",
            );
            q.push_values(chunk, |mut b, m| {
                b.push_bind(lease.sweep_id)
                    .push_bind(lease.trial_id)
                    .push_bind(lease.cell)
                    .push_bind(m.episode as i64)
                    .push_bind(m.cumulative_reward)
                    .push_bind(m.mean_lift_mm)
                    .push_bind(m.lift_success_pct)
                    .push_bind(m.rotations)
                    .push_bind(m.grasp_pct);
            });
            q.push(" ON CONFLICT DO NOTHING");
            q.build().execute(&mut **tx).await?;
        }

        let latest = batch.iter().max_by_key(|m| m.episode).copied().unwrap_or_default();
        let latest_json = serde_json::to_string(&latest).ok();
        // SET expressions all see the row's old values, so each CASE compares with the old last.
        let episodes_stored: i64 = sqlx::query_scalar(
            "UPDATE trials SET
                 episodes_done = episodes_done + ?1,
                 latest = CASE WHEN ?2 > last_episode THEN ?3 ELSE latest END,
                 latest_reward = CASE WHEN ?2 > last_episode THEN ?6 ELSE latest_reward END,
                 latest_lift_mm = CASE WHEN ?2 > last_episode THEN ?7 ELSE latest_lift_mm END,
                 latest_success_pct = CASE WHEN ?2 > last_episode THEN ?8 ELSE latest_success_pct END,
                 latest_rotations = CASE WHEN ?2 > last_episode THEN ?9 ELSE latest_rotations END,
                 last_episode = max(last_episode, ?2),
                 updated_at = ?4
             WHERE id = ?5 RETURNING episodes_done",
        )
        .bind(inserted as i64)
        .bind(latest.episode as i64)
        .bind(latest_json)
        .bind(now)
        .bind(lease.trial_id)
        .bind(latest.cumulative_reward)
        .bind(latest.mean_lift_mm)
        .bind(latest.lift_success_pct)
        .bind(latest.rotations)
        .fetch_one(&mut **tx)
        .await?;
        self.renew_if_due(tx, &lease, now).await?;
        Ok(Ingested {
            sweep_id: lease.sweep_id,
            trial_id: lease.trial_id,
            reply: IngestReply { inserted, duplicates: batch.len() as u64 - inserted, episodes_stored },
        })
    }

    /// Keeps the trial's checkpoint taken after `episode` episodes as its resume point, unless
    /// some episode up to it is not stored (resuming would skip rows; the rows of a worker are
    /// always sent before its checkpoint, so this is a confused worker) or this lease already
    /// stored a later one. A checkpoint of an earlier lease is replaced whatever its episode:
    /// this lease did not resume from it (it was not offered, or the worker found it unusable).
    pub async fn put_checkpoint(&self, lease_id: LeaseId, token: &str, episode: u32, bytes: &[u8], now: f64) -> StoreResult<CheckpointReply> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        if episode == 0 || episode as i64 > lease.episodes {
            return Err(StoreError::field("episode", format!("must be 1 to {}, got {episode}", lease.episodes)));
        }
        if bytes.is_empty() {
            return Err(StoreError::field("body", "the checkpoint is empty"));
        }
        let mut reply = CheckpointReply { episode, bytes: bytes.len() as u64, stored: false, ignored: None };
        let prefix = stored_prefix(&mut tx, lease.trial_id).await?;
        let held: Option<(LeaseId, i64)> =
            sqlx::query_as("SELECT lease_id, episode FROM checkpoints WHERE trial_id = ?").bind(lease.trial_id).fetch_optional(&mut *tx).await?;
        if episode as i64 > prefix {
            reply.ignored = Some(CheckpointIgnored::AheadOfEpisodes);
        } else if held.is_some_and(|(by, at)| by == lease.id && at > episode as i64) {
            reply.ignored = Some(CheckpointIgnored::Older);
        } else {
            sqlx::query(
                "INSERT INTO checkpoints (trial_id, lease_id, episode, bytes, stored_at) VALUES (?, ?, ?, ?, ?)
                 ON CONFLICT (trial_id) DO UPDATE SET lease_id = excluded.lease_id, episode = excluded.episode,
                     bytes = excluded.bytes, stored_at = excluded.stored_at, from_trial = NULL, from_curriculum = NULL",
            )
            .bind(lease.trial_id)
            .bind(lease.id)
            .bind(episode as i64)
            .bind(bytes)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            reply.stored = true;
            self.fork_branches(&mut tx, lease.trial_id, episode, bytes, now).await?;
        }
        self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(reply)
    }

    /// The trial's latest checkpoint: (episode, bytes).
    pub async fn get_checkpoint(&self, lease_id: LeaseId, token: &str, now: f64) -> StoreResult<(i64, Vec<u8>)> {
        let mut tx = self.pool.begin().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let row: Option<(i64, Vec<u8>)> =
            sqlx::query_as("SELECT episode, bytes FROM checkpoints WHERE trial_id = ?").bind(lease.trial_id).fetch_optional(&mut *tx).await?;
        tx.commit().await?;
        row.ok_or_else(|| StoreError::NotFound(format!("checkpoint of trial {}", lease.trial_id)))
    }
}

/// Highest n such that episodes 1..=n of the trial are all stored (without a scan when the
/// stored episodes are exactly 1..=last).
pub(super) async fn stored_prefix(tx: &mut WriteTx, trial_id: TrialId) -> StoreResult<i64> {
    let (done, last): (i64, i64) =
        sqlx::query_as("SELECT episodes_done, last_episode FROM trials WHERE id = ?").bind(trial_id).fetch_one(&mut **tx).await?;
    if done == last {
        return Ok(last);
    }
    let episodes: Vec<i64> =
        sqlx::query_scalar("SELECT episode FROM episodes WHERE trial_id = ? ORDER BY episode").bind(trial_id).fetch_all(&mut **tx).await?;
    let mut n = 0;
    for e in episodes {
        if e != n + 1 {
            break;
        }
        n = e;
    }
    Ok(n)
}

/// Largest magnitude accepted for any metric: far beyond any real episode, and small enough
/// that the summary's sums of squares stay finite.
const MAX_METRIC_ABS: f64 = 1e9;

/// The most minibatch steps an update can take: `ppo.epochs` ≤ 100 times a rollout of at most
/// 1,000,000 steps in minibatches of at least 1 (experiment::PpoConfig::validate).
const MAX_MINIBATCH_STEPS: f64 = 1e8;

/// Every row's episode in 1..=total and unique in the batch, every value finite and of a
/// sane size, percentages in [0, 100], the clip fraction in [0, 1], the minibatch steps in
/// [0, 1e8] (or unmeasured, as the grasp may be), the LR multiplier not
/// negative and the lift part of the reward not positive; field names are JSON paths.
fn validate_batch(batch: &[EpisodeMetrics], total: u32) -> StoreResult<()> {
    let mut errors = Vec::new();
    let mut seen = HashSet::with_capacity(batch.len());
    for (i, m) in batch.iter().enumerate() {
        if m.episode == 0 || m.episode > total {
            errors.push(FieldError { field: format!("episodes[{i}].episode"), message: format!("must be 1 to {total}, got {}", m.episode) });
        } else if !seen.insert(m.episode) {
            errors.push(FieldError { field: format!("episodes[{i}].episode"), message: format!("episode {} appears twice in the batch", m.episode) });
        }
        for (name, v) in EpisodeMetrics::COLUMNS.iter().zip(m.values()).skip(1) {
            if m.unmeasured(name) {
                continue; // not measured by the worker's build: stored as NULL
            }
            let range = match *name {
                "lift_success_pct" | "contact_pct" | "grasp_pct" => Some((0.0, 100.0)),
                "clip_frac" => Some((0.0, 1.0)),
                "minibatch_steps" => Some((0.0, MAX_MINIBATCH_STEPS)),
                "lr_mult" => Some((0.0, MAX_METRIC_ABS)),
                "reward_lift" => Some((-MAX_METRIC_ABS, 0.0)),
                _ => None,
            };
            let (lo, hi) = range.unwrap_or((-MAX_METRIC_ABS, MAX_METRIC_ABS));
            if !v.is_finite() {
                errors.push(FieldError { field: format!("episodes[{i}].{name}"), message: format!("must be finite, got {v}") });
            } else if v < lo || v > hi {
                errors.push(FieldError { field: format!("episodes[{i}].{name}"), message: format!("must be in [{lo}, {hi}], got {v}") });
            }
        }
        if errors.len() >= 20 {
            break;
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(StoreError::Invalid(errors))
    }
}
