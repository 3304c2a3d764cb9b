//! Version skew seen by a real worker process: a coordinator of another build hands it a lease
//! whose spec this build cannot read, or refuses its protocol version. The coordinator here is a
//! small HTTP responder in the test (a newer build's coordinator does not exist yet); the lease
//! it hands out is a real coordinator's grant with one field added.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{json, Value};

use crate::common::{free_port, http, temp_dir, Coordinator, Proc};

/// One request as the responder saw it.
#[derive(Debug, Clone)]
struct Seen {
    method: String,
    path: String,
    protocol: Option<String>,
    body: String,
}

/// Answers each request with `answer(request, how many came before)`, closing the connection
/// after each; records every request.
fn responder(answer: impl Fn(&Seen, usize) -> (u16, String) + Send + 'static) -> (String, Arc<Mutex<Vec<Seen>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = seen.clone();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let mut line = String::new();
            if reader.read_line(&mut line).is_err() {
                continue;
            }
            let mut parts = line.split_whitespace();
            let (method, path) = (parts.next().unwrap_or("").to_string(), parts.next().unwrap_or("").to_string());
            let (mut length, mut protocol) = (0usize, None);
            loop {
                let mut h = String::new();
                if reader.read_line(&mut h).unwrap_or(0) == 0 || h == "\r\n" {
                    break;
                }
                let (k, v) = h.split_once(':').unwrap_or((&h, ""));
                match k.trim().to_ascii_lowercase().as_str() {
                    "content-length" => length = v.trim().parse().unwrap_or(0),
                    "x-waddington-protocol" => protocol = Some(v.trim().to_string()),
                    _ => {}
                }
            }
            let mut body = vec![0; length];
            let _ = reader.read_exact(&mut body);
            let req = Seen { method, path, protocol, body: String::from_utf8_lossy(&body).into_owned() };
            let n = {
                let mut all = log.lock().unwrap();
                all.push(req.clone());
                all.len() - 1
            };
            let (status, text) = answer(&req, n);
            let reply =
                format!("HTTP/1.1 {status} X\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{text}", text.len());
            let _ = stream.write_all(reply.as_bytes());
        }
    });
    (base, seen)
}

/// A real grant from a real coordinator of this build, for a one-trial sweep.
fn real_grant() -> Value {
    let dir = temp_dir("skew-grant");
    let c = Coordinator::start(&dir, free_port(), &[]);
    c.post_sweep(
        &json!({"name": "skew", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 4, "steps_per_episode": 20}),
    );
    let mut r = http()
        .post(&format!("{}/api/leases", c.base))
        .header(experiment::protocol::PROTOCOL_HEADER, experiment::protocol::PROTOCOL_VERSION.to_string())
        .send_json(json!({"worker": "probe", "slot": 0}))
        .unwrap();
    assert_eq!(r.status().as_u16(), 201);
    r.body_mut().read_json().unwrap()
}

fn worker(base: &str, dir: &std::path::Path) -> Proc {
    let args = ["work", "--server", base, "--slots", "1", "--name", "old", "--exit-when-idle"];
    Proc::spawn(&args, dir.join("worker.log"))
}

/// `/healthz` as a coordinator of this build answers it.
fn health() -> (u16, String) {
    let v = experiment::protocol::PROTOCOL_VERSION;
    (200, json!({"ok": true, "version": "0.1.0", "protocol": v, "oldest_worker_protocol": v}).to_string())
}

#[test]
fn a_worker_handed_a_lease_it_cannot_read_refuses_it_with_the_reason_and_keeps_claiming() {
    let mut grant = real_grant();
    grant["spec"]["world"]["a_newer_builds_field_m"] = json!(0.5);
    let lease = grant["lease"]["id"].as_i64().unwrap();
    let trial = grant["trial"]["id"].as_i64().unwrap();
    let claims = std::sync::atomic::AtomicUsize::new(0);
    let (base, seen) = responder(move |req, _| match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/healthz") => health(),
        ("POST", "/api/leases") if claims.fetch_add(1, std::sync::atomic::Ordering::SeqCst) == 0 => (201, grant.to_string()),
        ("POST", "/api/leases") => (204, String::new()),
        ("POST", p) if p.ends_with("/refuse") => (200, json!({"trial_id": trial, "trial_state": "queued", "attempts": 1}).to_string()),
        _ => (404, json!({"code": "no_route", "message": "not here"}).to_string()),
    });
    let dir = temp_dir("skew-refuse");
    let mut w = worker(&base, &dir);
    let status = w.wait_exit(Duration::from_secs(60)).expect("the worker exits once nothing is queued");
    assert!(status.success(), "worker exited {status}; log:\n{}", w.log_text());
    let seen: Vec<Seen> = seen.lock().unwrap().iter().filter(|r| r.path != "/healthz").cloned().collect();
    let paths: Vec<&str> = seen.iter().map(|r| r.path.as_str()).collect();
    assert_eq!(paths, ["/api/leases", format!("/api/leases/{lease}/refuse").as_str(), "/api/leases"], "{seen:?}");
    let reason: Value = serde_json::from_str(&seen[1].body).unwrap();
    let reason = reason["reason"].as_str().unwrap();
    assert!(reason.contains("a_newer_builds_field_m") && reason.contains("cannot run this trial"), "{reason}");
    let version = experiment::protocol::PROTOCOL_VERSION.to_string();
    assert!(seen.iter().all(|r| r.protocol.as_deref() == Some(version.as_str())), "every lease call names the protocol: {seen:?}");
}

#[test]
fn a_worker_whose_protocol_the_coordinator_refuses_exits_naming_both_versions() {
    let v = experiment::protocol::PROTOCOL_VERSION;
    // At start, from /healthz.
    let (base, _) =
        responder(move |_, _| (200, json!({"ok": true, "version": "9.0.0", "protocol": v + 1, "oldest_worker_protocol": v + 1}).to_string()));
    let mut w = worker(&base, &temp_dir("skew-health"));
    let status = w.wait_exit(Duration::from_secs(30)).expect("the worker exits at start");
    let log = w.log_text();
    assert!(!status.success() && log.contains(&format!("worker speaks {v}")) && log.contains(&format!("protocols {} to {}", v + 1, v + 1)), "{log}");
    // At a claim, when /healthz said nothing readable.
    let (base, _) = responder(move |req, _| match req.path.as_str() {
        "/healthz" => (404, "no".to_string()),
        _ => {
            let message = format!("worker speaks lease protocol {v}, this coordinator leases to protocols {0} to {0}", v + 1);
            (409, json!({"code": "protocol_mismatch", "message": message, "worker_protocol": v, "coordinator_protocol": v + 1}).to_string())
        }
    });
    let mut w = worker(&base, &temp_dir("skew-claim"));
    let status = w.wait_exit(Duration::from_secs(30)).expect("the worker exits instead of retrying forever");
    let log = w.log_text();
    assert!(!status.success() && log.contains(&format!("coordinator_protocol\":{}", v + 1)), "{log}");
}
