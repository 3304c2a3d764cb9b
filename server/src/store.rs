//! Everything the coordinator keeps, in SQLite through sqlx: sweeps, trials, leases, episode
//! rows and the per-trial checkpoint points the summaries are read from.
//!
//! Writes that must be atomic (claims, lease calls, ingestion) run inside `BEGIN IMMEDIATE`,
//! so two coordinators' connections never interleave a read-then-write. Every method takes
//! `now` (unix seconds) so lease expiry is testable without sleeping.

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use experiment::sweep::{FieldError, SweepDef};
use experiment::EpisodeMetrics;
use serde::{Deserialize, Serialize};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{QueryBuilder, Row, Sqlite, SqlitePool, Transaction};

use crate::error::ApiError;

/// Most episode rows in one ingestion batch.
pub const MAX_BATCH: usize = 10_000;
/// Rows per multi-row INSERT (18 parameters each, well under SQLite's limit).
const INSERT_CHUNK: usize = 100;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SweepId(pub i64);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TrialId(pub i64);
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LeaseId(pub i64);

/// Lease policy.
#[derive(Debug, Clone, Copy)]
pub struct LeasePolicy {
    pub ttl_s: f64,
    /// A trial is failed after this many failed attempts (expired or failed leases).
    pub max_attempts: i64,
}

#[derive(Clone)]
pub struct Store {
    pool: SqlitePool,
    pub policy: LeasePolicy,
}

/// Counts of a sweep's trials by state.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrialCounts {
    pub total: i64,
    pub queued: i64,
    pub running: i64,
    pub done: i64,
    pub failed: i64,
    pub cancelled: i64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepStatus {
    pub id: SweepId,
    pub name: String,
    pub state: String,
    pub created_at: f64,
    pub finished_at: Option<f64>,
    pub trials: TrialCounts,
    pub episodes_done: i64,
    pub episodes_total: i64,
    pub episodes_per_trial: i64,
    pub throughput_episodes_per_s: f64,
    pub eta_s: Option<f64>,
    pub workers_connected: i64,
    pub definition: serde_json::Value,
}

/// What a sweep's summary needs to know about it.
#[derive(Debug, Clone)]
pub struct SweepMeta {
    pub id: SweepId,
    pub name: String,
    pub state: String,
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

/// One trial as listed.
#[derive(Debug, Clone, Serialize)]
pub struct TrialRow {
    pub id: TrialId,
    pub sweep_id: SweepId,
    pub idx: i64,
    /// Object × tactile × curriculum × lr schedule combination, numbered in queue order.
    pub cell: i64,
    pub curriculum: String,
    pub tactile: String,
    pub object: String,
    pub seed: i64,
    pub lr_schedule: String,
    pub desired_lift_mm: f64,
    pub state: String,
    pub attempts: i64,
    pub worker: Option<String>,
    pub last_episode: i64,
    pub episodes_stored: i64,
    pub episodes: i64,
    pub latest: Option<EpisodeMetrics>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fail_reason: Option<String>,
    pub checkpoint_episode: Option<i64>,
}

/// A trial's metrics at one checkpoint episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointRow {
    pub trial_id: i64,
    pub episode: u32,
    pub cumulative_reward: f64,
    pub mean_lift_mm: f64,
    pub lift_success_pct: f64,
    pub rotations: f64,
}

/// One trial's factors and its latest episode's summary metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialFinal {
    pub id: i64,
    pub cell: i64,
    pub curriculum: String,
    pub tactile: String,
    pub object: String,
    pub seed: i64,
    pub lr_schedule: String,
    pub desired_lift_mm: f64,
    pub last_episode: u32,
    /// Lift success %, mean lift mm, rotations (signed), cumulative reward at `last_episode`.
    pub latest: Option<[f64; 4]>,
}

/// Sums over one cell's trials at one episode; `sums[i]` is (Σx, Σx²) of
/// [`crate::summary::METRICS`]`[i]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSums {
    pub cell: i64,
    pub episode: u32,
    pub count: u64,
    pub sums: [(f64, f64); 4],
}

