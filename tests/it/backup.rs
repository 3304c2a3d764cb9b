//! A study survives losing its coordinator's machine: `waddington backup` copies a real
//! coordinator's database while a real worker writes to it, `serve` on the copy answers every
//! row the original had when the copy began, equal; a backup that fails leaves no file; and a
//! coordinator stopped by SIGTERM leaves a `.db` that is the whole study by itself.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::common::{free_port, http, temp_dir, Coordinator, BIN};

const ADMIN: &str = "backup-admin-token";

fn backup(base: &str, token: Option<&str>, out: &Path) -> Output {
    let mut cmd = Command::new(BIN);
    cmd.args(["backup", "--out", out.to_str().unwrap()])
        .env("WADDINGTON_SERVER", base)
        .env_remove("WADDINGTON_ADMIN_TOKEN")
        .env_remove("WADDINGTON_READ_TOKEN");
    if let Some(t) = token {
        cmd.env("WADDINGTON_ADMIN_TOKEN", t);
    }
    cmd.output().unwrap()
}

fn partial(out: &Path) -> std::path::PathBuf {
    std::path::PathBuf::from(format!("{}.partial", out.display()))
}

/// `file` served by a coordinator of its own (as the only file in a fresh directory): its CSV.
fn served_csv(name: &str, file: &Path, sweep: i64) -> String {
    let dir = temp_dir(name);
    std::fs::copy(file, dir.join("waddington.db")).unwrap();
    let c = Coordinator::start(&dir, free_port(), &[]);
    c.get_text(&format!("/api/sweeps/{sweep}/episodes.csv"))
}

fn rows(csv: &str) -> BTreeSet<String> {
    csv.lines().skip(1).map(str::to_string).collect()
}

#[test]
fn a_backup_taken_while_a_worker_writes_serves_the_same_rows_and_a_sigterm_leaves_the_db_whole() {
    let dir = temp_dir("backup");
    let mut c = Coordinator::start(&dir, free_port(), &["--admin-token", ADMIN]);
    let sweep = json!({"name": "backup", "curricula": ["C1"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 1,
                       "episodes": 30, "steps_per_episode": 200});
    let mut r = http().post(&format!("{}/api/sweeps", c.base)).header("Authorization", &format!("Bearer {ADMIN}")).send_json(&sweep).unwrap();
    let v: Value = r.body_mut().read_json().unwrap();
    assert_eq!(r.status().as_u16(), 201, "{v}");
    let id = v["id"].as_i64().unwrap();
    let mut w = c.worker("backup", &["--batch-episodes", "1"]);

    // Mid-sweep: rows arrive one by one while the copy is made.
    let end = Instant::now() + Duration::from_secs(120);
    let done_before = loop {
        let done = c.get(&format!("/api/sweeps/{id}"))["episodes_done"].as_u64().unwrap();
        if done >= 3 {
            break done;
        }
        assert!(Instant::now() < end, "no rows arrived");
        std::thread::sleep(Duration::from_millis(50));
    };
    let mid = dir.join("mid.db");
    let out = backup(&c.base, Some(ADMIN), &mid);
    let said = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{said}\n{}", String::from_utf8_lossy(&out.stderr));
    let size = std::fs::metadata(&mid).unwrap().len();
    assert!(said.starts_with(&format!("wrote {}: {size} bytes", mid.display())), "{said}");
    assert!(!partial(&mid).exists());
    assert!(!server::backup::temp_path(&c.db).exists(), "the coordinator's temporary copy is gone");

    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    let full = c.get_text(&format!("/api/sweeps/{id}/episodes.csv"));
    assert_eq!(rows(&full).len(), 60);
    let at_mid = rows(&served_csv("backup-mid", &mid, id));
    assert!(at_mid.len() as u64 >= done_before, "the copy holds every row stored before it began: {} < {done_before}", at_mid.len());
    assert!(at_mid.is_subset(&rows(&full)), "every row of the copy is the original's, equal");

    // At the end, still serving: the copy's CSV is the original's, byte for byte.
    let last = dir.join("last.db");
    assert!(backup(&c.base, Some(ADMIN), &last).status.success());
    assert_eq!(served_csv("backup-last", &last, id), full);

    // A backup that fails exits non-zero and keeps nothing: no admin token, no coordinator.
    let refused = dir.join("refused.db");
    let out = backup(&c.base, None, &refused);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("401"), "{}", String::from_utf8_lossy(&out.stderr));
    let nobody = backup(&format!("http://127.0.0.1:{}", free_port()), Some(ADMIN), &refused);
    assert!(!nobody.status.success());
    assert!(!refused.exists() && !partial(&refused).exists());

    // SIGTERM: the coordinator stops cleanly and its .db alone is the study.
    drop(w);
    c.proc.sigterm();
    let status = c.proc.wait_exit(Duration::from_secs(30)).expect("the coordinator exits on SIGTERM");
    assert!(status.success(), "{status}");
    let log = c.proc.log_text();
    assert!(log.contains("WAL checkpointed at the stop"), "{log}");
    let wal = std::fs::metadata(format!("{}-wal", c.db.display())).map(|m| m.len()).unwrap_or(0);
    assert_eq!(wal, 0, "the WAL is empty or gone after a clean stop");
    assert_eq!(served_csv("backup-stopped", &c.db, id), full);
}
