//! One file per subcommand family, each owning its flags.

pub mod bench_ingest;
pub mod bench_soak;
pub mod demo;
pub mod serve;
pub mod sim;
pub mod train;
pub mod work;

/// Logs to stderr, filtered by `RUST_LOG` (default `info`).
pub fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
}
