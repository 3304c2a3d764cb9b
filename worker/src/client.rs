//! The worker process: lease trials from a coordinator, run them, stream their metrics back.
//!
//! Each slot is one thread running one trial at a time. While a trial runs, a heartbeat thread
//! renews its lease. Episode metrics are buffered and sent in batches; when the coordinator
//! cannot be reached the batch stays in the buffer, training goes on, and sending is retried
//! with exponential back-off. A checkpoint is uploaded only after every episode it covers has
//! been acknowledged, so the coordinator never holds a checkpoint ahead of its rows. A 409 on
//! any call means the lease is no longer ours (expired and re-leased, cancelled): the slot
//! drops the trial at once. On shutdown (SIGTERM) each slot checkpoints its trial, uploads
//! what it holds and releases the lease, so another worker resumes instead of starting over.
//!
//! Each checkpoint's evaluation replay is uploaded after the checkpoint, and with the trial's
//! last one the policy's safetensors, so the coordinator can offer the final policy.
//!
//! Every call carries the build's lease-protocol version (`X-Waddington-Protocol`); a coordinator
//! that does not lease to it answers the claim with 409 `protocol_mismatch`, and the worker exits
//! naming both versions. A lease whose spec this build cannot read (a newer coordinator's field)
//! is refused with the reason and the slot goes on claiming: the coordinator requeues it for the
//! other workers.
//!
//! Protocol: `api.yaml`, `/api/leases…`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use experiment::protocol::{
    CheckpointReply, ClaimRequest, EpisodeBatch, FailRequest, HeartbeatReply, HeartbeatRequest, IngestReply, LeaseEnd, LeaseEnding, LeaseGrant,
    LeaseHead, LeaseInfo, PolicyReply, ReplayReply, BUILD_HEADER, PROTOCOL_HEADER, PROTOCOL_VERSION, WORKER_HEADER,
};
use experiment::replay::Replay;
use experiment::EpisodeMetrics;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::trial::{run_trial, Checkpoint, Control, TrialError, TrialSink};
use ppo::Policy;

/// The worker's default [`WorkerConfig::checkpoint_interval`]: with a checkpoint every 10
/// episodes a slot would otherwise upload ≈ 130 kB every 1–3 s, which 2,000 slots turn into a
/// write load no single SQLite file sustains (docs/benchmarks.md, `bench fleet`).
pub const DEFAULT_CHECKPOINT_INTERVAL: Duration = Duration::from_secs(30);

/// How a worker behaves; the defaults suit a coordinator on a LAN.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// Base URL of the coordinator, e.g. `http://10.0.0.5:8080`.
    pub server: String,
    /// Bearer worker token, when the coordinator requires one.
    pub token: Option<String>,
    /// Trials run in parallel (one thread each).
    pub slots: usize,
    /// This worker's name in the coordinator's tables.
    pub name: String,
    /// Send metrics once this many episodes are buffered…
    pub batch_episodes: usize,
    /// …or once the oldest buffered episode is this old.
    pub batch_interval: Duration,
    /// Longest wait between retries while the coordinator is unreachable.
    pub max_backoff: Duration,
    /// Longest wait between lease attempts while the queue is empty.
    pub idle_poll: Duration,
    /// Stop when no trial is queued, instead of waiting for more (used by tests and the demo).
    pub exit_when_idle: bool,
    /// Upload a trial's checkpoint at most this often (the runner's others are dropped; the
    /// one taken at shutdown always goes). A lost worker costs at most this much training.
    pub checkpoint_interval: Duration,
}

impl WorkerConfig {
    pub fn new(server: impl Into<String>) -> Self {
        WorkerConfig {
            server: server.into().trim_end_matches('/').to_string(),
            token: None,
            slots: 1,
            name: default_name(),
            batch_episodes: 16,
            batch_interval: Duration::from_secs(2),
            max_backoff: Duration::from_secs(10),
            idle_poll: Duration::from_secs(5),
            exit_when_idle: false,
            checkpoint_interval: DEFAULT_CHECKPOINT_INTERVAL,
        }
    }
}

/// Host name and process id, e.g. `lab-3:4121`.
pub fn default_name() -> String {
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "worker".to_string());
    format!("{host}:{}", std::process::id())
}

#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("the coordinator refused the worker token (401): {0}")]
    Unauthorized(String),
    #[error("the coordinator answered {status} to {what}: {body}")]
    Refused { what: String, status: u16, body: String },
    #[error("the coordinator does not lease to this worker's protocol (worker speaks {PROTOCOL_VERSION}): {0}")]
    ProtocolMismatch(String),
    #[error("slot thread panicked")]
    Panicked,
}

