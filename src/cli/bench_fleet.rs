//! `waddington bench fleet`: can one coordinator keep a cluster's slots? One real coordinator
//! process (`waddington serve` on a fresh SQLite file) and N simulated worker slots in this
//! process: no physics; each slot claims a trial, then heartbeats, sends episode batches and
//! uploads checkpoints on the real worker's schedule at a given episode rate, for a fixed time.
//! A pool of client threads serves every slot's calls as they fall due, so the bench measures
//! the coordinator, not thousands of client threads; how late the pool ran is printed too
//! (when it is large, the client, not the coordinator, was the limit).
//!
//! Last line: `slots=N rows_per_s=… heartbeat_p99_ms=… heartbeat_max_ms=… expired=… lost=…`,
//! where `rows_per_s` is the steady state (rows acknowledged per second after the run's first
//! quarter, to compare with the slots' rate), `expired` counts lease calls answered 409 (a lease the coordinator let expire) and
//! `lost` the rows acknowledged to a slot that the coordinator does not hold at the end.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context};
use experiment::protocol::{ClaimRequest, EpisodeBatch, LeaseGrant, PROTOCOL_HEADER, PROTOCOL_VERSION};
use serde_json::json;

use super::bench_ingest::synthetic_episode;

#[derive(clap::Args)]
pub struct BenchFleetArgs {
    /// Simulated worker slots (one trial each).
    #[arg(long, default_value_t = 100)]
    pub slots: u32,
    /// How long the slots run after they have all claimed.
    #[arg(long, default_value_t = 60)]
    pub seconds: u64,
    /// Episodes per second each slot produces (`bench trial`'s samples/s ÷ steps per episode).
    #[arg(long, default_value_t = 10.0)]
    pub episodes_per_s: f64,
    /// A slot sends a batch once this many episodes are buffered…
    #[arg(long, default_value_t = 16)]
    pub batch_episodes: u32,
    /// …or once its oldest buffered episode is this old (the worker's defaults: 16, 2 s).
    #[arg(long, default_value_t = 2.0)]
    pub batch_interval_s: f64,
    /// A slot uploads a checkpoint after every this many episodes (a sweep's `checkpoint_every`).
    #[arg(long, default_value_t = 10)]
    pub checkpoint_every: u32,
    /// …of this many bytes (a 1,000-step learner's checkpoint is ≈ 133 kB)…
    #[arg(long, default_value_t = 133_000)]
    pub checkpoint_bytes: usize,
    /// …at most once per this many seconds (the worker's `--checkpoint-interval-s`).
    #[arg(long, default_value_t = worker::client::DEFAULT_CHECKPOINT_INTERVAL.as_secs_f64())]
    pub checkpoint_interval_s: f64,
    /// Lease TTL the coordinator gives (the slots heartbeat every TTL / 3, as workers do).
    #[arg(long, default_value_t = 60.0)]
    pub ttl_s: f64,
    /// Client threads serving the slots' calls.
    #[arg(long, default_value_t = 64)]
    pub threads: usize,
    /// Database file (default: a fresh file in the temp directory, removed afterwards). Give a
    /// copy of a study's to measure `--backups` on a database of that size.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Take backups (`POST /api/backup`, read to the end) one after another from the run's first
    /// quarter to its end, and report the heartbeats sent while one was being made or sent
    /// apart from the others.
    #[arg(long)]
    pub backups: bool,
}

/// One slot's lease and progress.
#[derive(Default)]
struct Slot {
    lease: Option<(i64, String)>,
    trial: i64,
    /// Episodes "produced" so far are due from this instant at the episode rate.
    started: Option<Instant>,
    /// Episodes the coordinator acknowledged.
    acked: u32,
    checkpointed: u32,
    /// When the slot last uploaded a checkpoint (the first goes at once, as a worker's does).
    last_checkpoint: Option<Instant>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Call {
    Heartbeat,
    Batch,
    Checkpoint,
}

#[derive(Default)]
struct Tally {
    /// When each heartbeat was sent, and how long it took.
    heartbeats: Mutex<Vec<(Instant, f64)>>,
    /// When each backup began and ended.
    backups: Mutex<Vec<(Instant, Instant)>>,
    batch_ms: Mutex<Vec<f64>>,
    checkpoint_ms: Mutex<Vec<f64>>,
    /// How late the client pool started each call (ms after it was due).
    lag_ms: Mutex<Vec<f64>>,
    expired: AtomicU64,
    errors: AtomicU64,
    rows_acked: AtomicU64,
}

/// Calls due, soonest first, and the slots they are for.
struct Schedule {
    queue: Mutex<BinaryHeap<Reverse<(Instant, u32, Call)>>>,
    wake: Condvar,
}

impl Schedule {
    fn push(&self, at: Instant, slot: u32, call: Call) {
        self.queue.lock().unwrap().push(Reverse((at, slot, call)));
        self.wake.notify_one();
    }

