//! `waddington serve`: the coordinator.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;

#[derive(clap::Args)]
pub struct ServeArgs {
    /// SQLite database file (created if missing; WAL journal beside it, checkpointed into it at
    /// a clean stop unless --external-checkpoints).
    #[arg(long, default_value = "waddington.db")]
    pub db: PathBuf,
    /// Address to listen on. A non-loopback address needs both tokens.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Bearer token workers must present (leases, metrics, checkpoints).
    #[arg(long, env = "WADDINGTON_WORKER_TOKEN", hide_env_values = true)]
    pub worker_token: Option<String>,
    /// Bearer token needed to change sweeps: create, validate, label, cancel, resume, extend,
    /// delete and prune; and to back up the database (`POST /api/backup`).
    #[arg(long, env = "WADDINGTON_ADMIN_TOKEN", hide_env_values = true)]
    pub admin_token: Option<String>,
    /// Bearer token (or `waddington_read` cookie) every read of `/api/…` needs, when set;
    /// `/healthz`, the dashboard's files and the workers' calls stay as they are.
    #[arg(long, env = "WADDINGTON_READ_TOKEN", hide_env_values = true)]
    pub read_token: Option<String>,
    /// Most event streams one client address may hold open.
    #[arg(long, default_value_t = 8)]
    pub max_event_streams_per_client: usize,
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
    /// Largest sweep archive `sweep import` may upload, in bytes (it is spooled to disk beside
    /// the database, then checked whole before anything is stored).
    #[arg(long, default_value_t = 16 << 30)]
    pub max_archive_bytes: u64,
    /// Seconds after which an event stream is ended (browsers' EventSource reconnects at once).
    #[arg(long, default_value_t = 600)]
    pub event_stream_max_s: u64,
    /// Leave the WAL's checkpoints to a replicator that runs them, such as Litestream: SQLite's
    /// automatic checkpoint is turned off and the clean stop runs none (so the `.db` alone is
    /// no longer the whole study after it). Run it only with the replicator: without one the
    /// `-wal` file grows until the coordinator stops.
    #[arg(long)]
    pub external_checkpoints: bool,
}

pub(super) fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread().enable_all().build().context("tokio runtime")
}

pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    super::init_tracing();
    let mut config = server::Config::new(args.db, args.listen);
    config.worker_token = args.worker_token.filter(|t| !t.is_empty());
    config.admin_token = args.admin_token.filter(|t| !t.is_empty());
    config.read_token = args.read_token.filter(|t| !t.is_empty());
    config.max_event_streams_per_client = args.max_event_streams_per_client.max(1);
    anyhow::ensure!(args.lease_ttl_s.is_finite() && args.lease_ttl_s > 0.0, "--lease-ttl-s must be a positive number of seconds");
    config.lease_ttl = Duration::from_secs_f64(args.lease_ttl_s);
    config.max_attempts = args.max_attempts.max(1);
    config.max_body_bytes = args.max_body_bytes;
    config.max_checkpoint_bytes = args.max_checkpoint_bytes;
    config.max_archive_bytes = args.max_archive_bytes;
    config.event_stream_max = std::time::Duration::from_secs(args.event_stream_max_s);
    if args.external_checkpoints {
        config.wal_checkpoints = server::store::WalCheckpoints::External;
    }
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