/// A granted lease, as the worker receives it.
#[derive(Debug, Clone, Serialize)]
pub struct LeaseGrant {
    pub lease: LeaseInfo,
    pub trial: LeasedTrial,
    pub spec: serde_json::Value,
    pub checkpoint: Option<CheckpointInfo>,
    pub episodes_stored: i64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LeaseInfo {
    pub id: LeaseId,
    pub token: String,
    pub ttl_s: f64,
    pub expires_at: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LeasedTrial {
    pub id: TrialId,
    pub sweep_id: SweepId,
    pub attempt: i64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CheckpointInfo {
    pub episode: i64,
    pub bytes: i64,
    pub url: String,
}

/// The trial's state after a lease ended (complete, release, fail).
#[derive(Debug, Clone, Serialize)]
pub struct LeaseEnd {
    pub trial_id: TrialId,
    #[serde(skip)]
    pub sweep_id: SweepId,
    pub trial_state: String,
    pub attempts: i64,
}

#[derive(Debug, Clone, Serialize)]
pub struct IngestResult {
    pub inserted: u64,
    pub duplicates: u64,
    pub episodes_stored: i64,
    #[serde(skip)]
    pub sweep_id: SweepId,
    #[serde(skip)]
    pub trial_id: TrialId,
}

/// A trial whose state changed outside a worker's call (lease expiry).
#[derive(Debug, Clone)]
pub struct TrialChange {
    pub sweep_id: SweepId,
    pub trial_id: TrialId,
    pub state: String,
    pub attempts: i64,
}

/// id, sweep_id, attempts, spec, checkpoint_episode, checkpoint length, episodes_done, last_episode.
type QueuedTrial = (i64, i64, i64, String, Option<i64>, Option<i64>, i64, i64);
/// trial_id, token, state, expires_at, sweep_id, episodes, the trial's lease_id, point_every, cell.
type LeaseRow = (i64, String, String, f64, i64, i64, Option<i64>, i64, i64);

/// The current lease, as checked at the start of every worker call.
struct CurrentLease {
    id: i64,
    trial_id: i64,
    sweep_id: i64,
    episodes: i64,
    point_every: i64,
    cell: i64,
}

pub fn now_s() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// A lease token: 128 bits from the standard library's per-process random hasher keys, mixed
/// with time and a counter. It guards against stale or confused workers; the bearer token
/// guards against strangers.
fn new_token() -> String {
    use std::collections::hash_map::RandomState;
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut parts = [0u64; 2];
    for (i, p) in parts.iter_mut().enumerate() {
        let mut h = RandomState::new().build_hasher();
        h.write_u64(n);
        h.write_usize(i);
        h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0));
        *p = h.finish();
    }
    format!("{:016x}{:016x}", parts[0], parts[1])
}

impl Store {
    /// Opens (creating if missing) the database at `path` and applies the migrations.
    pub async fn open(path: &Path, policy: LeasePolicy) -> Result<Store, ApiError> {
        let options = SqliteConnectOptions::from_str("sqlite:")
            .map_err(ApiError::Database)?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true)
            // Rows cross from SQLite's thread in batches of this many; the default (50) costs a
            // thread hand-off per 50 rows, which dominates a summary on a busy machine.
            .row_buffer_size(4096);
        let pool = SqlitePoolOptions::new().max_connections(8).connect_with(options).await?;
        sqlx::migrate!("../migrations").run(&pool).await.map_err(|e| ApiError::Internal(format!("migrations: {e}")))?;
        Ok(Store { pool, policy })
    }

    pub fn pool(&self) -> &SqlitePool {
        &self.pool
    }

    async fn begin_immediate(&self) -> Result<Transaction<'static, Sqlite>, ApiError> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    /// At start-up, gives every active lease a full TTL from `now`: while the coordinator was
    /// down no worker could heartbeat, and their leases must not expire (and count a failed
    /// attempt) for that. A worker that really died still expires one TTL later.
    pub async fn extend_active_leases(&self, now: f64) -> Result<u64, ApiError> {
        let r = sqlx::query("UPDATE leases SET expires_at = MAX(expires_at, ?) WHERE state = 'active'")
            .bind(now + self.policy.ttl_s)
            .execute(&self.pool)
            .await?;
        Ok(r.rows_affected())
    }

    pub async fn ping(&self) -> Result<(), ApiError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    // ----- sweeps -----

