//! The coordinator: sweeps over HTTP, leases to workers, idempotent ingestion of episode
//! metrics into SQLite, incremental summaries and the study's figures.
//!
//! Shape (axum examples'): [`router`] builds the whole HTTP surface from an [`AppState`],
//! layers are composed in one place, [`start`] binds, runs background tasks (lease expiry,
//! progress events) and shuts down on SIGINT/SIGTERM, leaving the database file whole (its WAL
//! checkpointed into it). Errors are one [`ApiError`] enum.
//!
//! **Architecture Invariant:** the SQL lives in [`store`], which knows nothing of HTTP;
//! handlers in [`routes`] only translate HTTP to store calls, and a `StoreError` becomes an
//! [`ApiError`] only there. Worker endpoints never return another trial's data. The worker
//! protocol's messages are `experiment::protocol`'s, shared with the worker.

pub mod archive;
pub mod backup;
pub mod csv;
pub mod dblock;
pub mod error;
pub mod events;
pub mod extract;
pub mod guard;
pub mod looks;
pub mod model;
pub mod planning;
pub mod reads;
pub mod routes;
pub mod store;
pub mod summary;
pub mod vocabulary;
pub mod workers;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::DefaultBodyLimit;
use axum::routing::{any, get, post, put};
use axum::Router;
use tokio::net::TcpListener;
use tokio::sync::watch;
use tower_http::services::ServeDir;
use tower_http::trace::TraceLayer;

pub use error::ApiError;
use events::Events;
use store::{LeasePolicy, Store};

/// Every route, as (method, path) in api.yaml's spelling. The router below must serve exactly
/// these; a test compares this list with api.yaml and with the live router.
pub const ROUTES: &[(&str, &str)] = &[
    ("get", "/healthz"),
    ("get", "/api/vocabulary"),
    ("get", "/api/sweeps"),
    ("post", "/api/sweeps"),
    ("post", "/api/sweeps/validate"),
    ("post", "/api/sweeps/import"),
    ("get", "/api/sweeps/{id}"),
    ("delete", "/api/sweeps/{id}"),
    ("patch", "/api/sweeps/{id}"),
    ("post", "/api/sweeps/{id}/cancel"),
    ("post", "/api/sweeps/{id}/resume"),
    ("post", "/api/sweeps/{id}/seeds"),
    ("post", "/api/sweeps/{id}/prune"),
    ("get", "/api/sweeps/{id}/trials"),
    ("get", "/api/sweeps/{id}/episodes.csv"),
    ("get", "/api/sweeps/{id}/summary"),
    ("get", "/api/sweeps/{id}/claims"),
    ("get", "/api/sweeps/{id}/claims.md"),
    ("get", "/api/sweeps/{id}/archive"),
    ("get", "/api/sweeps/{id}/figures/{name}"),
    ("get", "/api/trials/{id}"),
    ("get", "/api/trials/{id}/episodes"),
    ("get", "/api/trials/{id}/replays"),
    ("get", "/api/trials/{id}/replays/{episode}"),
    ("get", "/api/trials/{id}/policy.safetensors"),
    ("get", "/api/events"),
    ("get", "/api/workers"),
    ("post", "/api/leases"),
    ("post", "/api/leases/{id}/heartbeat"),
    ("post", "/api/leases/{id}/episodes"),
    ("put", "/api/leases/{id}/checkpoint"),
    ("get", "/api/leases/{id}/checkpoint"),
    ("put", "/api/leases/{id}/replays/{episode}"),
    ("put", "/api/leases/{id}/replays/{episode}/policy"),
    ("post", "/api/leases/{id}/complete"),
    ("post", "/api/leases/{id}/release"),
    ("post", "/api/leases/{id}/fail"),
    ("post", "/api/leases/{id}/refuse"),
    ("post", "/api/backup"),
];

