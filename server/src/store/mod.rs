//! Everything the coordinator keeps, in SQLite through sqlx: sweeps, trials, leases, episode
//! rows and the per-trial checkpoint points the summaries are read from.
//!
//! Split by concern: [`sweeps`] (create, status, cancel), [`trials`] (reads of trials and
//! episodes), [`points`] (the summary's aggregates), [`leases`] (claim, heartbeat, the three
//! endings, expiry), [`ingest`] (episode rows and checkpoints), [`forks`] (branches that start
//! from another trial's checkpoint), [`start_from`] (trials that start from another sweep's), [`replays`] (evaluation replays and the final policy) and [`backup`] (a copy while serving, the files left whole at a clean stop). Rows are read into
//! `sqlx::FromRow` structs by column name.
//!
//! Writes that must be atomic (claims, lease calls, ingestion) run inside `BEGIN IMMEDIATE`,
//! so two coordinators' connections never interleave a read-then-write. Every method takes
//! `now` (unix seconds) so lease expiry is testable without sleeping.
//!
//! **Architecture Invariant:** the store knows nothing of HTTP. It answers with a
//! [`StoreError`]; the routes turn that into an `ApiError`.

use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use experiment::sweep::FieldError;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Sqlite, SqlitePool, Transaction};
use thiserror::Error;

use crate::model::LeaseState;

pub mod archive;
mod backup;
mod forks;
mod ingest;
mod leases;
mod points;
mod replays;
mod start_from;
mod sweeps;
mod tokens;
mod trials;

pub use crate::model::{LeaseId, SweepId, TrialChange, TrialId};
pub use backup::{AtRest, WalCheckpoints};
pub use ingest::{IngestJob, Ingested, MAX_BATCH, MAX_GROUP};
pub use leases::{LeaseEnded, NotCurrent};
pub use replays::{check_policy_file, PolicyTrial, POLICY_TRIAL_SPEC_KEY};
pub use sweeps::{SweepStatus, TrialCounts};
pub use tokens::same_secret;
pub use trials::{HeldTrial, TrialRow};

/// Connections for the public reads.
const READ_CONNECTIONS: u32 = 3;

/// Lease policy.
#[derive(Debug, Clone, Copy)]
pub struct LeasePolicy {
    pub ttl_s: f64,
    /// A trial is failed after this many failed attempts (expired or failed leases).
    pub max_attempts: i64,
}

#[derive(Clone)]
pub struct Store {
    /// Workers' calls and every write.
    pool: SqlitePool,
    /// Public reads only (read-only connections).
    reads: SqlitePool,
    /// Heartbeats' lease checks (read-only connections of their own): a lease a recent batch
    /// renewed is answered without a write, and never queues behind writers or public reads.
    lease_reads: SqlitePool,
    pub policy: LeasePolicy,
    /// The group writer's queue (see [`ingest`]); None in the writer's own handle.
    ingests: Option<ingest::IngestQueue>,
    /// The writer's turn, shared by every handle (see [`Store::begin_immediate`]).
    turn: Arc<tokio::sync::Mutex<()>>,
    /// Who checkpoints the WAL (see [`backup`]).
    checkpoints: WalCheckpoints,
}

/// Why the store refused or failed a call.
#[derive(Debug, Error)]
pub enum StoreError {
    #[error("{0} not found")]
    NotFound(String),
    /// The lease expired, was re-leased, released, completed or cancelled, or the token is
    /// wrong; `state` says which.
    #[error("lease {lease_id} is not current ({state}); drop the trial")]
    LeaseNotCurrent { lease_id: i64, state: NotCurrent },
    /// The call does not fit the current state (e.g. cancelling a finished sweep).
    #[error("{0}")]
    Conflict(String),
    /// One entry per bad field.
    #[error("invalid request: {}", crate::model::describe_fields(.0))]
    Invalid(Vec<FieldError>),
    /// `complete` with episodes missing; the attempt ended as `change` says.
    #[error("trial has {stored} of {total} episodes stored; the attempt is counted and the trial {}", .change.state)]
    IncompleteTrial { stored: i64, total: i64, change: TrialChange },
    #[error("database: {0}")]
    Database(#[from] sqlx::Error),
    #[error("migrations: {0}")]
    Migrations(#[from] sqlx::migrate::MigrateError),
    /// Stored data the store cannot read back (or write), e.g. a spec that is not JSON.
    #[error("{0}")]
    Corrupt(String),
}

impl StoreError {
    /// A single bad field.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        StoreError::Invalid(vec![FieldError { field: field.into(), message: message.into() }])
    }
}

pub type StoreResult<T> = Result<T, StoreError>;

pub fn now_s() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

impl Store {
    /// Opens (creating if missing) the database at `path` and applies the migrations; the
    /// coordinator checkpoints the WAL.
    pub async fn open(path: &Path, policy: LeasePolicy) -> StoreResult<Store> {
        Self::open_with(path, policy, WalCheckpoints::Coordinator).await
    }

