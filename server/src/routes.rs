//! HTTP handlers: each translates a request into one store call and the answer into JSON.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::http::{header, StatusCode, Uri};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use experiment::protocol::{
    CheckpointReply, ClaimRequest, EpisodeBatch, FailRequest, HeartbeatReply, HeartbeatRequest, IngestReply, LeaseEnd, LeaseEnding,
};
use experiment::replay::{CheckedFrames, Replay};
use experiment::sweep::{FieldError, SweepRequest};
use futures_util::stream::Stream;
use serde::Deserialize;
use serde_json::json;

use crate::error::ApiError;
use crate::extract::{AdminAuth, ApiJson, ApiPath, ApiQuery, LeaseToken, NoQuery, NotCrossSite, OptionalJson, RawJson, WorkerAuth, WorkerProtocol};
use crate::model::{LeaseId, SweepId, SweepState, TrialChange, TrialId, TrialState};
use crate::store::{now_s, LeaseEnded, StoreError, SweepStatus, TrialRow};
use crate::{summary, AppState};

type ApiResult<T> = Result<T, ApiError>;

pub async fn healthz(_: NoQuery, State(state): State<AppState>) -> ApiResult<Json<serde_json::Value>> {
    state.store.ping().await?;
    use experiment::protocol::{OLDEST_WORKER_PROTOCOL, PROTOCOL_VERSION};
    Ok(Json(json!({
        "ok": true,
        "version": env!("CARGO_PKG_VERSION"),
        "protocol": PROTOCOL_VERSION,
        "oldest_worker_protocol": OLDEST_WORKER_PROTOCOL,
    })))
}

/// The study's names, colours and presets for the dashboard ([`crate::vocabulary`]).
pub async fn vocabulary(_: NoQuery) -> Json<&'static crate::vocabulary::Vocabulary> {
    Json(crate::vocabulary::vocabulary())
}

pub async fn no_route(uri: Uri) -> ApiError {
    ApiError::NoRoute(uri.path().to_string())
}

pub async fn method_not_allowed() -> ApiError {
    ApiError::MethodNotAllowed
}

// ----- sweeps -----

pub async fn create_sweep(
    _: AdminAuth,
    State(state): State<AppState>,
    RawJson(text, req): RawJson<SweepRequest>,
) -> ApiResult<(StatusCode, Json<serde_json::Value>)> {
    crate::extract::refuse_duplicate_keys(text.as_bytes())?;
    let labels = req.labels();
    let def = crate::planning::off_runtime(move || req.resolve()).await.map_err(ApiError::Invalid)?;
    let id = state.store.create_labelled_sweep(&def, &labels, now_s()).await?;
    state.events.definition_changed(id);
    // As the store planned the forks: the status reads them back.
    let status = state.store.sweep_status(id).await?;
    tracing::info!(sweep = id.0, name = %def.name, trials = def.trial_count(), "sweep created");
    Ok((
        StatusCode::CREATED,
        Json(json!({
            "id": id,
            "name": def.name,
            "trials": def.trial_count(),
            "episodes_total": def.trial_count() * def.episodes as u64,
            "episodes_simulated": status.episodes_simulated,
            // As stored: with the hypotheses' registration, if any.
            "definition": status.definition,
        })),
    ))
}