/// The outcome of one call to the coordinator: its answer read as `T` (a protocol reply, or a
/// checkpoint's bytes), or why there is none.
enum Reply<T> {
    Ok(T),
    NoContent,
    /// 409: the lease is not current; drop the trial.
    LeaseLost,
    /// Transport error or 5xx: try again later.
    Unreachable(String),
    Fatal(ClientError),
}

/// The coordinator as the worker sees it.
#[derive(Clone)]
struct Coordinator {
    http: ureq::Agent,
    base: String,
    token: Option<String>,
    /// The name for the worker header: only a printable-ASCII name can travel in a header (the
    /// claim's body carries any name).
    name: Option<String>,
}

impl Coordinator {
    fn new(config: &WorkerConfig) -> Self {
        let http = ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(30))).build().into();
        Coordinator {
            http,
            base: config.server.clone(),
            token: config.token.clone(),
            name: Some(config.name.clone()).filter(|n| n.chars().all(|c| c == ' ' || c.is_ascii_graphic())),
        }
    }

    fn request(&self, method: &str, path: &str, lease: Option<&LeaseInfo>) -> ureq::RequestBuilder<ureq::typestate::WithBody> {
        let url = format!("{}{path}", self.base);
        let mut r = match method {
            "PUT" => self.http.put(&url),
            _ => self.http.post(&url),
        };
        if let Some(t) = &self.token {
            r = r.header("Authorization", &format!("Bearer {t}"));
        }
        if let Some(l) = lease {
            r = r.header("X-Lease-Token", &l.token);
        }
        self.identify(r.header(PROTOCOL_HEADER, &PROTOCOL_VERSION.to_string()))
    }

    /// Adds the worker's name and build (what the coordinator lists in `GET /api/workers`).
    fn identify<B>(&self, r: ureq::RequestBuilder<B>) -> ureq::RequestBuilder<B> {
        let r = r.header(BUILD_HEADER, crate::BUILD);
        match &self.name {
            Some(name) => r.header(WORKER_HEADER, name),
            None => r,
        }
    }

    fn get_bytes(&self, path: &str, lease: &LeaseInfo) -> Reply<Vec<u8>> {
        let mut r = self.identify(
            self.http
                .get(&format!("{}{path}", self.base))
                .header("X-Lease-Token", &lease.token)
                .header(PROTOCOL_HEADER, &PROTOCOL_VERSION.to_string()),
        );
        if let Some(t) = &self.token {
            r = r.header("Authorization", &format!("Bearer {t}"));
        }
        Self::classify(path, r.call(), |body| body.with_config().limit(1 << 30).read_to_vec())
    }

    /// A reply whose 2xx body is the JSON of `T`.
    fn classify_json<T: DeserializeOwned>(what: &str, result: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Reply<T> {
        Self::classify(what, result, |body| body.read_json())
    }

    /// Sorts an answer by what the worker does about it; `read` reads a 2xx body.
    fn classify<T>(
        what: &str,
        result: Result<ureq::http::Response<ureq::Body>, ureq::Error>,
        read: impl FnOnce(&mut ureq::Body) -> Result<T, ureq::Error>,
    ) -> Reply<T> {
        let mut resp = match result {
            Ok(r) => r,
            Err(e) => return Reply::Unreachable(e.to_string()),
        };
        let status = resp.status().as_u16();
        match status {
            204 => Reply::NoContent,
            200..=299 => match read(resp.body_mut()) {
                Ok(v) => Reply::Ok(v),
                // The answer arrived whole but is not the protocol's: asking again cannot help.
                Err(ureq::Error::Json(e)) if !e.is_io() => {
                    Reply::Fatal(ClientError::Refused { what: what.to_string(), status, body: format!("unreadable answer: {e}") })
                }
                Err(e) => Reply::Unreachable(format!("{what}: {e}")),
            },
            409 => {
                let body = resp.body_mut().read_to_string().unwrap_or_default();
                let code = serde_json::from_str::<serde_json::Value>(&body).ok().and_then(|v| v["code"].as_str().map(str::to_string));
                if code.as_deref() == Some("protocol_mismatch") {
                    Reply::Fatal(ClientError::ProtocolMismatch(body))
                } else {
                    Reply::LeaseLost
                }
            }
            500..=599 | 429 | 408 => Reply::Unreachable(format!("{what}: HTTP {status}")),
            _ => {
                let body = resp.body_mut().read_to_string().unwrap_or_default();
                if status == 401 {
                    Reply::Fatal(ClientError::Unauthorized(body))
                } else {
                    Reply::Fatal(ClientError::Refused { what: what.to_string(), status, body })
                }
            }
        }
    }

    fn post_json<T: DeserializeOwned>(&self, path: &str, lease: Option<&LeaseInfo>, body: &impl Serialize) -> Reply<T> {
        Self::classify_json(path, self.request("POST", path, lease).send_json(body))
    }

    /// Reads `/healthz` once at start: a coordinator that does not lease to this build's protocol
    /// is an error now, not at the first claim; one that cannot be reached yet is left to the
    /// slots' retries.
    fn check_protocol(&self) -> Result<(), ClientError> {
        let Ok(mut resp) = self.http.get(&format!("{}/healthz", self.base)).call() else { return Ok(()) };
        let Ok(health) = resp.body_mut().read_json::<serde_json::Value>() else { return Ok(()) };
        let (Some(current), oldest) = (health["protocol"].as_u64(), health["oldest_worker_protocol"].as_u64()) else {
            return Err(ClientError::ProtocolMismatch(format!("the coordinator reports no lease protocol (a build before versions): {health}")));
        };
        let oldest = oldest.unwrap_or(current);
        if !(oldest..=current).contains(&(PROTOCOL_VERSION as u64)) {
            return Err(ClientError::ProtocolMismatch(format!("the coordinator leases to protocols {oldest} to {current}: {health}")));
        }
        tracing::info!(coordinator = %health["version"], protocol = current, "coordinator speaks this worker's protocol");
        Ok(())
    }

    /// A lease (201), or `NoContent` when nothing is queued.
    fn lease(&self, name: &str, slot: usize) -> Reply<Offer> {
        match self.post_json::<serde_json::Value>("/api/leases", None, &ClaimRequest { worker: name.to_string(), slot: slot as u32 }) {
            Reply::Ok(v) => match Offer::read(v) {
                Ok(offer) => Reply::Ok(offer),
                Err(e) => Reply::Fatal(ClientError::Refused { what: "/api/leases".into(), status: 201, body: format!("unreadable lease: {e}") }),
            },
            Reply::NoContent => Reply::NoContent,
            Reply::LeaseLost => Reply::LeaseLost,
            Reply::Unreachable(e) => Reply::Unreachable(e),
            Reply::Fatal(e) => Reply::Fatal(e),
        }
    }

    fn heartbeat(&self, lease: &LeaseInfo, episode: u32) -> Reply<HeartbeatReply> {
        self.post_json(&format!("/api/leases/{}/heartbeat", lease.id), Some(lease), &HeartbeatRequest { episode: Some(episode) })
    }

    fn send_episodes(&self, lease: &LeaseInfo, episodes: &[EpisodeMetrics]) -> Reply<IngestReply> {
        self.post_json(&format!("/api/leases/{}/episodes", lease.id), Some(lease), &EpisodeBatch { episodes: episodes.to_vec() })
    }

    fn get_checkpoint(&self, lease: &LeaseInfo) -> Reply<Vec<u8>> {
        self.get_bytes(&format!("/api/leases/{}/checkpoint", lease.id), lease)
    }

    fn put_checkpoint(&self, lease: &LeaseInfo, checkpoint: &Checkpoint) -> Reply<CheckpointReply> {
        let path = format!("/api/leases/{}/checkpoint?episode={}", lease.id, checkpoint.episodes_done());
        let r = self.request("PUT", &path, Some(lease)).header("Content-Type", "application/octet-stream").send(checkpoint.as_bytes());
        Self::classify_json(&path, r)
    }

    fn put_replay(&self, lease: &LeaseInfo, replay: &Replay) -> Reply<ReplayReply> {
        let path = format!("/api/leases/{}/replays/{}", lease.id, replay.episode);
        Self::classify_json(&path, self.request("PUT", &path, Some(lease)).send_json(replay))
    }

    fn put_policy(&self, lease: &LeaseInfo, episode: u32, policy: &[u8]) -> Reply<PolicyReply> {
        let path = format!("/api/leases/{}/replays/{episode}/policy", lease.id);
        let r = self.request("PUT", &path, Some(lease)).header("Content-Type", "application/octet-stream").send(policy);
        Self::classify_json(&path, r)
    }

    fn end(&self, lease: &LeaseInfo, how: LeaseEnding, reason: Option<&str>) -> Reply<LeaseEnd> {
        let path = format!("/api/leases/{}/{how}", lease.id);
        match reason {
            Some(r) => self.post_json(&path, Some(lease), &FailRequest { reason: r.chars().take(2000).collect() }),
            None => self.post_json(&path, Some(lease), &serde_json::json!({})),
        }
    }
}