    /// Stores a validated sweep and its trials; returns its id.
    pub async fn create_sweep(&self, def: &SweepDef, now: f64) -> Result<SweepId, ApiError> {
        let trials = def.expand();
        let point_every = (def.episodes / 40).max(1);
        let definition = serde_json::to_string(def).map_err(|e| ApiError::Internal(e.to_string()))?;
        let switch_after = serde_json::to_string(&def.switch_after_episodes()).unwrap_or_else(|_| "[]".into());
        let mut tx = self.begin_immediate().await?;
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO sweeps (name, definition, episodes_per_trial, trial_count, point_every, switch_after, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(&def.name)
        .bind(&definition)
        .bind(def.episodes as i64)
        .bind(trials.len() as i64)
        .bind(point_every as i64)
        .bind(&switch_after)
        .bind(now)
        .fetch_one(&mut *tx)
        .await?;
        let mut cells: std::collections::HashMap<(String, &str, String, &str), usize> = std::collections::HashMap::new();
        for (idx, spec) in trials.iter().enumerate() {
            let spec_json = serde_json::to_string(spec).map_err(|e| ApiError::Internal(e.to_string()))?;
            let key = (spec.object.id.clone(), spec.tactile.as_str(), spec.curriculum.id.clone(), spec.lr_schedule.as_str());
            let next = cells.len();
            let cell = *cells.entry(key).or_insert(next);
            sqlx::query(
                "INSERT INTO trials (sweep_id, idx, cell, curriculum, tactile, object, seed, lr_schedule, desired_lift_mm, spec, episodes, updated_at)
                 VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            )
            .bind(id)
            .bind(idx as i64)
            .bind(cell as i64)
            .bind(&spec.curriculum.id)
            .bind(spec.tactile.as_str())
            .bind(&spec.object.id)
            .bind(spec.seed as i64)
            .bind(spec.lr_schedule.as_str())
            .bind(spec.object.desired_lift_mm())
            .bind(&spec_json)
            .bind(spec.episodes as i64)
            .bind(now)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(SweepId(id))
    }

    pub async fn sweep_ids(&self) -> Result<Vec<SweepId>, ApiError> {
        let ids: Vec<i64> = sqlx::query_scalar("SELECT id FROM sweeps ORDER BY id DESC").fetch_all(&self.pool).await?;
        Ok(ids.into_iter().map(SweepId).collect())
    }

    pub async fn sweep_meta(&self, id: SweepId) -> Result<SweepMeta, ApiError> {
        let row = sqlx::query("SELECT name, state, episodes_per_trial, point_every, switch_after FROM sweeps WHERE id = ?")
            .bind(id.0)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| ApiError::NotFound(format!("sweep {}", id.0)))?;
        let switch: String = row.get(4);
        Ok(SweepMeta {
            id,
            name: row.get(0),
            state: row.get(1),
            episodes: row.get::<i64, _>(2) as u32,
            point_every: row.get::<i64, _>(3) as u32,
            switch_after: serde_json::from_str(&switch).unwrap_or_default(),
        })
    }

    /// Status without the in-memory throughput (the caller fills it in).
    pub async fn sweep_status(&self, id: SweepId) -> Result<SweepStatus, ApiError> {
        let row = sqlx::query("SELECT name, state, created_at, finished_at, episodes_per_trial, trial_count, definition FROM sweeps WHERE id = ?")
            .bind(id.0)
            .fetch_optional(&self.pool)
            .await?
            .ok_or_else(|| ApiError::NotFound(format!("sweep {}", id.0)))?;
        let per_trial: i64 = row.get(4);
        let trial_count: i64 = row.get(5);
        let definition: String = row.get(6);
        let mut counts = TrialCounts { total: trial_count, ..Default::default() };
        let mut episodes_done = 0;
        let rows = sqlx::query("SELECT state, count(*), sum(episodes_done) FROM trials WHERE sweep_id = ? GROUP BY state")
            .bind(id.0)
            .fetch_all(&self.pool)
            .await?;
        for r in rows {
            let n: i64 = r.get(1);
            episodes_done += r.get::<Option<i64>, _>(2).unwrap_or(0);
            match r.get::<String, _>(0).as_str() {
                "queued" => counts.queued = n,
                "running" => counts.running = n,
                "done" => counts.done = n,
                "failed" => counts.failed = n,
                _ => counts.cancelled = n,
            }
        }
        let workers_connected: i64 = sqlx::query_scalar("SELECT count(DISTINCT worker) FROM trials WHERE sweep_id = ? AND state = 'running'")
            .bind(id.0)
            .fetch_one(&self.pool)
            .await?;
        Ok(SweepStatus {
            id,
            name: row.get(0),
            state: row.get(1),
            created_at: row.get(2),
            finished_at: row.get(3),
            trials: counts,
            episodes_done,
            episodes_total: per_trial * trial_count,
            episodes_per_trial: per_trial,
            throughput_episodes_per_s: 0.0,
            eta_s: None,
            workers_connected,
            definition: serde_json::from_str(&definition).unwrap_or(serde_json::Value::Null),
        })
    }

    /// Cancels a queued or running sweep: its unfinished trials become cancelled and their
    /// leases stop being current.
    pub async fn cancel_sweep(&self, id: SweepId, now: f64) -> Result<(), ApiError> {
        let mut tx = self.begin_immediate().await?;
        let state: Option<String> = sqlx::query_scalar("SELECT state FROM sweeps WHERE id = ?").bind(id.0).fetch_optional(&mut *tx).await?;
        match state.as_deref() {
            None => return Err(ApiError::NotFound(format!("sweep {}", id.0))),
            Some("queued" | "running") => {}
            Some(s) => return Err(ApiError::Conflict(format!("sweep {} is already {s}", id.0))),
        }
        sqlx::query(
            "UPDATE leases SET state = 'cancelled', ended_at = ?
             WHERE state = 'active' AND trial_id IN (SELECT id FROM trials WHERE sweep_id = ?)",
        )
        .bind(now)
        .bind(id.0)
        .execute(&mut *tx)
        .await?;
        sqlx::query(
            "UPDATE trials SET state = 'cancelled', lease_id = NULL, updated_at = ?
             WHERE sweep_id = ? AND state IN ('queued', 'running')",
        )
        .bind(now)
        .bind(id.0)
        .execute(&mut *tx)
        .await?;
        sqlx::query("UPDATE sweeps SET state = 'cancelled', finished_at = ? WHERE id = ?").bind(now).bind(id.0).execute(&mut *tx).await?;
        tx.commit().await?;
        Ok(())
    }

    // ----- trials -----

    const TRIAL_COLUMNS: &'static str = "id, sweep_id, idx, curriculum, tactile, object, seed, lr_schedule, desired_lift_mm, state, attempts, worker,
         last_episode, episodes_done, episodes, latest, fail_reason, checkpoint_episode, cell";

    fn trial_row(r: &sqlx::sqlite::SqliteRow) -> TrialRow {
        let latest: Option<String> = r.get(15);
        TrialRow {
            id: TrialId(r.get(0)),
            sweep_id: SweepId(r.get(1)),
            idx: r.get(2),
            curriculum: r.get(3),
            tactile: r.get(4),
            object: r.get(5),
            seed: r.get(6),
            lr_schedule: r.get(7),
            desired_lift_mm: r.get(8),
            state: r.get(9),
            attempts: r.get(10),
            worker: r.get(11),
            last_episode: r.get(12),
            episodes_stored: r.get(13),
            episodes: r.get(14),
            latest: latest.and_then(|s| serde_json::from_str(&s).ok()),
            fail_reason: r.get(16),
            checkpoint_episode: r.get(17),
            cell: r.get(18),
        }
    }

    /// The sweep's trials in queue order (404 when the sweep does not exist).
    pub async fn trials_of(&self, sweep: SweepId) -> Result<Vec<TrialRow>, ApiError> {
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = ?").bind(sweep.0).fetch_optional(&self.pool).await?;
        if exists.is_none() {
            return Err(ApiError::NotFound(format!("sweep {}", sweep.0)));
        }
        let sql = format!("SELECT {} FROM trials WHERE sweep_id = ? ORDER BY idx", Self::TRIAL_COLUMNS);
        let rows = sqlx::query(&sql).bind(sweep.0).fetch_all(&self.pool).await?;
        Ok(rows.iter().map(Self::trial_row).collect())
    }

    /// One trial and its spec.
    pub async fn trial(&self, id: TrialId) -> Result<(TrialRow, serde_json::Value), ApiError> {
        let sql = format!("SELECT {}, spec FROM trials WHERE id = ?", Self::TRIAL_COLUMNS);
        let row = sqlx::query(&sql).bind(id.0).fetch_optional(&self.pool).await?.ok_or_else(|| ApiError::NotFound(format!("trial {}", id.0)))?;
        let spec: String = row.get(19);
        Ok((Self::trial_row(&row), serde_json::from_str(&spec).unwrap_or(serde_json::Value::Null)))
    }

    /// Every stored episode of one trial, in order.
    pub async fn trial_episodes(&self, id: TrialId) -> Result<Vec<EpisodeMetrics>, ApiError> {
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM trials WHERE id = ?").bind(id.0).fetch_optional(&self.pool).await?;
        if exists.is_none() {
            return Err(ApiError::NotFound(format!("trial {}", id.0)));
        }
        self.episodes_between(id, 0, u32::MAX).await
    }

    /// Episodes `from..=to` of one trial, in order.
    pub async fn episodes_between(&self, id: TrialId, from: u32, to: u32) -> Result<Vec<EpisodeMetrics>, ApiError> {
        let rows = sqlx::query(
            "SELECT episode, c_r, c_l, lr_mult, cumulative_reward, reward_rot, reward_lift, mean_lift_mm, max_lift_mm,
                    lift_success_pct, rotations, contact_pct, policy_loss, value_loss, entropy, approx_kl, clip_frac
             FROM episodes WHERE trial_id = ? AND episode BETWEEN ? AND ? ORDER BY episode",
        )
        .bind(id.0)
        .bind(from as i64)
        .bind(to as i64)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .iter()
            .map(|r| EpisodeMetrics {
                episode: r.get::<i64, _>(0) as u32,
                c_r: r.get(1),
                c_l: r.get(2),
                lr_mult: r.get(3),
                cumulative_reward: r.get(4),
                reward_rot: r.get(5),
                reward_lift: r.get(6),
                mean_lift_mm: r.get(7),
                max_lift_mm: r.get(8),
                lift_success_pct: r.get(9),
                rotations: r.get(10),
                contact_pct: r.get(11),
                policy_loss: r.get(12),
                value_loss: r.get(13),
                entropy: r.get(14),
                approx_kl: r.get(15),
                clip_frac: r.get(16),
            })
            .collect())
    }

