//! The workers a coordinator has heard from, in memory: every claim (busy or idle: an idle
//! worker claims every few seconds) and every successful lease call that names its worker
//! (`X-Waddington-Worker`) is a contact — from a name heard before, or the name the lease was
//! claimed under (so a header cannot add a worker that never claimed). What `GET /api/workers` lists and what
//! `workers_connected` counts; after a restart it refills within one claim interval, and the
//! trials a worker holds come from the store, not from here.

use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex};

use serde::Serialize;

/// At most this many workers are remembered; past it, the longest silent are forgotten.
const MAX_WORKERS: usize = 10_000;

/// What is known of one worker from its calls.
#[derive(Debug, Clone, Serialize)]
pub struct WorkerSeen {
    pub name: String,
    /// Slots it has claimed for.
    pub slots: BTreeSet<u32>,
    /// Its lease-protocol version and build, as its last call gave them.
    pub protocol: Option<u32>,
    pub build: Option<String>,
    /// Unix time (s) of its first and latest contact.
    pub first_contact_at: f64,
    pub last_contact_at: f64,
}

#[derive(Clone)]
pub struct Workers {
    inner: Arc<Mutex<HashMap<String, WorkerSeen>>>,
    /// A worker is connected while its latest contact is at most this old (s): the lease TTL.
    pub window_s: f64,
}

impl Workers {
    pub fn new(window_s: f64) -> Self {
        Workers { inner: Arc::default(), window_s }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, WorkerSeen>> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Records a contact from `name` (and, when known, the slot it claims for).
    pub fn contact(&self, name: &str, slot: Option<u32>, protocol: Option<u32>, build: Option<&str>, now: f64) {
        let mut all = self.lock();
        if !all.contains_key(name) && all.len() >= MAX_WORKERS {
            if let Some(oldest) = all.values().min_by(|a, b| a.last_contact_at.total_cmp(&b.last_contact_at)).map(|w| w.name.clone()) {
                all.remove(&oldest);
            }
        }
        let w = all.entry(name.to_string()).or_insert_with(|| WorkerSeen {
            name: name.to_string(),
            slots: BTreeSet::new(),
            protocol: None,
            build: None,
            first_contact_at: now,
            last_contact_at: now,
        });
        w.last_contact_at = w.last_contact_at.max(now);
        w.slots.extend(slot);
        if protocol.is_some() {
            w.protocol = protocol;
        }
        if let Some(b) = build {
            w.build = Some(b.chars().take(64).collect());
        }
    }

    /// Whether `name` is remembered.
    pub fn knows(&self, name: &str) -> bool {
        self.lock().contains_key(name)
    }

    /// Every worker remembered, most recent contact first.
    pub fn snapshot(&self) -> Vec<WorkerSeen> {
        let mut all: Vec<WorkerSeen> = self.lock().values().cloned().collect();
        all.sort_by(|a, b| b.last_contact_at.total_cmp(&a.last_contact_at).then_with(|| a.name.cmp(&b.name)));
        all
    }

    /// Workers heard from within the window.
    pub fn connected(&self, now: f64) -> usize {
        self.lock().values().filter(|w| now - w.last_contact_at <= self.window_s).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contacts_merge_per_name_and_age_out_of_the_window() {
        let w = Workers::new(60.0);
        w.contact("a", Some(0), Some(2), Some("0.1.0"), 100.0);
        w.contact("a", Some(1), None, None, 130.0);
        w.contact("b", Some(0), Some(2), None, 150.0);
        let all = w.snapshot();
        assert_eq!(all.iter().map(|x| x.name.as_str()).collect::<Vec<_>>(), ["b", "a"]);
        assert_eq!(all[1].slots.iter().copied().collect::<Vec<_>>(), [0, 1]);
        assert_eq!(
            (all[1].protocol, all[1].build.as_deref(), all[1].first_contact_at, all[1].last_contact_at),
            (Some(2), Some("0.1.0"), 100.0, 130.0)
        );
        assert_eq!(w.connected(150.0), 2);
        assert_eq!(w.connected(195.0), 1, "a's last contact is 65 s old");
    }
}