/// A claim's answer as this build reads it.
enum Offer {
    Readable(Box<LeaseGrant>),
    /// The lease and trial are readable, the spec is not (a newer coordinator's field, a value
    /// this build's validation refuses): the lease is refused with `reason`.
    Unreadable {
        head: LeaseHead,
        reason: String,
    },
}

impl Offer {
    /// Reads a grant; Err only when not even the lease and trial can be read.
    fn read(v: serde_json::Value) -> Result<Offer, serde_json::Error> {
        let why = match serde_json::from_value::<LeaseGrant>(v.clone()) {
            Ok(grant) => {
                let errors = grant.spec.validate();
                if errors.is_empty() {
                    return Ok(Offer::Readable(Box::new(grant)));
                }
                format!("invalid spec: {}", errors.join("; "))
            }
            Err(e) => format!("unreadable lease: {e}"),
        };
        let head: LeaseHead = serde_json::from_value(v)?;
        let reason = format!("worker build {} (lease protocol {PROTOCOL_VERSION}) cannot run this trial: {why}", env!("CARGO_PKG_VERSION"));
        Ok(Offer::Unreadable { head, reason })
    }
}

/// Exponential back-off from 200 ms up to `max`.
struct Backoff {
    next: Duration,
    max: Duration,
}

impl Backoff {
    fn new(max: Duration) -> Self {
        Backoff { next: Duration::from_millis(200), max }
    }
    /// The delay to wait now; the next one is twice as long, up to `max`.
    fn step(&mut self) -> Duration {
        let now = self.next;
        self.next = (self.next * 2).min(self.max);
        now
    }
    fn wait(&mut self, stop: &AtomicBool) {
        sleep_unless(self.step(), stop);
    }
    fn reset(&mut self) {
        self.next = Duration::from_millis(200);
    }
}

