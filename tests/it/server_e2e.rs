//! The real `waddington serve` process on loopback: a lease that stops heart-beating expires
//! and its trial resumes elsewhere from its checkpoint, a stale worker gets 409, SIGTERM stops
//! the coordinator cleanly and a restart on the same database keeps everything.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

struct Coordinator {
    child: Child,
    base: String,
}

impl Coordinator {
    fn start(db: &std::path::Path, extra: &[&str]) -> Coordinator {
        let mut child = Command::new(env!("CARGO_BIN_EXE_waddington"))
            .args(["serve", "--db", db.to_str().unwrap(), "--listen", "127.0.0.1:0"])
            .args(extra)
            .env_remove("WADDINGTON_WORKER_TOKEN")
            .env_remove("WADDINGTON_ADMIN_TOKEN")
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn waddington serve");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let base = line.trim().strip_prefix("listening on ").unwrap_or_else(|| panic!("unexpected first line {line:?}")).to_string();
        Coordinator { child, base }
    }

    fn terminate(mut self) -> std::process::ExitStatus {
        let pid = self.child.id().to_string();
        assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < deadline, "coordinator did not stop on SIGTERM");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Coordinator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::new_with_config(ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(30))).build())
}

/// POSTs `body`; lease calls carry this build's protocol version, as a worker's do.
fn post(a: &ureq::Agent, url: String, token: Option<&str>, body: Value) -> (u16, Value) {
    let mut req = a.post(url).header(experiment::protocol::PROTOCOL_HEADER, experiment::protocol::PROTOCOL_VERSION.to_string());
    if let Some(t) = token {
        req = req.header("x-lease-token", t);
    }
    let mut resp = req.send_json(body).unwrap();
    let status = resp.status().as_u16();
    let text = resp.body_mut().read_to_string().unwrap();
    (status, serde_json::from_str(&text).unwrap_or(Value::Null))
}

fn get(a: &ureq::Agent, url: String) -> Value {
    a.get(url).call().unwrap().body_mut().read_json().unwrap()
}

fn rows(range: std::ops::RangeInclusive<u32>) -> Value {
    let rows: Vec<Value> = range
        .map(|e| {
            json!({"episode": e, "c_r": 0.0, "c_l": 0.49, "lr_mult": 0.8, "cumulative_reward": -250.0 + e as f64, "reward_rot": 0.0,
                   "reward_lift": -250.0 + e as f64, "mean_lift_mm": 3.0 * e as f64, "max_lift_mm": 9.0, "lift_success_pct": 5.0,
                   "rotations": 0.1, "contact_pct": 40.0, "policy_loss": -0.01, "value_loss": 2.0, "entropy": 9.9,
                   "approx_kl": 0.001, "clip_frac": 0.02})
        })
        .collect();
    json!({ "episodes": rows })
}

