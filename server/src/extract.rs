//! Extractors whose rejections come out as [`ApiError`] JSON, and the bearer-token checks.

use axum::extract::rejection::BytesRejection;
use axum::extract::{FromRequest, FromRequestParts, Path, Query, Request};
use axum::http::request::Parts;
use axum::http::{header, StatusCode};
use bytes::Bytes;
use serde::de::DeserializeOwned;

use crate::error::ApiError;
use crate::store::same_secret;
use crate::AppState;

mod words;

/// A JSON body: 415 without a JSON content type, 413 when too large, 400 when not JSON,
/// 422 naming the field when JSON of the wrong shape.
pub struct ApiJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        require_json(&req)?;
        let bytes = body_bytes(req, state).await?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// A JSON body as [`ApiJson`] refuses it, kept also as the text that was sent (to store it
/// as received).
pub struct RawJson<T>(pub String, pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for RawJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        require_json(&req)?;
        let bytes = body_bytes(req, state).await?;
        let value = parse_json(&bytes)?;
        let text = String::from_utf8(bytes.to_vec()).map_err(|e| ApiError::MalformedJson(e.to_string()))?;
        Ok(RawJson(text, value))
    }
}

/// An optional JSON body: an empty body means `T::default()`.
pub struct OptionalJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned + Default> FromRequest<S> for OptionalJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let bytes = body_bytes(req, state).await?;
        if bytes.iter().all(u8::is_ascii_whitespace) {
            return Ok(OptionalJson(T::default()));
        }
        parse_json(&bytes).map(OptionalJson)
    }
}

/// 415 unless the request says its body is JSON.
fn require_json(req: &Request) -> Result<(), ApiError> {
    if is_json(req.headers()) {
        Ok(())
    } else {
        Err(ApiError::UnsupportedMediaType("application/json"))
    }
}

async fn body_bytes<S: Send + Sync>(req: Request, state: &S) -> Result<Bytes, ApiError> {
    Bytes::from_request(req, state).await.map_err(|r: BytesRejection| {
        if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::PayloadTooLarge(r.body_text())
        } else {
            ApiError::BadRequest(r.body_text())
        }
    })
}

/// A large JSON body (a replay) read into one buffer sized by its `Content-Length` (axum's
/// collector holds the chunks and a copy at once), refused past `limit` bytes, then parsed as
/// [`parse_json`] parses, its text kept: the upload costs little more than its size.
pub async fn large_json<T: DeserializeOwned>(req: Request, limit: usize) -> Result<(String, T), ApiError> {
    require_json(&req)?;
    if declared_length(&req).is_some_and(|n| n > limit) {
        return Err(too_large(limit));
    }
    let buf = large_bytes(req, limit).await?;
    let value = parse_json(&buf)?;
    let text = String::from_utf8(buf).map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    Ok((text, value))
}

fn declared_length(req: &Request) -> Option<usize> {
    req.headers().get(header::CONTENT_LENGTH).and_then(|v| v.to_str().ok()).and_then(|v| v.parse::<usize>().ok())
}

fn too_large(limit: usize) -> ApiError {
    ApiError::PayloadTooLarge(format!("the body is larger than {limit} bytes"))
}

/// The raw body, at most `limit` bytes: read until it passes the limit, then 413 (as axum's
/// own limit does, so a client still sending hears the answer rather than a reset).
pub async fn large_bytes(req: Request, limit: usize) -> Result<Vec<u8>, ApiError> {
    use futures_util::StreamExt;
    let mut buf = Vec::with_capacity(declared_length(&req).unwrap_or(0).min(limit));
    let mut stream = req.into_body().into_data_stream();
    while let Some(chunk) = stream.next().await {
        let chunk = chunk.map_err(|e| ApiError::BadRequest(format!("reading the body: {e}")))?;
        if buf.len() + chunk.len() > limit {
            return Err(too_large(limit));
        }
        buf.extend_from_slice(&chunk);
    }
    Ok(buf)
}