/// How the coordinator runs.
#[derive(Debug, Clone)]
pub struct Config {
    pub db: PathBuf,
    pub listen: SocketAddr,
    pub worker_token: Option<String>,
    pub admin_token: Option<String>,
    /// When set, every GET under `/api/` but the workers' (`/api/leases…`) needs it (or the
    /// admin token) as a bearer token or the `waddington_read` cookie; `/healthz` and the
    /// dashboard's files stay open.
    pub read_token: Option<String>,
    pub lease_ttl: Duration,
    pub max_attempts: u32,
    /// The dashboard's static files, served at `/` when given.
    pub web_dir: Option<PathBuf>,
    /// Largest JSON body accepted.
    pub max_body_bytes: usize,
    /// Largest checkpoint accepted.
    pub max_checkpoint_bytes: usize,
    /// Largest sweep archive `POST /api/sweeps/import` accepts.
    pub max_archive_bytes: u64,
    /// Most open event streams (`GET /api/events`); more are answered 503 `busy`.
    pub max_event_subscribers: usize,
    /// Most open event streams from one client address; more are answered 429.
    pub max_event_streams_per_client: usize,
    /// An event stream ends after this long (the browser's EventSource reconnects), so no
    /// connection holds a subscriber slot forever.
    pub event_stream_max: Duration,
    /// How long a client may take to send a request's headers before its connection is closed
    /// (a slow-loris client holds no more than a socket for this long).
    pub header_read_timeout: Duration,
    /// Who checkpoints the WAL: the coordinator, or a replicator such as Litestream
    /// ([`store::WalCheckpoints`]).
    pub wal_checkpoints: store::WalCheckpoints,
}

impl Config {
    pub fn new(db: PathBuf, listen: SocketAddr) -> Self {
        Config {
            db,
            listen,
            worker_token: None,
            admin_token: None,
            read_token: None,
            lease_ttl: Duration::from_secs(60),
            max_attempts: 3,
            web_dir: None,
            max_body_bytes: 4 << 20,
            max_checkpoint_bytes: 64 << 20,
            max_archive_bytes: 16 << 30,
            max_event_subscribers: 64,
            max_event_streams_per_client: 8,
            event_stream_max: Duration::from_secs(600),
            header_read_timeout: Duration::from_secs(10),
            wal_checkpoints: store::WalCheckpoints::Coordinator,
        }
    }

    /// Refuses to expose an unauthenticated coordinator beyond this machine.
    pub fn check_exposure(&self) -> Result<(), ApiError> {
        let missing = self.worker_token.as_deref().is_none_or(str::is_empty) || self.admin_token.as_deref().is_none_or(str::is_empty);
        if !self.listen.ip().is_loopback() && missing {
            return Err(ApiError::Internal(format!(
                "refusing to listen on non-loopback {} without both a worker token and an admin token \
                 (--worker-token/WADDINGTON_WORKER_TOKEN, --admin-token/WADDINGTON_ADMIN_TOKEN)",
                self.listen
            )));
        }
        Ok(())
    }
}

/// Shared by every handler.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    pub config: Arc<Config>,
    pub events: Events,
    /// Limits and caches the figures, summaries and CSV exports.
    pub heavy: reads::HeavyReads,
    /// Flips to true when the server shuts down, so long-lived streams end.
    pub shutdown: watch::Receiver<bool>,
    /// The one backup at a time ([`backup`]).
    pub backups: backup::Backups,
}