    /// Waits for the next due call, or None once `stop` is set.
    fn next(&self, stop: &AtomicBool) -> Option<(Instant, u32, Call)> {
        let mut q = self.queue.lock().unwrap();
        loop {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let now = Instant::now();
            let wait = match q.peek() {
                Some(Reverse((at, _, _))) if *at <= now => return q.pop().map(|Reverse(c)| c),
                Some(Reverse((at, _, _))) => (*at - now).min(Duration::from_millis(100)),
                None => Duration::from_millis(100),
            };
            q = self.wake.wait_timeout(q, wait).unwrap().0;
        }
    }
}

/// A coordinator child process, stopped when dropped.
struct Coordinator(std::process::Child);

impl Drop for Coordinator {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub fn run(args: BenchFleetArgs) -> anyhow::Result<()> {
    super::init_tracing_at("warn");
    if args.slots == 0 || args.episodes_per_s <= 0.0 || args.threads == 0 {
        bail!("--slots, --episodes-per-s and --threads must be positive");
    }
    let (db, temporary) = match &args.db {
        Some(p) => (p.clone(), false),
        None => (std::env::temp_dir().join(format!("waddington-bench-fleet-{}.db", std::process::id())), true),
    };
    let result = fleet(&args, &db);
    if temporary {
        for suffix in ["", "-wal", "-shm"] {
            let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
        }
    }
    result
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(60))).build().into()
}

fn start_coordinator(args: &BenchFleetArgs, db: &std::path::Path) -> anyhow::Result<(Coordinator, String)> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let listen = format!("127.0.0.1:{port}");
    let child = Command::new(std::env::current_exe()?)
        .args(["serve", "--db", &db.display().to_string(), "--listen", &listen, "--lease-ttl-s", &args.ttl_s.to_string()])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .context("starting the coordinator")?;
    let coordinator = Coordinator(child);
    let base = format!("http://{listen}");
    let http = agent();
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end {
        if http.get(&format!("{base}/healthz")).call().is_ok_and(|r| r.status() == 200) {
            return Ok((coordinator, base));
        }
        thread::sleep(Duration::from_millis(100));
    }
    bail!("the coordinator did not answer /healthz within 30 s")
}

fn fleet(args: &BenchFleetArgs, db: &std::path::Path) -> anyhow::Result<()> {
    let (_coordinator, base) = start_coordinator(args, db)?;
    let http = agent();
    // One trial per slot, long enough that none finishes during the run.
    let episodes = ((args.episodes_per_s * args.seconds as f64 * 1.5) as u32 + 100).min(experiment::sweep::MAX_EPISODES);
    let sweep = json!({
        "name": format!("bench-fleet-{}", args.slots), "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"],
        "seeds": args.slots, "episodes": episodes, "steps_per_episode": 1000, "checkpoint_every": args.checkpoint_every,
    });
    let mut r = http.post(&format!("{base}/api/sweeps")).send_json(&sweep)?;
    if r.status() != 201 {
        bail!("sweep refused: {}", r.body_mut().read_to_string()?);
    }
    let sweep_id = r.body_mut().read_json::<serde_json::Value>()?["id"].as_i64().ok_or_else(|| anyhow!("no sweep id"))?;

    let slots: Arc<Vec<Mutex<Slot>>> = Arc::new((0..args.slots).map(|_| Mutex::new(Slot::default())).collect());
    let schedule = Arc::new(Schedule { queue: Mutex::new(BinaryHeap::new()), wake: Condvar::new() });
    let (stop, tally) = (Arc::new(AtomicBool::new(false)), Arc::new(Tally::default()));
    let t = Instant::now();
    claim_all(args, &base, &slots, &schedule)?;
    println!("slots={} claimed in {:.1} s; {} episodes per trial", args.slots, t.elapsed().as_secs_f64(), episodes);

    let pool: Vec<_> = (0..args.threads)
        .map(|_| {
            let (base, slots, schedule, stop, tally) = (base.clone(), slots.clone(), schedule.clone(), stop.clone(), tally.clone());
            let args = Timing::of(args);
            thread::spawn(move || serve_calls(&base, &slots, &schedule, &stop, &tally, &args))
        })
        .collect();
    // The steady state: rows acknowledged per second after the first quarter of the run (the
    // slots start within one batch period, and each holds up to a batch unsent at the end, so a
    // count over the whole run would understate a coordinator that keeps up).
    let run = Duration::from_secs(args.seconds);
    thread::sleep(run / 4);
    let (steady_from, acked_before) = (Instant::now(), tally.rows_acked.load(Ordering::Relaxed));
    let backups = args.backups.then(|| {
        let (base, stop, tally) = (base.clone(), stop.clone(), tally.clone());
        thread::spawn(move || back_up_until(&base, &stop, &tally))
    });
    thread::sleep(run - run / 4);
    let steady_rows_per_s = (tally.rows_acked.load(Ordering::Relaxed) - acked_before) as f64 / steady_from.elapsed().as_secs_f64().max(1e-9);
    stop.store(true, Ordering::Relaxed);
    let stopped = Instant::now();
    // The rows the slots produced by then: what a coordinator that keeps up acknowledges, less
    // each slot's last unsent batch.
    let due: u64 = slots
        .iter()
        .filter_map(|s| s.lock().unwrap().started)
        .map(|start| (stopped.saturating_duration_since(start).as_secs_f64() * args.episodes_per_s) as u64)
        .sum();
    schedule.wake.notify_all();
    for h in pool {
        let _ = h.join();
    }
    if let Some(h) = backups {
        let _ = h.join();
    }

    let stored = http.get(&format!("{base}/api/sweeps/{sweep_id}")).call()?.body_mut().read_json::<serde_json::Value>()?["episodes_done"]
        .as_u64()
        .unwrap_or(0);
    report(args, &tally, stored, due, steady_rows_per_s);
    Ok(())
}

