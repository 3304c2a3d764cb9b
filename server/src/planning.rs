//! Where a sweep's definition is resolved, expanded into trials and its forks planned: on a
//! blocking thread, one plan at a time.
//!
//! A definition of 10,000 trials with 16-phase custom curricula fits in 12 kB of JSON and takes
//! seconds of CPU and hundreds of megabytes to expand and plan (measured in round four of
//! docs/hardening.md: 4–7 s and 635 MB for one). On the async runtime that stalled every
//! request, heartbeats and row uploads included; three at once took 1.2 GB. Here the work runs
//! off the runtime, and one plan at a time (the others wait their turn), so the memory it takes
//! is that of the largest definition the limits allow, once.

use std::sync::LazyLock;

use tokio::sync::Semaphore;

/// One plan at a time, across validate, create and extend.
static TURN: LazyLock<Semaphore> = LazyLock::new(|| Semaphore::new(1));

/// Runs `work` on a blocking thread once it is this plan's turn. A panic in it is raised here,
/// in the caller's task (a handler's becomes the JSON 500 every panic gets).
pub async fn off_runtime<T: Send + 'static>(work: impl FnOnce() -> T + Send + 'static) -> T {
    let _turn = TURN.acquire().await.expect("the planning semaphore is never closed");
    match tokio::task::spawn_blocking(work).await {
        Ok(t) => t,
        Err(e) => std::panic::resume_unwind(e.into_panic()),
    }
}