    /// Every trial's metrics at the checkpoint episodes `every, 2·every, …` and `last`.
    /// Read from trial_points when `every` is a multiple of the sweep's point interval,
    /// otherwise (slowly) from the episode rows.
    pub async fn points(&self, meta: &SweepMeta, every: u32) -> Result<Vec<PointRow>, ApiError> {
        let rows = if every.is_multiple_of(meta.point_every.max(1)) {
            sqlx::query(
                "SELECT trial_id, episode, cumulative_reward, mean_lift_mm, lift_success_pct, rotations FROM trial_points
                 WHERE sweep_id = ? AND (episode % ? = 0 OR episode = ?)",
            )
            .bind(meta.id.0)
            .bind(every as i64)
            .bind(meta.episodes as i64)
            .fetch_all(&self.pool)
            .await?
        } else {
            sqlx::query(
                "SELECT e.trial_id, e.episode, e.cumulative_reward, e.mean_lift_mm, e.lift_success_pct, e.rotations
                 FROM trials t JOIN episodes e ON e.trial_id = t.id
                 WHERE t.sweep_id = ? AND (e.episode % ? = 0 OR e.episode = ?)",
            )
            .bind(meta.id.0)
            .bind(every as i64)
            .bind(meta.episodes as i64)
            .fetch_all(&self.pool)
            .await?
        };
        Ok(rows
            .iter()
            .map(|r| PointRow {
                trial_id: r.get(0),
                episode: r.get::<i64, _>(1) as u32,
                cumulative_reward: r.get(2),
                mean_lift_mm: r.get(3),
                lift_success_pct: r.get(4),
                rotations: r.get(5),
            })
            .collect())
    }

