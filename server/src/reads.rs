//! The public heavy reads (figures, summaries, the CSV export) kept from starving workers.
//!
//! Measured at paper scale (4.8 M rows, 40 groups): a figure costs 0.27–0.38 s of CPU to draw,
//! a summary ~35 ms, the CSV ~30 s of streaming. On two cores, sixteen readers drawing figures
//! on the async runtime used to hold every runtime thread, and heartbeats waited behind them.
//! So: at most [`HEAVY_READS`] of these run at once (others wait for a permit, within the
//! request timeout); figures are drawn on the blocking pool and cached per sweep version
//! (`Events::version`), so an unchanged sweep's figure is drawn once; and their SQL runs on
//! the store's read-only connections, never the workers'.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use crate::error::ApiError;
use crate::model::SweepId;

/// Heavy reads at once: one per core of the machines this runs on, leaving the runtime free.
pub const HEAVY_READS: usize = 2;
/// A running sweep changes with every batch; its figure is redrawn at most this often.
const FIGURE_MIN_AGE: Duration = Duration::from_secs(2);
/// Cached figures kept (all figures of a few sweeps and variants).
const FIGURE_CACHE_ENTRIES: usize = 64;

#[derive(Clone)]
pub struct HeavyReads {
    permits: Arc<Semaphore>,
    figures: Arc<Mutex<HashMap<FigureKey, Cached>>>,
}

/// (sweep, variant, figure name).
type FigureKey = (SweepId, String, &'static str);

struct Cached {
    version: u64,
    drawn: Instant,
    svg: Arc<String>,
}

impl Default for HeavyReads {
    fn default() -> Self {
        HeavyReads { permits: Arc::new(Semaphore::new(HEAVY_READS)), figures: Arc::default() }
    }
}

impl HeavyReads {
    /// Waits for a heavy-read slot; hold it while the read runs.
    pub async fn permit(&self) -> Result<OwnedSemaphorePermit, ApiError> {
        self.permits.clone().acquire_owned().await.map_err(|_| ApiError::Internal("shutting down".into()))
    }

    /// The cached figure, when drawn at `version` or less than [`FIGURE_MIN_AGE`] ago.
    pub fn cached_figure(&self, key: &FigureKey, version: u64) -> Option<Arc<String>> {
        let figures = self.figures.lock().unwrap_or_else(|p| p.into_inner());
        figures.get(key).filter(|c| c.version == version || c.drawn.elapsed() < FIGURE_MIN_AGE).map(|c| c.svg.clone())
    }

    pub fn store_figure(&self, key: FigureKey, version: u64, svg: Arc<String>) {
        let mut figures = self.figures.lock().unwrap_or_else(|p| p.into_inner());
        if figures.len() >= FIGURE_CACHE_ENTRIES && !figures.contains_key(&key) {
            if let Some(oldest) = figures.iter().min_by_key(|(_, c)| c.drawn).map(|(k, _)| k.clone()) {
                figures.remove(&oldest);
            }
        }
        figures.insert(key, Cached { version, drawn: Instant::now(), svg });
    }
}
