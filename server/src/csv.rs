//! The sweep's episode rows as CSV (`GET /api/sweeps/{id}/episodes.csv`), streamed trial by
//! trial so a paper-scale sweep never sits in memory.

use std::time::Duration;

use experiment::EpisodeMetrics;
use tokio::sync::mpsc;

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

/// Sends the header and then each trial's rows into `tx`, reading one trial at a time under a
/// heavy-read permit that is let go before the rows are sent: a client that stops reading
/// holds no permit, so it cannot block summaries and figures for everyone, and after
/// [`SEND_DEADLINE`] without taking a chunk its export ends. Stops when the receiver is gone,
/// and ends with the error when a read fails.
pub async fn stream(store: Store, heavy: HeavyReads, trials: Vec<TrialRow>, tx: mpsc::Sender<Result<String, std::io::Error>>) {
    let send = |item| async { matches!(tokio::time::timeout(SEND_DEADLINE, tx.send(item)).await, Ok(Ok(()))) };
    if !send(Ok(header())).await {
        return;
    }
    for t in trials.iter().filter(|t| t.episodes_stored > 0) {
        let read = match heavy.permit().await {
            Ok(_permit) => store.episodes_between(t.id, 0, u32::MAX).await.map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        let chunk = match read {
            Ok(episodes) => rows(t, &episodes),
            Err(e) => {
                send(Err(std::io::Error::other(e))).await;
                return;
            }
        };
        if !send(Ok(chunk)).await {
            return;
        }
    }
}

/// A field quoted when it must be (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
