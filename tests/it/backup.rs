//! A study survives losing its coordinator's machine: `waddington backup` copies a real
//! coordinator's database while a real worker writes to it, `serve` on the copy answers every
//! row the original had when the copy began, equal; a backup that fails leaves no file; a
//! coordinator stopped by SIGTERM leaves a `.db` that is the whole study by itself; and a
//! coordinator killed mid-sweep, its files deleted, served again from a backup or from a
//! Litestream replica, finishes the sweep with the rows of an undisturbed run, bit for bit.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant, SystemTime};

use serde_json::{json, Value};

use crate::common::{free_port, http, litestream, rows_by_key, temp_dir, undisturbed_csv, Coordinator, Proc, BIN};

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

/// Creates `sweep` with the admin token; its id.
fn post_sweep(c: &Coordinator, sweep: &Value) -> i64 {
    let mut r = http().post(&format!("{}/api/sweeps", c.base)).header("Authorization", &format!("Bearer {ADMIN}")).send_json(sweep).unwrap();
    let v: Value = r.body_mut().read_json().unwrap();
    assert_eq!(r.status().as_u16(), 201, "{v}");
    v["id"].as_i64().unwrap()
}

/// The sweep's trial ids by curriculum.
fn trial_ids(c: &Coordinator, sweep: i64) -> BTreeMap<String, i64> {
    let trials = c.get(&format!("/api/sweeps/{sweep}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).expect("trial list");
    list.iter().map(|t| (t["curriculum"].as_str().unwrap().to_string(), t["id"].as_i64().unwrap())).collect()
}

fn wait_stored(c: &Coordinator, trial: i64, at_least: u64) -> Value {
    let end = Instant::now() + Duration::from_secs(120);
    loop {
        let t = c.get(&format!("/api/trials/{trial}"));
        if t["episodes_stored"].as_u64().unwrap_or(0) >= at_least {
            return t;
        }
        assert!(Instant::now() < end, "trial {trial} did not reach {at_least} episodes: {t}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Two trials (C1, C2) of `episodes` episodes with a checkpoint every 2, which a one-slot
/// worker sending every row and checkpoint at once ([`EAGER`]) runs one after the other.
fn short_sweep(name: &str, episodes: u32) -> Value {
    json!({"name": name, "curricula": ["C1", "C2"], "tactile": ["3d"], "objects": ["O1"], "seeds": [4],
           "episodes": episodes, "steps_per_episode": 1000, "lr_schedule": "piecewise", "checkpoint_every": 2})
}

const EAGER: [&str; 4] = ["--batch-episodes", "1", "--checkpoint-interval-s", "0"];

/// The machine is gone: the coordinator killed (no clean stop), and its files with it.
fn lose(c: &mut Coordinator) {
    c.proc.sigkill();
    for suffix in ["", "-wal", "-shm"] {
        let file = PathBuf::from(format!("{}{suffix}", c.db.display()));
        let _ = std::fs::remove_file(&file);
        assert!(!file.exists());
    }
}

/// The episodes a worker resumed trials after, in its log's order.
fn resumed_after(log: &str) -> Vec<u64> {
    log.split("resuming after episode ").skip(1).map(|rest| rest.split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap()).collect()
}

#[test]
fn a_coordinator_lost_mid_sweep_and_served_again_from_a_backup_finishes_with_the_undisturbed_rows() {
    let sweep = short_sweep("lost", 8);
    let (old, port) = (temp_dir("lost"), free_port());
    let flags = ["--lease-ttl-s", "2", "--admin-token", ADMIN];
    let mut c = Coordinator::start(&old, port, &flags);
    let id = post_sweep(&c, &sweep);
    let trials = trial_ids(&c, id);
    let (first, second) = (trials["C1"], trials["C2"]);
    let mut w = c.worker("survivor", &EAGER);

    // The backup, mid-way through the first trial.
    wait_stored(&c, first, 3);
    let copy = old.join("copy.db");
    let out = backup(&c.base, Some(ADMIN), &copy);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The coordinator goes on: the first trial ends and the second begins (a lease the copy
    // never had); then the machine is lost.
    let at_loss = wait_stored(&c, second, 2);
    assert!(at_loss["episodes_stored"].as_u64().unwrap() < 8, "the second trial ended before the loss; make it longer: {at_loss}");
    lose(&mut c);

    // Another machine serves the copy at the old address; the worker, retrying, finds it there.
    let new = temp_dir("lost-restored");
    std::fs::copy(&copy, new.join("waddington.db")).unwrap();
    let c = Coordinator::start(&new, port, &flags);
    // The first trial as the copy holds it: mid-way, leased (by the lost coordinator, for the
    // lease TTL the restart gives), with a checkpoint.
    let t = c.get(&format!("/api/trials/{first}"));
    let (stored, checkpoint) = (t["episodes_stored"].as_u64().unwrap(), t["checkpoint_episode"].as_u64().unwrap_or(0));
    assert!(t["state"] == "running" && (3..8).contains(&stored) && (2..=stored).contains(&checkpoint), "{t}");

    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    // The copy's lease expired (one attempt) and the trial went on from the copy's checkpoint;
    // the second trial, unknown to the copy but for its row in the queue, ran from its start.
    assert_eq!(c.get(&format!("/api/trials/{first}"))["attempts"], 1);
    let log = w.log_text();
    assert_eq!(resumed_after(&log), [checkpoint], "{log}");
    let restored = rows_by_key(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    assert_eq!(restored.len(), 16);
    assert_eq!(restored, rows_by_key(&undisturbed_csv("lost-calm", &sweep)), "the rows of an undisturbed run, bit for bit");
}

/// Waits until the replica holds a sync that Litestream took after `since`: a level-0 LTX file
/// (one sync's changes), whose modification time Litestream sets to when it took them.
fn wait_for_sync(replica: &Path, since: SystemTime, sidecar: &Proc) {
    let newest = || -> Option<SystemTime> {
        let entries = std::fs::read_dir(replica.join("ltx/0")).ok()?;
        let synced = entries.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "ltx"));
        synced.filter_map(|e| e.metadata().ok()?.modified().ok()).max()
    };
    let end = Instant::now() + Duration::from_secs(60);
    while newest().is_none_or(|t| t <= since) {
        assert!(Instant::now() < end, "Litestream synced nothing to {} in 60 s:\n{}", replica.display(), sidecar.log_text());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// deploy/litestream.yml, the sidecars' configuration, with its paths moved to `db` and
/// `replica`.
fn litestream_config(db: &Path, replica: &Path) -> String {
    let deployed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/litestream.yml")).unwrap();
    let (db_at, replica_at) = ("path: /data/waddington.db", "path: /replica/waddington");
    assert!(deployed.contains(db_at) && deployed.contains(replica_at), "{deployed}");
    deployed.replace(db_at, &format!("path: {}", db.display())).replace(replica_at, &format!("path: {}", replica.display()))
}

#[test]
fn a_coordinator_lost_mid_trial_and_restored_from_its_litestream_replica_finishes_with_the_undisturbed_rows() {
    let litestream = litestream();
    let sweep = short_sweep("replica", 16);
    let (old, port) = (temp_dir("replica"), free_port());
    let replica = temp_dir("replica-volume").join("waddington");
    let config = old.join("litestream.yml");
    std::fs::write(&config, litestream_config(&old.join("waddington.db"), &replica)).unwrap();
    let mut c = Coordinator::start(&old, port, &["--lease-ttl-s", "2", "--admin-token", ADMIN, "--external-checkpoints"]);
    let mut sidecar = Proc::spawn_program(&litestream, &["replicate", "-config", config.to_str().unwrap()], old.join("litestream.log"));
    let id = post_sweep(&c, &sweep);
    let first = trial_ids(&c, id)["C1"];
    wait_for_sync(&replica, SystemTime::UNIX_EPOCH, &sidecar); // the replica's first sync
    let mut w = c.worker("survivor", &EAGER);

    // Lost mid-trial, with rows the replica has not got: Litestream stops (SIGSTOP) after a
    // sync that came once 4 rows were stored, the worker has two more rows acknowledged, then
    // the coordinator and Litestream die at once.
    wait_stored(&c, first, 4);
    wait_for_sync(&replica, SystemTime::now(), &sidecar);
    sidecar.pause();
    let paused_at = c.get(&format!("/api/trials/{first}"))["episodes_stored"].as_u64().unwrap();
    let at_loss = wait_stored(&c, first, paused_at + 2)["episodes_stored"].as_u64().unwrap();
    c.proc.sigkill();
    sidecar.sigkill();
    assert!(at_loss < 16, "the trial ended before the loss; make it longer");
    let log = sidecar.log_text();
    assert!(!log.contains("level=ERROR"), "{log}");
    lose(&mut c);
    let _ = std::fs::remove_dir_all(old.join(".waddington.db-litestream"));

    // Another machine: the replica restored, then served at the old address.
    let new = temp_dir("replica-restored");
    let restoring = Instant::now();
    let out = Command::new(&litestream)
        .args(["restore", "-o"])
        .arg(new.join("waddington.db"))
        .arg(format!("file://{}", replica.display()))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let restore_ms = restoring.elapsed().as_millis();
    // What the replica held (read where the worker does not reach, before it sends more).
    let held = rows_by_key(&served_csv("replica-held", &new.join("waddington.db"), id)).keys().filter(|k| k.0 == "C1").count();
    assert!((4..=paused_at as usize).contains(&held), "the replica holds the rows of its last sync, no later one: {held}");
    eprintln!("litestream: the replica held {held} of the {at_loss} rows stored a moment before the loss; restored in {restore_ms} ms");
    let c = Coordinator::start(&new, port, &["--lease-ttl-s", "2", "--admin-token", ADMIN]);

    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    // The worker goes on with the lease the replica holds, after the rows it lost: its
    // completion is refused with rows missing (or the lease expires first, if the worker's
    // back-off outlasts its TTL), one attempt, and the trial resumes from the replica's
    // checkpoint.
    let log = w.log_text();
    assert_eq!(c.get(&format!("/api/trials/{first}"))["attempts"], 1);
    let resumed = resumed_after(&log);
    assert!(resumed.len() == 1 && (2..=held as u64).contains(&resumed[0]), "resumed after {resumed:?}; the replica held {held} rows:\n{log}");
    eprintln!("litestream: completion refused: {}; resumed after {resumed:?}", log.contains("complete refused"));
    let restored = rows_by_key(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    assert_eq!(restored.len(), 32);
    assert_eq!(restored, rows_by_key(&undisturbed_csv("replica-calm", &sweep)), "the rows of an undisturbed run, bit for bit");
}