    /// [`Store::open`], with the WAL checkpointed as `checkpoints` says.
    pub async fn open_with(path: &Path, policy: LeasePolicy, checkpoints: WalCheckpoints) -> StoreResult<Store> {
        let mut options = SqliteConnectOptions::from_str("sqlite:")?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            // FULL: a write answered to a worker (rows, a checkpoint, a lease's end) survives a
            // power cut, not just a crash of the process. Measured with `bench ingest`: 84,663
            // rows/s with NORMAL, see the README for FULL (the floor is 50,000).
            .synchronous(SqliteSynchronous::Full)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true)
            // Rows cross from SQLite's thread in batches of this many; the default (50) costs a
            // thread hand-off per 50 rows, which dominates a summary on a busy machine.
            .row_buffer_size(4096);
        if checkpoints == WalCheckpoints::External {
            // Litestream's advice for a server that writes all the time: only it checkpoints.
            options = options.pragma("wal_autocheckpoint", "0");
        }
        let pool = SqlitePoolOptions::new().max_connections(8).connect_with(options.clone()).await?;
        sqlx::migrate!("../migrations").run(&pool).await?;
        // The public reads (summaries, figures, CSV, listings) get connections of their own:
        // however many readers wait, and however long a cancelled query keeps running on its
        // connection's thread, claims, heartbeats and ingestion never queue behind them.
        let reads = SqlitePoolOptions::new()
            .max_connections(READ_CONNECTIONS)
            .acquire_timeout(Duration::from_secs(30))
            .connect_with(options.clone().read_only(true))
            .await?;
        let lease_reads = SqlitePoolOptions::new().max_connections(2).connect_with(options.read_only(true)).await?;
        let (queue, inbox) = tokio::sync::mpsc::channel(ingest::QUEUE_DEPTH);
        let turn = Arc::new(tokio::sync::Mutex::new(()));
        let writer = Store {
            pool: pool.clone(),
            reads: reads.clone(),
            lease_reads: lease_reads.clone(),
            policy,
            ingests: None,
            turn: turn.clone(),
            checkpoints,
        };
        // The group writer runs on a thread and runtime of its own: it awaits each of its
        // statements in turn, and on the server's runtime every await queued behind hundreds of
        // request tasks (`bench fleet` at 2,000 slots: a group of 64 batches took 0.6 s, with
        // the disk and the CPUs mostly idle).
        std::thread::Builder::new()
            .name("ingest-writer".into())
            .spawn(move || match tokio::runtime::Builder::new_current_thread().enable_all().build() {
                Ok(rt) => rt.block_on(ingest::group_writer(writer, inbox)),
                Err(e) => tracing::error!("the ingestion writer's runtime did not start ({e}); batches are stored one by one"),
            })
            .map_err(|e| StoreError::Corrupt(format!("starting the ingestion writer: {e}")))?;
        Ok(Store { pool, reads, lease_reads, policy, ingests: Some(queue), turn, checkpoints })
    }

    pub fn pool(&self) -> &SqlitePool {
        &self.pool
    }

    /// A write transaction, begun once this handle's turn at the writer comes: writers queue
    /// first come first served on one async lock instead of polling SQLite's busy handler, so
    /// a heartbeat or checkpoint never loses the lock to the group writer time after time
    /// (which `bench fleet` showed as seconds of waiting with the coordinator half idle).
    async fn begin_immediate(&self) -> StoreResult<WriteTx> {
        let turn = self.turn.clone().lock_owned().await;
        let tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        Ok(WriteTx { tx, _turn: turn })
    }

    /// At start-up, gives every active lease a full TTL from `now`: while the coordinator was
    /// down no worker could heartbeat, and their leases must not expire (and count a failed
    /// attempt) for that. A worker that really died still expires one TTL later.
    pub async fn extend_active_leases(&self, now: f64) -> StoreResult<u64> {
        let r = sqlx::query("UPDATE leases SET expires_at = MAX(expires_at, ?) WHERE state = ?")
            .bind(now + self.policy.ttl_s)
            .bind(LeaseState::Active)
            .execute(&self.pool)
            .await?;
        Ok(r.rows_affected())
    }

    pub async fn ping(&self) -> StoreResult<()> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }
}

/// A write transaction holding the store's writer turn until it is committed or dropped.
pub(super) struct WriteTx {
    tx: Transaction<'static, Sqlite>,
    _turn: tokio::sync::OwnedMutexGuard<()>,
}

impl WriteTx {
    pub(super) async fn commit(self) -> Result<(), sqlx::Error> {
        self.tx.commit().await
    }
}

impl std::ops::Deref for WriteTx {
    type Target = sqlx::SqliteConnection;
    fn deref(&self) -> &sqlx::SqliteConnection {
        &self.tx
    }
}

impl std::ops::DerefMut for WriteTx {
    fn deref_mut(&mut self) -> &mut sqlx::SqliteConnection {
        &mut self.tx
    }
}

/// A JSON text column that must parse (a spec, a definition) or the store is corrupt.
fn json_text<T: serde::Serialize>(value: &T) -> StoreResult<String> {
    serde_json::to_string(value).map_err(|e| StoreError::Corrupt(e.to_string()))
}