/// Sleeps up to `d`, waking early when `stop` is set.
fn sleep_unless(d: Duration, stop: &AtomicBool) {
    let end = Instant::now() + d;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if now >= end {
            return;
        }
        thread::sleep((end - now).min(Duration::from_millis(50)));
    }
}

/// Runs `config.slots` slots until `shutdown` is set (or, with `exit_when_idle`, until the
/// queue is empty). Returns the first fatal error (e.g. a refused token).
pub fn run(config: WorkerConfig, shutdown: Arc<AtomicBool>) -> Result<(), ClientError> {
    let coordinator = Coordinator::new(&config);
    coordinator.check_protocol()?;
    let handles: Vec<_> = (0..config.slots.max(1))
        .map(|slot| {
            let (c, cfg, stop) = (coordinator.clone(), config.clone(), shutdown.clone());
            thread::Builder::new().name(format!("slot-{slot}")).spawn(move || run_slot(&c, &cfg, slot, &stop)).expect("spawn slot thread")
        })
        .collect();
    let mut first_error = None;
    for h in handles {
        match h.join() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                first_error.get_or_insert(e);
            }
            Err(_) => {
                first_error.get_or_insert(ClientError::Panicked);
            }
        }
    }
    first_error.map_or(Ok(()), Err)
}

fn run_slot(c: &Coordinator, config: &WorkerConfig, slot: usize, shutdown: &AtomicBool) -> Result<(), ClientError> {
    let mut backoff = Backoff::new(config.max_backoff);
    while !shutdown.load(Ordering::Relaxed) {
        match c.lease(&config.name, slot) {
            Reply::Ok(Offer::Readable(lease)) => {
                backoff.reset();
                run_leased(c, config, *lease, shutdown)?;
            }
            Reply::Ok(Offer::Unreadable { head, reason }) => {
                tracing::error!(slot, trial_id = head.trial.id.0, lease = head.lease.id.0, "refusing the lease: {reason}");
                end_lease(c, &head.lease, LeaseEnding::Refuse, Some(&reason), shutdown, config)?;
            }
            Reply::NoContent => {
                if config.exit_when_idle {
                    return Ok(());
                }
                sleep_unless(config.idle_poll, shutdown);
            }
            Reply::Unreachable(e) => {
                tracing::warn!(slot, "coordinator unreachable ({e}); retrying");
                backoff.wait(shutdown);
            }
            Reply::Fatal(e) => return Err(e),
            Reply::LeaseLost => backoff.wait(shutdown),
        }
    }
    Ok(())
}

/// What the heartbeat thread and the slot share about one lease.
struct LeaseFlags {
    /// The coordinator said 409: the lease is gone.
    lost: AtomicBool,
    /// The trial is over on this side: stop heartbeating.
    finished: AtomicBool,
    last_episode: std::sync::atomic::AtomicU32,
}