    /// Every trial's factors and latest summary metrics, in queue order (404 for no sweep).
    pub async fn trial_finals(&self, sweep: SweepId) -> Result<Vec<TrialFinal>, ApiError> {
        let rows = sqlx::query(
            "SELECT id, cell, curriculum, tactile, object, seed, lr_schedule, desired_lift_mm, last_episode,
                    latest_reward, latest_lift_mm, latest_success_pct, latest_rotations
             FROM trials WHERE sweep_id = ? ORDER BY idx",
        )
        .bind(sweep.0)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .iter()
            .map(|r| {
                let latest = match (r.get::<Option<f64>, _>(9), r.get::<Option<f64>, _>(10), r.get::<Option<f64>, _>(11), r.get::<Option<f64>, _>(12)) {
                    (Some(reward), Some(lift), Some(success), Some(rot)) => Some([success, lift, rot, reward]),
                    _ => None,
                };
                TrialFinal {
                    id: r.get(0),
                    cell: r.get(1),
                    curriculum: r.get(2),
                    tactile: r.get(3),
                    object: r.get(4),
                    seed: r.get(5),
                    lr_schedule: r.get(6),
                    desired_lift_mm: r.get(7),
                    last_episode: r.get::<i64, _>(8) as u32,
                    latest,
                }
            })
            .collect())
    }

    /// Per cell and checkpoint episode (`every, 2·every, …` and the last), the count, sums and
    /// sums of squares of the summary's metrics over trials, rotations clipped at 0.
    /// Aggregated in SQL from trial_points' covering index when `every` is a multiple of the
    /// sweep's point interval, otherwise (slowly) from the episode rows.
    pub async fn cell_sums(&self, meta: &SweepMeta, every: u32) -> Result<Vec<CellSums>, ApiError> {
        const AGG: &str = "count(*),
             sum(lift_success_pct), sum(lift_success_pct * lift_success_pct),
             sum(mean_lift_mm), sum(mean_lift_mm * mean_lift_mm),
             sum(max(rotations, 0.0)), sum(max(rotations, 0.0) * max(rotations, 0.0)),
             sum(cumulative_reward), sum(cumulative_reward * cumulative_reward)";
        let rows = if every.is_multiple_of(meta.point_every.max(1)) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(format!("SELECT cell, episode, {AGG} FROM trial_points WHERE sweep_id = "));
            q.push_bind(meta.id.0).push(" AND episode IN (");
            let mut list = q.separated(", ");
            for e in crate::summary::checkpoints(every, meta.episodes) {
                list.push_bind(e as i64);
            }
            q.push(") GROUP BY cell, episode");
            q.build().fetch_all(&self.pool).await?
        } else {
            let sql = format!(
                "SELECT cell, episode, {AGG} FROM
                     (SELECT t.cell AS cell, e.episode AS episode, e.lift_success_pct AS lift_success_pct, e.mean_lift_mm AS mean_lift_mm,
                             e.rotations AS rotations, e.cumulative_reward AS cumulative_reward
                      FROM trials t JOIN episodes e ON e.trial_id = t.id
                      WHERE t.sweep_id = ?1 AND (e.episode % ?2 = 0 OR e.episode = ?3))
                 GROUP BY cell, episode"
            );
            sqlx::query(&sql).bind(meta.id.0).bind(every as i64).bind(meta.episodes as i64).fetch_all(&self.pool).await?
        };
        Ok(rows
            .iter()
            .map(|r| {
                let pair = |i: usize| (r.get::<f64, _>(3 + 2 * i), r.get::<f64, _>(4 + 2 * i));
                CellSums { cell: r.get(0), episode: r.get::<i64, _>(1) as u32, count: r.get::<i64, _>(2) as u64, sums: [pair(0), pair(1), pair(2), pair(3)] }
            })
            .collect())
    }

    // ----- leases -----

    /// Puts the trials of leases that expired before `now` back in the queue with one more
    /// attempt, or fails them after `max_attempts`.
    pub async fn expire_stale(&self, now: f64) -> Result<Vec<TrialChange>, ApiError> {
        let mut tx = self.begin_immediate().await?;
        let changes = self.expire_stale_in(&mut tx, now).await?;
        tx.commit().await?;
        Ok(changes)
    }

    async fn expire_stale_in(&self, tx: &mut Transaction<'static, Sqlite>, now: f64) -> Result<Vec<TrialChange>, ApiError> {
        let expired: Vec<(i64, i64, String)> = sqlx::query_as(
            "UPDATE leases SET state = 'expired', ended_at = ? WHERE state = 'active' AND expires_at < ? RETURNING id, trial_id, worker",
        )
        .bind(now)
        .bind(now)
        .fetch_all(&mut **tx)
        .await?;
        let mut changes = Vec::new();
        for (lease_id, trial_id, worker) in expired {
            let reason = format!("lease expired without heartbeat (worker {worker})");
            if let Some(c) = self.end_attempt(tx, lease_id, trial_id, true, &reason, now).await? {
                changes.push(c);
            }
        }
        Ok(changes)
    }

    /// Ends the trial's current attempt on `lease_id`: requeued (one more attempt if
    /// `counts`), or failed once attempts reach the maximum.
    async fn end_attempt(
        &self,
        tx: &mut Transaction<'static, Sqlite>,
        lease_id: i64,
        trial_id: i64,
        counts: bool,
        reason: &str,
        now: f64,
    ) -> Result<Option<TrialChange>, ApiError> {
        let row: Option<(i64, String, i64)> = sqlx::query_as(
            "UPDATE trials SET
                 attempts = attempts + ?1,
                 state = CASE WHEN attempts + ?1 >= ?2 THEN 'failed' ELSE 'queued' END,
                 fail_reason = CASE WHEN attempts + ?1 >= ?2 THEN ?3 || ' (' || (attempts + ?1) || ' attempts)' ELSE fail_reason END,
                 lease_id = NULL, worker = NULL, slot = NULL, updated_at = ?4
             WHERE id = ?5 AND lease_id = ?6
             RETURNING sweep_id, state, attempts",
        )
        .bind(counts as i64)
        .bind(self.policy.max_attempts)
        .bind(reason)
        .bind(now)
        .bind(trial_id)
        .bind(lease_id)
        .fetch_optional(&mut **tx)
        .await?;
        let Some((sweep_id, state, attempts)) = row else { return Ok(None) };
        if state == "failed" {
            self.finish_sweep_if_done(tx, sweep_id, now).await?;
        }
        Ok(Some(TrialChange { sweep_id: SweepId(sweep_id), trial_id: TrialId(trial_id), state, attempts }))
    }

    /// Marks the sweep done (or failed, when no trial succeeded) once no trial is left to run.
    async fn finish_sweep_if_done(&self, tx: &mut Transaction<'static, Sqlite>, sweep_id: i64, now: f64) -> Result<(), ApiError> {
        sqlx::query(
            "UPDATE sweeps SET
                 state = CASE WHEN EXISTS (SELECT 1 FROM trials WHERE sweep_id = ?1 AND state = 'done') THEN 'done' ELSE 'failed' END,
                 finished_at = ?2
             WHERE id = ?1 AND state IN ('queued', 'running')
               AND NOT EXISTS (SELECT 1 FROM trials WHERE sweep_id = ?1 AND state IN ('queued', 'running'))",
        )
        .bind(sweep_id)
        .bind(now)
        .execute(&mut **tx)
        .await?;
        Ok(())
    }

    /// Claims the next queued trial for `worker`'s `slot`, or None when nothing is queued.
    pub async fn claim(&self, worker: &str, slot: u32, now: f64) -> Result<(Option<LeaseGrant>, Vec<TrialChange>), ApiError> {
        let mut tx = self.begin_immediate().await?;
        let changes = self.expire_stale_in(&mut tx, now).await?;
        let next: Option<QueuedTrial> = sqlx::query_as(
            "SELECT id, sweep_id, attempts, spec, checkpoint_episode, length(checkpoint), episodes_done, last_episode
             FROM trials WHERE state = 'queued' ORDER BY sweep_id, idx LIMIT 1",
        )
        .fetch_optional(&mut *tx)
        .await?;
        let Some((trial_id, sweep_id, attempts, spec, ck_episode, ck_len, done, last)) = next else {
            tx.commit().await?;
            return Ok((None, changes));
        };
        let token = new_token();
        let expires_at = now + self.policy.ttl_s;
        let lease_id: i64 = sqlx::query_scalar(
            "INSERT INTO leases (trial_id, token, worker, slot, state, created_at, expires_at) VALUES (?, ?, ?, ?, 'active', ?, ?) RETURNING id",
        )
        .bind(trial_id)
        .bind(&token)
        .bind(worker)
        .bind(slot as i64)
        .bind(now)
        .bind(expires_at)
        .fetch_one(&mut *tx)
        .await?;
        sqlx::query("UPDATE trials SET state = 'running', lease_id = ?, worker = ?, slot = ?, updated_at = ? WHERE id = ?")
            .bind(lease_id)
            .bind(worker)
            .bind(slot as i64)
            .bind(now)
            .bind(trial_id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("UPDATE sweeps SET state = 'running' WHERE id = ? AND state = 'queued'").bind(sweep_id).execute(&mut *tx).await?;
        let episodes_stored = if done == last { last } else { self.contiguous_prefix(&mut tx, trial_id).await? };
        tx.commit().await?;
        let checkpoint = match (ck_episode, ck_len) {
            (Some(episode), Some(bytes)) => Some(CheckpointInfo { episode, bytes, url: format!("/api/leases/{lease_id}/checkpoint") }),
            _ => None,
        };
        let grant = LeaseGrant {
            lease: LeaseInfo { id: LeaseId(lease_id), token, ttl_s: self.policy.ttl_s, expires_at },
            trial: LeasedTrial { id: TrialId(trial_id), sweep_id: SweepId(sweep_id), attempt: attempts + 1 },
            spec: serde_json::from_str(&spec).map_err(|e| ApiError::Internal(format!("stored spec: {e}")))?,
            checkpoint,
            episodes_stored,
        };
        Ok((Some(grant), changes))
    }

    /// Highest n such that episodes 1..=n are all stored.
    async fn contiguous_prefix(&self, tx: &mut Transaction<'static, Sqlite>, trial_id: i64) -> Result<i64, ApiError> {
        let episodes: Vec<i64> = sqlx::query_scalar("SELECT episode FROM episodes WHERE trial_id = ? ORDER BY episode").bind(trial_id).fetch_all(&mut **tx).await?;
        let mut n = 0;
        for e in episodes {
            if e != n + 1 {
                break;
            }
            n = e;
        }
        Ok(n)
    }

    /// Checks that `lease_id` is current and `token` is its token.
    async fn current_lease(&self, tx: &mut Transaction<'static, Sqlite>, lease_id: LeaseId, token: &str, now: f64) -> Result<CurrentLease, ApiError> {
        let row: Option<LeaseRow> = sqlx::query_as(
            "SELECT l.trial_id, l.token, l.state, l.expires_at, t.sweep_id, t.episodes, t.lease_id, s.point_every, t.cell
             FROM leases l JOIN trials t ON t.id = l.trial_id JOIN sweeps s ON s.id = t.sweep_id WHERE l.id = ?",
        )
        .bind(lease_id.0)
        .fetch_optional(&mut **tx)
        .await?;
        let Some((trial_id, real_token, state, expires_at, sweep_id, episodes, trial_lease, point_every, cell)) = row else {
            return Err(ApiError::NotFound(format!("lease {}", lease_id.0)));
        };
        let not_current = |state: &str| Err(ApiError::LeaseNotCurrent { lease_id: lease_id.0, state: state.to_string() });
        if real_token.len() != token.len() || real_token.bytes().zip(token.bytes()).any(|(a, b)| a != b) {
            return not_current("wrong_token");
        }
        if state != "active" {
            return not_current(&state);
        }
        if expires_at < now {
            return not_current("expired");
        }
        if trial_lease != Some(lease_id.0) {
            return not_current("superseded");
        }
        Ok(CurrentLease { id: lease_id.0, trial_id, sweep_id, episodes, point_every, cell })
    }

    async fn renew(&self, tx: &mut Transaction<'static, Sqlite>, lease: &CurrentLease, now: f64) -> Result<f64, ApiError> {
        let expires_at = now + self.policy.ttl_s;
        sqlx::query("UPDATE leases SET expires_at = ? WHERE id = ?").bind(expires_at).bind(lease.id).execute(&mut **tx).await?;
        Ok(expires_at)
    }

    /// Renews the lease; returns its new expiry.
    pub async fn heartbeat(&self, lease_id: LeaseId, token: &str, now: f64) -> Result<f64, ApiError> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let expires_at = self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(expires_at)
    }

    /// Stores a batch of episode rows, exactly once per (trial, episode), and the trial's
    /// checkpoint points with them. A bad row refuses the whole batch.
    pub async fn ingest(&self, lease_id: LeaseId, token: &str, batch: &[EpisodeMetrics], now: f64) -> Result<IngestResult, ApiError> {
        if batch.len() > MAX_BATCH {
            return Err(ApiError::field("episodes", format!("at most {MAX_BATCH} episodes per batch, got {}", batch.len())));
        }
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        validate_batch(batch, lease.episodes as u32)?;

        let mut inserted = 0u64;
        for chunk in batch.chunks(INSERT_CHUNK) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(
                "INSERT INTO episodes (trial_id, episode, c_r, c_l, lr_mult, cumulative_reward, reward_rot, reward_lift, mean_lift_mm,
                 max_lift_mm, lift_success_pct, rotations, contact_pct, policy_loss, value_loss, entropy, approx_kl, clip_frac) ",
            );
            q.push_values(chunk, |mut b, m| {
                b.push_bind(lease.trial_id).push_bind(m.episode as i64);
                for v in &m.values()[1..] {
                    b.push_bind(*v);
                }
            });
            q.push(" ON CONFLICT DO NOTHING");
            inserted += q.build().execute(&mut *tx).await?.rows_affected();
        }

        let every = lease.point_every.max(1) as u32;
        let total = lease.episodes as u32;
        let points: Vec<&EpisodeMetrics> = batch.iter().filter(|m| m.episode % every == 0 || m.episode == total).collect();
        for chunk in points.chunks(INSERT_CHUNK) {
            let mut q: QueryBuilder<Sqlite> =
                QueryBuilder::new("INSERT INTO trial_points (sweep_id, trial_id, cell, episode, cumulative_reward, mean_lift_mm, lift_success_pct, rotations) ");
            q.push_values(chunk, |mut b, m| {
                b.push_bind(lease.sweep_id)
                    .push_bind(lease.trial_id)
                    .push_bind(lease.cell)
                    .push_bind(m.episode as i64)
                    .push_bind(m.cumulative_reward)
                    .push_bind(m.mean_lift_mm)
                    .push_bind(m.lift_success_pct)
                    .push_bind(m.rotations);
            });
            q.push(" ON CONFLICT DO NOTHING");
            q.build().execute(&mut *tx).await?;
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
        .fetch_one(&mut *tx)
        .await?;
        self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(IngestResult {
            inserted,
            duplicates: batch.len() as u64 - inserted,
            episodes_stored,
            sweep_id: SweepId(lease.sweep_id),
            trial_id: TrialId(lease.trial_id),
        })
    }

    /// Stores the trial's checkpoint taken after `episode` episodes (an older one never
    /// replaces a newer one).
    pub async fn put_checkpoint(&self, lease_id: LeaseId, token: &str, episode: u32, bytes: &[u8], now: f64) -> Result<(), ApiError> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        if episode == 0 || episode as i64 > lease.episodes {
            return Err(ApiError::field("episode", format!("must be 1 to {}, got {episode}", lease.episodes)));
        }
        if bytes.is_empty() {
            return Err(ApiError::field("body", "the checkpoint is empty"));
        }
        sqlx::query(
            "UPDATE trials SET checkpoint = ?, checkpoint_episode = ?, updated_at = ?
             WHERE id = ? AND (checkpoint_episode IS NULL OR checkpoint_episode <= ?)",
        )
        .bind(bytes)
        .bind(episode as i64)
        .bind(now)
        .bind(lease.trial_id)
        .bind(episode as i64)
        .execute(&mut *tx)
        .await?;
        self.renew(&mut tx, &lease, now).await?;
        tx.commit().await?;
        Ok(())
    }

    /// The trial's latest checkpoint: (episode, bytes).
    pub async fn get_checkpoint(&self, lease_id: LeaseId, token: &str, now: f64) -> Result<(i64, Vec<u8>), ApiError> {
        let mut tx = self.pool.begin().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let row: Option<(Option<i64>, Option<Vec<u8>>)> =
            sqlx::query_as("SELECT checkpoint_episode, checkpoint FROM trials WHERE id = ?").bind(lease.trial_id).fetch_optional(&mut *tx).await?;
        tx.commit().await?;
        match row {
            Some((Some(episode), Some(bytes))) => Ok((episode, bytes)),
            _ => Err(ApiError::NotFound(format!("checkpoint of trial {}", lease.trial_id))),
        }
    }

    /// The trial is finished: refused while some episode is missing.
    pub async fn complete(&self, lease_id: LeaseId, token: &str, now: f64) -> Result<LeaseEnd, ApiError> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        let stored: i64 = sqlx::query_scalar("SELECT episodes_done FROM trials WHERE id = ?").bind(lease.trial_id).fetch_one(&mut *tx).await?;
        if stored < lease.episodes {
            return Err(ApiError::IncompleteTrial { stored, total: lease.episodes });
        }
        sqlx::query("UPDATE leases SET state = 'completed', ended_at = ? WHERE id = ?").bind(now).bind(lease.id).execute(&mut *tx).await?;
        let attempts: i64 = sqlx::query_scalar("UPDATE trials SET state = 'done', lease_id = NULL, updated_at = ? WHERE id = ? RETURNING attempts")
            .bind(now)
            .bind(lease.trial_id)
            .fetch_one(&mut *tx)
            .await?;
        self.finish_sweep_if_done(&mut tx, lease.sweep_id, now).await?;
        tx.commit().await?;
        Ok(LeaseEnd { trial_id: TrialId(lease.trial_id), sweep_id: SweepId(lease.sweep_id), trial_state: "done".into(), attempts })
    }

    /// The worker gives the trial back (shutting down): requeued, no attempt counted.
    pub async fn release(&self, lease_id: LeaseId, token: &str, now: f64) -> Result<LeaseEnd, ApiError> {
        self.end_lease(lease_id, token, "released", false, "", now).await
    }

    /// The trial failed on the worker: one more attempt; failed after the maximum.
    pub async fn fail(&self, lease_id: LeaseId, token: &str, reason: &str, now: f64) -> Result<LeaseEnd, ApiError> {
        let reason = if reason.is_empty() { "the worker reported a failure".to_string() } else { format!("worker: {reason}") };
        self.end_lease(lease_id, token, "failed", true, &reason, now).await
    }

    async fn end_lease(&self, lease_id: LeaseId, token: &str, lease_state: &str, counts: bool, reason: &str, now: f64) -> Result<LeaseEnd, ApiError> {
        let mut tx = self.begin_immediate().await?;
        let lease = self.current_lease(&mut tx, lease_id, token, now).await?;
        sqlx::query("UPDATE leases SET state = ?, ended_at = ? WHERE id = ?").bind(lease_state).bind(now).bind(lease.id).execute(&mut *tx).await?;
        let change = self
            .end_attempt(&mut tx, lease.id, lease.trial_id, counts, reason, now)
            .await?
            .ok_or_else(|| ApiError::Internal("lease and trial disagree".into()))?;
        tx.commit().await?;
        Ok(LeaseEnd { trial_id: change.trial_id, sweep_id: change.sweep_id, trial_state: change.state, attempts: change.attempts })
    }
}

