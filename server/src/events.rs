//! Progress for the dashboard: an in-memory ingestion rate per sweep, and a broadcast of
//! server-sent events (`sweep` status snapshots, at most once a second per changed sweep,
//! `trial` state changes as they happen, and `deleted` when a sweep is deleted). A `sweep` event carries the sweep's definition only
//! when the definition is new or changed (created, extended by seeds); otherwise the counts,
//! rates, state and labels, ≈ 0.5 kB instead of ≈ 3 kB.

use std::collections::{HashMap, HashSet, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::json;
use tokio::sync::broadcast;

use crate::model::{SweepId, SweepState, TrialChange};
use crate::store::SweepStatus;
use crate::AppState;

/// Window over which throughput is measured.
const RATE_WINDOW: Duration = Duration::from_secs(60);

#[derive(Debug, Clone)]
pub struct Event {
    /// SSE event name: "sweep", "trial" or "deleted".
    pub kind: &'static str,
    pub data: serde_json::Value,
}

#[derive(Clone)]
pub struct Events {
    tx: broadcast::Sender<Event>,
    inner: Arc<Mutex<Inner>>,
    /// The workers heard from (what `workers_connected` counts).
    pub workers: crate::workers::Workers,
}

#[derive(Default)]
struct Inner {
    dirty: HashSet<SweepId>,
    /// Sweeps whose next event carries their definition.
    definitions: HashSet<SweepId>,
    /// Per sweep, a counter bumped by every change (rows, trial states, cancel): what cached
    /// figures are keyed by.
    versions: HashMap<SweepId, u64>,
    /// Per sweep, (when, episodes newly stored) samples within the window.
    rates: HashMap<SweepId, VecDeque<(Instant, u64)>>,
    /// Open event streams per client address.
    streams: HashMap<std::net::IpAddr, usize>,
}

/// One client's hold on an event stream; let go when dropped.
pub struct ClientStream {
    events: Events,
    client: Option<std::net::IpAddr>,
}

impl Drop for ClientStream {
    fn drop(&mut self) {
        let Some(ip) = self.client else { return };
        let mut inner = self.events.lock();
        if let Some(n) = inner.streams.get_mut(&ip) {
            *n -= 1;
            if *n == 0 {
                inner.streams.remove(&ip);
            }
        }
    }
}

impl Default for Events {
    fn default() -> Self {
        Self::new()
    }
}

impl Events {
    pub fn new() -> Self {
        let (tx, _) = broadcast::channel(1024);
        Events { tx, inner: Arc::new(Mutex::new(Inner::default())), workers: crate::workers::Workers::new(60.0) }
    }

    /// With this registry of workers (its window is the lease TTL).
    pub fn with_workers(self, workers: crate::workers::Workers) -> Self {
        Events { workers, ..self }
    }

    pub fn subscribe(&self) -> broadcast::Receiver<Event> {
        self.tx.subscribe()
    }

    /// Open event streams.
    pub fn subscribers(&self) -> usize {
        self.tx.receiver_count()
    }

    /// A stream for `client` unless it holds `cap` already (an unknown client is not counted).
    /// `client` is a [`client_key`].
    pub fn client_stream(&self, client: Option<std::net::IpAddr>, cap: usize) -> Option<ClientStream> {
        if let Some(ip) = client {
            let mut inner = self.lock();
            let n = inner.streams.entry(ip).or_insert(0);
            if *n >= cap {
                return None;
            }
            *n += 1;
        }
        Some(ClientStream { events: self.clone(), client })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The sweep changed: a status event goes out at the next tick.
    pub fn touch(&self, sweep: SweepId) {
        let mut inner = self.lock();
        inner.dirty.insert(sweep);
        *inner.versions.entry(sweep).or_default() += 1;
    }

    /// The sweep's definition is new or changed: its next status event carries it.
    pub fn definition_changed(&self, sweep: SweepId) {
        self.lock().definitions.insert(sweep);
        self.touch(sweep);
    }

    /// The sweep's version in this process (see `Inner::versions`).
    pub fn version(&self, sweep: SweepId) -> u64 {
        self.lock().versions.get(&sweep).copied().unwrap_or(0)
    }

    /// `n` episodes of `sweep` were newly stored.
    pub fn episodes_stored(&self, sweep: SweepId, n: u64) {
        let mut inner = self.lock();
        inner.dirty.insert(sweep);
        if n > 0 {
            *inner.versions.entry(sweep).or_default() += 1;
            let now = Instant::now();
            let q = inner.rates.entry(sweep).or_default();
            q.push_back((now, n));
            while q.front().is_some_and(|(t, _)| now.duration_since(*t) > RATE_WINDOW) {
                q.pop_front();
            }
        }
    }

    /// Episodes per second stored for `sweep` over the last minute (or since the first sample).
    pub fn throughput(&self, sweep: SweepId) -> f64 {
        let inner = self.lock();
        let Some(q) = inner.rates.get(&sweep) else { return 0.0 };
        let now = Instant::now();
        let recent: Vec<_> = q.iter().filter(|(t, _)| now.duration_since(*t) <= RATE_WINDOW).collect();
        let Some(first) = recent.first() else { return 0.0 };
        let total: u64 = recent.iter().map(|(_, n)| n).sum();
        let span = now.duration_since(first.0).as_secs_f64().max(1.0);
        total as f64 / span
    }

    /// Fills in throughput, ETA (none while no worker runs the sweep's trials) and the workers
    /// connected to the coordinator (at least those running this sweep's trials).
    pub fn with_rates(&self, mut status: SweepStatus) -> SweepStatus {
        let heard = self.workers.connected(crate::store::now_s()) as i64;
        status.workers_connected = status.workers_running.max(heard);
        let rate = self.throughput(status.id);
        status.throughput_episodes_per_s = rate;
        let remaining = (status.episodes_total - status.episodes_done).max(0) as f64;
        status.eta_s = match status.state {
            // No ETA while no worker holds one of its trials: the rate of the last minute is
            // of workers that may be gone.
            SweepState::Queued | SweepState::Running if rate > 0.0 && status.workers_running > 0 => Some(remaining / rate),
            SweepState::Queued | SweepState::Running => None,
            SweepState::Done | SweepState::Failed | SweepState::Cancelled => Some(0.0),
        };
        status
    }

    pub fn trial_changed(&self, c: &TrialChange, worker: Option<&str>) {
        self.touch(c.sweep_id);
        let _ = self.tx.send(Event {
            kind: "trial",
            data: json!({"sweep_id": c.sweep_id, "trial_id": c.trial_id, "state": c.state, "attempts": c.attempts, "worker": worker}),
        });
    }

    /// The sweep is gone: a `deleted` event at once, and nothing more about it.
    pub fn sweep_deleted(&self, sweep: SweepId) {
        {
            let mut inner = self.lock();
            inner.dirty.remove(&sweep);
            inner.definitions.remove(&sweep);
            inner.rates.remove(&sweep);
            // Cached figures are keyed by the version: a bump leaves none of the sweep's current.
            *inner.versions.entry(sweep).or_default() += 1;
        }
        let _ = self.tx.send(Event { kind: "deleted", data: json!({ "sweep_id": sweep }) });
    }

    fn take_dirty(&self) -> Vec<SweepId> {
        self.lock().dirty.drain().collect()
    }

    fn send_status(&self, mut status: SweepStatus) {
        if !self.lock().definitions.remove(&status.id) {
            status.definition = serde_json::Value::Null;
        }
        if let Ok(data) = serde_json::to_value(&status) {
            let _ = self.tx.send(Event { kind: "sweep", data });
        }
    }
}

/// Once a second, a status event for every sweep that changed.
pub async fn progress_loop(state: AppState) {
    let mut shutdown = state.shutdown.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_secs(1)) => {}
            _ = shutdown.wait_for(|s| *s) => return,
        }
        for id in state.events.take_dirty() {
            if let Ok(status) = state.store.sweep_status(id).await {
                state.events.send_status(state.events.with_rates(status));
            }
        }
    }
}

