//! `waddington work`: a worker that leases trials from a coordinator.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use worker::client::{self, WorkerConfig};

#[derive(clap::Args)]
pub struct WorkArgs {
    /// Base URL of the coordinator.
    #[arg(long, env = "WADDINGTON_SERVER", hide_env_values = true, default_value = "http://127.0.0.1:8080")]
    pub server: String,
    /// Bearer token the coordinator expects from workers.
    #[arg(long, env = "WADDINGTON_WORKER_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Trials run in parallel, one thread each (default: one per core).
    #[arg(long)]
    pub slots: Option<usize>,
    /// Name shown in the coordinator's tables, followed by `:` and the process id so that two
    /// workers given one name stay apart (default: the host name).
    #[arg(long)]
    pub name: Option<String>,
    /// Send metrics once this many episodes are buffered…
    #[arg(long, default_value_t = 16)]
    pub batch_episodes: usize,
    /// …or once the oldest buffered episode is this many seconds old. Larger batches mean
    /// fewer requests: a cluster of thousands of slots uses 64 and 8 (docs/deploy.md).
    #[arg(long, default_value_t = 2.0)]
    pub batch_interval_s: f64,
    /// Exit when no trial is queued instead of waiting for more.
    #[arg(long)]
    pub exit_when_idle: bool,
    /// Upload a trial's checkpoint at most once per this many seconds (the one taken at
    /// shutdown always goes; 0: every checkpoint the sweep's `checkpoint_every` asks for).
    #[arg(long, default_value_t = worker::client::DEFAULT_CHECKPOINT_INTERVAL.as_secs_f64())]
    pub checkpoint_interval_s: f64,
}

pub fn run(args: WorkArgs) -> anyhow::Result<()> {
    // Before any thread starts: candle's matmuls run single-threaded per slot.
    ppo::init_single_thread();
    super::init_tracing();
    let shutdown = Arc::new(AtomicBool::new(false));
    // SIGTERM / SIGINT: checkpoint, upload, release the leases, exit.
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, shutdown.clone())?;
    }
    let mut config = WorkerConfig::new(args.server);
    config.token = args.token.filter(|t| !t.is_empty());
    config.slots = args.slots.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if let Some(name) = args.name {
        config.name = format!("{name}:{}", std::process::id());
    }
    config.batch_episodes = args.batch_episodes.max(1);
    anyhow::ensure!(
        args.batch_interval_s.is_finite() && args.batch_interval_s > 0.0 && args.batch_interval_s <= 60.0,
        "--batch-interval-s must be a number of seconds above 0 and at most 60"
    );
    config.batch_interval = Duration::from_secs_f64(args.batch_interval_s);
    config.exit_when_idle = args.exit_when_idle;
    anyhow::ensure!(
        args.checkpoint_interval_s.is_finite() && args.checkpoint_interval_s >= 0.0,
        "--checkpoint-interval-s must be a number of seconds, 0 or more"
    );
    config.checkpoint_interval = Duration::from_secs_f64(args.checkpoint_interval_s);
    config.idle_poll = Duration::from_secs(2);
    tracing::info!(server = %config.server, slots = config.slots, name = %config.name, "worker starting");
    client::run(config, shutdown)?;
    tracing::info!("worker stopped");
    Ok(())
}
