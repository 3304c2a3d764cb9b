//! The sweep's episode rows as CSV (`GET /api/sweeps/{id}/episodes.csv`), streamed trial by
//! trial so a paper-scale sweep never sits in memory, and either whole — every row of the
//! trials as listed when the export began — or visibly cut off ([`body`]).

use std::time::Duration;

use axum::body::Body;
use experiment::EpisodeMetrics;
use tokio::sync::mpsc;

use crate::model::SweepId;
use crate::reads::HeavyReads;
use crate::store::{Store, TrialRow};

/// Users' scripts rely on the header starting trial_id,curriculum,tactile,object,seed,episode;
/// the lr schedule and the variant follow, then the metrics.
pub fn header() -> String {
    let mut header = String::from("trial_id,curriculum,tactile,object,seed,episode,lr_schedule,variant");
    for c in &EpisodeMetrics::COLUMNS[1..] {
        header.push(',');
        header.push_str(c);
    }
    header.push('\n');
    header
}

/// One trial's rows.
pub fn rows(t: &TrialRow, episodes: &[EpisodeMetrics]) -> String {
    let f = &t.factors;
    let variant = field(&f.variant);
    let prefix = format!("{},{},{},{},{}", t.id, field(&f.curriculum), field(&f.tactile), field(&f.object), f.seed);
    let mut chunk = String::with_capacity(episodes.len() * 200);
    for m in episodes {
        chunk.push_str(&prefix);
        chunk.push_str(&format!(",{},{},{}", m.episode, f.lr_schedule, variant));
        for x in &m.values()[1..] {
            if x.is_nan() {
                chunk.push(','); // an unmeasured column: an empty field
            } else {
                chunk.push_str(&format!(",{x}"));
            }
        }
        chunk.push('\n');
    }
    chunk
}

/// How long the export waits for a client to take the next chunk before it gives up on it.
pub const SEND_DEADLINE: Duration = Duration::from_secs(60);

/// What the export task hands the response body.
pub enum Piece {
    Rows(String),
    /// Every row of the listing was sent: the body may end.
    End,
    /// The export cannot be completed: the body is cut off.
    Failed(String),
}

/// The export of `trials` (as listed, in one snapshot) as a response body: the header, then each
/// trial's rows, read by a task of its own ([`stream`]). The body ends cleanly only after
/// [`Piece::End`]; a failure, or the task stopping without an end, ends it with an error, so
/// hyper closes the connection without the chunked body's last chunk and the client sees an
/// incomplete body instead of a short file.
pub fn body(store: Store, heavy: HeavyReads, sweep: SweepId, trials: Vec<TrialRow>) -> Body {
    let (tx, rx) = mpsc::channel::<Piece>(4);
    tokio::spawn(stream(store, heavy, sweep, trials, tx));
    let pieces = futures_util::stream::unfold(Some(rx), |rx| async move {
        let mut rx = rx?;
        let item = match rx.recv().await {
            Some(Piece::Rows(rows)) => Ok(rows),
            Some(Piece::End) => return None,
            Some(Piece::Failed(why)) => Err(std::io::Error::other(why)),
            None => Err(std::io::Error::other("the export stopped before its end")),
        };
        let rest = item.is_ok().then_some(rx);
        Some((item, rest))
    });
    // Fused: the gzip layer polls a body again after its end (for trailers), and an unfold
    // polled again panics.
    Body::from_stream(futures_util::StreamExt::fuse(pieces))
}

/// Sends the header and then each trial's rows into `tx`, then [`Piece::End`]. Reads one trial
/// at a time under a heavy-read permit that is let go before the rows are sent: a client that
/// stops reading holds no permit, so it cannot block summaries and figures for everyone, and
/// after [`SEND_DEADLINE`] without taking a chunk its export ends (cut off). Stops when the
/// receiver is gone.
///
/// **One snapshot.** Each trial's rows are read up to the last episode the listing saw, so rows
/// stored meanwhile do not show for the trials read late and not for those read early. Rows are
/// only ever added (a trial resumed from a checkpoint uploads rows already stored again, and
/// they are ignored: `store::ingest`), so a trial read within that bound holds at least the
/// rows the listing counted; fewer means they were deleted with the sweep meanwhile, and the
/// export fails rather than pass a short file for a whole one. (More can only be a gap below the
/// bound filled meanwhile: those rows are sent.)
pub async fn stream(store: Store, heavy: HeavyReads, sweep: SweepId, trials: Vec<TrialRow>, tx: mpsc::Sender<Piece>) {
    let send = |piece| async { matches!(tokio::time::timeout(SEND_DEADLINE, tx.send(piece)).await, Ok(Ok(()))) };
    if !send(Piece::Rows(header())).await {
        return;
    }
    for t in trials.iter().filter(|t| t.episodes_stored > 0) {
        let last = u32::try_from(t.last_episode).unwrap_or(u32::MAX);
        let read = match heavy.permit().await {
            Ok(_permit) => store.episodes_between(t.id, 0, last).await.map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        let piece = match read {
            Ok(episodes) if (episodes.len() as i64) < t.episodes_stored => {
                let why = format!(
                    "trial {} of sweep {sweep} holds {} of the {} rows listed when the export began: deleted meanwhile",
                    t.id,
                    episodes.len(),
                    t.episodes_stored
                );
                tracing::warn!("CSV export cut off: {why}");
                Piece::Failed(why)
            }
            Ok(episodes) => Piece::Rows(rows(t, &episodes)),
            Err(e) => {
                tracing::warn!(%sweep, trial = t.id.0, error = %e, "CSV export cut off: reading a trial's rows failed");
                Piece::Failed(e)
            }
        };
        let failed = matches!(piece, Piece::Failed(_));
        if !send(piece).await || failed {
            return;
        }
    }
    send(Piece::End).await;
}

/// A field quoted when it must be (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
