//! The command-line client against real processes: a coordinator with an admin token, two
//! idle workers that `waddington workers` lists, and a sweep validated, submitted, watched to
//! its end, downloaded, then another cancelled (watch fails), resumed, extended by a seed
//! (watch succeeds), labelled and listed by tag, and the first deleted — all through
//! `waddington sweep …`.

use std::process::{Command, Output};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::common::{free_port, temp_dir, Coordinator, BIN};

const ADMIN: &str = "cli-admin-token";

fn cli(base: &str, token: Option<&str>, args: &[&str]) -> Output {
    let mut cmd = Command::new(BIN);
    cmd.args(args).env("WADDINGTON_SERVER", base).env_remove("WADDINGTON_READ_TOKEN").env_remove("WADDINGTON_ADMIN_TOKEN");
    if let Some(t) = token {
        cmd.env("WADDINGTON_ADMIN_TOKEN", t);
    }
    cmd.output().unwrap()
}

/// Writes a sweep definition to `dir/file` and returns its path.
fn definition_file(dir: &std::path::Path, file: &str, definition: Value) -> String {
    let path = dir.join(file);
    std::fs::write(&path, definition.to_string()).unwrap();
    path.to_str().unwrap().to_string()
}

fn ok(out: &Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "exit {}: {text}\nstderr: {}", out.status, String::from_utf8_lossy(&out.stderr));
    text
}