/// Reads and drops up to `limit` bytes of the body, a chunk at a time.
pub async fn discard_body(req: Request, limit: usize) {
    use futures_util::StreamExt;
    let mut stream = req.into_body().into_data_stream();
    let mut seen = 0usize;
    while let Some(Ok(chunk)) = stream.next().await {
        seen += chunk.len();
        if seen > limit {
            return;
        }
    }
}

/// Bodies larger than this that fail the fast path are not read again as a tree of
/// `serde_json::Value` (≈ 18 times their size for arrays of numbers): their error is named by
/// the direct path, and a float where an integer belongs is refused rather than read as one.
const TREE_REREAD_MAX_BYTES: usize = 1 << 20;

pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    // Every body is an object; serde would also fill a struct from an array, field by field.
    if bytes.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return Err(match serde_json::from_slice::<serde::de::IgnoredAny>(bytes) {
            Ok(_) => ApiError::field("body", "must be a JSON object"),
            Err(e) => ApiError::MalformedJson(e.to_string()),
        });
    }
    // The fast path; tracking the path of every value costs ~2x on large episode batches, so
    // it is paid only to name the field of a body that failed.
    if let Ok(v) = serde_json::from_slice(bytes) {
        return Ok(v);
    }
    // JSON (and api.yaml's JSON Schema) makes `3.0` an integer; serde's integers do not, so
    // a body that failed is read again with such numbers as integers, and its error named.
    // Bodies with maps (a sweep's overrides) never come larger; a replay's repeated field is
    // refused by its struct on the direct path below.
    let tree = if bytes.len() <= TREE_REREAD_MAX_BYTES { serde_json::from_slice::<serde_json::Value>(bytes).ok() } else { None };
    if let Some(mut value) = tree {
        // A struct refuses a repeated field on the fast path; read as a tree it would keep the
        // last, so the slow path checks for repeats first.
        refuse_duplicate_keys(bytes)?;
        integral_floats_to_integers(&mut value);
        return every_field_error::<T>(value);
    }
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    match serde_path_to_error::deserialize::<_, T>(&mut *de) {
        // A value followed by anything but whitespace is not one JSON body.
        Ok(v) => de.end().map(|()| v).map_err(|e| ApiError::MalformedJson(e.to_string())),
        Err(e) => {
            let path = e.path().to_string();
            let inner = e.into_inner();
            match inner.classify() {
                serde_json::error::Category::Data => {
                    let (field, message) = field_and_words(&path, &inner.to_string(), None);
                    Err(ApiError::field(field, message))
                }
                _ => Err(ApiError::MalformedJson(inner.to_string())),
            }
        }
    }
}

/// Reads `body` as `T`; when it cannot, names every field it can that is wrong, not only the
/// first: after each error the value at its path is taken out and the body read again, so a
/// wrong type no longer hides the errors after it (at most 100). A missing field takes its
/// object out with it, reported only if it was missing from the body itself.
fn every_field_error<T: DeserializeOwned>(mut body: serde_json::Value) -> Result<T, ApiError> {
    use experiment::sweep::FieldError;
    let original = body.clone();
    let mut errors: Vec<FieldError> = Vec::new();
    let mut taken_out: Vec<String> = Vec::new();
    while errors.len() < 100 {
        let e = match serde_path_to_error::deserialize::<_, T>(&body) {
            Ok(v) if errors.is_empty() => return Ok(v),
            Ok(_) => break,
            Err(e) => e,
        };
        let (field, message) = field_and_words(&e.path().to_string(), &e.into_inner().to_string(), Some(&original));
        if message == "is required" {
            // A field taken out for its own error is missing now: its object goes too, unreported.
            let ours = taken_out.contains(&field);
            if !ours {
                errors.push(FieldError { field: field.clone(), message });
            }
            match words::parent_of(&field).and_then(|parent| words::remove_at(&mut body, parent)) {
                Some(removed) => taken_out.push(removed),
                None => break,
            }
            continue;
        }
        errors.push(FieldError { field: field.clone(), message });
        match words::remove_at(&mut body, &field) {
            Some(removed) => taken_out.push(removed),
            None => break,
        }
    }
    Err(ApiError::Invalid(errors))
}

