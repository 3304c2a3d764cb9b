//! A real coordinator on a loopback TCP port with a real SQLite file, and a small blocking
//! HTTP client for driving it.
#![allow(dead_code)]

use std::time::Duration;

use serde_json::{json, Value};

pub struct TestServer {
    pub base: String,
    pub agent: ureq::Agent,
    pub dir: tempfile::TempDir,
    pub db: std::path::PathBuf,
    running: Option<server::Running>,
    pub rt: tokio::runtime::Runtime,
}

pub fn config(dir: &tempfile::TempDir) -> server::Config {
    let mut c = server::Config::new(dir.path().join("coordinator.db"), "127.0.0.1:0".parse().unwrap());
    c.lease_ttl = Duration::from_secs(30);
    c
}

impl TestServer {
    pub fn start() -> Self {
        Self::start_with(|_| {})
    }

    pub fn start_with(tweak: impl FnOnce(&mut server::Config)) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let mut c = config(&dir);
        tweak(&mut c);
        let db = c.db.clone();
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        let running = rt.block_on(server::start(c)).expect("server starts");
        let base = format!("http://{}", running.addr);
        // A fresh connection per request: a refusal sent before the body is read (a 401) ends
        // its connection, and a pooled one reused in that instant fails as "peer disconnected"
        // (seen once in `tokens_guard_worker_and_admin_endpoints` on a loaded machine).
        let agent = ureq::Agent::new_with_config(
            ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(30))).max_idle_connections(0).build(),
        );
        TestServer { base, agent, dir, db, running: Some(running), rt }
    }

    pub fn stop(&mut self) {
        if let Some(r) = self.running.take() {
            self.rt.block_on(r.shutdown()).unwrap();
        }
    }

    pub fn get(&self, path: &str, headers: &[(&str, &str)]) -> (u16, Value) {
        let (status, text) = self.get_text(path, headers);
        (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
    }

    pub fn get_text(&self, path: &str, headers: &[(&str, &str)]) -> (u16, String) {
        let mut req = self.agent.get(format!("{}{path}", self.base));
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        let mut resp = req.call().unwrap();
        (resp.status().as_u16(), resp.body_mut().read_to_string().unwrap())
    }

    pub fn get_bytes(&self, path: &str, headers: &[(&str, &str)]) -> (u16, Vec<u8>, Option<String>) {
        let mut req = self.agent.get(format!("{}{path}", self.base));
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        let mut resp = req.call().unwrap();
        let episode = resp.headers().get("x-checkpoint-episode").map(|v| v.to_str().unwrap().to_string());
        (resp.status().as_u16(), resp.body_mut().read_to_vec().unwrap(), episode)
    }

    /// Sends `body` as-is with the given content type (for malformed bodies too). Calls under
    /// `/api/leases` carry this build's protocol version, as the worker's do, unless `headers`
    /// give one.
    pub fn send(&self, method: &str, path: &str, headers: &[(&str, &str)], content_type: &str, body: &[u8]) -> (u16, Value) {
        let url = format!("{}{path}", self.base);
        let mut req = match method {
            "POST" => self.agent.post(url),
            "PUT" => self.agent.put(url),
            "PATCH" => self.agent.patch(url),
            other => panic!("method {other}"),
        };
        let protocol = experiment::protocol::PROTOCOL_HEADER;
        if path.starts_with("/api/leases") && !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case(protocol)) {
            req = req.header(protocol, experiment::protocol::PROTOCOL_VERSION.to_string());
        }
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        if !content_type.is_empty() {
            req = req.header("content-type", content_type);
        }
        let mut resp = req.send(body).unwrap();
        let status = resp.status().as_u16();
        let text = resp.body_mut().read_to_string().unwrap();
        (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
    }

    pub fn delete(&self, path: &str, headers: &[(&str, &str)]) -> (u16, Value) {
        let mut req = self.agent.delete(format!("{}{path}", self.base));
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        let mut resp = req.call().unwrap();
        let status = resp.status().as_u16();
        let text = resp.body_mut().read_to_string().unwrap();
        (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
    }

    pub fn post(&self, path: &str, headers: &[(&str, &str)], body: &Value) -> (u16, Value) {
        self.send("POST", path, headers, "application/json", body.to_string().as_bytes())
    }

    /// Claims a lease for `worker`/`slot`; returns (lease id, token, answer).
    pub fn claim(&self, headers: &[(&str, &str)], worker: &str, slot: u32) -> Option<(i64, String, Value)> {
        let (status, v) = self.post("/api/leases", headers, &json!({"worker": worker, "slot": slot}));
        match status {
            204 => None,
            201 => Some((v["lease"]["id"].as_i64().unwrap(), v["lease"]["token"].as_str().unwrap().to_string(), v)),
            other => panic!("claim answered {other}: {v}"),
        }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Genuine-looking metrics for `episode` of a trial whose curriculum is given by (c_r, c_l).
pub fn episode(n: u32, lift_mm: f64, success: f64, rotations: f64, reward: f64) -> Value {
    json!({
        "episode": n, "c_r": 0.51, "c_l": 0.49, "lr_mult": 0.9, "cumulative_reward": reward,
        "reward_rot": 12.5, "reward_lift": reward - 12.5, "mean_lift_mm": lift_mm, "max_lift_mm": lift_mm + 6.0,
        "lift_success_pct": success, "rotations": rotations, "contact_pct": 71.0, "policy_loss": -0.012,
        "value_loss": 3.2, "entropy": 9.93, "approx_kl": 0.0011, "clip_frac": 0.04
    })
}

/// A checkpoint's bytes as a worker lays them out (an 8-byte length, a JSON header naming the
/// episodes it was taken after, then the learner's state: here `payload`).
pub fn checkpoint(episodes_done: u32, payload: &[u8]) -> Vec<u8> {
    let header = format!(r#"{{"format":"waddington-trial-checkpoint/1","episodes_done":{episodes_done}}}"#);
    experiment::protocol::lay_out_checkpoint(header.as_bytes(), payload)
}

pub const TINY: &str = r#"{"name": "tiny", "curricula": ["C1", "C3"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 2, "episodes": 6, "steps_per_episode": 50, "lr_schedule": "piecewise"}"#;