#[test]
fn the_cli_validates_submits_watches_downloads_cancels_resumes_and_deletes_and_lists_workers() {
    let dir = temp_dir("cli");
    let c = Coordinator::start(&dir, free_port(), &["--admin-token", ADMIN]);
    let b = c.base.clone();

    // Two idle workers: both listed, idle, within the window.
    let _w1 = c.worker("cli-a", &[]);
    let _w2 = c.worker("cli-b", &[]);
    let end = Instant::now() + Duration::from_secs(30);
    let listed = loop {
        let v: Value = serde_json::from_str(&ok(&cli(&b, None, &["workers", "--json"]))).unwrap();
        if v["connected"] == 2 || Instant::now() > end {
            break v;
        }
        std::thread::sleep(Duration::from_millis(300));
    };
    let names: Vec<&str> = listed["workers"].as_array().unwrap().iter().filter_map(|w| w["name"].as_str()).collect();
    // A worker's name is its --name and its pid.
    assert!(names.iter().any(|n| n.starts_with("cli-a:")) && names.iter().any(|n| n.starts_with("cli-b:")), "{listed}");
    assert!(
        listed["workers"].as_array().unwrap().iter().all(|w| w["state"] == "idle" && w["protocol"] == experiment::protocol::PROTOCOL_VERSION),
        "{listed}"
    );
    assert!(ok(&cli(&b, None, &["workers"])).starts_with("2 connected"));

    let def = definition_file(
        &dir,
        "sweep.json",
        json!({"name": "cli", "curricula": ["C1"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 1, "episodes": 4, "steps_per_episode": 50}),
    );

    // Validate: the count and cost, nothing stored; without the admin token a clear refusal.
    let said = ok(&cli(&b, Some(ADMIN), &["sweep", "validate", &def]));
    assert!(said.starts_with("valid: 2 trials, 8 episodes (8 simulated), 400 samples simulated"), "{said}");
    let refused = cli(&b, None, &["sweep", "submit", &def]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--admin-token"), "{}", String::from_utf8_lossy(&refused.stderr));
    assert_eq!(ok(&cli(&b, None, &["sweep", "list"])), "", "nothing was stored");
    // A refused definition is one line naming the field, never a stack backtrace.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, json!({"name": "bad", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": -2}).to_string()).unwrap();
    let refused = Command::new(BIN)
        .args(["sweep", "validate", bad.to_str().unwrap()])
        .env("WADDINGTON_SERVER", &b)
        .env("WADDINGTON_ADMIN_TOKEN", ADMIN)
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{said}");
    assert!(said.starts_with("Error: ") && said.contains("seeds") && said.contains("not -2"), "{said}");
    assert!(!said.to_lowercase().contains("backtrace") && said.trim_end().lines().count() <= 3, "{said}");
    // Help names the environment variable without a dangling `=`.
    let help = ok(&cli(&b, None, &["sweep", "list", "--help"]));
    assert!(help.contains("[env: WADDINGTON_SERVER]"), "{help}");

    // Submit, watch to the end (exit 0), download.
    let id = ok(&cli(&b, Some(ADMIN), &["sweep", "submit", &def])).trim().to_string();
    let watched = ok(&cli(&b, None, &["sweep", "watch", &id, "--interval-s", "0.3"]));
    assert!(watched.contains(": done;"), "{watched}");
    let out = dir.join("download");
    let said = ok(&cli(&b, None, &["sweep", "download", &id, "--out", out.to_str().unwrap()]));
    assert!(said.contains("episodes.csv") && said.contains("waddington.svg"), "{said}");
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8, "a header and 8 rows");
    assert!(std::fs::read_to_string(out.join("waddington.svg")).unwrap().starts_with("<svg"));
    let status: Value = serde_json::from_str(&std::fs::read_to_string(out.join("status.json")).unwrap()).unwrap();
    assert_eq!(status["state"], "done");

    // Another, cancelled at once: watch fails; resumed: watch succeeds; then deleted.
    let long = definition_file(
        &dir,
        "long.json",
        json!({"name": "cli-2", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 2, "episodes": 4, "steps_per_episode": 50}),
    );
    let id2 = ok(&cli(&b, Some(ADMIN), &["sweep", "submit", &long])).trim().to_string();
    ok(&cli(&b, Some(ADMIN), &["sweep", "cancel", &id2]));
    let failed = cli(&b, None, &["sweep", "watch", &id2]);
    assert!(!failed.status.success() && String::from_utf8_lossy(&failed.stderr).contains("ended cancelled"));
    let said = ok(&cli(&b, Some(ADMIN), &["sweep", "resume", &id2]));
    assert!(said.starts_with("requeued"), "{said}");
    let said = ok(&cli(&b, Some(ADMIN), &["sweep", "extend", &id2, "--more", "1"]));
    assert!(said.starts_with("added 1 trials for seeds [3]"), "{said}");
    ok(&cli(&b, None, &["sweep", "watch", &id2, "--interval-s", "0.3"]));
    let gone = cli(&b, Some(ADMIN), &["sweep", "delete", &id]);
    assert!(ok(&gone).starts_with(&format!("deleted sweep {id}: 2 trials, 8 episode rows")));
    let missing = cli(&b, None, &["sweep", "status", &id]);
    assert!(!missing.status.success() && String::from_utf8_lossy(&missing.stderr).contains("404"));
    let listed = ok(&cli(&b, None, &["sweep", "list"]));
    assert_eq!(listed.lines().count(), 1, "{listed}");
    assert!(listed.starts_with(&format!("sweep {id2} \"cli-2\": done")), "{listed}");

    // Labels: tags and a note set, the list filtered by tag and state, a bad tag refused.
    let said = ok(&cli(&b, Some(ADMIN), &["sweep", "label", &id2, "--tag", "pilot", "--tag", "c1", "--note", "first look"]));
    assert!(said.ends_with("; tags pilot, c1\n"), "{said}");
    assert_eq!(ok(&cli(&b, None, &["sweep", "list", "--tag", "pilot"])).lines().count(), 1);
    assert_eq!(ok(&cli(&b, None, &["sweep", "list", "--tag", "other"])), "");
    assert_eq!(ok(&cli(&b, None, &["sweep", "list", "--state", "queued"])), "");
    let bad = cli(&b, Some(ADMIN), &["sweep", "label", &id2, "--tag", "has space"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("tags[0]"), "{}", String::from_utf8_lossy(&bad.stderr));
    let v: Value = serde_json::from_str(&ok(&cli(&b, None, &["sweep", "status", &id2, "--json"]))).unwrap();
    assert_eq!((v["tags"].clone(), v["note"].clone()), (json!(["pilot", "c1"]), json!("first look")), "the refused label changed nothing");
    assert!(ok(&cli(&b, None, &["sweep", "status", &id2])).ends_with("\nnote: first look\n"), "status shows the note");

    // A sweep of two variants: its figures are downloaded per variant, each in its own folder.
    let two = dir.join("variants.json");
    std::fs::write(
        &two,
        json!({"name": "cli-v", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 4, "steps_per_episode": 50,
               "variants": [{"name": "a"}, {"name": "b/2", "ppo": {"epochs": 2}}]})
        .to_string(),
    )
    .unwrap();
    let id3 = ok(&cli(&b, Some(ADMIN), &["sweep", "submit", two.to_str().unwrap(), "--watch"])).lines().next().unwrap().trim().to_string();
    let out3 = dir.join("download-variants");
    let said = ok(&cli(&b, None, &["sweep", "download", &id3, "--out", out3.to_str().unwrap()]));
    let (a, b2) = (std::fs::read_to_string(out3.join("a/waddington.svg")), std::fs::read_to_string(out3.join("b_2/waddington.svg")));
    let (a, b2) = (a.expect(&said), b2.expect(&said));
    assert!(a.starts_with("<svg") && b2.starts_with("<svg") && a != b2, "one figure per variant: {said}");
    assert!(!out3.join("waddington.svg").exists(), "no figure of an unnamed variant: {said}");

    // Logs written to files are plain text, with values as users write them.
    for log in [c.proc.log_text(), _w1.log_text(), _w2.log_text()] {
        assert!(!log.is_empty() && !log.contains('\x1b'), "escape codes in a log file:\n{log}");
        assert!(!log.contains("Some(") && !log.contains("None"), "a Rust debug form in a log:\n{log}");
    }
}

#[test]
fn status_and_watch_say_when_no_worker_is_there_to_run_a_sweep() {
    let dir = temp_dir("cli-idle");
    let c = Coordinator::start(&dir, free_port(), &["--admin-token", ADMIN]);
    let def = definition_file(
        &dir,
        "sweep.json",
        json!({"name": "idle", "curricula": ["C1"], "tactile": ["none"], "objects": ["O1"], "seeds": 1, "episodes": 4, "steps_per_episode": 50}),
    );
    let id = ok(&cli(&c.base, Some(ADMIN), &["sweep", "submit", &def])).trim().to_string();
    let status = ok(&cli(&c.base, None, &["sweep", "status", &id]));
    assert!(status.contains("no worker connected") && !status.contains("ETA"), "{status}");
    assert_eq!(c.get(&format!("/api/sweeps/{id}"))["eta_s"], Value::Null);
    // watch, without a terminal, says so at once rather than nothing.
    let mut watch = Command::new(BIN)
        .args(["sweep", "watch", &id, "--interval-s", "0.2"])
        .env("WADDINGTON_SERVER", &c.base)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    watch.kill().unwrap();
    let out = watch.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains(&format!("sweep {id}; no worker connected")), "{said}");
}