/// The field a serde error names and its message in the house's words: a missing field is
/// named itself (`curricula[0].id`), not its object; a custom curriculum's error carries the
/// path inside it (`phases[0].c_l: …`), which joins the field's.
fn field_and_words(path: &str, message: &str, body: Option<&serde_json::Value>) -> (String, String) {
    let child = |parent: &str, inner: &str| if parent == "body" { inner.to_string() } else { format!("{parent}.{inner}") };
    let is_path = |p: &str| !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || "_.[]".contains(c));
    let at = if path == "." || path.is_empty() { "body" } else { path };
    let (field, message) = match message.split_once(": ") {
        Some((inner, rest)) if is_path(inner) => (child(at, inner), rest),
        _ => (at.to_string(), message),
    };
    if let Some(name) = message.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`')) {
        return (child(&field, name), "is required".to_string());
    }
    // An unknown field is named itself, whether or not the path already ends with it.
    let unknown = message.strip_prefix("unknown field `").and_then(|m| m.split('`').next());
    let field = match unknown {
        Some(name) if field != name && !field.ends_with(&format!(".{name}")) => child(&field, name),
        _ => field,
    };
    let got = body.and_then(|b| words::value_at(b, &field));
    (field, words::house_words(message, got))
}

/// 400 when an object of the body repeats a key: JSON leaves the meaning open, and serde's maps
/// would keep the last silently (a sweep's `world` or `ppo` overrides). Run on bodies with maps
/// and on the slow path of [`parse_json`]; a struct refuses a repeated field itself, so the fast
/// path (every ingestion batch) does not pay for it.
pub fn refuse_duplicate_keys(bytes: &[u8]) -> Result<(), ApiError> {
    use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
    struct Unique;
    impl<'de> Deserialize<'de> for Unique {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            d.deserialize_any(Unique)
        }
    }
    impl<'de> Visitor<'de> for Unique {
        type Value = Unique;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("JSON")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Unique, A::Error> {
            let mut seen = std::collections::HashSet::new();
            while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                if !seen.insert(key.clone()) {
                    return Err(serde::de::Error::custom(format!("duplicate key \"{key}\"")));
                }
                map.next_value::<Unique>()?;
            }
            Ok(Unique)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Unique, A::Error> {
            while seq.next_element::<Unique>()?.is_some() {}
            Ok(Unique)
        }
        fn visit_bool<E>(self, _: bool) -> Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_i64<E>(self, _: i64) -> Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_u64<E>(self, _: u64) -> Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_f64<E>(self, _: f64) -> Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_str<E>(self, _: &str) -> Result<Unique, E> {
            Ok(Unique)
        }
        fn visit_unit<E>(self) -> Result<Unique, E> {
            Ok(Unique)
        }
    }
    serde_json::from_slice::<Unique>(bytes).map(|_| ()).map_err(|e| ApiError::MalformedJson(e.to_string()))
}

/// Rewrites every float with no fractional part (and within i64) as an integer; true when any
/// was.
fn integral_floats_to_integers(v: &mut serde_json::Value) -> bool {
    use serde_json::Value;
    match v {
        Value::Number(n) if !n.is_i64() && !n.is_u64() => match n.as_f64() {
            Some(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => {
                *v = Value::from(f as i64);
                true
            }
            _ => false,
        },
        Value::Array(items) => items.iter_mut().fold(false, |any, x| integral_floats_to_integers(x) | any),
        Value::Object(map) => map.values_mut().fold(false, |any, x| integral_floats_to_integers(x) | any),
        _ => false,
    }
}

/// A path parameter; a malformed one is a 400.
pub struct ApiPath<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned + Send> FromRequestParts<S> for ApiPath<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        Path::<T>::from_request_parts(parts, state)
            .await
            .map(|Path(v)| ApiPath(v))
            .map_err(|r| ApiError::BadRequest(format!("bad path parameter: {}", r.body_text())))
    }
}

/// Query parameters; malformed ones are a 400.
pub struct ApiQuery<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for ApiQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        Query::<T>::from_request_parts(parts, state)
            .await
            .map(|Query(v)| ApiQuery(v))
            .map_err(|r| ApiError::BadRequest(format!("bad query: {}", r.body_text())))
    }
}