fn run_leased(c: &Coordinator, config: &WorkerConfig, lease: LeaseGrant, shutdown: &AtomicBool) -> Result<(), ClientError> {
    let trial_id = lease.trial.id;
    match lease.checkpoint.as_ref() {
        Some(c) => tracing::info!(trial_id = trial_id.0, lease = lease.lease.id.0, "leased trial, resuming after episode {}", c.episode),
        None => tracing::info!(trial_id = trial_id.0, lease = lease.lease.id.0, "leased trial, starting at episode 1"),
    }
    let resume = match &lease.checkpoint {
        None => None,
        Some(_) => match fetch_checkpoint(c, &lease.lease, config, shutdown) {
            Ok(ck) => ck,
            // Lease lost or shutting down while fetching: nothing has been done yet.
            Err(()) => return Ok(()),
        },
    };
    // A fork starts from its parent's checkpoint at the boundary, which names the parent's
    // curriculum; one that does not is unusable, and the trial starts over.
    let resume = match (resume, lease.checkpoint.as_ref().and_then(|c| c.forked_from.as_ref())) {
        (Some(mut ck), Some(from)) => match ck.adopt_fork(&from.curriculum, &lease.spec.curriculum.id) {
            Ok(()) => {
                tracing::info!(trial_id = trial_id.0, parent = from.trial_id.0, episode = ck.episodes_done(), "forking from the parent's checkpoint");
                Some(ck)
            }
            Err(e) => {
                tracing::error!(trial_id = trial_id.0, "unusable fork checkpoint, starting the trial over: {e}");
                None
            }
        },
        (resume, _) => resume,
    };

    let flags = Arc::new(LeaseFlags { lost: AtomicBool::new(false), finished: AtomicBool::new(false), last_episode: Default::default() });
    let heartbeat = {
        let (c, flags) = (c.clone(), flags.clone());
        let lease_info = lease.lease.clone();
        thread::spawn(move || heartbeat_loop(&c, &lease_info, &flags))
    };

    let mut sink = UploadSink {
        c,
        lease: &lease.lease,
        config,
        shutdown,
        flags: &flags,
        already_stored: lease.episodes_stored,
        buffer: Vec::new(),
        oldest: None,
        pending_checkpoint: None,
        last_checkpoint: None,
        pending_replays: Vec::new(),
        episodes_total: lease.spec.episodes,
        checkpoint_at: lease.checkpoint_at.clone(),
        backoff: Backoff::new(config.max_backoff),
        next_try: Instant::now(),
        refused: None,
    };
    let mut result = run_trial(&lease.spec, resume.as_ref(), &mut sink);
    // A checkpoint the runner refuses before its first episode (another trial's, a corrupt
    // one) is dropped and the trial starts over: its rows are deterministic, so those already
    // stored are ignored, and this lease's first checkpoint replaces the unusable one.
    if resume.is_some() && flags.last_episode.load(Ordering::Relaxed) == 0 && !flags.lost.load(Ordering::Relaxed) {
        if let Err(e @ (TrialError::CheckpointMismatch(_) | TrialError::BadCheckpoint(_) | TrialError::Ppo(_))) = &result {
            tracing::error!(trial_id = trial_id.0, "unusable checkpoint, starting the trial over: {e}");
            result = run_trial(&lease.spec, None, &mut sink);
        }
    }

    let outcome = match result {
        _ if flags.lost.load(Ordering::Relaxed) => {
            tracing::warn!(trial_id = trial_id.0, "lease lost; dropping the trial");
            Ok(())
        }
        _ if sink.refused.is_some() => {
            let reason = sink.refused.take().unwrap_or_default();
            end_lease(c, &lease.lease, LeaseEnding::Fail, Some(&reason), shutdown, config)
        }
        Ok(end) => {
            // Everything must reach the coordinator before the lease ends.
            if sink.drain_blocking() {
                let how = if end.completed { LeaseEnding::Complete } else { LeaseEnding::Release };
                end_lease(c, &lease.lease, how, None, shutdown, config)
            } else {
                Ok(())
            }
        }
        Err(e) => {
            tracing::error!(trial_id = trial_id.0, "trial failed: {e}");
            end_lease(c, &lease.lease, LeaseEnding::Fail, Some(&e.to_string()), shutdown, config)
        }
    };
    flags.finished.store(true, Ordering::Relaxed);
    let _ = heartbeat.join();
    outcome
}