#[test]
fn expired_trial_resumes_from_checkpoint_and_survives_a_coordinator_restart() {
    let dir = crate::common::temp_dir("server-e2e");
    let db = dir.join("coordinator.db");
    let a = agent();
    let c = Coordinator::start(&db, &["--lease-ttl-s", "1"]);
    let b = c.base.clone();

    let (st, v) = post(
        &a,
        format!("{b}/api/sweeps"),
        None,
        json!({"name": "e2e", "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"], "seeds": 2, "episodes": 4}),
    );
    assert_eq!(st, 201, "{v}");
    let sweep = v["id"].as_i64().unwrap();

    // A worker leases the first trial, stores two episodes and a checkpoint, then goes silent.
    let (st, dead) = post(&a, format!("{b}/api/leases"), None, json!({"worker": "dead-host", "slot": 0}));
    assert_eq!(st, 201, "{dead}");
    let (dl, dt) = (dead["lease"]["id"].as_i64().unwrap(), dead["lease"]["token"].as_str().unwrap().to_string());
    assert_eq!(post(&a, format!("{b}/api/leases/{dl}/episodes"), Some(&dt), rows(1..=2)).0, 200);
    let mut resp = a.put(format!("{b}/api/leases/{dl}/checkpoint?episode=2")).header("x-lease-token", &dt).send(&checkpoint_after_two()[..]).unwrap();
    assert_eq!(resp.status().as_u16(), 200, "{}", resp.body_mut().read_to_string().unwrap());
    std::thread::sleep(Duration::from_millis(2500));

    // Another worker gets the same trial back, second attempt, with the checkpoint.
    let (st, alive) = post(&a, format!("{b}/api/leases"), None, json!({"worker": "alive-host", "slot": 0}));
    assert_eq!(st, 201);
    assert_eq!(alive["trial"]["id"], dead["trial"]["id"]);
    assert_eq!(alive["trial"]["attempt"], 2);
    assert_eq!(alive["checkpoint"]["episode"], 2);
    assert_eq!(alive["episodes_stored"], 2);
    let (al, at) = (alive["lease"]["id"].as_i64().unwrap(), alive["lease"]["token"].as_str().unwrap().to_string());
    let mut ck = a.get(format!("{b}/api/leases/{al}/checkpoint")).header("x-lease-token", &at).call().unwrap();
    assert_eq!(ck.body_mut().read_to_vec().unwrap(), checkpoint_after_two());

    // The silent worker wakes up: every call on its old lease is refused.
    let (st, e) = post(&a, format!("{b}/api/leases/{dl}/heartbeat"), Some(&dt), json!({}));
    assert_eq!((st, e["code"].as_str()), (409, Some("lease_not_current")));
    assert_eq!(post(&a, format!("{b}/api/leases/{dl}/episodes"), Some(&dt), rows(3..=4)).0, 409);

    // The live worker finishes both trials (re-sending episode 2 is harmless).
    assert_eq!(post(&a, format!("{b}/api/leases/{al}/episodes"), Some(&at), rows(2..=4)).1["inserted"], 2);
    assert_eq!(post(&a, format!("{b}/api/leases/{al}/complete"), Some(&at), json!({})).0, 200);
    let (_, second) = post(&a, format!("{b}/api/leases"), None, json!({"worker": "alive-host", "slot": 0}));
    let (sl, stok) = (second["lease"]["id"].as_i64().unwrap(), second["lease"]["token"].as_str().unwrap().to_string());
    assert_eq!(post(&a, format!("{b}/api/leases/{sl}/episodes"), Some(&stok), rows(1..=4)).0, 200);
    assert_eq!(post(&a, format!("{b}/api/leases/{sl}/complete"), Some(&stok), json!({})).0, 200);
    let status = get(&a, format!("{b}/api/sweeps/{sweep}"));
    assert_eq!((status["state"].as_str(), status["episodes_done"].as_i64()), (Some("done"), Some(8)));
    let trials = get(&a, format!("{b}/api/sweeps/{sweep}/trials"));
    assert_eq!(trials["trials"][0]["attempts"], 1);

    // SIGTERM: a clean exit. A restart on the same file serves the same results.
    assert!(c.terminate().success());
    let c = Coordinator::start(&db, &[]);
    let status = get(&a, format!("{}/api/sweeps/{sweep}", c.base));
    assert_eq!((status["state"].as_str(), status["episodes_done"].as_i64()), (Some("done"), Some(8)));
    let mut csv = a.get(format!("{}/api/sweeps/{sweep}/episodes.csv", c.base)).call().unwrap();
    let csv = csv.body_mut().read_to_string().unwrap();
    assert!(csv.starts_with("trial_id,curriculum,tactile,object,seed,episode,"));
    assert_eq!(csv.lines().count(), 9);
    let summary = get(&a, format!("{}/api/sweeps/{sweep}/summary", c.base));
    assert_eq!(summary["groups"][0]["points"].as_array().unwrap().last().unwrap()["mean_lift_mm"]["mean"], 12.0);
    drop(c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn coordinator_refuses_a_public_address_without_tokens() {
    let dir = std::env::temp_dir().join(format!("waddington-server-public-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_waddington"))
        .args(["serve", "--db", dir.join("x.db").to_str().unwrap(), "--listen", "0.0.0.0:0"])
        .env_remove("WADDINGTON_WORKER_TOKEN")
        .env_remove("WADDINGTON_ADMIN_TOKEN")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("non-loopback"), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_coordinator_on_the_same_database_exits_naming_the_first() {
    let dir = crate::common::temp_dir("two-coordinators");
    let db = dir.join("coordinator.db");
    let first = Coordinator::start(&db, &[]);
    let port = crate::common::free_port().to_string();
    let listen = format!("127.0.0.1:{port}");
    let mut second = crate::common::Proc::spawn(&["serve", "--db", db.to_str().unwrap(), "--listen", &listen], dir.join("second.log"));
    let status = second.wait_exit(Duration::from_secs(30)).expect("the second coordinator exits");
    let log = second.log_text();
    assert!(!status.success(), "{log}");
    assert!(log.contains("in use by another coordinator") && log.contains(&format!("pid {}", first.child.id())), "{log}");
    // The first is unharmed.
    let a = agent();
    assert!(a.get(format!("{}/healthz", first.base)).call().unwrap().status().is_success());
}

/// The coordinator's peak resident memory so far (VmHWM), in bytes.
fn peak_rss_bytes(c: &Coordinator) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{}/status", c.child.id())).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).expect("VmHWM in /proc/PID/status");
    line.split_whitespace().nth(1).unwrap().parse::<u64>().unwrap() * 1024
}

#[test]
fn a_large_wrong_shaped_replay_costs_less_than_twice_its_size_and_a_stale_lease_none() {
    let db = crate::common::temp_dir("replay-mem").join("coordinator.db");
    let a = agent();
    let c = Coordinator::start(&db, &[]);
    let b = c.base.clone();
    let (st, v) = post(
        &a,
        format!("{b}/api/sweeps"),
        None,
        json!({"name": "mem", "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"], "seeds": 1, "episodes": 4}),
    );
    assert_eq!(st, 201, "{v}");
    let (st, lease) = post(&a, format!("{b}/api/leases"), None, json!({"worker": "w", "slot": 0}));
    assert_eq!(st, 201, "{lease}");
    let (id, token) = (lease["lease"]["id"].as_i64().unwrap(), lease["lease"]["token"].as_str().unwrap().to_string());

    // ≈ 15 MB of frames of the right shape, then a field of the wrong type: it fails only at
    // its very end.
    let row = format!("[{}]", vec!["0.123456"; experiment::replay::REPLAY_COLUMNS.len()].join(","));
    let frames = vec![row.as_str(); 15_000_000 / (row.len() + 1)].join(",");
    let body = format!(r#"{{"episode": 1, "frames": [{frames}], "columns": 7}}"#);
    let put = |token: &str| {
        let mut resp = a
            .put(format!("{b}/api/leases/{id}/replays/1"))
            .header("x-lease-token", token)
            .header("content-type", "application/json")
            .send(body.as_bytes())
            .unwrap();
        (resp.status().as_u16(), resp.body_mut().read_to_string().unwrap())
    };
    let before = peak_rss_bytes(&c);
    let (st, text) = put("not-the-lease-token");
    assert_eq!(st, 409, "a stale or wrong lease is refused before its body is read: {text}");
    let (st, text) = put(&token);
    assert!(st == 400 || st == 422, "{st} {text}");
    let raised = peak_rss_bytes(&c).saturating_sub(before);
    // The body's buffer and nothing that grows with the frames: the frames are checked as they
    // are parsed and not kept (a frame of the wrong length ends the parse at once). Measured
    // 1.01-1.03x (commit of this test); keeping the frames cost 1.3-2.0x, the tree re-read 18x.
    // The issue's bound is 2x; 1.5x also fails if the frames are kept again.
    assert!(raised < 3 * body.len() as u64 / 2, "the upload of {} bytes raised the peak by {raised} bytes", body.len());
    eprintln!("a {} byte wrong-shaped replay raised the coordinator's peak by {raised} bytes", body.len());
}

/// A checkpoint after two episodes as a worker lays it out (an 8-byte length, the JSON header,
/// then the learner's state: here a few bytes).
fn checkpoint_after_two() -> Vec<u8> {
    let header = br#"{"format":"waddington-trial-checkpoint/1","episodes_done":2}"#;
    experiment::protocol::lay_out_checkpoint(header, b"after-two")
}
