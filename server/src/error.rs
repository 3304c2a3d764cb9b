//! The one error type of the coordinator's HTTP surface. Every refusal renders as JSON
//! `{"code", "message", ...}` with a stable `code` (listed in api.yaml).

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use experiment::sweep::FieldError;
use serde_json::json;
use thiserror::Error;

use crate::model::{describe_fields, TrialState};
use crate::store::{NotCurrent, StoreError};

#[derive(Debug, Error)]
pub enum ApiError {
    /// The body is not JSON at all.
    #[error("malformed JSON: {0}")]
    MalformedJson(String),
    #[error("{0}")]
    BadRequest(String),
    #[error("missing or wrong bearer token")]
    Unauthorized,
    /// Refused whatever the credentials: a browser-borne request to an unauthenticated
    /// coordinator (foreign Host or Origin, a cross-site POST).
    #[error("{0}")]
    Forbidden(String),
    /// Too many of something already (event-stream subscribers); try again later.
    #[error("{0}")]
    Busy(String),
    /// This client holds its share of something already (event streams).
    #[error("{0}")]
    TooManyStreams(String),
    #[error("{0} not found")]
    NotFound(String),
    /// No route at this path.
    #[error("no route {0}")]
    NoRoute(String),
    #[error("method not allowed")]
    MethodNotAllowed,
    /// The lease expired, was re-leased, released, completed or cancelled.
    #[error("lease {lease_id} is not current ({state}); drop the trial")]
    LeaseNotCurrent { lease_id: i64, state: NotCurrent },
    #[error("{0}")]
    Conflict(String),
    /// A claim from a worker whose lease protocol this coordinator does not speak.
    #[error("worker speaks lease protocol {}, this coordinator leases to protocols {oldest} to {current}; run a worker of a matching build", worker.map_or("1 (no X-Waddington-Protocol header)".to_string(), |v| v.to_string()))]
    ProtocolMismatch { worker: Option<u32>, oldest: u32, current: u32 },
    #[error("{0}")]
    NoData(String),
    #[error("request body too large: {0}")]
    PayloadTooLarge(String),
    #[error("expected Content-Type: {0}")]
    UnsupportedMediaType(&'static str),
    /// One entry per bad field.
    #[error("invalid request: {}", describe_fields(.0))]
    Invalid(Vec<FieldError>),
    /// `complete` with episodes missing: the lease ended and the attempt counted.
    #[error("trial has {stored} of {total} episodes stored; the attempt is counted and the trial is {trial_state}")]
    IncompleteTrial { stored: i64, total: i64, trial_state: TrialState, attempts: i64 },
    /// The request took longer than the coordinator allows; safe to retry.
    #[error("the request took longer than {0} s")]
    Timeout(u64),
    #[error("database: {0}")]
    Database(sqlx::Error),
    #[error("{0}")]
    Internal(String),
}

/// The store's refusals and failures, as the HTTP surface reports them: the one place where
/// the store meets HTTP.
impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::NotFound(what) => ApiError::NotFound(what),
            StoreError::LeaseNotCurrent { lease_id, state } => ApiError::LeaseNotCurrent { lease_id, state },
            StoreError::Conflict(m) => ApiError::Conflict(m),
            StoreError::Invalid(fields) => ApiError::Invalid(fields),
            StoreError::IncompleteTrial { stored, total, change } => {
                ApiError::IncompleteTrial { stored, total, trial_state: change.state, attempts: change.attempts }
            }
            StoreError::Database(e) => ApiError::Database(e),
            e @ (StoreError::Migrations(_) | StoreError::Corrupt(_)) => ApiError::Internal(e.to_string()),
        }
    }
}

impl ApiError {
    /// A single bad field.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        ApiError::Invalid(vec![FieldError { field: field.into(), message: message.into() }])
    }

    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson(_) | ApiError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::Unauthorized => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::NotFound(_) | ApiError::NoRoute(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::LeaseNotCurrent { .. } | ApiError::Conflict(_) | ApiError::NoData(_) | ApiError::ProtocolMismatch { .. } => {
                StatusCode::CONFLICT
            }
            ApiError::PayloadTooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Invalid(_) | ApiError::IncompleteTrial { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Timeout(_) | ApiError::Busy(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::TooManyStreams(_) => StatusCode::TOO_MANY_REQUESTS,
            ApiError::Database(_) | ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    pub fn code(&self) -> &'static str {
        match self {
            ApiError::MalformedJson(_) => "malformed_json",
            ApiError::BadRequest(_) => "bad_request",
            ApiError::Unauthorized => "unauthorized",
            ApiError::Forbidden(_) => "forbidden",
            ApiError::Busy(_) => "busy",
            ApiError::TooManyStreams(_) => "too_many_streams",
            ApiError::NotFound(_) => "not_found",
            ApiError::NoRoute(_) => "no_route",
            ApiError::MethodNotAllowed => "method_not_allowed",
            ApiError::LeaseNotCurrent { .. } => "lease_not_current",
            ApiError::Conflict(_) => "conflict",
            ApiError::ProtocolMismatch { .. } => "protocol_mismatch",
            ApiError::NoData(_) => "no_data",
            ApiError::PayloadTooLarge(_) => "payload_too_large",
            ApiError::UnsupportedMediaType(_) => "unsupported_media_type",
            ApiError::Invalid(_) => "invalid",
            ApiError::IncompleteTrial { .. } => "incomplete_trial",
            ApiError::Timeout(_) => "timeout",
            ApiError::Database(_) | ApiError::Internal(_) => "internal",
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        if status.is_server_error() {
            tracing::error!(error = %self, "request failed");
        }
        let mut body = json!({ "code": self.code(), "message": self.to_string() });
        match &self {
            ApiError::Invalid(fields) => {
                body["fields"] = json!(&fields[..fields.len().min(crate::model::MAX_REPORTED_FIELDS)]);
                body["fields_total"] = json!(fields.len());
            }
            ApiError::LeaseNotCurrent { state, .. } => body["lease_state"] = json!(state.as_str()),
            ApiError::ProtocolMismatch { worker, oldest, current } => {
                body["worker_protocol"] = json!(worker.unwrap_or(1));
                body["coordinator_protocol"] = json!(current);
                body["oldest_worker_protocol"] = json!(oldest);
            }
            ApiError::IncompleteTrial { stored, total, trial_state, attempts } => {
                body["episodes_stored"] = json!(stored);
                body["episodes_total"] = json!(total);
                body["trial_state"] = json!(trial_state);
                body["attempts"] = json!(attempts);
            }
            _ => {}
        }
        let mut resp = (status, Json(body)).into_response();
        match self {
            ApiError::Unauthorized => {
                resp.headers_mut().insert("www-authenticate", axum::http::HeaderValue::from_static("Bearer"));
            }
            ApiError::Busy(_) | ApiError::Timeout(_) => {
                resp.headers_mut().insert("retry-after", axum::http::HeaderValue::from_static("5"));
            }
            _ => {}
        }
        resp
    }
}

/// A handler's panic answered as the JSON 500 every other failure gets (for tower-http's
/// `CatchPanicLayer`; without it the connection closes with no answer). The panic's message is
/// logged, not sent.
pub fn panic_response(payload: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let what = payload.downcast_ref::<String>().map(String::as_str).or_else(|| payload.downcast_ref::<&str>().copied()).unwrap_or("(no message)");
    tracing::error!(panic = what, "a handler panicked");
    ApiError::Internal("the request failed inside the coordinator (logged)".into()).into_response()
}