/// Who counts as one client for the per-client stream limit: every loopback address is one
/// client (a local process can connect from any of 127.0.0.0/8), an IPv6 address counts by its
/// /64 (what one host is usually given), an IPv4-mapped address as its IPv4 address.
pub fn client_key(ip: std::net::IpAddr) -> std::net::IpAddr {
    use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};
    let ip = match ip {
        IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
        v4 => v4,
    };
    match ip {
        _ if ip.is_loopback() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(v6) => {
            let s = v6.segments();
            IpAddr::V6(Ipv6Addr::new(s[0], s[1], s[2], s[3], 0, 0, 0, 0))
        }
        v4 => v4,
    }
}

#[cfg(test)]
mod client_key_tests {
    use super::client_key;

    #[test]
    fn loopback_addresses_are_one_client_and_ipv6_counts_by_its_64() {
        let key = |s: &str| client_key(s.parse().unwrap()).to_string();
        assert_eq!(key("127.0.0.1"), "127.0.0.1");
        assert_eq!(key("127.0.0.9"), "127.0.0.1");
        assert_eq!(key("::1"), "127.0.0.1");
        assert_eq!(key("::ffff:127.0.0.5"), "127.0.0.1");
        assert_eq!(key("::ffff:10.1.2.3"), "10.1.2.3");
        assert_eq!(key("10.1.2.3"), "10.1.2.3");
        assert_eq!(key("2001:db8:1:2:aaaa::1"), key("2001:db8:1:2:bbbb::7"));
        assert_ne!(key("2001:db8:1:2::1"), key("2001:db8:1:3::1"));
    }
}
