//! `waddington bench ingest`: episode-row ingestion rate and summary latency on a synthetic
//! sweep, through the same store calls the HTTP handlers make (claim, batched ingest,
//! complete), with several concurrent "workers" contending for the one SQLite writer; with
//! `--http`, through a real coordinator on a loopback port instead (ureq, keep-alive). With
//! `--backup`, a copy of the database (`POST /api/backup`'s `VACUUM INTO`) is made half-way
//! through, and what the ingesting writers waited meanwhile is printed.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use experiment::protocol::{ClaimRequest, EpisodeBatch, IngestReply, LeaseGrant, PROTOCOL_HEADER, PROTOCOL_VERSION};
use experiment::sweep::{CurriculumRef, ObjectRef, Seeds, SweepRequest};
use experiment::EpisodeMetrics;
use server::store::{now_s, LeasePolicy, Store, SweepId, WalCheckpoints};
use server::summary;

use super::serve::runtime;

#[derive(clap::Args)]
pub struct BenchIngestArgs {
    /// Trials (rounded up to whole seeds over the paper's 40 cells); 2,400 is the paper's study.
    #[arg(long, default_value_t = 2400)]
    pub trials: u32,
    /// Episodes per trial; 2,000 is the paper's.
    #[arg(long, default_value_t = 2000)]
    pub episodes: u32,
    /// Episodes per ingestion batch (one transaction each).
    #[arg(long, default_value_t = 100)]
    pub batch: u32,
    /// Concurrent ingesting tasks.
    #[arg(long, default_value_t = 4)]
    pub workers: u32,
    /// Summary queries to time.
    #[arg(long, default_value_t = 5)]
    pub summary_runs: u32,
    /// Database file (default: a fresh file in the temp directory, removed afterwards).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Go through a real coordinator on a loopback port (JSON over HTTP) instead of the store.
    #[arg(long)]
    pub http: bool,
    /// Only time the summary of this sweep id in `--db` (kept from an earlier run).
    #[arg(long, requires = "db")]
    pub summary_of: Option<i64>,
    /// Also copy the database as `POST /api/backup` does (`VACUUM INTO`) once half the rows are
    /// in, while the workers go on ingesting; prints the copy's time and size, and the ingest
    /// calls' latencies during the copy and outside it.
    #[arg(long, conflicts_with = "http")]
    pub backup: bool,
    /// Run no WAL checkpoint, as `serve --external-checkpoints` (to time ingestion while
    /// Litestream replicates `--db` and checkpoints it).
    #[arg(long)]
    pub external_checkpoints: bool,
}

struct BenchReport {
    trials: u64,
    rows: u64,
    ingest_s: f64,
    rows_per_s: f64,
    summary_ms_median: f64,
    summary_ms_max: f64,
    summary_groups: usize,
    backup: Option<BackupReport>,
}

/// `--backup`: every ingest call's start and duration, and the rows stored so far.
#[derive(Default)]
struct Probe {
    calls: Mutex<Vec<(Instant, Duration)>>,
    rows: AtomicU64,
}

struct BackupReport {
    ms: f64,
    bytes: u64,
    rows_at_start: u64,
    /// Ingest calls that overlapped the copy, and their latencies (ms, sorted).
    during: Vec<f64>,
    /// The others.
    outside: Vec<f64>,
}

/// The median and the largest of sorted latencies (0 when there are none).
fn p50_max(sorted: &[f64]) -> (f64, f64) {
    (sorted.get(sorted.len() / 2).copied().unwrap_or(0.0), sorted.last().copied().unwrap_or(0.0))
}

/// The store's errors as the binary reports them.
fn store_err(e: server::store::StoreError) -> anyhow::Error {
    anyhow!("{e}")
}

pub fn run(args: BenchIngestArgs) -> anyhow::Result<()> {
    // Per-trial info lines would swamp the figures; RUST_LOG still wins.
    super::init_tracing_at("warn");
    if let (Some(sweep), Some(db)) = (args.summary_of, &args.db) {
        let mut ms = runtime()?.block_on(time_summary(db, SweepId(sweep), args.summary_runs))?;
        ms.sort_by(f64::total_cmp);
        println!("summary_ms_median={:.1} summary_ms_max={:.1}", ms[ms.len() / 2], ms[ms.len() - 1]);
        return Ok(());
    }
    let (db, temporary) = match &args.db {
        Some(p) => (p.clone(), false),
        None => (std::env::temp_dir().join(format!("waddington-bench-ingest-{}.db", std::process::id())), true),
    };
    let report = runtime()?.block_on(bench(&args, &db));
    if temporary {
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
        }
    }
    let r = report?;
    let path = if args.http { "http" } else { "store" };
    println!("trials={} episodes_per_trial={} batch={} workers={} path={path}", r.trials, args.episodes, args.batch, args.workers);
    println!("rows={} ingest_s={:.2} rows_per_s={:.0}", r.rows, r.ingest_s, r.rows_per_s);
    println!("summary_groups={} summary_ms_median={:.1} summary_ms_max={:.1}", r.summary_groups, r.summary_ms_median, r.summary_ms_max);
    if let Some(b) = &r.backup {
        let ((p50_during, max_during), (p50_outside, max_outside)) = (p50_max(&b.during), p50_max(&b.outside));
        println!(
            "backup_ms={:.0} backup_bytes={} rows_at_backup={} ingest_calls_during={} ingest_ms_p50_during={p50_during:.1} \
             ingest_ms_max_during={max_during:.1} ingest_ms_p50_outside={p50_outside:.1} ingest_ms_max_outside={max_outside:.1}",
            b.ms,
            b.bytes,
            b.rows_at_start,
            b.during.len()
        );
    }
    Ok(())
}