/// The whole HTTP surface.
pub fn router(state: AppState) -> Router {
    use routes::*;
    let api = Router::new()
        .route("/healthz", get(healthz))
        .route("/api/vocabulary", get(vocabulary))
        .route("/api/sweeps", get(list_sweeps).post(create_sweep))
        .route("/api/sweeps/validate", post(validate_sweep))
        .route(archive::routes::IMPORT_PATH, post(archive::routes::import))
        .route("/api/sweeps/{id}", get(sweep_status).delete(delete_sweep).patch(label_sweep))
        .route("/api/sweeps/{id}/resume", post(resume_sweep))
        .route("/api/sweeps/{id}/seeds", post(extend_sweep))
        .route("/api/sweeps/{id}/cancel", post(cancel_sweep))
        .route("/api/sweeps/{id}/prune", post(prune_sweep))
        .route("/api/sweeps/{id}/trials", get(sweep_trials).layer(gzip()))
        .route("/api/sweeps/{id}/episodes.csv", get(episodes_csv).layer(gzip()))
        .route("/api/sweeps/{id}/summary", get(summary).layer(gzip()))
        .route("/api/sweeps/{id}/claims", get(sweep_claims))
        .route("/api/sweeps/{id}/claims.md", get(sweep_claims_md))
        .route("/api/sweeps/{id}/archive", get(archive::routes::export))
        .route("/api/sweeps/{id}/figures/{name}", get(figure).layer(gzip()))
        .route("/api/trials/{id}", get(trial))
        .route("/api/trials/{id}/episodes", get(trial_episodes).layer(gzip()))
        .route("/api/trials/{id}/replays", get(trial_replays))
        .route("/api/trials/{id}/replays/{episode}", get(trial_replay))
        .route("/api/trials/{id}/policy.safetensors", get(trial_policy))
        .route("/api/events", get(events_stream))
        .route("/api/workers", get(list_workers))
        .route("/api/leases", post(claim_lease))
        .route("/api/leases/{id}/heartbeat", post(heartbeat))
        .route("/api/leases/{id}/episodes", post(post_episodes))
        .route("/api/leases/{id}/checkpoint", get(get_checkpoint).put(put_checkpoint).layer(DefaultBodyLimit::max(state.config.max_checkpoint_bytes)))
        .route("/api/leases/{id}/replays/{episode}", put(put_replay).layer(DefaultBodyLimit::max(state.config.max_checkpoint_bytes)))
        .route("/api/leases/{id}/replays/{episode}/policy", put(put_policy).layer(DefaultBodyLimit::max(state.config.max_checkpoint_bytes)))
        .route("/api/leases/{id}/complete", post(complete))
        .route("/api/leases/{id}/release", post(release))
        .route("/api/leases/{id}/fail", post(fail))
        .route("/api/leases/{id}/refuse", post(refuse))
        .route(backup::PATH, post(backup::backup))
        .route("/api", any(no_route))
        .route("/api/{*rest}", any(no_route))
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(state.config.max_body_bytes))
        .layer(axum::middleware::from_fn_with_state(state.clone(), routes::note_worker))
        .layer(axum::middleware::from_fn(request_timeout));
    let app = match &state.config.web_dir {
        Some(dir) => {
            let files = ServeDir::new(dir).append_index_html_on_directories(true);
            api.fallback(move |req: axum::extract::Request| static_file(files.clone(), req))
        }
        None => api.fallback(no_route),
    };
    let app = app.layer(axum::middleware::from_fn_with_state(state.clone(), guard::check_read_token));
    catch_panics(app.layer(axum::middleware::from_fn_with_state(state.clone(), guard::check_host_and_origin)))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// gzip, for a client that accepts it, on the large text answers: the CSV export (a study's
/// 29.7 MB as 8.6 MB at this level, in the same 1.5 s; the default level saves another 7 % for
/// four times the CPU), a sweep's trials and summary, a trial's rows, figures. Not on
/// the event stream (each event must reach the browser as it happens), checkpoints, policies
/// and backups (binary, and a backup announces its length). A body cut off stays cut off: the
/// encoder passes the error on, and the gzip stream is left without its end.
fn gzip() -> tower_http::compression::CompressionLayer {
    tower_http::compression::CompressionLayer::new().quality(tower_http::CompressionLevel::Fastest)
}

/// The longest file name (bytes) of the usual file systems (ext4, XFS, APFS, NTFS: 255).
const MAX_FILE_NAME_BYTES: usize = 255;

/// A file of the dashboard's directory; any path it cannot open (missing, a name too long for
/// the file system, not a file) is a JSON 404, never a 500.
async fn static_file(mut files: ServeDir, req: axum::extract::Request) -> axum::response::Response {
    use axum::response::IntoResponse;
    use tower_service::Service;
    let path = req.uri().path().to_string();
    // A segment no file system has a name for is not asked of it (ServeDir logs an ERROR for
    // each, so anyone could fill the log).
    if path.split('/').any(|segment| segment.len() > MAX_FILE_NAME_BYTES) {
        return ApiError::NoRoute(path).into_response();
    }
    match files.call(req).await {
        Ok(resp) if !resp.status().is_server_error() && resp.status() != axum::http::StatusCode::NOT_FOUND => resp.map(axum::body::Body::new),
        _ => ApiError::NoRoute(path).into_response(),
    }
}