/// What a sweep would be, stored nowhere: its trials, episodes and samples, what forks save,
/// and the core-hours at the measured rate. The same checks and errors as creating it.
pub async fn validate_sweep(
    _: AdminAuth,
    State(state): State<AppState>,
    RawJson(text, req): RawJson<SweepRequest>,
) -> ApiResult<Json<serde_json::Value>> {
    use experiment::sweep::ESTIMATED_SAMPLES_PER_CORE_S;
    crate::extract::refuse_duplicate_keys(text.as_bytes())?;
    let (def, trials, forks) = crate::planning::off_runtime(move || {
        let def = req.resolve()?;
        let trials = def.expand();
        let forks = def.forks(&trials);
        Ok((def, trials, forks))
    })
    .await
    .map_err(ApiError::Invalid)?;
    // Trials that start from another sweep's: which, or the refusal creating it would give.
    let starts = match def.start_from {
        Some(from) => Some(state.store.plan_start(from, &trials).await?),
        None => None,
    };
    let episodes_total = trials.len() as u64 * def.episodes as u64;
    let started: u64 = def.start_from.map_or(0, |f| f.episode as u64 * trials.len() as u64);
    let shared: u64 = forks.iter().flatten().map(|f| f.episode as u64).sum::<u64>() + started;
    let steps = def.steps_per_episode as u64;
    let samples_simulated = (episodes_total - shared) * steps;
    let listed: Vec<serde_json::Value> = trials
        .iter()
        .zip(&forks)
        .enumerate()
        .take(MAX_VALIDATED_TRIALS)
        .map(|(idx, (t, fork))| {
            json!({
                "idx": idx, "variant": t.variant, "curriculum": t.curriculum.id, "tactile": t.tactile, "object": t.object.id,
                "seed": t.seed, "lr_schedule": t.lr_schedule,
                "fork": fork.map(|f| json!({"parent_idx": f.parent, "episode": f.episode})),
                "started_from": starts.as_ref().map(|s| json!({"trial": s[idx], "episode": def.start_from.map(|f| f.episode)})),
            })
        })
        .collect();
    Ok(Json(json!({
        "valid": true,
        "name": def.name,
        "trials": trials.len(),
        "episodes_total": episodes_total,
        "episodes_simulated": episodes_total - shared,
        "samples_total": episodes_total * steps,
        "samples_simulated": samples_simulated,
        "samples_per_core_s": ESTIMATED_SAMPLES_PER_CORE_S,
        "core_hours": samples_simulated as f64 / ESTIMATED_SAMPLES_PER_CORE_S / 3600.0,
        "trial_list": listed,
        "trial_list_truncated": trials.len() > MAX_VALIDATED_TRIALS,
        "design": crate::looks::preview(&def),
        "definition": def,
    })))
}

/// At most this many trials are listed by `validate`.
const MAX_VALIDATED_TRIALS: usize = 10_000;

/// Requeues a sweep's cancelled and failed trials (attempts reset; each resumes from its
/// latest checkpoint, when one is kept).
pub async fn resume_sweep(
    _: AdminAuth,
    _: NotCrossSite,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<serde_json::Value>> {
    let requeued = state.store.resume_sweep(SweepId(id), now_s()).await?;
    state.events.touch(SweepId(id));
    tracing::info!(sweep = id, requeued, "sweep resumed");
    let status = state.events.with_rates(state.store.sweep_status(SweepId(id)).await?);
    Ok(Json(json!({ "requeued": requeued, "sweep": status })))
}

/// `POST /api/sweeps/{id}/seeds`: a list of new seeds, or a count of seeds after the sweep's
/// largest.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtendRequest {
    seeds: experiment::sweep::Seeds,
}

/// Adds seeds to a sweep: their trials join its queue.
pub async fn extend_sweep(
    _: AdminAuth,
    _: NotCrossSite,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiJson(req): ApiJson<ExtendRequest>,
) -> ApiResult<Json<serde_json::Value>> {
    let (added, seeds) = state.store.extend_sweep(SweepId(id), &req.seeds, now_s()).await?;
    state.events.definition_changed(SweepId(id));
    tracing::info!(sweep = id, added, "sweep extended by {} seeds", seeds.len());
    let status = state.events.with_rates(state.store.sweep_status(SweepId(id)).await?);
    Ok(Json(json!({ "added": added, "seeds": seeds, "sweep": status })))
}

/// Sets a sweep's tags and/or note (`Labels`; an absent field stays as it is).
pub async fn label_sweep(
    _: AdminAuth,
    _: NotCrossSite,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiJson(labels): ApiJson<experiment::sweep::Labels>,
) -> ApiResult<Json<SweepStatus>> {
    let errors = labels.validate();
    if !errors.is_empty() {
        return Err(ApiError::Invalid(errors));
    }
    state.store.set_labels(SweepId(id), &labels).await?;
    state.events.touch(SweepId(id));
    tracing::info!(sweep = id, "sweep labels set");
    Ok(Json(state.events.with_rates(state.store.sweep_status(SweepId(id)).await?)))
}

/// Deletes a finished (done, failed or cancelled) sweep with its trials, rows, checkpoints and
/// replays.
pub async fn delete_sweep(
    _: AdminAuth,
    _: NotCrossSite,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<serde_json::Value>> {
    let (trials, episodes) = state.store.delete_sweep(SweepId(id)).await?;
    state.events.sweep_deleted(SweepId(id));
    tracing::info!(sweep = id, trials, episodes, "sweep deleted");
    Ok(Json(json!({ "deleted": id, "trials": trials, "episodes": episodes })))
}

/// `GET /api/sweeps` filters: a state and a tag (both optional).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListQuery {
    pub state: Option<String>,
    pub tag: Option<String>,
}