/// Largest magnitude accepted for any metric: far beyond any real episode, and small enough
/// that the summary's sums of squares stay finite.
const MAX_METRIC_ABS: f64 = 1e9;

/// Every row's episode in 1..=total and unique in the batch, every value finite and of a
/// sane size, percentages in [0, 100], the clip fraction in [0, 1], the LR multiplier not
/// negative and the lift part of the reward not positive; field names are JSON paths.
fn validate_batch(batch: &[EpisodeMetrics], total: u32) -> Result<(), ApiError> {
    let mut errors = Vec::new();
    let mut seen = std::collections::HashSet::with_capacity(batch.len());
    for (i, m) in batch.iter().enumerate() {
        if m.episode == 0 || m.episode > total {
            errors.push(FieldError { field: format!("episodes[{i}].episode"), message: format!("must be 1 to {total}, got {}", m.episode) });
        } else if !seen.insert(m.episode) {
            errors.push(FieldError { field: format!("episodes[{i}].episode"), message: format!("episode {} appears twice in the batch", m.episode) });
        }
        for (name, v) in EpisodeMetrics::COLUMNS.iter().zip(m.values()).skip(1) {
            let range = match *name {
                "lift_success_pct" | "contact_pct" => Some((0.0, 100.0)),
                "clip_frac" => Some((0.0, 1.0)),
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
        Err(ApiError::Invalid(errors))
    }
}
