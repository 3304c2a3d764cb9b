//! What an unauthenticated coordinator (no worker or no admin token; it then listens on
//! loopback only) does against the browsers on its own machine.
//!
//! DNS rebinding: a page on `evil.example` whose name then resolves to 127.0.0.1 reaches this
//! port as a same-origin request, Host `evil.example:8080`. So without both tokens, every
//! request must name a loopback host in `Host`, and an `Origin`, when a browser sends one,
//! must be a loopback origin too. With both tokens set the bearer tokens do this job for
//! writes (a rebinding page does not know them) and any Host is accepted, e.g. behind a proxy;
//! reads need no token unless a read token is set, so a coordinator listening on loopback keeps
//! the check for GETs whatever its tokens (a local proxy must pass a loopback Host).
//!
//! The read token ([`check_read_token`]): when set, every GET under `/api/` but the workers'
//! needs it, or the admin token, as a bearer token or as the `waddington_read` cookie (which
//! the dashboard sets once, and which images, downloads and the event stream carry).

use axum::extract::{Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::error::ApiError;
use crate::AppState;

/// True when `authority` (`host[:port]`) names this machine.
pub fn is_loopback_authority(authority: &str) -> bool {
    let host = match authority.strip_prefix('[') {
        // [::1]:8080; anything after the bracket but a port (`[::1]evil.example`) is not this machine.
        Some(rest) => match rest.split_once(']') {
            Some((ip, "")) => ip,
            Some((ip, port)) if port.strip_prefix(':').is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit())) => ip,
            _ => return false,
        },
        None => authority.rsplit_once(':').map_or(authority, |(h, port)| if port.bytes().all(|b| b.is_ascii_digit()) { h } else { authority }),
    };
    let host = host.trim_end_matches('.').to_ascii_lowercase();
    host == "localhost" || host.ends_with(".localhost") || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// `Origin: scheme://authority` (or `null`) to its authority.
fn origin_authority(origin: &str) -> Option<&str> {
    origin.split_once("://").map(|(_, rest)| rest.split('/').next().unwrap_or(rest))
}

pub async fn check_host_and_origin(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let open = state.config.admin_token.is_none() || state.config.worker_token.is_none();
    let read_on_loopback = state.config.listen.ip().is_loopback() && is_read(req.method());
    if open || read_on_loopback {
        let headers = req.headers();
        // An absolute-form request line (`GET http://name/… HTTP/1.1`) names a host too: the
        // first of it and `Host` that is not this machine is refused.
        // Two Host headers (a loopback one first, another after it) are refused, not read as the first.
        if headers.get_all(header::HOST).iter().count() > 1 {
            return ApiError::Forbidden("a request names its Host twice; this coordinator answers one Host, this machine's".into()).into_response();
        }
        let target = req.uri().authority().map(|a| a.as_str());
        let host = target.filter(|t| !is_loopback_authority(t)).or_else(|| headers.get(header::HOST).and_then(|v| v.to_str().ok())).or(target);
        if !host.is_some_and(is_loopback_authority) {
            return ApiError::Forbidden(format!(
                "Host {:?} is not this machine; this coordinator answers reads (and, without tokens, everything) only for localhost",
                host.unwrap_or("")
            ))
            .into_response();
        }
        if let Some(origin) = headers.get(header::ORIGIN) {
            let origin = origin.to_str().unwrap_or("");
            if !origin_authority(origin).is_some_and(is_loopback_authority) {
                return ApiError::Forbidden(format!("Origin {origin:?} is not this machine; only local pages may call this coordinator"))
                    .into_response();
            }
        }
    }
    next.run(req).await
}

fn is_read(method: &axum::http::Method) -> bool {
    method == axum::http::Method::GET || method == axum::http::Method::HEAD
}

/// The cookie the dashboard keeps the read token in.
pub const READ_COOKIE: &str = "waddington_read";

/// The value of cookie `name` in a `Cookie` header.
fn cookie<'a>(headers: &'a axum::http::HeaderMap, name: &str) -> Option<&'a str> {
    headers.get_all(header::COOKIE).iter().filter_map(|v| v.to_str().ok()).flat_map(|v| v.split(';')).find_map(|pair| {
        let (k, v) = pair.trim().split_once('=')?;
        (k == name).then_some(v)
    })
}

/// 401 for a read of `/api/…` (not a worker's) without the read token, when one is set.
pub async fn check_read_token(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let Some(read) = state.config.read_token.as_deref() else { return next.run(req).await };
    let path = req.uri().path();
    let guarded = is_read(req.method()) && path.starts_with("/api/") && !path.starts_with("/api/leases");
    if guarded {
        let headers = req.headers();
        let bearer = crate::extract::bearer_token(headers);
        let admin = state.config.admin_token.as_deref();
        let ok = |t: &str| crate::store::same_secret(t, read) || admin.is_some_and(|a| crate::store::same_secret(t, a));
        if !bearer.is_some_and(ok) && !cookie(headers, READ_COOKIE).is_some_and(ok) {
            return ApiError::Unauthorized.into_response();
        }
    }
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_authorities_and_others() {
        for ok in ["localhost", "localhost:8080", "127.0.0.1:3000", "127.3.4.5", "[::1]:80", "app.localhost:1", "LOCALHOST."] {
            assert!(is_loopback_authority(ok), "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8080",
            "10.0.0.1:80",
            "localhost.evil.example",
            "",
            "[::2]:80",
            "127.0.0.1.evil:80",
            "[::1]evil.example",
            "[::1]:",
            "[::1]:80x",
            "[::1",
        ] {
            assert!(!is_loopback_authority(bad), "{bad}");
        }
        assert_eq!(origin_authority("http://127.0.0.1:8080"), Some("127.0.0.1:8080"));
        assert_eq!(origin_authority("null"), None);
    }
}