/// What to resume from: `Ok(Some)` a checkpoint, `Ok(None)` start over, `Err` drop the lease.
fn fetch_checkpoint(c: &Coordinator, lease: &LeaseInfo, config: &WorkerConfig, shutdown: &AtomicBool) -> Result<Option<Checkpoint>, ()> {
    let mut backoff = Backoff::new(config.max_backoff);
    loop {
        match c.get_checkpoint(lease) {
            Reply::Ok(b) => {
                return match Checkpoint::from_bytes(&b) {
                    Ok(ck) => Ok(Some(ck)),
                    // A corrupt checkpoint cannot be resumed from; the trial starts over, and
                    // since its rows are deterministic the re-sent ones are ignored.
                    Err(e) => {
                        tracing::error!("unusable checkpoint, starting the trial over: {e}");
                        Ok(None)
                    }
                };
            }
            Reply::LeaseLost => return Err(()),
            Reply::Fatal(ClientError::Refused { status: 404, .. }) => return Ok(None),
            Reply::Fatal(_) => return Err(()),
            Reply::NoContent | Reply::Unreachable(_) => {
                if shutdown.load(Ordering::Relaxed) {
                    return Err(());
                }
                backoff.wait(shutdown);
            }
        }
    }
}

fn heartbeat_loop(c: &Coordinator, lease: &LeaseInfo, flags: &LeaseFlags) {
    let period = Duration::from_secs_f64((lease.ttl_s / 3.0).clamp(0.2, 30.0));
    loop {
        sleep_unless(period, &flags.finished);
        if flags.finished.load(Ordering::Relaxed) {
            return;
        }
        match c.heartbeat(lease, flags.last_episode.load(Ordering::Relaxed)) {
            Reply::LeaseLost => {
                flags.lost.store(true, Ordering::Relaxed);
                return;
            }
            Reply::Unreachable(e) => tracing::warn!(lease = lease.id.0, "heartbeat failed: {e}"),
            _ => {}
        }
    }
}

/// Whether a checkpoint taken `now` is uploaded: the lease's first, one at least `interval`
/// after the last, and one that must go (`always`: taken when the worker stops, or at a fork).
fn checkpoint_due(last: Option<Instant>, now: Instant, interval: Duration, always: bool) -> bool {
    always || last.is_none_or(|t| now.saturating_duration_since(t) >= interval)
}

/// Ends a lease (complete, release, fail or refuse), retrying while the coordinator is unreachable.
fn end_lease(
    c: &Coordinator,
    lease: &LeaseInfo,
    how: LeaseEnding,
    reason: Option<&str>,
    shutdown: &AtomicBool,
    config: &WorkerConfig,
) -> Result<(), ClientError> {
    let mut backoff = Backoff::new(config.max_backoff);
    // While shutting down, give up after a bounded time: the lease then simply expires.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match c.end(lease, how, reason) {
            Reply::Ok(_) | Reply::NoContent | Reply::LeaseLost => return Ok(()),
            Reply::Fatal(ClientError::Unauthorized(b)) => return Err(ClientError::Unauthorized(b)),
            // "complete" refused (422 incomplete_trial: some row is missing): the coordinator
            // has ended the lease, counted the attempt and requeued (or failed) the trial.
            Reply::Fatal(e) if how == LeaseEnding::Complete => {
                tracing::error!(lease = lease.id.0, "complete refused ({e}); the coordinator requeued the trial");
                return Ok(());
            }
            Reply::Fatal(e) => {
                tracing::error!(lease = lease.id.0, "{how} refused: {e}");
                return Ok(());
            }
            Reply::Unreachable(e) => {
                if shutdown.load(Ordering::Relaxed) && Instant::now() > deadline {
                    tracing::warn!(lease = lease.id.0, "giving up on {how} while shutting down: {e}");
                    return Ok(());
                }
                backoff.wait(&AtomicBool::new(false));
            }
        }
    }
}

/// An upload's fate, as [`UploadSink::settle`] reads a reply.
enum Upload<T> {
    /// Acknowledged, with the coordinator's answer unless it sent none (204).
    Acked(Option<T>),
    /// Not sent (unreachable, or the lease is lost): kept for the next attempt, if any.
    Later,
    /// Refused for what it is: sending it again cannot help.
    Refused(ClientError),
}

impl<T> Upload<T> {
    fn map<U>(self, f: impl FnOnce(T) -> U) -> Upload<U> {
        match self {
            Upload::Acked(v) => Upload::Acked(v.map(f)),
            Upload::Later => Upload::Later,
            Upload::Refused(e) => Upload::Refused(e),
        }
    }
}

/// Episode rows per request: about 250 kB of JSON, far below the coordinator's limits.
const MAX_ROWS_PER_REQUEST: usize = 500;

