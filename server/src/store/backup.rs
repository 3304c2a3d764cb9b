//! The study's files: a consistent copy made while the coordinator serves ([`Store::backup_into`],
//! behind `POST /api/backup`), and the database left whole at a clean stop
//! ([`Store::close_at_rest`]).
//!
//! In WAL mode a committed write may sit in `<db>-wal` until a checkpoint moves it into the
//! database file, so a copy of a running coordinator's `.db` alone can miss rows. `VACUUM INTO`
//! writes a new, compact database from one read transaction: writers go on while it runs (a
//! reader never blocks a WAL writer), and the copy has no WAL of its own. At a clean stop the
//! whole WAL is checkpointed into the database and truncated, so the `.db` alone is the study.
//!
//! **A replicator's checkpoints.** Litestream (docs/deploy.md, "A continuous replica") copies
//! the WAL as it grows and holds a read transaction open so that no one else restarts it
//! before it has copied it; it wants to run every checkpoint itself. With
//! [`WalCheckpoints::External`] the coordinator runs none: SQLite's automatic checkpoint is off
//! on its connections and a clean stop skips the `TRUNCATE`, which Litestream's read
//! transaction would otherwise hold for the whole busy timeout (measured: the stop took 10.0 s
//! instead of 0.02 s, and still left the WAL).

use std::path::Path;
use std::time::Duration;

use super::{Store, StoreError, StoreResult};

/// How long a clean stop waits for each pool's connections to close.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(5);

/// Who checkpoints the WAL into the database file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum WalCheckpoints {
    /// The coordinator: SQLite's automatic checkpoint (PASSIVE, once the WAL holds 1,000
    /// pages) and a `TRUNCATE` at a clean stop, so the `.db` alone is the study after one.
    #[default]
    Coordinator,
    /// A replicator that checkpoints by itself (Litestream): none by the coordinator, neither
    /// automatic nor at the stop. Without the replicator running, the `-wal` file grows until
    /// the last connection to the database closes.
    External,
}

/// What the checkpoint at a clean stop did (`PRAGMA wal_checkpoint(TRUNCATE)`'s answer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AtRest {
    /// Another connection (another process reading the file) kept the checkpoint from
    /// finishing: the `-wal` file still holds frames the `.db` lacks.
    pub busy: bool,
    /// Frames the WAL still holds (0 once it has been truncated; -1 when the database is not
    /// in WAL mode).
    pub wal_frames: i64,
    /// Of those, how many are also in the database file.
    pub checkpointed: i64,
}

impl Store {
    /// Writes a consistent copy of the whole database to `path`, which must not exist (SQLite
    /// refuses to overwrite a non-empty file). Returns the copy's size in bytes.
    pub async fn backup_into(&self, path: &Path) -> StoreResult<u64> {
        let name = path.to_str().ok_or_else(|| StoreError::Corrupt(format!("the backup's path {} is not UTF-8", path.display())))?;
        // On a connection of the write pool (a read-only one cannot create the copy); it takes
        // no writer's turn, since it only reads the database.
        sqlx::query("VACUUM INTO ?").persistent(false).bind(name).execute(&self.pool).await?;
        let bytes = tokio::fs::metadata(path).await.map_err(|e| StoreError::Corrupt(format!("the backup {}: {e}", path.display())))?.len();
        Ok(bytes)
    }

    /// At a clean stop, once nothing is served: waits for the write in progress (the writers'
    /// turn), checkpoints the whole WAL into the database file and truncates it, then closes
    /// every connection (the write pool's last, which lets SQLite delete `-wal` and `-shm`).
    /// No write can start meanwhile; the store answers nothing afterwards. With
    /// [`WalCheckpoints::External`] it only closes the connections and answers `None`.
    pub async fn close_at_rest(&self) -> StoreResult<Option<AtRest>> {
        let _turn = self.turn.lock().await;
        let at_rest = match self.checkpoints {
            WalCheckpoints::Coordinator => {
                let (busy, wal_frames, checkpointed): (i64, i64, i64) =
                    sqlx::query_as("PRAGMA wal_checkpoint(TRUNCATE)").persistent(false).fetch_one(&self.pool).await?;
                Some(AtRest { busy: busy != 0, wal_frames, checkpointed })
            }
            WalCheckpoints::External => None,
        };
        // Read-only connections cannot remove the WAL when they close last: they go first.
        for pool in [&self.reads, &self.lease_reads, &self.pool] {
            if tokio::time::timeout(CLOSE_TIMEOUT, pool.close()).await.is_err() {
                tracing::warn!("a database connection was still busy {} s after the stop; closing without it", CLOSE_TIMEOUT.as_secs());
            }
        }
        Ok(at_rest)
    }
}