/// Answers a handler's panic with a JSON 500 instead of closing the connection. A panic inside
/// a store transaction drops the transaction uncommitted, so nothing half-written is kept.
pub fn catch_panics<S: Clone + Send + Sync + 'static>(app: Router<S>) -> Router<S> {
    app.layer(tower_http::catch_panic::CatchPanicLayer::custom(error::panic_response))
}

/// A running coordinator (for tests and the CLI).
pub struct Running {
    pub addr: SocketAddr,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<std::io::Result<()>>,
    /// This coordinator's hold on its database ([`dblock`]).
    _lock: dblock::DbLock,
}

impl Running {
    /// Stops accepting, ends event streams, waits for in-flight requests, then checkpoints the
    /// WAL into the database file and closes it ([`store::Store::close_at_rest`]): after a
    /// clean stop the `.db` alone holds the study (unless a replicator checkpoints, as
    /// `Config::wal_checkpoints` says).
    pub async fn shutdown(self) -> std::io::Result<()> {
        let _ = self.stop.send(true);
        self.task.await.unwrap_or_else(|e| Err(std::io::Error::other(e)))
    }

    /// Waits until the server stops by itself (a signal), as cleanly as [`Running::shutdown`].
    pub async fn wait(self) -> std::io::Result<()> {
        self.task.await.unwrap_or_else(|e| Err(std::io::Error::other(e)))
    }
}

/// Opens the database, binds, and serves in the background until [`Running::shutdown`] or a
/// SIGINT/SIGTERM.
pub async fn start(config: Config) -> Result<Running, ApiError> {
    config.check_exposure()?;
    let lock = dblock::DbLock::acquire(&config.db, config.listen)?;
    let policy = LeasePolicy { ttl_s: config.lease_ttl.as_secs_f64(), max_attempts: config.max_attempts.max(1) as i64 };
    let store = Store::open_with(&config.db, policy, config.wal_checkpoints).await?;
    let extended = store.extend_active_leases(store::now_s()).await?;
    if extended > 0 {
        tracing::info!(leases = extended, "gave active leases a fresh TTL after start-up");
    }
    let listener = TcpListener::bind(config.listen).await.map_err(|e| ApiError::Internal(format!("bind {}: {e}", config.listen)))?;
    let addr = listener.local_addr().map_err(|e| ApiError::Internal(e.to_string()))?;
    let (stop, shutdown) = watch::channel(false);
    let events = Events::new().with_workers(workers::Workers::new(config.lease_ttl.as_secs_f64()));
    let state = AppState {
        store: store.clone(),
        config: Arc::new(config),
        events: events.clone(),
        heavy: Default::default(),
        shutdown: shutdown.clone(),
        backups: Default::default(),
    };

    tokio::spawn(expiry_loop(state.clone()));
    // A look reached while no coordinator was serving is taken now.
    let for_looks = store.clone();
    tokio::spawn(async move { looks::advance_all(&for_looks, store::now_s()).await });
    tokio::spawn(events::progress_loop(state.clone()));

    let header_read_timeout = state.config.header_read_timeout;
    let db = state.config.db.clone();
    let app = router(state);
    let mut on_stop = shutdown.clone();
    let stop_for_signal = stop.clone();
    tokio::spawn(async move {
        tokio::select! {
            _ = shutdown_signal() => { let _ = stop_for_signal.send(true); }
            _ = on_stop.wait_for(|s| *s) => {}
        }
    });
    let task = tokio::spawn(async move {
        let served = serve_http1(listener, app, header_read_timeout, shutdown).await;
        // Nothing is served any more: leave the .db file whole.
        let mut wal = db.clone().into_os_string();
        wal.push("-wal");
        let wal_bytes = std::fs::metadata(&wal).map_or(0, |m| m.len());
        match store.close_at_rest().await {
            Ok(None) => tracing::info!(
                db = %db.display(),
                wal_bytes,
                "WAL left to the replicator at the stop (external checkpoints): restore from the replica, or copy the .db with its -wal"
            ),
            Ok(Some(r)) if r.busy => tracing::warn!(
                db = %db.display(),
                wal_frames = r.wal_frames,
                checkpointed = r.checkpointed,
                "another connection kept the WAL from being checkpointed whole at the stop; copy the -wal file with the .db"
            ),
            Ok(Some(_)) => tracing::info!(db = %db.display(), wal_bytes, "WAL checkpointed at the stop: the .db file alone holds the study"),
            Err(e) => tracing::warn!(db = %db.display(), error = %e, "the WAL checkpoint at the stop failed; copy the -wal file with the .db"),
        }
        served
    });
    tracing::info!(%addr, "coordinator listening");
    Ok(Running { addr, stop, task, _lock: lock })
}