/// Sends a trial's output to the coordinator as it is produced.
struct UploadSink<'a> {
    c: &'a Coordinator,
    lease: &'a LeaseInfo,
    config: &'a WorkerConfig,
    shutdown: &'a AtomicBool,
    flags: &'a LeaseFlags,
    /// Episodes 1..=this were already stored when the lease began; not re-sent.
    already_stored: u32,
    buffer: Vec<EpisodeMetrics>,
    oldest: Option<Instant>,
    /// The newest checkpoint not yet uploaded; sent after the rows it covers.
    pending_checkpoint: Option<Checkpoint>,
    /// When this lease last queued a checkpoint for upload.
    last_checkpoint: Option<Instant>,
    /// Replays not yet uploaded, oldest first, each with the policy's bytes when it is the
    /// trial's last; sent after the checkpoint.
    pending_replays: Vec<(Replay, Option<Vec<u8>>)>,
    episodes_total: u32,
    /// Episodes whose checkpoint the coordinator needs (forks start there).
    checkpoint_at: Vec<u32>,
    backoff: Backoff,
    /// Earliest time of the next attempt after a failure.
    next_try: Instant,
    /// Why the coordinator refused our rows, if it did; the trial then fails.
    refused: Option<String>,
}

impl UploadSink<'_> {
    /// What an upload's reply means here: acknowledged (with the coordinator's answer, when it
    /// sent one), or not sent. A 409 marks the lease lost; an unreachable coordinator is logged
    /// and the upload stays pending.
    fn settle<T>(&self, what: &str, reply: Reply<T>) -> Upload<T> {
        match reply {
            Reply::Ok(v) => Upload::Acked(Some(v)),
            Reply::NoContent => Upload::Acked(None),
            Reply::LeaseLost => {
                self.flags.lost.store(true, Ordering::Relaxed);
                Upload::Later
            }
            Reply::Unreachable(e) => {
                tracing::warn!(lease = self.lease.id.0, "could not send {what} ({e}); will retry");
                Upload::Later
            }
            Reply::Fatal(e) => Upload::Refused(e),
        }
    }

    /// One attempt to send the buffer, then any pending checkpoint, then the pending replays.
    /// Returns true when nothing is left to send. Marks the lease lost on 409.
    fn try_flush(&mut self) -> bool {
        while !self.buffer.is_empty() {
            // Chunks stay well under the coordinator's batch and body limits, however much
            // piled up during an outage.
            let n = self.buffer.len().min(MAX_ROWS_PER_REQUEST);
            let reply = self.c.send_episodes(self.lease, &self.buffer[..n]);
            match self.settle(&format!("{} episodes", self.buffer.len()), reply) {
                Upload::Acked(_) => {
                    self.buffer.drain(..n);
                    if self.buffer.is_empty() {
                        self.oldest = None;
                    }
                }
                Upload::Later => return false,
                // The coordinator refuses the rows themselves (e.g. a non-finite metric):
                // resending cannot help, so the trial is reported failed.
                Upload::Refused(e) => {
                    tracing::error!(lease = self.lease.id.0, "episodes refused: {e}");
                    self.refused = Some(e.to_string());
                    return false;
                }
            }
        }
        if let Some(ck) = &self.pending_checkpoint {
            match self.settle("the checkpoint", self.c.put_checkpoint(self.lease, ck)) {
                Upload::Acked(reply) => {
                    if let Some(CheckpointReply { stored: false, ignored, episode, .. }) = reply {
                        tracing::warn!(lease = self.lease.id.0, episode, "checkpoint not kept by the coordinator: {ignored:?}");
                    }
                    self.pending_checkpoint = None;
                }
                Upload::Later => return false,
                Upload::Refused(e) => {
                    tracing::error!("checkpoint refused: {e}");
                    self.pending_checkpoint = None;
                }
            }
        }
        while let Some((replay, policy)) = self.pending_replays.first() {
            // The replay first: the policy is stored with it. Both are idempotent, so a retry
            // after a half-done attempt sends both again harmlessly.
            let mut sent = self.settle("a replay", self.c.put_replay(self.lease, replay)).map(|_| ());
            if let (Upload::Acked(_), Some(bytes)) = (&sent, policy) {
                sent = self.settle("a policy", self.c.put_policy(self.lease, replay.episode, bytes)).map(|_| ());
            }
            match sent {
                Upload::Acked(_) => {
                    self.pending_replays.remove(0);
                }
                Upload::Later => return false,
                // A refused replay is not worth failing the trial for; it is dropped.
                Upload::Refused(e) => {
                    tracing::error!("replay refused: {e}");
                    self.pending_replays.remove(0);
                }
            }
        }
        true
    }

    /// What the runner does next: stop when the lease is lost or the coordinator refused our
    /// data, `on_shutdown` when the worker is shutting down, else go on.
    fn next(&self, on_shutdown: Control) -> Control {
        if self.flags.lost.load(Ordering::Relaxed) || self.refused.is_some() {
            Control::Stop
        } else if self.shutdown.load(Ordering::Relaxed) {
            on_shutdown
        } else {
            Control::Continue
        }
    }

    /// Flushes if due, without ever blocking training for long: after a failure the next
    /// attempt waits for the back-off.
    fn flush_if_due(&mut self, force: bool) {
        let due = force || self.buffer.len() >= self.config.batch_episodes || self.oldest.is_some_and(|t| t.elapsed() >= self.config.batch_interval);
        if !due || Instant::now() < self.next_try {
            return;
        }
        if self.try_flush() {
            self.backoff.reset();
        } else {
            self.next_try = Instant::now() + self.backoff.step();
        }
    }

    /// Sends everything, retrying with back-off until it is acknowledged or the lease is lost.
    /// While shutting down it gives up after 30 s (the lease then expires, and the coordinator
    /// still has every row up to its latest checkpoint). Returns true when all was sent.
    fn drain_blocking(&mut self) -> bool {
        let deadline = Instant::now() + Duration::from_secs(30);
        let never = AtomicBool::new(false);
        let mut backoff = Backoff::new(self.config.max_backoff);
        loop {
            if self.try_flush() {
                return true;
            }
            if self.flags.lost.load(Ordering::Relaxed) || self.refused.is_some() {
                return false;
            }
            if self.shutdown.load(Ordering::Relaxed) && Instant::now() > deadline {
                tracing::warn!(lease = self.lease.id.0, "shutting down with {} unsent episodes", self.buffer.len());
                return false;
            }
            backoff.wait(&never);
        }
    }
}

