//! `waddington`: a thin command line over the libraries. Each subcommand parses its flags here
//! (clap derive) and calls one library function.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "waddington", version = worker::BUILD, about = "Curriculum studies of dexterous manipulation: simulator, PPO, coordinator and workers")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Start a coordinator and local workers, run the quick sweep, print where the results are.
    Demo(cli::demo::DemoArgs),
    /// Run one simulated episode with a chosen controller and write a per-step CSV trace.
    Sim(cli::sim::SimArgs),
    /// Run one trial locally and write one CSV row per episode.
    Train(cli::train::TrainArgs),
    /// Run the coordinator.
    Serve(cli::serve::ServeArgs),
    /// Run a worker that leases trials from a coordinator.
    Work(cli::work::WorkArgs),
    /// A client of a coordinator: submit, validate, list, label, watch, cancel, resume, extend,
    /// delete and download sweeps over HTTP (`status` for one).
    #[command(subcommand)]
    Sweep(cli::client::SweepCommand),
    /// The workers a coordinator has heard from, idle and busy.
    Workers(cli::client::ServerArgs),
    /// A consistent copy of a running coordinator's database (`POST /api/backup`), written to
    /// `--out`; `serve --db` that file to restore it.
    Backup(cli::client::BackupArgs),
    /// Benchmarks that print measured figures.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Physics: µs per sub-step and control steps per second under the random controller.
    Sim(cli::sim::BenchSimArgs),
    /// PPO on the Pendulum swing-up: prints `mean_return=<value>` last.
    PpoPendulum(cli::train::BenchPendulumArgs),
    /// A short trial at the paper's PPO settings: prints `samples_per_s=<value>` last.
    Trial(cli::train::BenchTrialArgs),
    /// Coordinator: episode-row ingestion rate and summary latency on a synthetic sweep.
    Ingest(cli::bench_ingest::BenchIngestArgs),
    /// Coordinator under readers: workers' heartbeat latency while figures, CSV and summaries
    /// are read; prints `heartbeat_p99_ms=<v> heartbeat_max_ms=<v> expired=<n>` last.
    Soak(cli::bench_soak::BenchSoakArgs),
    /// Coordinator under a cluster: N simulated worker slots (no physics) against one real
    /// coordinator process; prints `slots=N rows_per_s=… heartbeat_p99_ms=… heartbeat_max_ms=…
    /// expired=… lost=…` last.
    Fleet(cli::bench_fleet::BenchFleetArgs),
}

/// An error ends the process with its message and causes on one line (`Error: a: b`) and exit
/// status 1, never a stack backtrace, whatever RUST_BACKTRACE says.
fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Demo(args) => cli::demo::run(args),
        Command::Sim(args) => cli::sim::run(args),
        Command::Train(args) => cli::train::run(args),
        Command::Serve(args) => cli::serve::run(args),
        Command::Work(args) => cli::work::run(args),
        Command::Sweep(cmd) => cli::client::run(cmd),
        Command::Workers(args) => cli::client::workers(args),
        Command::Backup(args) => cli::client::backup(args),
        Command::Bench(BenchCommand::Sim(args)) => cli::sim::bench(args),
        Command::Bench(BenchCommand::PpoPendulum(args)) => cli::train::bench_pendulum(args),
        Command::Bench(BenchCommand::Trial(args)) => cli::train::bench_trial(args),
        Command::Bench(BenchCommand::Ingest(args)) => cli::bench_ingest::run(args),
        Command::Bench(BenchCommand::Soak(args)) => cli::bench_soak::run(args),
        Command::Bench(BenchCommand::Fleet(args)) => cli::bench_fleet::run(args),
    }
}