/// Deterministic, plausible-looking metrics for one episode.
pub(super) fn synthetic_episode(trial: i64, episode: u32, total: u32) -> EpisodeMetrics {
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
        grasp_pct: Some(40.0 * progress),
        policy_loss: -0.01,
        value_loss: 1.0,
        entropy: 9.9,
        approx_kl: 0.001,
        clip_frac: 0.05,
        minibatch_steps: Some(620),
    }
}

/// A trial's episodes in batches of `batch`.
pub(super) fn batches(trial: i64, total: u32, batch: u32) -> impl Iterator<Item = Vec<EpisodeMetrics>> {
    let batch = batch.max(1);
    (0..total.div_ceil(batch)).map(move |k| {
        let first = k * batch + 1;
        (first..=(first + batch - 1).min(total)).map(|e| synthetic_episode(trial, e, total)).collect()
    })
}

fn checkpoints(args: &BenchIngestArgs) -> WalCheckpoints {
    if args.external_checkpoints {
        WalCheckpoints::External
    } else {
        WalCheckpoints::Coordinator
    }
}

fn open_store(db: &Path, checkpoints: WalCheckpoints) -> impl std::future::Future<Output = Result<Store, server::store::StoreError>> + '_ {
    Store::open_with(db, LeasePolicy { ttl_s: 3600.0, max_attempts: 3 }, checkpoints)
}

async fn bench(args: &BenchIngestArgs, db: &Path) -> anyhow::Result<BenchReport> {
    let store = open_store(db, checkpoints(args)).await.map_err(store_err)?;
    let seeds = args.trials.div_ceil(40).max(1) as u64;
    let req = SweepRequest {
        name: Some("bench-ingest".into()),
        curricula: Some(experiment::curriculum::PRESET_IDS.iter().map(|c| CurriculumRef::Preset(c.to_string())).collect()),
        tactile: Some(vec!["none".into(), "3d".into()]),
        objects: Some(["O1", "O2", "O3", "O4"].iter().map(|o| ObjectRef::Preset(o.to_string())).collect()),
        seeds: Some(Seeds::Count(seeds)),
        episodes: Some(args.episodes),
        // Every trial claimable from the start, as the bench has always measured.
        fork: Some(false),
        ..Default::default()
    };
    let def = req.resolve().map_err(|e| anyhow!("{e:?}"))?;
    let sweep = store.create_sweep(&def, now_s()).await.map_err(store_err)?;
    let probe = args.backup.then(|| Arc::new(Probe::default()));
    let copy = probe.clone().map(|p| tokio::spawn(backup_half_way(store.clone(), db.to_path_buf(), def.trial_count() * args.episodes as u64, p)));
    let started = Instant::now();
    let rows = if args.http { ingest_over_http(args, db).await? } else { ingest_direct(args, &store, probe.clone()).await? };
    let ingest_s = started.elapsed().as_secs_f64();
    let backup = match (copy, probe) {
        (Some(copy), Some(probe)) => {
            let (window, bytes, rows_at_start) = copy.await??;
            Some(backup_report(&probe, window, bytes, rows_at_start))
        }
        _ => None,
    };

    let mut times = Vec::new();
    let mut groups = 0;
    let mut parts = [0.0f64; 3];
    for _ in 0..args.summary_runs.max(1) {
        let t = Instant::now();
        let data = summary::load(&store, sweep, None).await.map_err(store_err)?;
        let loaded = t.elapsed();
        let s = summary::summarise(&data);
        let summarised = t.elapsed();
        std::hint::black_box(serde_json::to_vec(&s)?);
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
        backup,
    })
}

/// Once half of `total` rows are in, copies the database to a file beside it (removed after);
/// returns the copy's start and duration, its size and the rows stored when it began.
async fn backup_half_way(store: Store, db: PathBuf, total: u64, probe: Arc<Probe>) -> anyhow::Result<((Instant, Duration), u64, u64)> {
    while probe.rows.load(Ordering::Relaxed) < total / 2 {
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    let file = server::backup::temp_path(&db);
    let _ = std::fs::remove_file(&file);
    let rows_at_start = probe.rows.load(Ordering::Relaxed);
    let start = Instant::now();
    let bytes = store.backup_into(&file).await.map_err(store_err);
    let window = (start, start.elapsed());
    let _ = std::fs::remove_file(&file);
    Ok((window, bytes?, rows_at_start))
}

fn backup_report(probe: &Probe, (start, took): (Instant, Duration), bytes: u64, rows_at_start: u64) -> BackupReport {
    let end = start + took;
    let (mut during, mut outside) = (Vec::new(), Vec::new());
    for &(t, d) in probe.calls.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        let ms = d.as_secs_f64() * 1e3;
        if t < end && t + d > start {
            during.push(ms);
        } else {
            outside.push(ms);
        }
    }
    during.sort_by(f64::total_cmp);
    outside.sort_by(f64::total_cmp);
    BackupReport { ms: took.as_secs_f64() * 1e3, bytes, rows_at_start, during, outside }
}

