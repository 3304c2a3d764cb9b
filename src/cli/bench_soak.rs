//! `waddington bench soak`: do public readers starve workers? A paper-shaped sweep in SQLite
//! (the paper's 2,400 trials, `--prefill` of them already complete so figures, CSV and the
//! summary have 40 cells of data), a real coordinator on loopback, N simulated workers that
//! heartbeat and ingest at the real rate (≈ 6 episodes/s per slot, a batch every 2 s, a
//! heartbeat every second), and M readers looping over the five figures, the CSV export and
//! summaries at odd intervals, all on the same machine. Prints the heartbeats' latency and
//! the leases lost, ending with `heartbeat_p99_ms=<v> heartbeat_max_ms=<v> expired=<n>`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use experiment::protocol::{ClaimRequest, EpisodeBatch, LeaseGrant, PROTOCOL_HEADER, PROTOCOL_VERSION};
use experiment::sweep::{CurriculumRef, ObjectRef, Seeds, SweepRequest};
use server::store::{now_s, LeasePolicy, Store};

use super::bench_ingest::{batches, synthetic_episode};
use super::serve::runtime;

#[derive(clap::Args)]
pub struct BenchSoakArgs {
    /// Trials in the sweep (rounded up to whole seeds over the paper's 40 cells).
    #[arg(long, default_value_t = 2400)]
    pub trials: u32,
    /// Episodes per trial.
    #[arg(long, default_value_t = 2000)]
    pub episodes: u32,
    /// Trials stored complete before the soak starts (what the readers read).
    #[arg(long, default_value_t = 400)]
    pub prefill: u32,
    /// Simulated worker slots.
    #[arg(long, default_value_t = 8)]
    pub workers: u32,
    /// Reader threads looping over figures, CSV and summaries.
    #[arg(long, default_value_t = 16)]
    pub readers: u32,
    /// How long the soak runs.
    #[arg(long, default_value_t = 60)]
    pub seconds: u64,
    /// Lease TTL the coordinator gives.
    #[arg(long, default_value_t = 10)]
    pub ttl_s: u64,
    /// Episodes per second each simulated slot produces.
    #[arg(long, default_value_t = 6.0)]
    pub episodes_per_s: f64,
    /// Database file (default: a fresh file in the temp directory, removed afterwards).
    #[arg(long)]
    pub db: Option<PathBuf>,
}

#[derive(Default)]
struct Tally {
    heartbeats_ms: Mutex<Vec<f64>>,
    ingest_ms: Mutex<Vec<f64>>,
    /// Lease calls answered 409 (the lease had expired or been re-leased).
    lost: AtomicU64,
    /// Worker calls that failed otherwise (transport, 5xx).
    errors: AtomicU64,
    rows: AtomicU64,
    reads: Mutex<Vec<(&'static str, u16, f64)>>,
}

pub fn run(args: BenchSoakArgs) -> anyhow::Result<()> {
    // Per-trial info lines would swamp the figures; RUST_LOG still wins.
    super::init_tracing_at("warn");
    let (db, temporary) = match &args.db {
        Some(p) => (p.clone(), false),
        None => (std::env::temp_dir().join(format!("waddington-bench-soak-{}.db", std::process::id())), true),
    };
    let result = soak(&args, &db);
    if temporary {
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
        }
    }
    result
}

