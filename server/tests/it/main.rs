//! The coordinator's integration tests, as one test binary: `http` drives a real coordinator
//! over loopback HTTP, `store` the store's rules with explicit clocks.

mod common;

mod console;
mod http;
mod store;