/// Times only the summary of an existing sweep (e.g. a database kept by an earlier run).
async fn time_summary(db: &Path, sweep: SweepId, runs: u32) -> anyhow::Result<Vec<f64>> {
    let store = open_store(db, WalCheckpoints::Coordinator).await.map_err(store_err)?;
    let mut out = Vec::new();
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let data = summary::load(&store, sweep, None).await.map_err(store_err)?;
        std::hint::black_box(serde_json::to_vec(&summary::summarise(&data))?);
        out.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(out)
}

async fn ingest_direct(args: &BenchIngestArgs, store: &Store, probe: Option<Arc<Probe>>) -> anyhow::Result<u64> {
    let (total, batch) = (args.episodes, args.batch);
    let mut tasks = Vec::new();
    for w in 0..args.workers.max(1) {
        let (store, probe) = (store.clone(), probe.clone());
        tasks.push(tokio::spawn(async move {
            let mut rows = 0u64;
            loop {
                let (grant, _) = store.claim(&format!("bench-{w}"), 0, now_s()).await?;
                let Some(g) = grant else { return Ok::<u64, server::store::StoreError>(rows) };
                for episodes in batches(g.trial.id.0, total, batch) {
                    let t = Instant::now();
                    let inserted = store.ingest(g.lease.id, &g.lease.token, &episodes, now_s()).await?.reply.inserted;
                    if let Some(p) = &probe {
                        p.calls.lock().unwrap_or_else(|e| e.into_inner()).push((t, t.elapsed()));
                        p.rows.fetch_add(inserted, Ordering::Relaxed);
                    }
                    rows += inserted;
                }
                store.complete(g.lease.id, &g.lease.token, now_s()).await?;
            }
        }));
    }
    let mut rows = 0;
    for t in tasks {
        rows += t.await?.map_err(store_err)?;
    }
    Ok(rows)
}

/// The same work through the real coordinator (its router, its layers), one keep-alive
/// connection per worker thread.
async fn ingest_over_http(args: &BenchIngestArgs, db: &Path) -> anyhow::Result<u64> {
    let mut config = server::Config::new(PathBuf::from(db), "127.0.0.1:0".parse()?);
    config.lease_ttl = Duration::from_secs(3600);
    config.wal_checkpoints = checkpoints(args);
    let running = server::start(config).await.map_err(|e| anyhow!("{e}"))?;
    let base = format!("http://{}", running.addr);
    let mut tasks = Vec::new();
    for w in 0..args.workers.max(1) {
        let (base, total, batch) = (base.clone(), args.episodes, args.batch);
        tasks.push(tokio::task::spawn_blocking(move || http_worker(&base, w, total, batch)));
    }
    let mut rows = 0;
    let mut failure = None;
    for t in tasks {
        match t.await.map_err(anyhow::Error::from).and_then(|r| r) {
            Ok(n) => rows += n,
            Err(e) => failure = Some(e),
        }
    }
    running.shutdown().await.context("coordinator")?;
    failure.map_or(Ok(rows), Err)
}

/// One ingesting worker over HTTP: claim, send every batch, complete, until nothing is queued.
fn http_worker(base: &str, w: u32, total: u32, batch: u32) -> anyhow::Result<u64> {
    let http: ureq::Agent = ureq::Agent::config_builder().http_status_as_error(false).build().into();
    let mut rows = 0u64;
    loop {
        let mut resp = http
            .post(&format!("{base}/api/leases"))
            .header(PROTOCOL_HEADER, PROTOCOL_VERSION.to_string())
            .send_json(ClaimRequest { worker: format!("bench-{w}"), slot: 0 })?;
        if resp.status() == 204 {
            return Ok(rows);
        }
        let g: LeaseGrant = resp.body_mut().read_json().context("claim answer")?;
        let lease = g.lease.id;
        for episodes in batches(g.trial.id.0, total, batch) {
            let mut resp = http
                .post(&format!("{base}/api/leases/{lease}/episodes"))
                .header("X-Lease-Token", &g.lease.token)
                .send_json(EpisodeBatch { episodes })?;
            anyhow::ensure!(resp.status() == 200, "episodes answered {}: {}", resp.status(), resp.body_mut().read_to_string().unwrap_or_default());
            rows += resp.body_mut().read_json::<IngestReply>()?.inserted;
        }
        http.post(&format!("{base}/api/leases/{lease}/complete")).header("X-Lease-Token", &g.lease.token).send_empty()?;
    }
}