fn soak(args: &BenchSoakArgs, db: &std::path::Path) -> anyhow::Result<()> {
    let rt = runtime()?;
    let t = Instant::now();
    let sweep = rt.block_on(prefill(args, db))?;
    println!("prefilled {} trials × {} episodes in {:.1} s", args.prefill, args.episodes, t.elapsed().as_secs_f64());

    let mut config = server::Config::new(db.to_path_buf(), "127.0.0.1:0".parse()?);
    config.lease_ttl = Duration::from_secs(args.ttl_s);
    let running = rt.block_on(server::start(config)).map_err(|e| anyhow!("{e}"))?;
    let base = format!("http://{}", running.addr);
    let stop = Arc::new(AtomicBool::new(false));
    let tally = Arc::new(Tally::default());
    let mut threads = Vec::new();
    for w in 0..args.workers {
        let (base, stop, tally, episodes, rate) = (base.clone(), stop.clone(), tally.clone(), args.episodes, args.episodes_per_s);
        threads.push(thread::spawn(move || worker(&base, w, episodes, rate, &stop, &tally)));
    }
    for r in 0..args.readers {
        let (base, stop, tally) = (base.clone(), stop.clone(), tally.clone());
        threads.push(thread::spawn(move || reader(&base, sweep, r, &stop, &tally)));
    }
    thread::sleep(Duration::from_secs(args.seconds));
    stop.store(true, Ordering::Relaxed);
    for t in threads {
        let _ = t.join();
    }
    rt.block_on(running.shutdown()).context("coordinator")?;

    let mut hb = tally.heartbeats_ms.lock().unwrap().clone();
    let mut ing = tally.ingest_ms.lock().unwrap().clone();
    hb.sort_by(f64::total_cmp);
    ing.sort_by(f64::total_cmp);
    let pct = |v: &[f64], p: f64| if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p).round() as usize] };
    println!("workers={} readers={} seconds={} ttl_s={}", args.workers, args.readers, args.seconds, args.ttl_s);
    println!(
        "rows_ingested={} ingest_calls={} ingest_p50_ms={:.1} ingest_p99_ms={:.1}",
        tally.rows.load(Ordering::Relaxed),
        ing.len(),
        pct(&ing, 0.5),
        pct(&ing, 0.99)
    );
    let reads = tally.reads.lock().unwrap();
    for kind in ["figure", "summary", "csv"] {
        let mut ms: Vec<f64> = reads.iter().filter(|r| r.0 == kind && r.1 == 200).map(|r| r.2).collect();
        ms.sort_by(f64::total_cmp);
        let refused = reads.iter().filter(|r| r.0 == kind && r.1 != 200).count();
        println!("reads {kind}: ok={} not_ok={refused} p50_ms={:.0} max_ms={:.0}", ms.len(), pct(&ms, 0.5), pct(&ms, 1.0));
    }
    println!("heartbeats={} heartbeat_p50_ms={:.1} worker_errors={}", hb.len(), pct(&hb, 0.5), tally.errors.load(Ordering::Relaxed));
    println!("heartbeat_p99_ms={:.1} heartbeat_max_ms={:.1} expired={}", pct(&hb, 0.99), pct(&hb, 1.0), tally.lost.load(Ordering::Relaxed));
    Ok(())
}

/// The sweep, with its first `prefill` trials stored complete through the store.
async fn prefill(args: &BenchSoakArgs, db: &std::path::Path) -> anyhow::Result<i64> {
    let store = Store::open(db, LeasePolicy { ttl_s: 3600.0, max_attempts: 3 }).await.map_err(|e| anyhow!("{e}"))?;
    let req = SweepRequest {
        name: Some("bench-soak".into()),
        curricula: Some(experiment::curriculum::PRESET_IDS.iter().map(|c| CurriculumRef::Preset(c.to_string())).collect()),
        tactile: Some(vec!["none".into(), "3d".into()]),
        objects: Some(["O1", "O2", "O3", "O4"].iter().map(|o| ObjectRef::Preset(o.to_string())).collect()),
        seeds: Some(Seeds::Count(args.trials.div_ceil(40).max(1) as u64)),
        episodes: Some(args.episodes),
        // Every trial claimable from the start, as the bench has always measured.
        fork: Some(false),
        ..Default::default()
    };
    let def = req.resolve().map_err(|e| anyhow!("{e:?}"))?;
    let sweep = store.create_sweep(&def, now_s()).await.map_err(|e| anyhow!("{e}"))?;
    let mut tasks = Vec::new();
    let per_task = args.prefill.div_ceil(4);
    for w in 0..4u32 {
        let (store, episodes) = (store.clone(), args.episodes);
        let n = per_task.min(args.prefill.saturating_sub(w * per_task));
        tasks.push(tokio::spawn(async move {
            for _ in 0..n {
                let (Some(g), _) = store.claim(&format!("prefill-{w}"), 0, now_s()).await? else { break };
                for rows in batches(g.trial.id.0, episodes, 500) {
                    store.ingest(g.lease.id, &g.lease.token, &rows, now_s()).await?;
                }
                store.complete(g.lease.id, &g.lease.token, now_s()).await?;
            }
            Ok::<(), server::store::StoreError>(())
        }));
    }
    for t in tasks {
        t.await?.map_err(|e| anyhow!("{e}"))?;
    }
    Ok(sweep.0)
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(60))).build().into()
}

/// One slot: claims a trial, produces episodes at `rate` per second and sends them every 2 s,
/// while its own thread heartbeats every second (as the real client does, on its own thread).
fn worker(base: &str, w: u32, episodes: u32, rate: f64, stop: &AtomicBool, tally: &Tally) {
    let lease: Mutex<Option<(i64, String)>> = Mutex::new(None);
    thread::scope(|scope| {
        scope.spawn(|| heartbeats(base, &lease, stop, tally));
        ingest(base, w, episodes, rate, &lease, stop, tally);
    });
}