pub async fn list_sweeps(State(state): State<AppState>, ApiQuery(q): ApiQuery<ListQuery>) -> ApiResult<Json<serde_json::Value>> {
    let wanted = match q.state.as_deref() {
        None => None,
        Some(name) => Some(SweepState::parse(name).ok_or_else(|| {
            ApiError::field("state", format!("unknown sweep state {name:?}; expected one of queued, running, done, failed, cancelled"))
        })?),
    };
    let mut sweeps = Vec::new();
    for id in state.store.sweep_ids_where(wanted, q.tag.as_deref()).await? {
        sweeps.push(state.events.with_rates(state.store.sweep_status(id).await?));
    }
    Ok(Json(json!({ "sweeps": sweeps })))
}

pub async fn sweep_status(State(state): State<AppState>, _: NoQuery, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let status = state.events.with_rates(state.store.sweep_status(SweepId(id)).await?);
    Ok(Json(status).into_response())
}

pub async fn cancel_sweep(_: AdminAuth, _: NotCrossSite, State(state): State<AppState>, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    state.store.cancel_sweep(SweepId(id), now_s()).await?;
    state.events.touch(SweepId(id));
    tracing::info!(sweep = id, "sweep cancelled");
    let status = state.events.with_rates(state.store.sweep_status(SweepId(id)).await?);
    Ok(Json(status).into_response())
}

/// Deletes the checkpoints of the sweep's done trials (the storage a study no longer needs).
pub async fn prune_sweep(
    _: AdminAuth,
    _: NotCrossSite,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
) -> ApiResult<Json<serde_json::Value>> {
    let (checkpoints, bytes) = state.store.prune_checkpoints(SweepId(id)).await?;
    tracing::info!(sweep = id, checkpoints, bytes, "finished trials' checkpoints pruned");
    Ok(Json(json!({ "sweep_id": id, "checkpoints_deleted": checkpoints, "bytes_freed": bytes })))
}

pub async fn sweep_trials(State(state): State<AppState>, _: NoQuery, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<serde_json::Value>> {
    let trials = state.store.trials_of(SweepId(id)).await?;
    Ok(Json(json!({ "trials": trials })))
}

/// Streams the CSV trial by trial ([`crate::csv`]), each trial read under a heavy-read permit
/// that is not held while the client reads.
/// `episodes.csv` filters: only the trials that match every one given.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CsvQuery {
    pub trial: Option<i64>,
    pub variant: Option<String>,
    pub curriculum: Option<String>,
    pub tactile: Option<String>,
    pub object: Option<String>,
    pub seed: Option<i64>,
    pub lr_schedule: Option<String>,
}

impl CsvQuery {
    /// The trials that match every filter; a filter no trial of the sweep matches is an error
    /// naming it and the values the sweep has (an empty file would hide a typo).
    fn select(&self, trials: Vec<TrialRow>) -> Result<Vec<TrialRow>, ApiError> {
        type Get = fn(&TrialRow) -> String;
        let filters: [(&str, Option<String>, Get); 7] = [
            ("trial", self.trial.map(|t| t.to_string()), |t| t.id.0.to_string()),
            ("variant", self.variant.clone(), |t| t.factors.variant.clone()),
            ("curriculum", self.curriculum.clone(), |t| t.factors.curriculum.clone()),
            ("tactile", self.tactile.clone(), |t| t.factors.tactile.clone()),
            ("object", self.object.clone(), |t| t.factors.object.clone()),
            ("seed", self.seed.map(|s| s.to_string()), |t| t.factors.seed.to_string()),
            ("lr_schedule", self.lr_schedule.clone(), |t| t.factors.lr_schedule.clone()),
        ];
        let mut errors = Vec::new();
        for (field, want, get) in &filters {
            let Some(want) = want else { continue };
            if !trials.iter().any(|t| get(t) == *want) {
                let mut has: Vec<String> = trials.iter().map(get).collect();
                has.sort();
                has.dedup();
                has.truncate(20);
                errors
                    .push(FieldError { field: (*field).into(), message: format!("no trial of this sweep has {want:?} (it has {})", has.join(", ")) });
            }
        }
        if !errors.is_empty() {
            return Err(ApiError::Invalid(errors));
        }
        Ok(trials.into_iter().filter(|t| filters.iter().all(|(_, want, get)| want.as_ref().is_none_or(|w| get(t) == *w))).collect())
    }
}