/// The accept loop: axum's `serve`, plus the header-read timeout, which needs hyper's timer
/// (`axum::serve` sets none). On `stop`, stops accepting, lets every connection finish its
/// in-flight request, and returns when all are closed.
async fn serve_http1(listener: TcpListener, app: Router, header_read_timeout: Duration, mut stop: watch::Receiver<bool>) -> std::io::Result<()> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let (open_tx, mut open_rx) = tokio::sync::mpsc::channel::<()>(1);
    loop {
        let (stream, peer) = tokio::select! {
            r = listener.accept() => match r {
                Ok(conn) => conn,
                Err(e) => {
                    // Out of file descriptors and the like: wait instead of spinning.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = stopped(&mut stop) => break,
        };
        let _ = stream.set_nodelay(true);
        let app = app.clone();
        let service = hyper::service::service_fn(move |req: hyper::Request<hyper::body::Incoming>| {
            let mut app = app.clone();
            let mut req = req.map(axum::body::Body::new);
            // The client's address, for the per-client cap on event streams.
            req.extensions_mut().insert(axum::extract::ConnectInfo(peer));
            tower_service::Service::call(&mut app, req)
        });
        let (mut stop, open) = (stop.clone(), open_tx.clone());
        tokio::spawn(async move {
            let _open = open;
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder.timer(TokioTimer::new()).header_read_timeout(header_read_timeout);
            let conn = builder.serve_connection(TokioIo::new(stream), service).with_upgrades();
            tokio::pin!(conn);
            tokio::select! {
                _ = conn.as_mut() => return,
                _ = stopped(&mut stop) => conn.as_mut().graceful_shutdown(),
            }
            let _ = conn.await;
        });
    }
    drop(listener);
    drop(open_tx);
    // Every connection task holds a sender; recv answers None once the last one is gone.
    let _ = open_rx.recv().await;
    Ok(())
}

/// Resolves once `stop` turns true (without holding its borrow across the await).
async fn stopped(stop: &mut watch::Receiver<bool>) {
    let _ = stop.wait_for(|s| *s).await;
}

/// How long a request may take before it is answered 503 `timeout` (streamed bodies — the
/// CSV export, the event stream — only need their headers out within it; a backup, one at a
/// time, is not timed: see [`backup::PATH`]).
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(30);

async fn request_timeout(req: axum::extract::Request, next: axum::middleware::Next) -> axum::response::Response {
    use axum::response::IntoResponse;
    if req.uri().path() == backup::PATH || archive::routes::is_archive_path(req.uri().path()) {
        return next.run(req).await;
    }
    match tokio::time::timeout(REQUEST_TIMEOUT, next.run(req)).await {
        Ok(response) => response,
        Err(_) => ApiError::Timeout(REQUEST_TIMEOUT.as_secs()).into_response(),
    }
}

/// Resolves on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = terminate => {},
    }
}

/// Requeues the trials of expired leases, a few times per TTL.
async fn expiry_loop(state: AppState) {
    let period = (state.config.lease_ttl / 4).clamp(Duration::from_millis(50), Duration::from_secs(5));
    let mut shutdown = state.shutdown.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(period) => {}
            _ = shutdown.wait_for(|s| *s) => return,
        }
        match state.store.expire_stale(store::now_s()).await {
            Ok(changes) => {
                for c in changes {
                    tracing::info!(trial = c.trial_id.0, state = %c.state, attempts = c.attempts, "lease expired");
                    state.events.trial_changed(&c, None);
                }
            }
            Err(e) => tracing::warn!(error = %e, "lease expiry pass failed"),
        }
    }
}
