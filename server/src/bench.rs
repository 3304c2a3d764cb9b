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
    /// Go through a real coordinator on a loopback port (JSON over HTTP/1.1 keep-alive)
    /// instead of calling the store directly.
    pub http: bool,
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
    let started = Instant::now();
    let rows = if config.http { ingest_over_http(&config, store.clone()).await? } else { ingest_direct(&config, &store).await? };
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

async fn ingest_direct(config: &BenchConfig, store: &Store) -> Result<u64, ApiError> {
    let total = config.episodes;
    let batch = config.batch.max(1);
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
    Ok(rows)
}

/// The same work through the HTTP surface: one keep-alive connection per worker task.
async fn ingest_over_http(config: &BenchConfig, store: Store) -> Result<u64, ApiError> {
    use std::sync::Arc;
    let (stop, shutdown) = tokio::sync::watch::channel(false);
    let mut server_config = crate::Config::new(config.db.clone(), "127.0.0.1:0".parse().expect("address"));
    server_config.lease_ttl = Duration::from_secs(3600);
    let state = crate::AppState { store, config: Arc::new(server_config), events: crate::events::Events::new(), shutdown };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.map_err(|e| ApiError::Internal(e.to_string()))?;
    let addr = listener.local_addr().map_err(|e| ApiError::Internal(e.to_string()))?;
    let app = crate::router(state);
    let mut on_stop = stop.subscribe();
    let server = tokio::spawn(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = on_stop.wait_for(|s| *s).await;
            })
            .await
    });
    let total = config.episodes;
    let batch = config.batch.max(1);
    let mut tasks = Vec::new();
    for w in 0..config.workers.max(1) {
        tasks.push(tokio::spawn(async move {
            let mut conn = RawHttp::connect(addr).await?;
            let mut rows = 0u64;
            loop {
                let (status, body) = conn.call("POST", "/api/leases", None, &format!("{{\"worker\": \"bench-{w}\", \"slot\": 0}}")).await?;
                if status == 204 {
                    return Ok::<u64, ApiError>(rows);
                }
                let grant: serde_json::Value = serde_json::from_slice(&body).map_err(|e| ApiError::Internal(format!("claim answer: {e}")))?;
                let (lease, token, trial) = (grant["lease"]["id"].as_i64().unwrap_or(0), grant["lease"]["token"].as_str().unwrap_or("").to_string(), grant["trial"]["id"].as_i64().unwrap_or(0));
                let mut next = 1;
                while next <= total {
                    let end = (next + batch - 1).min(total);
                    let episodes: Vec<EpisodeMetrics> = (next..=end).map(|e| synthetic_episode(trial, e, total)).collect();
                    let json = serde_json::to_string(&serde_json::json!({ "episodes": episodes })).map_err(|e| ApiError::Internal(e.to_string()))?;
                    let (status, body) = conn.call("POST", &format!("/api/leases/{lease}/episodes"), Some(&token), &json).await?;
                    if status != 200 {
                        return Err(ApiError::Internal(format!("episodes answered {status}: {}", String::from_utf8_lossy(&body))));
                    }
                    let r: serde_json::Value = serde_json::from_slice(&body).map_err(|e| ApiError::Internal(e.to_string()))?;
                    rows += r["inserted"].as_u64().unwrap_or(0);
                    next = end + 1;
                }
                // An empty body: the handler reads none, and an unread body would end the keep-alive.
                conn.call("POST", &format!("/api/leases/{lease}/complete"), Some(&token), "").await?;
            }
        }));
    }
    let mut rows = 0;
    let mut failure = None;
    for t in tasks {
        match t.await.map_err(|e| ApiError::Internal(e.to_string())).and_then(|r| r) {
            Ok(n) => rows += n,
            Err(e) => failure = Some(e),
        }
    }
    let _ = stop.send(true);
    let _ = server.await;
    failure.map_or(Ok(rows), Err)
}

/// A minimal HTTP/1.1 keep-alive client, enough for the benchmark's JSON calls.
struct RawHttp {
    stream: tokio::io::BufReader<tokio::net::TcpStream>,
}

impl RawHttp {
    async fn connect(addr: std::net::SocketAddr) -> Result<Self, ApiError> {
        let stream = tokio::net::TcpStream::connect(addr).await.map_err(|e| ApiError::Internal(e.to_string()))?;
        let _ = stream.set_nodelay(true);
        Ok(RawHttp { stream: tokio::io::BufReader::new(stream) })
    }

    async fn call(&mut self, method: &str, path: &str, lease_token: Option<&str>, json: &str) -> Result<(u16, Vec<u8>), ApiError> {
        use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt};
        let io = |e: std::io::Error| ApiError::Internal(format!("bench http: {e}"));
        let token = lease_token.map(|t| format!("x-lease-token: {t}\r\n")).unwrap_or_default();
        let head = format!(
            "{method} {path} HTTP/1.1\r\nhost: bench\r\ncontent-type: application/json\r\n{token}content-length: {}\r\n\r\n",
            json.len()
        );
        let s = self.stream.get_mut();
        s.write_all(head.as_bytes()).await.map_err(io)?;
        s.write_all(json.as_bytes()).await.map_err(io)?;
        let mut line = String::new();
        self.stream.read_line(&mut line).await.map_err(io)?;
        let status: u16 = line.split_whitespace().nth(1).and_then(|c| c.parse().ok()).ok_or_else(|| ApiError::Internal(format!("bad status line {line:?}")))?;
        let mut length = 0usize;
        loop {
            line.clear();
            self.stream.read_line(&mut line).await.map_err(io)?;
            let l = line.trim_end();
            if l.is_empty() {
                break;
            }
            if let Some((k, v)) = l.split_once(':') {
                if k.eq_ignore_ascii_case("content-length") {
                    length = v.trim().parse().unwrap_or(0);
                }
            }
        }
        let mut body = vec![0u8; length];
        self.stream.read_exact(&mut body).await.map_err(io)?;
        Ok((status, body))
    }
}