/// For the reads that take no query parameters: one given is a 400 naming it, since a filter
/// the route does not have would otherwise be ignored (`?state=done` on a trial list).
pub struct NoQuery;

impl<S: Send + Sync> FromRequestParts<S> for NoQuery {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, ApiError> {
        match parts.uri.query().filter(|q| !q.is_empty()) {
            None => Ok(NoQuery),
            Some(q) => {
                let shown: String = q.chars().take(100).collect();
                Err(ApiError::BadRequest(format!("bad query: this route takes no query parameters, got {shown:?}")))
            }
        }
    }
}

/// The token of an `Authorization: Bearer …` header; the scheme's name is case-insensitive
/// (RFC 9110 §11.1).
pub(crate) fn bearer_token(headers: &axum::http::HeaderMap) -> Option<&str> {
    let value = headers.get(header::AUTHORIZATION)?.to_str().ok()?.trim_start();
    let (scheme, token) = value.split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

fn check(parts: &Parts, token: &Option<String>) -> Result<(), ApiError> {
    match token {
        None => Ok(()),
        Some(t) if bearer_token(&parts.headers).is_some_and(|b| same_secret(b, t)) => Ok(()),
        Some(_) => Err(ApiError::Unauthorized),
    }
}

/// Present on worker endpoints: the worker token, when the coordinator has one.
pub struct WorkerAuth;

impl FromRequestParts<AppState> for WorkerAuth {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        check(parts, &state.config.worker_token).map(|_| WorkerAuth)
    }
}

/// Present on endpoints that create or cancel sweeps: the admin token, when configured.
pub struct AdminAuth;

impl FromRequestParts<AppState> for AdminAuth {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        check(parts, &state.config.admin_token).map(|_| AdminAuth)
    }
}

/// Present on admin calls without a JSON body (cancelling a sweep). Without an admin token,
/// a page on another site could make the browser POST here (a form, or `fetch` in `no-cors`
/// mode, needs no preflight); such a request can carry neither a JSON content type nor a
/// custom header, so one of the two is required. Creating a sweep needs its JSON body anyway.
pub struct NotCrossSite;

impl FromRequestParts<AppState> for NotCrossSite {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        if state.config.admin_token.is_none() && !is_json(&parts.headers) && !parts.headers.contains_key("x-requested-with") {
            return Err(ApiError::Forbidden(
                "without an admin token, this call needs Content-Type: application/json (body {}) or an X-Requested-With header".into(),
            ));
        }
        Ok(NotCrossSite)
    }
}

fn is_json(headers: &axum::http::HeaderMap) -> bool {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| ct.split(';').next().unwrap_or("").trim().eq_ignore_ascii_case("application/json"))
}

/// The `X-Lease-Token` header every call on a lease carries.
pub struct LeaseToken(pub String);

impl<S: Send + Sync> FromRequestParts<S> for LeaseToken {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, ApiError> {
        match parts.headers.get("x-lease-token").and_then(|v| v.to_str().ok()) {
            Some(t) if !t.is_empty() => Ok(LeaseToken(t.to_string())),
            _ => Err(ApiError::BadRequest("missing X-Lease-Token header".to_string())),
        }
    }
}

/// The worker's lease-protocol version, from `X-Waddington-Protocol` (None: a worker from
/// before versions, which sends none). A value that is not a number is a 400.
pub struct WorkerProtocol(pub Option<u32>);

impl<S: Send + Sync> FromRequestParts<S> for WorkerProtocol {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, ApiError> {
        let Some(value) = parts.headers.get(experiment::protocol::PROTOCOL_HEADER) else { return Ok(WorkerProtocol(None)) };
        match value.to_str().ok().and_then(|v| v.trim().parse::<u32>().ok()) {
            Some(v) => Ok(WorkerProtocol(Some(v))),
            None => Err(ApiError::BadRequest(format!("{} must be a protocol version (an integer)", experiment::protocol::PROTOCOL_HEADER))),
        }
    }
}
