//! The `waddington` package's integration tests, as one test binary (one link instead of
//! eight): each module is one former `tests/*.rs` file and keeps its tests' names.

mod common;

mod api_contract;
mod archive;
mod backup;
mod cli_client;
mod compose_file;
mod csv_reads;
mod dashboard_browser;
mod dashboard_palette;
mod demo;
mod demo_signals;
mod deploy_files;
mod e2e_workers;
mod hypotheses;
mod policy_replay;
mod python_client;
mod server_e2e;
mod train_profiles;
mod worker_skew;
