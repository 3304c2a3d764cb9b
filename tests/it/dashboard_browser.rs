//! The dashboard as a person sees it: the real coordinator (`waddington serve`) on loopback
//! with a fresh SQLite file, a small sweep trained for real by a worker, and headless Chromium
//! (Debian's `chromium`, driven by playwright-core from `tests/browser/dashboard.js`) looking
//! at the sweep list while the worker runs, the sweep page's figures, a trial's curves and its
//! animated replays (frames advance, pause, scrubber, speed, checkpoint selector), and the
//! new-sweep form (refusing an invalid sweep, then creating one from the quick preset). It also
//! holds the page to the figures' vocabulary (colours, names, each preset's values: computed
//! here from `figures` and `experiment`, not from the page or the coordinator's vocabulary
//! route) and checks that an answer for a page the user has left does not draw over the newer
//! page. Screenshots are kept in `target/dashboard-screenshots/`.
//!
//! A second test (`tests/browser/console.js`) looks at the researcher's console on a sweep of
//! two variants and a one-seed sweep, both trained for real: the variant column and filters,
//! the variants compared, each metric's ordering stated only as far as the summary's tests go
//! (ties, "no difference detected", no interval for one trial), a trial's any-metric chart and
//! downloads, the workers page, and the form's profile and advanced JSON validated live.
//! Screenshots in `target/console-screenshots/`.
//!
//! Needs: `node`, `/usr/bin/chromium` (or `$CHROMIUM`) and `npm ci --prefix tests/browser`;
//! without them the test fails and says what is missing.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};

use crate::common::repo;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

const CURRICULA: [&str; 2] = ["C1", "C3"];
const TACTILE: [&str; 2] = ["none", "3d"];

