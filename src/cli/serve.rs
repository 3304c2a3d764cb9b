//! `waddington serve` (the coordinator) and `waddington bench ingest`.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;

#[derive(clap::Args)]
pub struct ServeArgs {
    /// SQLite database file (created if missing; WAL journal beside it).
    #[arg(long, default_value = "waddington.db")]
    pub db: PathBuf,
    /// Address to listen on. A non-loopback address needs both tokens.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Bearer token workers must present (leases, metrics, checkpoints).
    #[arg(long, env = "WADDINGTON_WORKER_TOKEN", hide_env_values = true)]
    pub worker_token: Option<String>,
    /// Bearer token needed to create and cancel sweeps.
    #[arg(long, env = "WADDINGTON_ADMIN_TOKEN", hide_env_values = true)]
    pub admin_token: Option<String>,
    /// Seconds a lease lives without a heartbeat.
    #[arg(long, default_value_t = 60.0)]
    pub lease_ttl_s: f64,
    /// Failed attempts (expired or failed leases) after which a trial is failed.
    #[arg(long, default_value_t = 3)]
    pub max_attempts: u32,
    /// The dashboard's directory, served at `/` (default: the repository's web/ when present).
    #[arg(long)]
    pub web_dir: Option<PathBuf>,
    /// Largest JSON request body, in bytes.
    #[arg(long, default_value_t = 4 << 20)]
    pub max_body_bytes: usize,
    /// Largest checkpoint upload, in bytes.
    #[arg(long, default_value_t = 64 << 20)]
    pub max_checkpoint_bytes: usize,
}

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
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread().enable_all().build().context("tokio runtime")
}

pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    super::init_tracing();
    let mut config = server::Config::new(args.db, args.listen);
    config.worker_token = args.worker_token.filter(|t| !t.is_empty());
    config.admin_token = args.admin_token.filter(|t| !t.is_empty());
    anyhow::ensure!(args.lease_ttl_s.is_finite() && args.lease_ttl_s > 0.0, "--lease-ttl-s must be a positive number of seconds");
    config.lease_ttl = Duration::from_secs_f64(args.lease_ttl_s);
    config.max_attempts = args.max_attempts.max(1);
    config.max_body_bytes = args.max_body_bytes;
    config.max_checkpoint_bytes = args.max_checkpoint_bytes;
    config.web_dir = args.web_dir.or_else(|| {
        let repo_web = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/web"));
        repo_web.is_dir().then_some(repo_web)
    });
    runtime()?.block_on(async move {
        let running = server::start(config).await.map_err(|e| anyhow::anyhow!("{e}"))?;
        // Scripts and tests read the address from this line (useful with port 0).
        println!("listening on http://{}", running.addr);
        let _ = std::io::stdout().flush();
        running.wait().await.context("server")?;
        tracing::info!("coordinator stopped");
        Ok(())
    })
}

pub fn bench_ingest(args: BenchIngestArgs) -> anyhow::Result<()> {
    // Per-trial info lines would swamp the figures; RUST_LOG still wins.
    if std::env::var_os("RUST_LOG").is_none() {
        std::env::set_var("RUST_LOG", "warn");
    }
    super::init_tracing();
    if let (Some(sweep), Some(db)) = (args.summary_of, &args.db) {
        let mut ms = runtime()?.block_on(server::bench::time_summary(db, sweep, args.summary_runs)).map_err(|e| anyhow::anyhow!("{e}"))?;
        ms.sort_by(f64::total_cmp);
        println!("summary_ms_median={:.1} summary_ms_max={:.1}", ms[ms.len() / 2], ms[ms.len() - 1]);
        return Ok(());
    }
    let (db, temporary) = match args.db {
        Some(p) => (p, false),
        None => (std::env::temp_dir().join(format!("waddington-bench-ingest-{}.db", std::process::id())), true),
    };
    let config = server::bench::BenchConfig {
        db: db.clone(),
        trials: args.trials,
        episodes: args.episodes,
        batch: args.batch,
        workers: args.workers,
        summary_runs: args.summary_runs,
        http: args.http,
    };
    let report = runtime()?.block_on(server::bench::run(config)).map_err(|e| anyhow::anyhow!("{e}"));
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
    Ok(())
}
