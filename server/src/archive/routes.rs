//! `GET /api/sweeps/{id}/archive` and `POST /api/sweeps/import`.
//!
//! An export is written whole to a temporary file beside the database, from one read
//! transaction, before its first byte is sent: the answer carries its `Content-Length`, and a
//! client that is slow to read holds neither a snapshot nor a heavy-read permit. An import is
//! spooled to such a file (at most `Config::max_archive_bytes`), checked whole, then stored in
//! one transaction; either every row of it is stored or none.

use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use axum::body::Body;
use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use futures_util::StreamExt;
use serde_json::json;
use tokio::io::AsyncWriteExt;

use super::{Totals, Writer, MEDIA_TYPE};
use crate::error::ApiError;
use crate::extract::{AdminAuth, ApiPath, NoQuery, NotCrossSite};
use crate::model::SweepId;
use crate::store::archive::{check_archive, Piece};
use crate::store::now_s;
use crate::AppState;

/// The import's path (exempt from the request timeout, as the export is).
pub const IMPORT_PATH: &str = "/api/sweeps/import";

/// Whether `path` is one of this module's routes: an archive of a paper-scale sweep takes
/// longer than the request timeout to write or store.
pub fn is_archive_path(path: &str) -> bool {
    path == IMPORT_PATH || (path.starts_with("/api/sweeps/") && path.ends_with("/archive"))
}

/// Media types an import body may be sent as.
const ACCEPTED: [&str; 3] = [MEDIA_TYPE, "application/x-gzip", "application/octet-stream"];

/// A temporary file beside the database, deleted when this is dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn beside(db: &Path, what: &str) -> TempFile {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let mut name = db.as_os_str().to_owned();
        name.push(format!(".{what}-{}-{}.tmp", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed)));
        TempFile(PathBuf::from(name))
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if let Err(e) = std::fs::remove_file(&self.0) {
            if e.kind() != std::io::ErrorKind::NotFound {
                tracing::warn!(path = %self.0.display(), error = %e, "a temporary archive file could not be deleted");
            }
        }
    }
}

/// `GET /api/sweeps/{id}/archive`.
pub async fn export(_: NoQuery, State(state): State<AppState>, ApiPath(id): ApiPath<i64>) -> Result<Response, ApiError> {
    let started = Instant::now();
    let file = TempFile::beside(&state.config.db, "archive");
    let (pieces, mut inbox) = tokio::sync::mpsc::channel::<Piece>(4);
    let path = file.0.clone();
    // Serialising and compressing on a blocking thread; the store reads on the runtime.
    let writer = tokio::task::spawn_blocking(move || -> std::io::Result<Option<(u64, Totals)>> {
        let Some(Piece::Header(header)) = inbox.blocking_recv() else { return Ok(None) };
        let mut w = Writer::new(BufWriter::new(std::fs::File::create(&path)?), &header)?;
        while let Some(piece) = inbox.blocking_recv() {
            if let Piece::Block(b) = piece {
                w.block(&b)?;
            }
        }
        let (out, totals) = w.finish()?;
        let f = out.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        Ok(Some((f.metadata()?.len(), totals)))
    });
    let read = match state.heavy.permit().await {
        Ok(_permit) => state.store.export_sweep(SweepId(id), pieces, now_s()).await.map_err(ApiError::from),
        Err(e) => Err(e),
    };
    let written = writer.await.map_err(|e| ApiError::Internal(format!("writing the archive: {e}")))?;
    read?;
    let (bytes, totals) = written
        .map_err(|e| ApiError::Internal(format!("writing the archive: {e}")))?
        .ok_or_else(|| ApiError::Internal("the archive was not written".into()))?;
    tracing::info!(sweep = id, bytes, rows = ?totals.rows, ms = started.elapsed().as_millis() as u64, "sweep archive written; sending it");
    let f = tokio::fs::File::open(&file.0).await.map_err(|e| ApiError::Internal(format!("cannot read the archive back: {e}")))?;
    Ok((
        [
            (header::CONTENT_TYPE, MEDIA_TYPE.to_string()),
            (header::CONTENT_LENGTH, bytes.to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"sweep-{id}.archive.gz\"")),
            (header::CACHE_CONTROL, "no-store".to_string()),
            (header::HeaderName::from_static("x-waddington-archive-sha256"), totals.sha256),
        ],
        Body::from_stream(crate::backup::chunks(f, file, "sweep archive sent")),
    )
        .into_response())
}