/// Every slot claims its trial (in parallel over the pool's width), and its calls are scheduled
/// from a staggered start, as independent workers would be.
fn claim_all(args: &BenchFleetArgs, base: &str, slots: &Arc<Vec<Mutex<Slot>>>, schedule: &Schedule) -> anyhow::Result<()> {
    let next = AtomicU64::new(0);
    let failures = AtomicU64::new(0);
    thread::scope(|scope| {
        for _ in 0..args.threads.min(args.slots as usize) {
            scope.spawn(|| {
                let http = agent();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed) as u32;
                    if i >= args.slots {
                        return;
                    }
                    let claim = http.post(&format!("{base}/api/leases")).header(PROTOCOL_HEADER, PROTOCOL_VERSION.to_string());
                    let grant: Option<LeaseGrant> = claim
                        .send_json(ClaimRequest { worker: format!("fleet-{i}"), slot: 0 })
                        .ok()
                        .filter(|r| r.status() == 201)
                        .and_then(|mut r| r.body_mut().read_json().ok());
                    let Some(g) = grant else {
                        failures.fetch_add(1, Ordering::Relaxed);
                        continue;
                    };
                    *slots[i as usize].lock().unwrap() = Slot { lease: Some((g.lease.id.0, g.lease.token)), trial: g.trial.id.0, ..Slot::default() };
                }
            });
        }
    });
    if failures.load(Ordering::Relaxed) > 0 {
        bail!("{} of {} claims failed", failures.load(Ordering::Relaxed), args.slots);
    }
    let timing = Timing::of(args);
    let now = Instant::now();
    for i in 0..args.slots {
        // A fixed, well-spread offset per slot within one batch period.
        let offset = timing.batch.mul_f64((i as f64 * 0.618_033_988_75).fract());
        slots[i as usize].lock().unwrap().started = Some(now + offset);
        schedule.push(now + offset + timing.heartbeat.mul_f64((i as f64 * 0.414_213_562).fract()), i, Call::Heartbeat);
        schedule.push(now + offset + timing.batch, i, Call::Batch);
    }
    Ok(())
}

/// The real worker's schedule, from the arguments.
#[derive(Clone)]
struct Timing {
    heartbeat: Duration,
    batch: Duration,
    rate: f64,
    checkpoint_every: u32,
    checkpoint_bytes: usize,
    checkpoint_interval: Duration,
}

impl Timing {
    fn of(args: &BenchFleetArgs) -> Timing {
        let fill = Duration::from_secs_f64(args.batch_episodes.max(1) as f64 / args.episodes_per_s);
        Timing {
            heartbeat: Duration::from_secs_f64((args.ttl_s / 3.0).clamp(0.2, 30.0)),
            batch: fill.min(Duration::from_secs_f64(args.batch_interval_s.max(0.05))),
            rate: args.episodes_per_s,
            checkpoint_every: args.checkpoint_every,
            checkpoint_bytes: args.checkpoint_bytes,
            checkpoint_interval: Duration::from_secs_f64(args.checkpoint_interval_s.max(0.0)),
        }
    }
}

