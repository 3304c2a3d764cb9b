//! Portable sweeps: `sweep export` on one coordinator, `sweep import` on another (real
//! processes, real SQLite files, the CLI over HTTP). An imported sweep's rows, summary and
//! figures equal the original's; a trial exported mid-run finishes there with the rows an
//! undisturbed run gives; a bad archive is refused by name and stores nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::common::{free_port, http, rows_by_key, temp_dir, Coordinator, BIN};

const ADMIN: &str = "archive-admin-token";

fn cli(base: &str, args: &[&str]) -> Output {
    Command::new(BIN).args(args).args(["--server", base, "--admin-token", ADMIN, "--json"]).output().unwrap()
}

fn export(c: &Coordinator, id: i64, out: &Path) -> Value {
    let o = cli(&c.base, &["sweep", "export", &id.to_string(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "export: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn import(c: &Coordinator, file: &Path) -> Value {
    let o = cli(&c.base, &["sweep", "import", file.to_str().unwrap()]);
    assert!(o.status.success(), "import: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn post_sweep(c: &Coordinator, sweep: &Value) -> i64 {
    let mut r = http().post(&format!("{}/api/sweeps", c.base)).header("Authorization", &format!("Bearer {ADMIN}")).send_json(sweep).unwrap();
    let v: Value = r.body_mut().read_json().unwrap();
    assert_eq!(r.status().as_u16(), 201, "{v}");
    v["id"].as_i64().unwrap()
}

/// C1 and C2, one seed, `episodes` episodes with a checkpoint every 2.
fn short_sweep(name: &str, episodes: u32) -> Value {
    json!({"name": name, "curricula": ["C1", "C2"], "tactile": ["3d"], "objects": ["O1"], "seeds": [5],
           "episodes": episodes, "steps_per_episode": 1000, "lr_schedule": "piecewise", "checkpoint_every": 2})
}

/// A one-slot worker that sends every row and checkpoint at once.
const EAGER: [&str; 4] = ["--batch-episodes", "1", "--checkpoint-interval-s", "0"];

fn trial(c: &Coordinator, sweep: i64, curriculum: &str) -> Value {
    let trials = c.get(&format!("/api/sweeps/{sweep}/trials"));
    trials["trials"].as_array().unwrap().iter().find(|t| t["curriculum"] == curriculum).cloned().unwrap()
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let end = Instant::now() + Duration::from_secs(180);
    while !done() {
        assert!(Instant::now() < end, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The summary as two coordinators can agree on it: without the sweep's and trials' ids.
fn comparable_summary(c: &Coordinator, id: i64) -> Value {
    let mut s = c.get(&format!("/api/sweeps/{id}/summary"));
    s.as_object_mut().unwrap().remove("sweep_id");
    for f in s["finals"].as_array_mut().unwrap() {
        f.as_object_mut().unwrap().remove("trial_id");
    }
    s
}

/// The two sweeps' figures are the same SVG; else the first line that differs.
fn assert_same_figures(a: (&Coordinator, i64), b: (&Coordinator, i64)) {
    for ((name, x), (_, y)) in figures(a.0, a.1).iter().zip(figures(b.0, b.1).iter()) {
        if let Some((i, (l, r))) = x.lines().zip(y.lines()).enumerate().find(|(_, (l, r))| l != r) {
            panic!("{name} differs at line {}: {l:?} vs {r:?}", i + 1);
        }
        assert_eq!(x.len(), y.len(), "{name}");
    }
}

/// Every figure, without the trial ids its marks carry (`data-trial="…"`).
fn figures(c: &Coordinator, id: i64) -> Vec<(String, String)> {
    let without_ids = |svg: String| -> String {
        let mut out = String::with_capacity(svg.len());
        let mut rest = svg.as_str();
        while let Some(i) = rest.find(" data-trial=\"") {
            out.push_str(&rest[..i]);
            let after = &rest[i + " data-trial=\"".len()..];
            rest = &after[after.find('"').map_or(after.len(), |j| j + 1)..];
        }
        out.push_str(rest);
        out
    };
    ["waddington.svg", "joint.svg", "reward-boxplots.svg", "violins.svg", "scheduler.svg", "hold.svg", "reliable.svg"]
        .iter()
        .map(|name| (name.to_string(), without_ids(c.get_text(&format!("/api/sweeps/{id}/figures/{name}")))))
        .collect()
}

#[test]
fn a_sweep_exported_mid_trial_and_imported_elsewhere_finishes_with_the_rows_summary_and_figures_of_an_undisturbed_run() {
    let sweep = short_sweep("portable", 8);
    let flags = ["--admin-token", ADMIN];

    // Undisturbed: the whole sweep on one coordinator.
    let calm = Coordinator::start(&temp_dir("archive-calm"), free_port(), &flags);
    let calm_id = post_sweep(&calm, &sweep);
    let mut w = calm.worker("calm", &[]);
    assert_eq!(calm.wait_sweep_end(calm_id, Duration::from_secs(300), &mut [&mut w])["state"], "done");
    drop(w);

    // Exported while its first trial is done and its second mid-way (with a checkpoint).
    let dir = temp_dir("archive-from");
    let mut from = Coordinator::start(&dir, free_port(), &flags);
    let id = post_sweep(&from, &sweep);
    let mut w = from.worker("exported", &EAGER);
    wait_until("C1 done and C2 checkpointed", || {
        let t = trial(&from, id, "C2");
        trial(&from, id, "C1")["state"] == "done" && t["episodes_stored"].as_u64().unwrap_or(0) >= 3
    });
    w.pause();
    let file = dir.join("portable.archive.gz");
    let exported = export(&from, id, &file);
    assert_eq!(exported["bytes"].as_u64().unwrap(), std::fs::metadata(&file).unwrap().len());
    assert!(!PathBuf::from(format!("{}.partial", file.display())).exists());
    let at_export = trial(&from, id, "C2");
    // The exporting machine is gone.
    w.sigkill();
    from.proc.sigkill();

    // Imported on another coordinator, which already has a sweep of its own (ids differ).
    let to = Coordinator::start(&temp_dir("archive-to"), free_port(), &flags);
    let other =
        post_sweep(&to, &json!({"name": "already here", "curricula": ["C3"], "tactile": ["none"], "objects": ["O1"], "seeds": [1], "episodes": 2}));
    let imported = import(&to, &file);
    let new_id = imported["id"].as_i64().unwrap();
    assert_ne!(new_id, other);
    assert_eq!(imported["name"], "portable");
    assert_eq!(imported["from"]["sweep_id"], id);
    assert_eq!(imported["requeued"], 1, "{imported}");
    assert_eq!(imported["unfinished"], 1, "{imported}");
    assert_eq!(imported["trials"].as_array().unwrap().len(), 2);
    let c2 = trial(&to, new_id, "C2");
    assert_eq!(c2["state"], "queued", "{c2}");
    assert_eq!(c2["episodes_stored"], at_export["episodes_stored"]);
    assert_eq!(trial(&to, new_id, "C1")["state"], "done");
    // The other sweep is untouched, and the definition (with its registration) came as it was.
    assert_eq!(to.get(&format!("/api/sweeps/{other}"))["trials"]["total"], 1);
    assert_eq!(to.get(&format!("/api/sweeps/{new_id}"))["definition"], calm.get(&format!("/api/sweeps/{calm_id}"))["definition"]);

    // Its unfinished trial resumes from the archived checkpoint and ends as if never moved.
    let mut w = to.worker("importer", &[]);
    let s = to.wait_sweep_end(new_id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    assert!(w.log_text().contains("resuming after episode"), "{}", w.log_text());
    let csv = |c: &Coordinator, id: i64| rows_by_key(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    assert_eq!(csv(&to, new_id).len(), 16);
    assert_eq!(csv(&to, new_id), csv(&calm, calm_id), "the rows of an undisturbed run, bit for bit");
    assert_eq!(comparable_summary(&to, new_id), comparable_summary(&calm, calm_id));
    assert_same_figures((&to, new_id), (&calm, calm_id));

    // A finished sweep exported and imported again is the same sweep, down to its CSV's bytes
    // but for the trial ids.
    let again = to.dir.join("again.archive.gz");
    export(&to, new_id, &again);
    let twin = import(&to, &again)["id"].as_i64().unwrap();
    assert_eq!(csv(&to, twin), csv(&to, new_id));
    assert_eq!(comparable_summary(&to, twin), comparable_summary(&to, new_id));
    assert_same_figures((&to, twin), (&to, new_id));
}

/// `gzip` (every Debian machine has it) in or out of a pipe.
fn gzip(args: &[&str], input: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut child = Command::new("gzip").args(args).stdin(std::process::Stdio::piped()).stdout(std::process::Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(input).unwrap();
    child.wait_with_output().unwrap().stdout
}

fn post_archive(c: &Coordinator, body: &[u8], content_type: &str) -> (u16, Value) {
    let mut r = http()
        .post(&format!("{}/api/sweeps/import", c.base))
        .header("Authorization", &format!("Bearer {ADMIN}"))
        .header("Content-Type", content_type)
        .send(body)
        .unwrap();
    let status = r.status().as_u16();
    (status, r.body_mut().read_json().unwrap_or(Value::Null))
}

#[test]
fn a_truncated_edited_newer_or_foreign_archive_is_refused_by_name_and_stores_nothing() {
    let c = Coordinator::start(&temp_dir("archive-bad"), free_port(), &["--admin-token", ADMIN]);
    let id = post_sweep(&c, &short_sweep("to be refused", 4));
    let file = c.dir.join("good.archive.gz");
    export(&c, id, &file);
    let good = std::fs::read(&file).unwrap();
    let text = String::from_utf8(gzip(&["-dc"], &good)).unwrap();
    assert!(text.lines().count() >= 4, "{text}");
    let sweeps_before = c.get("/api/sweeps");

    let edited = gzip(&["-c"], text.replacen("\"C1\"", "\"C3\"", 1).as_bytes());
    let newer_format = gzip(&["-c"], text.replacen("\"format\":1", "\"format\":2", 1).as_bytes());
    let newer_schema = {
        let header: Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        let schema = header["schema"].as_i64().unwrap();
        gzip(&["-c"], text.replacen(&format!("\"schema\":{schema}"), &format!("\"schema\":{}", schema + 1), 1).as_bytes())
    };
    let no_end = gzip(&["-c"], text.lines().take(text.lines().count() - 1).map(|l| format!("{l}\n")).collect::<String>().as_bytes());
    let cases: [(&str, Vec<u8>, &str, u16, &str); 8] = [
        ("cut in half", good[..good.len() / 2].to_vec(), "application/gzip", 422, "cut short or damaged"),
        ("its last byte cut", good[..good.len() - 1].to_vec(), "application/gzip", 422, "cut short or damaged"),
        ("without its end line", no_end, "application/gzip", 422, "without its end line"),
        ("a value edited", edited, "application/gzip", 422, "changed after it was written"),
        ("a newer format", newer_format, "application/gzip", 422, "newer than this coordinator reads"),
        ("a newer schema", newer_schema, "application/gzip", 422, "newer than this one's"),
        ("not gzip", text.clone().into_bytes(), "application/gzip", 422, "not whole gzip"),
        ("as JSON", good.clone(), "application/json", 415, "application/gzip"),
    ];
    for (what, body, content_type, status, says) in cases {
        let (got, v) = post_archive(&c, &body, content_type);
        assert_eq!(got, status, "{what}: {v}");
        let message = v["fields"][0]["message"].as_str().or(v["message"].as_str()).unwrap_or_default();
        assert!(message.contains(says), "{what}: {v}");
        if status == 422 {
            assert_eq!(v["fields"][0]["field"], "archive", "{what}: {v}");
        }
        assert_eq!(c.get("/api/sweeps"), sweeps_before, "{what}: nothing stored");
    }
    let (got, v) = post_archive(&c, b"", "application/gzip");
    assert_eq!((got, v["fields"][0]["field"].as_str()), (422, Some("archive")), "{v}");
    // The good one still imports, and nothing of the refused ones was left beside the database.
    assert_eq!(post_archive(&c, &good, "application/gzip").0, 201);
    let leftovers: Vec<String> =
        std::fs::read_dir(&c.dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".tmp")).collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // Without the admin token: 401, nothing read.
    let r = http().post(&format!("{}/api/sweeps/import", c.base)).header("Content-Type", "application/gzip").send(&good[..]).unwrap();
    assert_eq!(r.status().as_u16(), 401);
}
