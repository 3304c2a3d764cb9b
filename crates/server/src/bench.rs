//! `waddington bench ingest`: episode-row ingestion rate and summary latency on a synthetic
//! sweep, through the same store calls the HTTP handlers make (claim, batched ingest,
//! complete), with several concurrent "workers" contending for the one SQLite writer.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use experiment::sweep::{CurriculumRef, ObjectRef, Seeds, SweepRequest};
use experiment::EpisodeMetrics;

use crate::error::ApiError;
use crate::store::{now_s, LeasePolicy, Store};
use crate::summary;

#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Database file (created; must not hold another sweep you care about).
    pub db: PathBuf,
    /// Trials, rounded up to whole seeds over the paper's 40 cells (2,400 = paper scale).
    pub trials: u32,
    pub episodes: u32,
    /// Episodes per ingestion batch.
    pub batch: u32,
    /// Concurrent ingesting tasks.
    pub workers: u32,
    /// Summary queries to time.
    pub summary_runs: u32,
}

#[derive(Debug, Clone)]
pub struct BenchReport {
    pub trials: u64,
    pub rows: u64,
    pub ingest_s: f64,
    pub rows_per_s: f64,
    pub summary_ms_median: f64,
    pub summary_ms_max: f64,
    pub summary_groups: usize,
}

/// Deterministic, plausible-looking metrics for one episode.
pub fn synthetic_episode(trial: i64, episode: u32, total: u32) -> EpisodeMetrics {
    let progress = episode as f64 / total.max(1) as f64;
    let wobble = (((trial as u64).wrapping_mul(2654435761) ^ episode as u64).wrapping_mul(0x9E3779B97F4A7C15) >> 11) as f64 / (1u64 << 53) as f64;
    let lift = 25.0 * progress + 4.0 * (wobble - 0.5);
    EpisodeMetrics {
        episode,
        c_r: 0.51,
        c_l: 0.49,
        lr_mult: 1.0 - progress,
        cumulative_reward: -400.0 * (1.0 - progress) + 50.0 * wobble,
        reward_rot: 30.0 * progress,
        reward_lift: -400.0 * (1.0 - progress),
        mean_lift_mm: lift,
        max_lift_mm: lift + 5.0,
        lift_success_pct: 100.0 * progress * wobble,
        rotations: 3.0 * progress * (wobble - 0.2),
        contact_pct: 50.0,
        policy_loss: -0.01,
        value_loss: 1.0,
        entropy: 9.9,
        approx_kl: 0.001,
        clip_frac: 0.05,
    }
}

pub async fn run(config: BenchConfig) -> Result<BenchReport, ApiError> {
    let store = Store::open(&config.db, LeasePolicy { ttl_s: 3600.0, max_attempts: 3 }).await?;
    let seeds = config.trials.div_ceil(40).max(1) as u64;
    let req = SweepRequest {
        name: Some("bench-ingest".into()),
        curricula: Some(experiment::curriculum::PRESET_IDS.iter().map(|c| CurriculumRef::Preset(c.to_string())).collect()),
        tactile: Some(vec!["none".into(), "3d".into()]),
        objects: Some(["O1", "O2", "O3", "O4"].iter().map(|o| ObjectRef::Preset(o.to_string())).collect()),
        seeds: Some(Seeds::Count(seeds)),
        episodes: Some(config.episodes),
        ..Default::default()
    };
    let def = req.resolve().map_err(ApiError::Invalid)?;
    let sweep = store.create_sweep(&def, now_s()).await?;
    let total = config.episodes;
    let batch = config.batch.max(1);

    let started = Instant::now();
    let mut tasks = Vec::new();
    for w in 0..config.workers.max(1) {
        let store = store.clone();
        tasks.push(tokio::spawn(async move {
            let mut rows = 0u64;
            loop {
                let (grant, _) = store.claim(&format!("bench-{w}"), 0, now_s()).await?;
                let Some(g) = grant else { return Ok::<u64, ApiError>(rows) };
                let mut next = 1;
                while next <= total {
                    let end = (next + batch - 1).min(total);
                    let episodes: Vec<EpisodeMetrics> = (next..=end).map(|e| synthetic_episode(g.trial.id.0, e, total)).collect();
                    rows += store.ingest(g.lease.id, &g.lease.token, &episodes, now_s()).await?.inserted;
                    next = end + 1;
                }
                store.complete(g.lease.id, &g.lease.token, now_s()).await?;
            }
        }));
    }
    let mut rows = 0;
    for t in tasks {
        rows += t.await.map_err(|e| ApiError::Internal(e.to_string()))??;
    }
    let ingest_s = started.elapsed().as_secs_f64();

    let mut times = Vec::new();
    let mut groups = 0;
    let mut parts = [0.0f64; 3];
    for _ in 0..config.summary_runs.max(1) {
        let t = Instant::now();
        let data = summary::load(&store, sweep, None).await?;
        let loaded = t.elapsed();
        let s = summary::summarise(&data);
        let summarised = t.elapsed();
        let body = serde_json::to_vec(&s).map_err(|e| ApiError::Internal(e.to_string()))?;
        std::hint::black_box(body);
        times.push(t.elapsed());
        parts = [loaded.as_secs_f64() * 1e3, (summarised - loaded).as_secs_f64() * 1e3, (t.elapsed() - summarised).as_secs_f64() * 1e3];
        groups = s.groups.len();
    }
    tracing::info!(load_ms = parts[0], summarise_ms = parts[1], serialise_ms = parts[2], "last summary run");
    times.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    Ok(BenchReport {
        trials: def.trial_count(),
        rows,
        ingest_s,
        rows_per_s: rows as f64 / ingest_s.max(1e-9),
        summary_ms_median: ms(times[times.len() / 2]),
        summary_ms_max: ms(*times.last().unwrap_or(&Duration::ZERO)),
        summary_groups: groups,
    })
}

/// Times only the summary of an existing sweep (e.g. a database kept by an earlier run).
pub async fn time_summary(db: &std::path::Path, sweep: i64, runs: u32) -> Result<Vec<f64>, ApiError> {
    let store = Store::open(db, LeasePolicy { ttl_s: 3600.0, max_attempts: 3 }).await?;
    let mut out = Vec::new();
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let data = summary::load(&store, crate::store::SweepId(sweep), None).await?;
        let s = summary::summarise(&data);
        std::hint::black_box(serde_json::to_vec(&s).map_err(|e| ApiError::Internal(e.to_string()))?);
        out.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(out)
}