/// Kills and reaps a child process when dropped, so a failing test leaves nothing running.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `target/` of this build (the binary lives in `target/<profile>/`).
fn target_dir() -> PathBuf {
    let exe = Path::new(env!("CARGO_BIN_EXE_waddington"));
    exe.parent().and_then(Path::parent).map(Path::to_path_buf).unwrap_or_else(|| repo().join("target"))
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn scratch_dir() -> PathBuf {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    let dir = std::env::temp_dir().join(format!("wadd-dashboard-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Fails, naming what to install, unless node, Chromium and playwright-core are all there.
fn browser_tools() -> (PathBuf, PathBuf) {
    let chromium = PathBuf::from(std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into()));
    let mut missing = Vec::new();
    if !chromium.exists() {
        missing.push(format!("Chromium at {} (apt-get install -y chromium, or set CHROMIUM)", chromium.display()));
    }
    let node_ok = Command::new("node").arg("--version").output().map(|o| o.status.success()).unwrap_or(false);
    if !node_ok {
        missing.push("node on PATH (apt-get install -y nodejs npm)".to_string());
    }
    let browser_dir = repo().join("tests/browser");
    if !browser_dir.join("node_modules/playwright-core/package.json").exists() {
        missing.push("playwright-core in tests/browser/node_modules (npm ci --prefix tests/browser)".to_string());
    }
    assert!(missing.is_empty(), "the dashboard browser test cannot run; missing: {} (`cargo xtask test` installs them all)", missing.join("; "));
    (chromium, browser_dir)
}

struct Http {
    agent: ureq::Agent,
    base: String,
}

impl Http {
    fn new(base: &str) -> Self {
        let agent = ureq::Agent::config_builder().http_status_as_error(false).timeout_global(Some(Duration::from_secs(60))).build().into();
        Http { agent, base: base.to_string() }
    }

    fn get(&self, path: &str) -> (u16, Value) {
        match self.agent.get(&format!("{}{path}", self.base)).call() {
            Ok(mut r) => (r.status().as_u16(), r.body_mut().read_json().unwrap_or(Value::Null)),
            Err(_) => (0, Value::Null),
        }
    }

    fn post(&self, path: &str, body: &Value, lease_token: Option<&str>) -> (u16, Value) {
        let mut req = self.agent.post(&format!("{}{path}", self.base));
        if let Some(t) = lease_token {
            req = req.header("X-Lease-Token", t);
        }
        let mut r = req.send_json(body).unwrap_or_else(|e| panic!("POST {path}: {e}"));
        (r.status().as_u16(), r.body_mut().read_json().unwrap_or(Value::Null))
    }
}

/// What the page must show, from the figures' palette and the presets as the coordinator
/// resolves them (tests/browser/dashboard.js, EXPECT_VOCABULARY).
fn expected_vocabulary() -> Value {
    let mut colours = serde_json::Map::new();
    // The paper's curricula, a lower-case spelling of one, and users' own ids (one not ASCII).
    for id in figures::CURRICULUM_COLOURS.iter().map(|(id, _)| *id).chain(["c2", "my-curriculum", "C9", "lift first, then roll ü"]) {
        colours.insert(id.to_string(), json!(figures::curriculum_colour_hex(id)));
    }
    let labels: serde_json::Map<String, Value> =
        figures::CURRICULUM_COLOURS.iter().map(|(id, _)| (id.to_string(), json!(figures::curriculum_label(id)))).collect();
    let tactile_labels: serde_json::Map<String, Value> =
        experiment::TactileMode::ALL.iter().map(|m| (m.as_str().to_string(), json!(figures::tactile_label(m.as_str())))).collect();
    // The form's presets: those without registered hypotheses (which it cannot carry).
    let presets: Vec<Value> = experiment::sweep::PRESETS
        .iter()
        .map(|id| (id, experiment::sweep::SweepRequest::preset_named(id).unwrap().resolve().unwrap()))
        .filter(|(_, def)| def.hypotheses.is_empty())
        .map(|(id, def)| {
            json!({
                "id": id,
                "name": def.name,
                "curricula": def.curricula.iter().map(|c| c.id.as_str()).collect::<Vec<_>>(),
                "tactile": def.tactile.iter().map(|m| m.as_str()).collect::<Vec<_>>(),
                "objects": def.objects.iter().map(|o| o.id.as_str()).collect::<Vec<_>>(),
                "seeds": def.seeds.len(),
                "episodes": def.episodes,
                "steps_per_episode": def.steps_per_episode,
                "lr_schedule": def.lr_schedules.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
                "checkpoint_every": def.checkpoint_every,
            })
        })
        .collect();
    json!({"colours": colours, "labels": labels, "tactile_labels": tactile_labels, "band_colour": figures::BAND_HEX, "presets": presets})
}

/// `waddington serve` on a free loopback port with `extra` flags, once it answers /healthz.
fn start_coordinator(dir: &Path, extra: &[&str]) -> (Running, String) {
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let log = std::fs::File::create(dir.join("serve.log")).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_waddington"))
        .args(["serve", "--db"])
        .arg(dir.join("waddington.db"))
        .args(["--listen", &listen, "--web-dir"])
        .arg(repo().join("web"))
        .args(extra)
        .env_remove("WADDINGTON_WORKER_TOKEN")
        .env_remove("WADDINGTON_ADMIN_TOKEN")
        .env_remove("WADDINGTON_READ_TOKEN")
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .expect("start `waddington serve`");
    let mut server = Running(child);
    let base = format!("http://{listen}");
    let http = Http::new(&base);
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if http.get("/healthz").0 == 200 {
            break;
        }
        if let Ok(Some(status)) = server.0.try_wait() {
            panic!("`waddington serve` exited with {status}: {}", std::fs::read_to_string(dir.join("serve.log")).unwrap_or_default());
        }
        assert!(Instant::now() < deadline, "the coordinator did not answer /healthz within 60 s");
        std::thread::sleep(Duration::from_millis(100));
    }
    (server, base)
}

/// A real worker process training the sweep's trials.
fn start_worker(base: &str, dir: &Path) -> Running {
    let log = std::fs::File::create(dir.join("work.log")).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_waddington"))
        .args(["work", "--server", base, "--slots", "2", "--batch-episodes", "2", "--name", "browser-test-worker"])
        .env_remove("WADDINGTON_WORKER_TOKEN")
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .expect("start `waddington work`");
    Running(child)
}

#[test]
fn dashboard_shows_live_progress_waddington_paths_per_curriculum_and_form_errors() {
    let (chromium, browser_dir) = browser_tools();
    let dir = scratch_dir();
    let (_server, base) = start_coordinator(&dir, &[]);
    let http = Http::new(&base);

    // A sweep small enough to train in seconds: 2 curricula × 2 tactile modes × 2 seeds,
    // 8 episodes of 100 steps, switching after episode 4.
    let (status, created) = http.post(
        "/api/sweeps",
        &json!({
            "name": "browser-check",
            "curricula": CURRICULA,
            "tactile": TACTILE,
            "objects": ["O1"],
            "seeds": 2,
            "episodes": 8,
            "steps_per_episode": 100,
            "lr_schedule": "piecewise",
            "checkpoint_every": 4,
            // One registered hypothesis the rows decide: C3 rewards rotation in its first
            // phase (c_r 0.51), C1 does not (0). The page must show it holding.
            "hypotheses": [{"id": "c3-rotation-reward", "says": "C3 rewards rotation in phase 1, C1 does not", "test": "paired-t",
                "metric": "c_r", "episodes": [1, 4], "compare": [{"curriculum": "C3", "tactile": "none"}, {"curriculum": "C1", "tactile": "none"}],
                "expect": "greater"}],
        }),
        None,
    );
    assert_eq!(status, 201, "creating the sweep: {created}");
    let sweep_id = created["id"].as_i64().expect("sweep id");
    assert_eq!(created["trials"], 8);

    let shots = target_dir().join("dashboard-screenshots");
    let _ = std::fs::remove_dir_all(&shots);
    let mut browser = Command::new("node")
        .arg(browser_dir.join("dashboard.js"))
        .arg(&base)
        .arg(sweep_id.to_string())
        .arg(&shots)
        .env("CHROMIUM", &chromium)
        .env("EXPECT_CURRICULA", CURRICULA.join(","))
        .env("EXPECT_TACTILE", TACTILE.join(","))
        .env("DONE_TIMEOUT_S", "600")
        .env("EXPECT_CLAIM", "c3-rotation-reward=holds")
        .env("QUICK_PRESET_JSON", serde_json::to_string(&experiment::sweep::SweepRequest::quick()).unwrap())
        .env("EXPECT_VOCABULARY", expected_vocabulary().to_string())
        .current_dir(&browser_dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start node");
    let stdout = browser.stdout.take().unwrap();
    let stderr = browser.stderr.take().unwrap();
    let browser = Running(browser);
    let (lines_tx, lines) = mpsc::channel::<String>();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if lines_tx.send(line).is_err() {
                break;
            }
        }
    });
    let err_tail = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            all.push_str(&line);
            all.push('\n');
        }
        all
    });

    // The script shows the empty sweep first, then says READY: only then does training start,
    // so the page must follow the progress live.
    let deadline = Instant::now() + Duration::from_secs(900);
    let mut transcript = Vec::new();
    let mut worker: Option<Running> = None;
    let outcome = loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left.min(Duration::from_secs(5))) {
            Ok(line) => {
                eprintln!("browser: {line}");
                if line == "READY" {
                    worker = Some(start_worker(&base, &dir));
                }
                let end = line == "PASS" || line.starts_with("FAIL");
                transcript.push(line);
                if end {
                    break transcript.last().cloned().unwrap();
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) if Instant::now() < deadline => {
                if let Some(w) = worker.as_mut() {
                    if let Ok(Some(status)) = w.0.try_wait() {
                        let sweep = http.get(&format!("/api/sweeps/{sweep_id}")).1;
                        if sweep["state"] != "done" {
                            break format!(
                                "FAIL the worker exited with {status} before the sweep was done: {}",
                                std::fs::read_to_string(dir.join("work.log")).unwrap_or_default()
                            );
                        }
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => break "FAIL the browser check took longer than 15 minutes".to_string(),
            Err(mpsc::RecvTimeoutError::Disconnected) => break "FAIL the browser script ended without a verdict".to_string(),
        }
    };
    drop(worker);
    drop(browser);
    let stderr = err_tail.join().unwrap_or_default();
    assert_eq!(
        outcome,
        "PASS",
        "\n{}\nbrowser stderr:\n{stderr}\nscreenshots in {}\ncoordinator log:\n{}",
        transcript.join("\n"),
        shots.display(),
        std::fs::read_to_string(dir.join("serve.log")).unwrap_or_default().lines().rev().take(40).collect::<Vec<_>>().join("\n")
    );
    for shot in
        ["1-sweeps-queued.png", "3-sweeps-done.png", "4-sweep.png", "5-waddington.png", "6b-replay.png", "7-form-refused.png", "8-form-created.png"]
    {
        assert!(shots.join(shot).exists(), "screenshot {shot} was not kept");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dashboard_asks_once_for_the_read_token_and_keeps_it() {
    let (chromium, browser_dir) = browser_tools();
    let dir = scratch_dir();
    let (read, admin) = ("browser-read-token", "browser-admin-token");
    let (_server, base) = start_coordinator(&dir, &["--read-token", read, "--admin-token", admin]);
    let http = Http::new(&base);
    assert_eq!(http.get("/api/sweeps").0, 401, "reads need the token");
    let mut created = http
        .agent
        .post(&format!("{base}/api/sweeps"))
        .header("Authorization", &format!("Bearer {admin}"))
        .send_json(json!({"name": "read-token-check", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 4}))
        .unwrap();
    assert_eq!(created.status().as_u16(), 201);
    let sweep_id = created.body_mut().read_json::<Value>().unwrap()["id"].as_i64().unwrap();

    let out = Command::new("node")
        .arg(browser_dir.join("read_token.js"))
        .arg(&base)
        .arg(sweep_id.to_string())
        .arg(read)
        .env("CHROMIUM", &chromium)
        .current_dir(&browser_dir)
        .output()
        .expect("start node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.lines().last() == Some("PASS"),
        "{stdout}\nbrowser stderr:\n{}\ncoordinator log:\n{}",
        String::from_utf8_lossy(&out.stderr),
        std::fs::read_to_string(dir.join("serve.log")).unwrap_or_default()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Polls the sweep until it is done (a worker trains it meanwhile), failing with the worker's
/// log if it is not within `limit`.
fn wait_until_done(http: &Http, sweep_id: i64, dir: &Path, limit: Duration) {
    let deadline = Instant::now() + limit;
    loop {
        let (_, status) = http.get(&format!("/api/sweeps/{sweep_id}"));
        if status["state"] == "done" {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "sweep {sweep_id} was not done within {limit:?} ({}): {}",
            status["trials"],
            std::fs::read_to_string(dir.join("work.log")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// The researcher's console (tests/browser/console.js): a sweep of two variants (two learning
/// rates) trained for real, its trials table with a variant column and filters, the variants
/// compared side by side, each metric's ranking stated as the statistics allow (a tie when
/// nothing lifts, "no difference detected" when the paired test is not significant, no
/// interval for one seed), the trial page's variant, any-metric chart and downloads, the
/// workers page, and the form's profile and advanced JSON checked live by the coordinator.
#[test]
fn dashboard_compares_variants_and_states_only_the_orderings_the_statistics_support() {
    let (chromium, browser_dir) = browser_tools();
    let dir = scratch_dir();
    let (_server, base) = start_coordinator(&dir, &[]);
    let http = Http::new(&base);

    // 2 variants × 2 curricula × 2 tactile modes × 2 seeds, 4 episodes of 50 steps: 16 trials
    // that learn nothing in that time (a lift tie) and differ by chance only.
    let (status, created) = http.post(
        "/api/sweeps",
        &json!({
            "name": "variants-check",
            "curricula": CURRICULA,
            "tactile": TACTILE,
            "objects": ["O1"],
            "seeds": 2,
            "episodes": 4,
            "steps_per_episode": 50,
            "checkpoint_every": 2,
            "profile": "lift-norm",
            "variants": [
                {"name": "lr-3e-4", "ppo": {"learning_rate": 0.0003}},
                {"name": "lr-1e-3", "ppo": {"learning_rate": 0.001}},
            ],
        }),
        None,
    );
    assert_eq!(status, 201, "creating the variants sweep: {created}");
    assert_eq!(created["trials"], 16);
    let variants_id = created["id"].as_i64().unwrap();
    // One seed per curriculum: means without an interval and no paired test.
    let (status, created) = http.post(
        "/api/sweeps",
        &json!({"name": "one-seed-check", "curricula": CURRICULA, "tactile": ["none"], "objects": ["O1"], "seeds": 1,
                "episodes": 2, "steps_per_episode": 50, "checkpoint_every": 1, "profile": "lift-norm"}),
        None,
    );
    assert_eq!(status, 201, "creating the one-seed sweep: {created}");
    let one_seed_id = created["id"].as_i64().unwrap();
    // An adaptive curriculum whose first phase (at most 3 episodes) ends after its first.
    let (status, created) = http.post(
        "/api/sweeps",
        &json!({"name": "adaptive-check", "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 4, "steps_per_episode": 50,
                "curricula": [{"id": "C1-quick", "phases": [
                    {"episodes": 3, "c_r": 0.0, "c_l": 0.49, "until": {"metric": "max_lift_mm", "window": 1, "at_least": -1000000.0}},
                    {"episodes": 1, "c_r": 0.51, "c_l": 0.49}]}]}),
        None,
    );
    assert_eq!(status, 201, "creating the adaptive sweep: {created}");
    let adaptive_id = created["id"].as_i64().unwrap();

    let _worker = start_worker(&base, &dir);
    for id in [variants_id, one_seed_id, adaptive_id] {
        wait_until_done(&http, id, &dir, Duration::from_secs(300));
    }

    let shots = target_dir().join("console-screenshots");
    let _ = std::fs::remove_dir_all(&shots);
    let profiles: Vec<&str> = experiment::Profile::ALL.iter().map(|p| p.as_str()).collect();
    // The worker stays up: the workers page must show it connected.
    let out = Command::new("node")
        .arg(browser_dir.join("console.js"))
        .arg(&base)
        .arg(variants_id.to_string())
        .arg(one_seed_id.to_string())
        .arg(&shots)
        .arg(adaptive_id.to_string())
        .env("CHROMIUM", &chromium)
        .env("EXPECT_WORKER", "browser-test-worker")
        .env("EXPECT_PROFILES", profiles.join(","))
        .current_dir(&browser_dir)
        .output()
        .expect("start node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.lines().last() == Some("PASS"),
        "{stdout}\nbrowser stderr:\n{}\nscreenshots in {}\ncoordinator log:\n{}",
        String::from_utf8_lossy(&out.stderr),
        shots.display(),
        std::fs::read_to_string(dir.join("serve.log")).unwrap_or_default().lines().rev().take(40).collect::<Vec<_>>().join("\n")
    );
    for shot in ["1-variants-sweep.png", "2-comparison.png", "3-one-seed.png", "4-trial.png", "5-workers.png", "6-form.png"] {
        assert!(shots.join(shot).exists(), "screenshot {shot} was not kept");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