/// Every second, a heartbeat on the slot's current lease, timed.
fn heartbeats(base: &str, lease: &Mutex<Option<(i64, String)>>, stop: &AtomicBool, tally: &Tally) {
    let http = agent();
    while !stop.load(Ordering::Relaxed) {
        thread::sleep(Duration::from_secs(1));
        let Some((id, token)) = lease.lock().unwrap().clone() else { continue };
        let t = Instant::now();
        let r = http.post(&format!("{base}/api/leases/{id}/heartbeat")).header("X-Lease-Token", &token).send_json(serde_json::json!({}));
        let ms = t.elapsed().as_secs_f64() * 1e3;
        match r.map(|r| r.status().as_u16()) {
            Ok(200) => tally.heartbeats_ms.lock().unwrap().push(ms),
            Ok(409) => {
                tally.heartbeats_ms.lock().unwrap().push(ms);
                tally.lost.fetch_add(1, Ordering::Relaxed);
                *lease.lock().unwrap() = None;
            }
            _ => {
                tally.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// Claims trials and sends their episodes as they are "produced".
fn ingest(base: &str, w: u32, episodes: u32, rate: f64, lease: &Mutex<Option<(i64, String)>>, stop: &AtomicBool, tally: &Tally) {
    let http = agent();
    'trials: while !stop.load(Ordering::Relaxed) {
        let claim = http.post(&format!("{base}/api/leases")).header(PROTOCOL_HEADER, PROTOCOL_VERSION.to_string());
        let g: LeaseGrant = match claim.send_json(ClaimRequest { worker: format!("soak-{w}"), slot: 0 }) {
            Ok(mut r) if r.status() == 201 => match r.body_mut().read_json() {
                Ok(g) => g,
                Err(_) => continue,
            },
            _ => {
                thread::sleep(Duration::from_secs(1));
                continue;
            }
        };
        let (id, token) = (g.lease.id.0, g.lease.token.clone());
        *lease.lock().unwrap() = Some((id, token.clone()));
        let started = Instant::now();
        let mut sent = g.episodes_stored;
        while sent < episodes {
            thread::sleep(Duration::from_secs(2));
            if stop.load(Ordering::Relaxed) || lease.lock().unwrap().is_none() {
                break 'trials;
            }
            let due = ((started.elapsed().as_secs_f64() * rate) as u32).min(episodes);
            if due <= sent {
                continue;
            }
            let rows: Vec<_> = (sent + 1..=due).map(|e| synthetic_episode(g.trial.id.0, e, episodes)).collect();
            let t = Instant::now();
            let r = http.post(&format!("{base}/api/leases/{id}/episodes")).header("X-Lease-Token", &token).send_json(EpisodeBatch { episodes: rows });
            tally.ingest_ms.lock().unwrap().push(t.elapsed().as_secs_f64() * 1e3);
            match r.map(|r| r.status().as_u16()) {
                Ok(200) => {
                    tally.rows.fetch_add((due - sent) as u64, Ordering::Relaxed);
                    sent = due;
                }
                Ok(409) => {
                    tally.lost.fetch_add(1, Ordering::Relaxed);
                    *lease.lock().unwrap() = None;
                    continue 'trials;
                }
                _ => {
                    tally.errors.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        if sent >= episodes {
            let _ = http.post(&format!("{base}/api/leases/{id}/complete")).header("X-Lease-Token", &token).send_empty();
        }
        *lease.lock().unwrap() = None;
    }
}

/// Loops over the five figures, the CSV export and summaries at odd intervals.
fn reader(base: &str, sweep: i64, r: u32, stop: &AtomicBool, tally: &Tally) {
    let http = agent();
    let figures = ["waddington", "joint", "reward-boxplots", "violins", "scheduler"];
    let mut i = r as usize;
    while !stop.load(Ordering::Relaxed) {
        let (kind, path) = match i % 8 {
            k @ 0..=4 => ("figure", format!("/api/sweeps/{sweep}/figures/{}.svg", figures[k])),
            5 | 6 => ("summary", format!("/api/sweeps/{sweep}/summary?every={}", 37 + (i * 13) % 400)),
            _ => ("csv", format!("/api/sweeps/{sweep}/episodes.csv")),
        };
        i += 1;
        let t = Instant::now();
        let status = match http.get(&format!("{base}{path}")).call() {
            Ok(mut resp) => {
                let status = resp.status().as_u16();
                let _ = std::io::copy(&mut resp.body_mut().as_reader(), &mut std::io::sink());
                status
            }
            Err(_) => 0,
        };
        tally.reads.lock().unwrap().push((kind, status, t.elapsed().as_secs_f64() * 1e3));
    }
}