/// The sweep's rows as CSV, streamed: every row of the trials as listed now, or a body cut off
/// ([`crate::csv::body`]).
pub async fn episodes_csv(State(state): State<AppState>, ApiPath(id): ApiPath<i64>, ApiQuery(q): ApiQuery<CsvQuery>) -> ApiResult<Response> {
    let trials = q.select(state.store.trials_of(SweepId(id)).await?)?;
    Ok((
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"sweep-{id}-episodes.csv\"")),
        ],
        crate::csv::body(state.store.clone(), state.heavy.clone(), SweepId(id), trials),
    )
        .into_response())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SummaryQuery {
    pub every: Option<u32>,
}

pub async fn summary(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    ApiQuery(q): ApiQuery<SummaryQuery>,
) -> ApiResult<Json<summary::Summary>> {
    let _permit = state.heavy.permit().await?;
    let data = summary::load(&state.store, SweepId(id), q.every).await?;
    let summarised = tokio::task::spawn_blocking(move || summary::summarise(&data)).await.map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok(Json(summarised))
}

/// The registered hypotheses' claims, computed from the rows (409 when the sweep registers none).
pub async fn sweep_claims(State(state): State<AppState>, ApiPath(id): ApiPath<i64>, _: NoQuery) -> ApiResult<Json<crate::looks::SweepClaims>> {
    let _permit = state.heavy.permit().await?;
    Ok(Json(crate::looks::claims(&state.store, SweepId(id)).await?))
}

/// The same claims as a Markdown table.
pub async fn sweep_claims_md(State(state): State<AppState>, ApiPath(id): ApiPath<i64>, _: NoQuery) -> ApiResult<Response> {
    let _permit = state.heavy.permit().await?;
    let claims = crate::looks::claims(&state.store, SweepId(id)).await?;
    Ok(([(header::CONTENT_TYPE, "text/markdown; charset=utf-8")], crate::looks::markdown(&claims)).into_response())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureQuery {
    /// Which variant of a sweep with variants to draw (default: the first).
    pub variant: Option<String>,
}

/// A figure, drawn on the blocking pool under a heavy-read permit, cached per sweep version.
pub async fn figure(
    State(state): State<AppState>,
    ApiPath((id, name)): ApiPath<(i64, String)>,
    ApiQuery(q): ApiQuery<FigureQuery>,
) -> ApiResult<Response> {
    let Some(fig) = name.strip_suffix(".svg").and_then(figures::Figure::named) else {
        let names: Vec<_> = figures::Figure::ALL.iter().map(|f| format!("{}.svg", f.name())).collect();
        return Err(ApiError::NotFound(format!("figure {name:?} (figures are {})", names.join(", "))));
    };
    let svg_response = |svg: std::sync::Arc<String>| ([(header::CONTENT_TYPE, "image/svg+xml")], svg.as_str().to_owned()).into_response();
    let key = (SweepId(id), q.variant.clone().unwrap_or_default(), fig.name());
    // Read before the data, so a change while drawing makes the next request draw again.
    let version = state.events.version(SweepId(id));
    if let Some(svg) = state.heavy.cached_figure(&key, version) {
        return Ok(svg_response(svg));
    }
    let _permit = state.heavy.permit().await?;
    if let Some(svg) = state.heavy.cached_figure(&key, version) {
        return Ok(svg_response(svg));
    }
    let data = summary::figure_data(&state.store, SweepId(id), q.variant.as_deref()).await?;
    if data.checkpoints.is_empty() && data.finals.is_empty() {
        return Err(ApiError::NoData(format!("sweep {id} has no episodes stored yet")));
    }
    let drawn = tokio::task::spawn_blocking(move || figures::render(fig, &data)).await.map_err(|e| ApiError::Internal(e.to_string()))?;
    let svg = drawn.map_err(|e| match e {
        figures::FigureError::NoData => ApiError::NoData(format!("not enough data for {} yet", fig.name())),
        figures::FigureError::Draw(m) => ApiError::Internal(format!("drawing {}: {m}", fig.name())),
    })?;
    let svg = std::sync::Arc::new(svg);
    state.heavy.store_figure(key, version, svg.clone());
    Ok(svg_response(svg))
}

pub async fn trial(State(state): State<AppState>, _: NoQuery, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<serde_json::Value>> {
    let (row, spec) = state.store.trial(TrialId(id)).await?;
    let mut v = serde_json::to_value(&row).map_err(|e| ApiError::Internal(e.to_string()))?;
    let parsed: experiment::TrialSpec = serde_json::from_value(spec.clone()).map_err(|e| ApiError::Internal(format!("stored spec: {e}")))?;
    v["switch_episodes"] = json!(state.store.switches_of(TrialId(id), &parsed, row.episodes_stored).await?);
    v["train_command"] = json!(experiment::command::train_command(&parsed));
    v["builds"] = json!(state.store.builds_of(TrialId(id)).await?);
    v["spec"] = spec;
    v["fail_reason"] = json!(row.fail_reason);
    Ok(Json(v))
}

pub async fn trial_episodes(State(state): State<AppState>, _: NoQuery, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<serde_json::Value>> {
    let episodes = state.store.trial_episodes(TrialId(id)).await?;
    Ok(Json(json!({"trial_id": id, "episodes": episodes})))
}

pub async fn trial_replays(State(state): State<AppState>, _: NoQuery, ApiPath(id): ApiPath<i64>) -> ApiResult<Json<serde_json::Value>> {
    let replays = state.store.replays_of(TrialId(id)).await?;
    Ok(Json(json!({"trial_id": id, "replays": replays})))
}

/// The replay as the worker sent it (validated then), without parsing it again.
pub async fn trial_replay(State(state): State<AppState>, _: NoQuery, ApiPath((id, episode)): ApiPath<(i64, u32)>) -> ApiResult<Response> {
    let text = state.store.replay(TrialId(id), episode).await?;
    Ok(([(header::CONTENT_TYPE, "application/json")], text).into_response())
}

pub async fn trial_policy(State(state): State<AppState>, _: NoQuery, ApiPath(id): ApiPath<i64>) -> ApiResult<Response> {
    let (episode, bytes) = state.store.final_policy(TrialId(id)).await?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/octet-stream".to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"trial-{id}-policy.safetensors\"")),
            (header::HeaderName::from_static("x-policy-episode"), episode.to_string()),
        ],
        bytes,
    )
        .into_response())
}