/// `POST /api/sweeps/import`: the archive as the body; a new sweep.
pub async fn import(_: AdminAuth, _: NotCrossSite, State(state): State<AppState>, headers: HeaderMap, body: Body) -> Result<Response, ApiError> {
    let started = Instant::now();
    let media =
        headers.get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("").split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    if !ACCEPTED.contains(&media.as_str()) {
        return Err(ApiError::UnsupportedMediaType("application/gzip (a sweep archive, as GET /api/sweeps/{id}/archive writes it)"));
    }
    let file = TempFile::beside(&state.config.db, "import");
    let bytes = spool(body, &file.0, state.config.max_archive_bytes).await?;
    let schema = state.store.archive_schema().await?;
    let plan = {
        let (path, schema) = (file.0.clone(), schema.clone());
        tokio::task::spawn_blocking(move || check_archive(&path, &schema))
            .await
            .map_err(|e| ApiError::Internal(format!("checking the archive: {e}")))??
    };
    let imported = state.store.import_sweep(&file.0, &plan, &schema).await?;
    drop(file);
    let id = imported.sweep_id;
    state.events.definition_changed(id);
    // A done sweep whose hypotheses are open at a look: its next seeds, as after any look.
    if let Err(e) = crate::looks::advance(&state.store, id, now_s()).await {
        tracing::warn!(sweep = id.0, error = %e, "the imported sweep's looks could not be advanced");
    }
    tracing::info!(
        sweep = id.0,
        from_sweep = plan.header.sweep_id,
        bytes,
        trials = imported.trials.len(),
        requeued = imported.requeued,
        ms = started.elapsed().as_millis() as u64,
        "sweep imported"
    );
    let trials: Vec<serde_json::Value> = imported.trials.iter().map(|(from, id)| json!({ "from": from, "id": id })).collect();
    Ok((
        StatusCode::CREATED,
        Json(json!({
            "id": id,
            "name": plan.header.name,
            "from": {
                "sweep_id": plan.header.sweep_id,
                "coordinator": plan.header.coordinator,
                "exported_at": plan.header.exported_at,
                "format": plan.header.format,
                "schema": plan.header.schema,
            },
            "bytes": bytes,
            "rows": imported.rows,
            "unfinished": plan.unfinished,
            "requeued": imported.requeued,
            "trials": trials,
        })),
    )
        .into_response())
}

/// Writes the request body to `path`; its size. Larger than `max` bytes: 413, and the rest is
/// not read.
async fn spool(body: Body, path: &Path, max: u64) -> Result<u64, ApiError> {
    let mut out = tokio::fs::File::create(path).await.map_err(|e| ApiError::Internal(format!("cannot spool the archive: {e}")))?;
    let mut stream = body.into_data_stream();
    let mut bytes = 0u64;
    while let Some(chunk) = stream.next().await {
        let chunk = chunk.map_err(|e| ApiError::BadRequest(format!("the archive's upload broke off: {e}")))?;
        bytes += chunk.len() as u64;
        if bytes > max {
            return Err(ApiError::PayloadTooLarge(format!("an archive may be at most {max} bytes (serve --max-archive-bytes)")));
        }
        out.write_all(&chunk).await.map_err(|e| ApiError::Internal(format!("cannot spool the archive: {e}")))?;
    }
    out.flush().await.map_err(|e| ApiError::Internal(format!("cannot spool the archive: {e}")))?;
    if bytes == 0 {
        return Err(ApiError::field("archive", "the body is empty: send the archive's bytes"));
    }
    Ok(bytes)
}