fn serve_calls(base: &str, slots: &[Mutex<Slot>], schedule: &Schedule, stop: &AtomicBool, tally: &Tally, timing: &Timing) {
    let http = agent();
    let checkpoint = vec![0x5Au8; timing.checkpoint_bytes];
    while let Some((due, i, call)) = schedule.next(stop) {
        tally.lag_ms.lock().unwrap().push(due.elapsed().as_secs_f64() * 1e3);
        let (lease, trial, started, acked, checkpointed, last_checkpoint) = {
            let s = slots[i as usize].lock().unwrap();
            (s.lease.clone(), s.trial, s.started, s.acked, s.checkpointed, s.last_checkpoint)
        };
        let (Some((id, token)), Some(started)) = (lease, started) else { continue };
        let t = Instant::now();
        let status = match call {
            Call::Heartbeat => {
                let r = http.post(&format!("{base}/api/leases/{id}/heartbeat")).header("X-Lease-Token", &token).send_json(json!({}));
                let status = r.map(|r| r.status().as_u16()).unwrap_or(0);
                tally.heartbeats.lock().unwrap().push((t, t.elapsed().as_secs_f64() * 1e3));
                schedule.push(due + timing.heartbeat, i, Call::Heartbeat);
                status
            }
            Call::Batch => {
                let produced = (started.elapsed().as_secs_f64() * timing.rate) as u32;
                let rows: Vec<_> = (acked + 1..=produced).map(|e| synthetic_episode(trial, e, u32::MAX)).collect();
                let mut status = 200;
                if !rows.is_empty() {
                    let r = http
                        .post(&format!("{base}/api/leases/{id}/episodes"))
                        .header("X-Lease-Token", &token)
                        .send_json(EpisodeBatch { episodes: rows });
                    status = r.map(|r| r.status().as_u16()).unwrap_or(0);
                    tally.batch_ms.lock().unwrap().push(t.elapsed().as_secs_f64() * 1e3);
                    if status == 200 {
                        tally.rows_acked.fetch_add((produced - acked) as u64, Ordering::Relaxed);
                        slots[i as usize].lock().unwrap().acked = produced;
                        // The worker uploads a checkpoint once the rows it covers are acknowledged,
                        // at most once per interval.
                        let every = timing.checkpoint_every;
                        let interval_over = last_checkpoint.is_none_or(|t| t.elapsed() >= timing.checkpoint_interval);
                        if every > 0 && produced / every > checkpointed / every && interval_over {
                            slots[i as usize].lock().unwrap().last_checkpoint = Some(Instant::now());
                            schedule.push(Instant::now(), i, Call::Checkpoint);
                        }
                    }
                }
                schedule.push(due + timing.batch, i, Call::Batch);
                status
            }
            Call::Checkpoint => {
                let episode = acked / timing.checkpoint_every * timing.checkpoint_every;
                let r = http
                    .put(&format!("{base}/api/leases/{id}/checkpoint?episode={episode}"))
                    .header("X-Lease-Token", &token)
                    .header("Content-Type", "application/octet-stream")
                    .send(&laid_out_checkpoint(episode, &checkpoint)[..]);
                let status = r.map(|r| r.status().as_u16()).unwrap_or(0);
                tally.checkpoint_ms.lock().unwrap().push(t.elapsed().as_secs_f64() * 1e3);
                if status == 200 {
                    slots[i as usize].lock().unwrap().checkpointed = episode;
                }
                status
            }
        };
        match status {
            200 => {}
            409 => {
                tally.expired.fetch_add(1, Ordering::Relaxed);
                slots[i as usize].lock().unwrap().lease = None;
            }
            _ => {
                tally.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// Backups one after another until `stop`; each one's start and end in the tally.
fn back_up_until(base: &str, stop: &AtomicBool, tally: &Tally) {
    let http = agent();
    while !stop.load(Ordering::Relaxed) {
        let began = Instant::now();
        let copied = http
            .post(&format!("{base}/api/backup"))
            .header("Content-Type", "application/json")
            .send(&b"{}"[..])
            .ok()
            .filter(|r| r.status() == 200)
            .and_then(|mut r| std::io::copy(&mut r.body_mut().with_config().limit(u64::MAX).reader(), &mut std::io::sink()).ok());
        if copied.is_none() {
            tally.errors.fetch_add(1, Ordering::Relaxed);
            thread::sleep(Duration::from_millis(100));
            continue;
        }
        tally.backups.lock().unwrap().push((began, Instant::now()));
    }
}

fn report(args: &BenchFleetArgs, tally: &Tally, stored: u64, due: u64, steady_rows_per_s: f64) {
    let sorted = |m: &Mutex<Vec<f64>>| {
        let mut v = m.lock().unwrap().clone();
        v.sort_by(f64::total_cmp);
        v
    };
    let pct = |v: &[f64], p: f64| if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p).round() as usize] };
    let heartbeats = tally.heartbeats.lock().unwrap().clone();
    let backups = tally.backups.lock().unwrap().clone();
    let during = |at: Instant| backups.iter().any(|(from, to)| (*from..*to).contains(&at));
    let ms_sorted = |keep: &dyn Fn(Instant) -> bool| {
        let mut v: Vec<f64> = heartbeats.iter().filter(|(at, _)| keep(*at)).map(|(_, ms)| *ms).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let hb = ms_sorted(&|_| true);
    let (batch, ck, lag) = (sorted(&tally.batch_ms), sorted(&tally.checkpoint_ms), sorted(&tally.lag_ms));
    let acked = tally.rows_acked.load(Ordering::Relaxed);
    let wanted = args.slots as f64 * args.episodes_per_s;
    println!(
        "rows: produced={due} acknowledged={acked} stored={stored}; produced_per_s={:.0} (the slots' rate: {wanted:.0})",
        due as f64 / args.seconds as f64
    );
    println!(
        "batches={} batch_p50_ms={:.1} batch_p99_ms={:.1} batch_max_ms={:.1}",
        batch.len(),
        pct(&batch, 0.5),
        pct(&batch, 0.99),
        pct(&batch, 1.0)
    );
    println!(
        "checkpoints={} checkpoint_p50_ms={:.1} checkpoint_p99_ms={:.1} checkpoint_max_ms={:.1}",
        ck.len(),
        pct(&ck, 0.5),
        pct(&ck, 0.99),
        pct(&ck, 1.0)
    );
    println!("heartbeats={} heartbeat_p50_ms={:.1} errors={}", hb.len(), pct(&hb, 0.5), tally.errors.load(Ordering::Relaxed));
    println!(
        "client_lag_p50_ms={:.1} client_lag_p99_ms={:.1} client_lag_max_ms={:.1} (the pool's own delay)",
        pct(&lag, 0.5),
        pct(&lag, 0.99),
        pct(&lag, 1.0)
    );
    if args.backups {
        // Outside: from the first backup's start on, so both sets share the run's steady part.
        let first = backups.first().map(|b| b.0);
        let (inside, outside) = (ms_sorted(&|at| during(at)), ms_sorted(&|at| !during(at) && first.is_some_and(|f| at >= f)));
        let mut took: Vec<f64> = backups.iter().map(|(from, to)| (*to - *from).as_secs_f64() * 1e3).collect();
        took.sort_by(f64::total_cmp);
        println!(
            "backups={} backup_p50_ms={:.0} backup_max_ms={:.0}; heartbeats during a backup={} p99_ms={:.1} max_ms={:.1}; outside={} p99_ms={:.1} max_ms={:.1}",
            took.len(),
            pct(&took, 0.5),
            pct(&took, 1.0),
            inside.len(),
            pct(&inside, 0.99),
            pct(&inside, 1.0),
            outside.len(),
            pct(&outside, 0.99),
            pct(&outside, 1.0)
        );
    }
    println!(
        "slots={} rows_per_s={:.0} heartbeat_p99_ms={:.1} heartbeat_max_ms={:.1} expired={} lost={}",
        args.slots,
        steady_rows_per_s,
        pct(&hb, 0.99),
        pct(&hb, 1.0),
        tally.expired.load(Ordering::Relaxed),
        acked.saturating_sub(stored)
    );
}

/// `state` as a checkpoint taken after `episode` episodes is laid out (an 8-byte length, the JSON
/// header naming its episodes, then the learner's state; `experiment::protocol::checkpoint_episodes_done`),
/// so the coordinator stores it as it stores a real worker's.
fn laid_out_checkpoint(episode: u32, state: &[u8]) -> Vec<u8> {
    let header = format!(r#"{{"format":"waddington-trial-checkpoint/1","episodes_done":{episode}}}"#);
    experiment::protocol::lay_out_checkpoint(header.as_bytes(), state)
}