pub async fn events_stream(
    _: NoQuery,
    State(state): State<AppState>,
    peer: Option<axum::Extension<axum::extract::ConnectInfo<std::net::SocketAddr>>>,
) -> ApiResult<Sse<impl Stream<Item = Result<SseEvent, Infallible>>>> {
    let open = state.events.subscribers();
    if open >= state.config.max_event_subscribers {
        return Err(ApiError::Busy(format!("{open} event streams are open already; try again later")));
    }
    let client = peer.map(|axum::Extension(axum::extract::ConnectInfo(addr))| crate::events::client_key(addr.ip()));
    let slot = state.events.client_stream(client, state.config.max_event_streams_per_client).ok_or_else(|| {
        ApiError::TooManyStreams(format!(
            "this client has {} event streams open already, the most per client; close one",
            state.config.max_event_streams_per_client
        ))
    })?;
    let rx = state.events.subscribe();
    let shutdown = state.shutdown.clone();
    let ends = tokio::time::Instant::now() + state.config.event_stream_max;
    // The client's slot is let go when the stream is dropped (it ended or the client left).
    let slot = std::sync::Arc::new(slot);
    let stream = futures_util::stream::unfold((rx, shutdown, true), move |(mut rx, mut shutdown, first)| {
        let _slot = slot.clone();
        async move {
            if first {
                // Something at once, so clients see the stream open before the first change.
                return Some((Ok(SseEvent::default().comment("waddington events")), (rx, shutdown, false)));
            }
            loop {
                let next = tokio::select! {
                    r = rx.recv() => r,
                    _ = shutdown.wait_for(|s| *s) => return None,
                    _ = tokio::time::sleep_until(ends) => return None,
                };
                match next {
                    Ok(ev) => {
                        let sse = SseEvent::default().event(ev.kind).data(ev.data.to_string());
                        return Some((Ok(sse), (rx, shutdown, false)));
                    }
                    Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(tokio::sync::broadcast::error::RecvError::Closed) => return None,
                }
            }
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

// ----- leases -----

/// A worker's name and build from its headers (`X-Waddington-Worker`, `X-Waddington-Build`),
/// when they are printable and short.
fn worker_headers(headers: &axum::http::HeaderMap) -> (Option<String>, Option<String>) {
    use experiment::protocol::{BUILD_HEADER, WORKER_HEADER};
    let text = |name: &str| {
        headers
            .get(name)
            .and_then(|v| v.to_str().ok())
            .map(str::trim)
            .filter(|v| !v.is_empty() && v.chars().count() <= 128 && experiment::names::is_printable_text(v))
            .map(str::to_string)
    };
    (text(WORKER_HEADER), text(BUILD_HEADER))
}

/// Notes a contact from the worker that made a successful lease call and named itself.
pub async fn note_worker(State(state): State<AppState>, req: axum::extract::Request, next: axum::middleware::Next) -> Response {
    let lease_call = req.uri().path().starts_with("/api/leases/");
    let (name, build) = if lease_call { worker_headers(req.headers()) } else { (None, None) };
    let protocol = req.headers().get(experiment::protocol::PROTOCOL_HEADER).and_then(|v| v.to_str().ok()).and_then(|v| v.trim().parse().ok());
    let lease = lease_call.then(|| req.uri().path().split('/').nth(3).and_then(|id| id.parse::<i64>().ok())).flatten();
    let resp = next.run(req).await;
    if let Some(name) = name.filter(|_| resp.status().is_success()) {
        // A lease call speaks for the worker the lease was claimed under, and for no other: a
        // header naming another worker (known or not) changes nothing of that worker's entry.
        let own = match lease {
            Some(id) => state.store.lease_worker(LeaseId(id)).await.ok().flatten().is_some_and(|w| w == name),
            None => false,
        };
        if own {
            state.events.workers.contact(&name, None, protocol, build.as_deref(), now_s());
        }
    }
    resp
}

/// The workers heard from (claims and lease calls) and the trials they hold.
pub async fn list_workers(_: NoQuery, State(state): State<AppState>) -> ApiResult<Json<serde_json::Value>> {
    let now = now_s();
    let ttl = state.store.policy.ttl_s;
    let held = state.store.running_trials_by_worker().await?;
    let mut names: Vec<String> = Vec::new();
    let seen = state.events.workers.snapshot();
    for w in &seen {
        names.push(w.name.clone());
    }
    for h in &held {
        if !names.contains(&h.worker) {
            names.push(h.worker.clone());
        }
    }
    let workers: Vec<serde_json::Value> = names
        .iter()
        .map(|name| {
            let w = seen.iter().find(|w| &w.name == name);
            let trials: Vec<&crate::store::HeldTrial> = held.iter().filter(|h| &h.worker == name).collect();
            // A lease's last renewal is its expiry less the TTL.
            let lease_contact = trials.iter().map(|h| h.expires_at - ttl).fold(f64::NEG_INFINITY, f64::max);
            let last = w.map_or(f64::NEG_INFINITY, |w| w.last_contact_at).max(lease_contact);
            let mut slots: std::collections::BTreeSet<u32> = w.map(|w| w.slots.clone()).unwrap_or_default();
            slots.extend(trials.iter().filter_map(|h| h.slot));
            json!({
                "name": name,
                "slots": slots,
                "protocol": w.and_then(|w| w.protocol),
                "build": w.and_then(|w| w.build.clone()),
                "trials": trials.iter().map(|h| json!({"trial_id": h.trial_id, "sweep_id": h.sweep_id, "slot": h.slot})).collect::<Vec<_>>(),
                "state": if trials.is_empty() { "idle" } else { "busy" },
                "connected": now - last <= ttl,
                "first_contact_at": w.map(|w| w.first_contact_at),
                "last_contact_at": last,
                "last_contact_s_ago": (now - last).max(0.0),
            })
        })
        .collect();
    let connected = workers.iter().filter(|w| w["connected"] == true).count();
    Ok(Json(json!({ "workers": workers, "connected": connected, "window_s": ttl })))
}

pub async fn claim_lease(
    _: WorkerAuth,
    WorkerProtocol(protocol): WorkerProtocol,
    State(state): State<AppState>,
    headers: axum::http::HeaderMap,
    ApiJson(req): ApiJson<ClaimRequest>,
) -> ApiResult<Response> {
    use experiment::protocol::{accepts_worker_protocol, OLDEST_WORKER_PROTOCOL, PROTOCOL_VERSION};
    if !accepts_worker_protocol(protocol) {
        return Err(ApiError::ProtocolMismatch { worker: protocol, oldest: OLDEST_WORKER_PROTOCOL, current: PROTOCOL_VERSION });
    }
    if req.worker.trim().is_empty() || req.worker.chars().count() > 128 || !experiment::names::is_printable_text(&req.worker) {
        return Err(ApiError::field(
            "worker",
            "must be 1 to 128 printable characters (no control, line-separator, bidirectional or zero-width characters)",
        ));
    }
    if req.slot > 1023 {
        return Err(ApiError::field("slot", format!("must be 0 to 1023, got {}", req.slot)));
    }
    let build = worker_headers(&headers).1;
    let (grant, expired) = state.store.claim_as(&req.worker, req.slot, protocol.unwrap_or(OLDEST_WORKER_PROTOCOL), build.as_deref(), now_s()).await?;
    state.events.workers.contact(&req.worker, Some(req.slot), protocol, build.as_deref(), now_s());
    for c in &expired {
        state.events.trial_changed(c, None);
    }
    match grant {
        None => Ok((StatusCode::NO_CONTENT, [(header::RETRY_AFTER, "2")]).into_response()),
        Some(g) => {
            let change = TrialChange { sweep_id: g.trial.sweep_id, trial_id: g.trial.id, state: TrialState::Running, attempts: g.trial.attempt - 1 };
            state.events.trial_changed(&change, Some(&req.worker));
            tracing::info!(trial = g.trial.id.0, lease = g.lease.id.0, worker = %req.worker, slot = req.slot, "trial leased");
            Ok((StatusCode::CREATED, Json(g)).into_response())
        }
    }
}

pub async fn heartbeat(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
    OptionalJson(_req): OptionalJson<HeartbeatRequest>,
) -> ApiResult<Json<HeartbeatReply>> {
    let expires_at = state.store.heartbeat(LeaseId(id), &token, now_s()).await?;
    Ok(Json(HeartbeatReply { expires_at, ttl_s: state.store.policy.ttl_s }))
}

pub async fn post_episodes(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
    ApiJson(batch): ApiJson<EpisodeBatch>,
) -> ApiResult<Json<IngestReply>> {
    let r = state.store.ingest(LeaseId(id), &token, &batch.episodes, now_s()).await?;
    state.events.episodes_stored(r.sweep_id, r.reply.inserted);
    Ok(Json(r.reply))
}

#[derive(Debug, Deserialize)]
pub struct CheckpointQuery {
    pub episode: u32,
}

/// The lease is checked before the body is read, as for replays.
pub async fn put_checkpoint(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
    ApiQuery(q): ApiQuery<CheckpointQuery>,
    req: axum::extract::Request,
) -> ApiResult<Json<CheckpointReply>> {
    let bytes = lease_then_body(&state, id, &token, req).await?;
    // A checkpoint stored under another episode than its own would be offered to the next
    // worker as that episode's, which then skips or repeats episodes and fails the trial.
    match experiment::protocol::checkpoint_episodes_done(&bytes) {
        None if !bytes.is_empty() => {
            return Err(ApiError::field("body", "not a checkpoint: no readable header (an 8-byte length, then JSON with episodes_done)"))
        }
        Some(own) if own != q.episode => {
            return Err(ApiError::field("episode", format!("the checkpoint was taken after episode {own}, not {}", q.episode)));
        }
        _ => {}
    }
    let reply = state.store.put_checkpoint(LeaseId(id), &token, q.episode, &bytes, now_s()).await?;
    if let Some(why) = reply.ignored {
        tracing::warn!(lease = id, episode = q.episode, ?why, "checkpoint not kept");
    }
    Ok(Json(reply))
}

pub async fn get_checkpoint(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
) -> ApiResult<Response> {
    let (episode, bytes) = state.store.get_checkpoint(LeaseId(id), &token, now_s()).await?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/octet-stream".to_string()),
            (header::HeaderName::from_static("x-checkpoint-episode"), episode.to_string()),
        ],
        bytes,
    )
        .into_response())
}

/// The lease is checked before the body is read: a replay for a lease that is not current is
/// read and dropped chunk by chunk (so the client hears the 409 instead of a reset), never held.
pub async fn put_replay(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath((id, episode)): ApiPath<(i64, u32)>,
    LeaseToken(token): LeaseToken,
    req: axum::extract::Request,
) -> ApiResult<Json<serde_json::Value>> {
    if let Err(e) = state.store.check_lease(LeaseId(id), &token, now_s()).await {
        crate::extract::discard_body(req, state.config.max_checkpoint_bytes).await;
        return Err(e.into());
    }
    // Frames are checked as they are parsed and not kept: what is stored is the text.
    let (text, replay): (String, Replay<CheckedFrames>) = crate::extract::large_json(req, state.config.max_checkpoint_bytes).await?;
    if replay.episode != episode {
        return Err(ApiError::field("episode", format!("the body's episode {} is not the path's {episode}", replay.episode)));
    }
    state.store.put_replay(LeaseId(id), &token, &replay, &text, now_s()).await?;
    Ok(Json(json!({"episode": episode, "frames": replay.frames.0, "bytes": text.len()})))
}

/// The lease is checked before the body is read; the file is checked before the write
/// transaction begins, so a large header holds up no other writer.
pub async fn put_policy(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath((id, episode)): ApiPath<(i64, u32)>,
    LeaseToken(token): LeaseToken,
    req: axum::extract::Request,
) -> ApiResult<Json<serde_json::Value>> {
    let bytes = lease_then_body(&state, id, &token, req).await?;
    let named = crate::store::check_policy_file(&bytes)?;
    state.store.put_policy(LeaseId(id), &token, episode, &bytes, named.as_ref(), now_s()).await?;
    Ok(Json(json!({"episode": episode, "bytes": bytes.len()})))
}

/// A lease upload's body once the lease is known to be current; for one that is not, the
/// body is read and dropped chunk by chunk (the client hears the 409, not a reset).
async fn lease_then_body(state: &AppState, id: i64, token: &str, req: axum::extract::Request) -> ApiResult<Vec<u8>> {
    if let Err(e) = state.store.check_lease(LeaseId(id), token, now_s()).await {
        crate::extract::discard_body(req, state.config.max_checkpoint_bytes).await;
        return Err(e.into());
    }
    crate::extract::large_bytes(req, state.config.max_checkpoint_bytes).await
}

/// Tells the dashboard, and answers the worker.
fn ended(state: &AppState, ended: LeaseEnded) -> Json<LeaseEnd> {
    let end = ended.reply;
    let change = TrialChange { sweep_id: ended.sweep_id, trial_id: end.trial_id, state: end.trial_state, attempts: end.attempts };
    state.events.trial_changed(&change, None);
    Json(end)
}

pub async fn complete(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
) -> ApiResult<Json<LeaseEnd>> {
    let end = match state.store.complete(LeaseId(id), &token, now_s()).await {
        Err(StoreError::IncompleteTrial { stored, total, change }) => {
            tracing::warn!(trial = change.trial_id.0, lease = id, stored, total, state = %change.state, "completion refused; attempt counted");
            state.events.trial_changed(&change, None);
            return Err(StoreError::IncompleteTrial { stored, total, change }.into());
        }
        r => r?,
    };
    tracing::info!(trial = end.reply.trial_id.0, lease = id, "trial done");
    // The last trial of a sweep with hypotheses may reach a look: evaluate it off the worker's path.
    let (store, sweep) = (state.store.clone(), end.sweep_id);
    tokio::spawn(async move {
        if let Err(e) = crate::looks::advance(&store, sweep, now_s()).await {
            tracing::warn!(sweep = sweep.0, error = %e, "could not evaluate the sweep's look");
        }
    });
    Ok(ended(&state, end))
}

pub async fn release(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
) -> ApiResult<Json<LeaseEnd>> {
    let end = state.store.release(LeaseId(id), &token, now_s()).await?;
    tracing::info!(trial = end.reply.trial_id.0, lease = id, "trial released");
    Ok(ended(&state, end))
}

pub async fn fail(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
    OptionalJson(req): OptionalJson<FailRequest>,
) -> ApiResult<Json<LeaseEnd>> {
    end_with_reason(&state, id, &token, &req, LeaseEnding::Fail).await
}

/// The worker cannot run the trial (its build cannot read the spec): requeued for the others.
pub async fn refuse(
    _: WorkerAuth,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    LeaseToken(token): LeaseToken,
    OptionalJson(req): OptionalJson<FailRequest>,
) -> ApiResult<Json<LeaseEnd>> {
    end_with_reason(&state, id, &token, &req, LeaseEnding::Refuse).await
}

/// A failure or refusal with the worker's reason: its first 2,000 characters, control
/// characters other than newline and tab shown as U+FFFD (no forged log lines or terminal
/// escapes in the log or on the trial page).
async fn end_with_reason(state: &AppState, id: i64, token: &str, req: &FailRequest, how: LeaseEnding) -> ApiResult<Json<LeaseEnd>> {
    let reason: String = req
        .reason
        .chars()
        .take(2000)
        .map(|c| if !experiment::names::is_printable_char(c) && c != '\n' && c != '\t' { '\u{FFFD}' } else { c })
        .collect();
    let end = match how {
        LeaseEnding::Refuse => state.store.refuse(LeaseId(id), token, &reason, now_s()).await?,
        _ => state.store.fail(LeaseId(id), token, &reason, now_s()).await?,
    };
    tracing::warn!(trial = end.reply.trial_id.0, lease = id, reason = ?reason, state = %end.reply.trial_state, "trial attempt ended: {how}");
    Ok(ended(state, end))
}