impl TrialSink for UploadSink<'_> {
    fn wants_replays(&self) -> bool {
        true
    }

    fn on_replay(&mut self, replay: &Replay, policy: &Policy) -> Control {
        let last = replay.episode == self.episodes_total;
        self.pending_replays.push((replay.clone(), last.then(|| policy.to_bytes())));
        self.flush_if_due(true);
        // A shutdown that came during the evaluation or the flush is not a stop here: this
        // episode's checkpoint may have been skipped as not due, so the runner goes on to the
        // next episode, which ends with the checkpoint and the stop.
        self.next(Control::Continue)
    }

    fn on_episode(&mut self, metrics: &EpisodeMetrics) -> Control {
        self.flags.last_episode.store(metrics.episode, Ordering::Relaxed);
        if metrics.episode > self.already_stored {
            self.buffer.push(*metrics);
            self.oldest.get_or_insert_with(Instant::now);
        }
        self.flush_if_due(false);
        self.next(Control::CheckpointAndStop)
    }

    /// At a fork's boundary, and at the trial's end: a finished trial's last state is where
    /// another sweep's trials may start (`start_from`).
    fn checkpoint_wanted(&self, episodes_done: u32) -> bool {
        self.checkpoint_at.contains(&episodes_done) || episodes_done == self.episodes_total
    }

    fn on_checkpoint(&mut self, checkpoint: &Checkpoint) -> Control {
        // The one taken at shutdown, the one a fork starts from and the last always go.
        let always = self.shutdown.load(Ordering::Relaxed) || self.checkpoint_wanted(checkpoint.episodes_done());
        let taken = checkpoint_due(self.last_checkpoint, Instant::now(), self.config.checkpoint_interval, always);
        if taken {
            self.pending_checkpoint = Some(checkpoint.clone());
            self.last_checkpoint = Some(Instant::now());
        }
        self.flush_if_due(true);
        // A shutdown that came during the flush still gets this checkpoint: the runner stops
        // after it (below), and the caller drains it with the rows and releases the lease.
        if !taken && self.shutdown.load(Ordering::Relaxed) {
            self.pending_checkpoint = Some(checkpoint.clone());
            self.last_checkpoint = Some(Instant::now());
        }
        self.next(Control::Stop)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_go_at_most_once_per_interval_except_the_first_and_the_last() {
        let (t0, every) = (Instant::now(), Duration::from_secs(30));
        assert!(checkpoint_due(None, t0, every, false), "a lease's first checkpoint goes");
        assert!(!checkpoint_due(Some(t0), t0 + Duration::from_secs(29), every, false));
        assert!(checkpoint_due(Some(t0), t0 + every, every, false));
        assert!(checkpoint_due(Some(t0), t0 + Duration::from_secs(1), every, true), "the one taken at shutdown always goes");
        assert!(checkpoint_due(Some(t0), t0, Duration::ZERO, false), "0 uploads every checkpoint");
    }
}
