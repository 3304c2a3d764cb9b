//! `POST /api/backup`: a consistent copy of the whole study while the coordinator serves. The
//! store writes it with `VACUUM INTO` to a temporary file beside the database
//! ([`crate::store::Store::backup_into`]); the handler streams it back as
//! `application/vnd.sqlite3` and deletes it once sent (or once its client has gone). One backup
//! at a time: another asked for meanwhile is answered 409 `conflict`.
//!
//! The copy is made in one read transaction, which in WAL mode never blocks the writers; what
//! it costs them on a busy machine is measured by `waddington bench ingest --backup`
//! (docs/deploy.md, "Backup and restore").

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use axum::body::Body;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use futures_util::stream::Stream;
use tokio::io::AsyncReadExt;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use crate::error::ApiError;
use crate::extract::{AdminAuth, NotCrossSite};
use crate::AppState;

/// The route. Exempt from the request timeout: a paper-scale study (≈ 2 GB) may take longer
/// than it to copy, and an admin's one backup at a time cannot pile up.
pub const PATH: &str = "/api/backup";

/// The media type of an SQLite database file.
pub const CONTENT_TYPE: &str = "application/vnd.sqlite3";

/// Bytes read from the copy per chunk of the answer.
const CHUNK_BYTES: usize = 256 << 10;

/// The one backup allowed at a time: held from the copy's start to its last byte sent.
#[derive(Clone)]
pub struct Backups(Arc<Semaphore>);

impl Default for Backups {
    fn default() -> Self {
        Backups(Arc::new(Semaphore::new(1)))
    }
}

/// Where the copy is written: beside the database (the same file system, whose free space the
/// study's owner watches anyway), under a name only this coordinator uses (`<db>.lock` keeps
/// it to one per database).
pub fn temp_path(db: &Path) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(".backup.tmp");
    PathBuf::from(name)
}

/// The copy's file and the backup's turn: the file is deleted and the turn given back when
/// this is dropped (the answer sent, its client gone, or the copy failed).
struct TempCopy {
    path: PathBuf,
    _turn: OwnedSemaphorePermit,
}

impl Drop for TempCopy {
    fn drop(&mut self) {
        if let Err(e) = std::fs::remove_file(&self.path) {
            if e.kind() != std::io::ErrorKind::NotFound {
                tracing::warn!(path = %self.path.display(), error = %e, "the backup's temporary file could not be deleted");
            }
        }
    }
}

/// `_body` (`{}`, or nothing) is read whole before anything is answered: a connection closed
/// with request bytes still unread in it is reset, and the reset discards the end of the copy
/// on its way to the client (the `{}` of `waddington backup`, arriving in a packet after the
/// headers, cut off 5 of 100 copies on loopback before this read).
pub async fn backup(_: AdminAuth, _: NotCrossSite, State(state): State<AppState>, _body: bytes::Bytes) -> Result<Response, ApiError> {
    let turn = state
        .backups
        .0
        .clone()
        .try_acquire_owned()
        .map_err(|_| ApiError::Conflict("a backup is being made or sent already; one at a time, retry when it has ended".into()))?;
    let path = temp_path(&state.config.db);
    // A file left by a coordinator that stopped mid-backup (`VACUUM INTO` needs a free path).
    match std::fs::remove_file(&path) {
        Ok(()) => tracing::info!(path = %path.display(), "deleted an earlier backup's leftover file"),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(ApiError::Internal(format!("cannot clear {} for the backup: {e}", path.display()))),
    }
    let copy = TempCopy { path, _turn: turn };
    let store = state.store.clone();
    let started = Instant::now();
    // On a task of its own, so a client that goes away does not cut the copy short: the task
    // ends it and then drops the file (and the turn).
    let (copy, made) = tokio::spawn(async move {
        let made = store.backup_into(&copy.path).await;
        (copy, made)
    })
    .await
    .map_err(|e| ApiError::Internal(format!("the backup failed: {e}")))?;
    let bytes = made?;
    tracing::info!(bytes, copy_ms = started.elapsed().as_millis() as u64, "backup made; sending it");
    let file = tokio::fs::File::open(&copy.path).await.map_err(|e| ApiError::Internal(format!("cannot read the backup back: {e}")))?;
    Ok((
        [
            (header::CONTENT_TYPE, CONTENT_TYPE.to_string()),
            (header::CONTENT_LENGTH, bytes.to_string()),
            (header::CONTENT_DISPOSITION, "attachment; filename=\"waddington-backup.db\"".to_string()),
            (header::CACHE_CONTROL, "no-store".to_string()),
        ],
        Body::from_stream(chunks(file, copy, "backup sent")),
    )
        .into_response())
}

/// A file's bytes, for an answer's body; `guard` (which deletes the file) is dropped at the end
/// or when the answer is, and `sent` logged once the last byte has gone.
pub(crate) fn chunks<G: Send + 'static>(file: tokio::fs::File, guard: G, sent: &'static str) -> impl Stream<Item = std::io::Result<bytes::Bytes>> {
    futures_util::stream::try_unfold((file, guard), move |(mut file, copy)| async move {
        let mut buf = vec![0; CHUNK_BYTES];
        let n = file.read(&mut buf).await?;
        if n == 0 {
            tracing::info!("{sent}");
            return Ok(None);
        }
        buf.truncate(n);
        Ok(Some((bytes::Bytes::from(buf), (file, copy))))
    })
}
