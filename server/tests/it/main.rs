//! The coordinator's integration tests, as one test binary: `http` drives a real coordinator
//! over loopback HTTP, `store` the store's rules with explicit clocks, `backup` the study's
//! files at a clean stop and in a backup.

mod common;

mod backup;
mod console;
mod http;
mod store;
