//! One file per subcommand family, each owning its flags.

pub mod bench_fleet;
pub mod bench_ingest;
pub mod bench_soak;
pub mod client;
pub mod demo;
pub mod serve;
pub mod sim;
pub mod train;
pub mod work;

/// `--profile`'s parser: one of `Profile::ALL`, so `--help` lists them and a wrong name is
/// refused with the list, from one place.
pub fn profile_parser() -> impl clap::builder::TypedValueParser<Value = experiment::Profile> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(experiment::Profile::ALL.map(experiment::Profile::as_str))
        .map(|name| experiment::Profile::parse(&name).expect("every possible value names a profile"))
}

/// Logs to stderr, filtered by `RUST_LOG` (default `info`).
pub fn init_tracing() {
    init_tracing_at("info");
}

/// Logs to stderr, filtered by `RUST_LOG`, or at `default` when it is unset. Colour only on a
/// terminal, so logs redirected to a file hold plain text.
pub fn init_tracing_at(default: &str) {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    let ansi = std::io::stderr().is_terminal();
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_ansi(ansi).with_writer(std::io::stderr).try_init();
}
