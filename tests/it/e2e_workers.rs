//! The coordinator and workers as real processes on loopback: sweeps finish with exactly one
//! row per episode, and neither a worker killed mid-trial nor a coordinator restarted mid-sweep
//! loses or duplicates data.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use crate::common::*;
use serde_json::{json, Value};

fn trial_of(c: &Coordinator, sweep: i64) -> Value {
    let trials = c.get(&format!("/api/sweeps/{sweep}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).expect("trial list").clone();
    assert_eq!(list.len(), 1);
    list[0].clone()
}

fn wait_for_episodes(c: &Coordinator, trial: i64, at_least: u64, timeout: Duration) {
    let end = Instant::now() + timeout;
    loop {
        let t = c.get(&format!("/api/trials/{trial}"));
        if t["episodes_stored"].as_u64().unwrap_or(0) >= at_least {
            return;
        }
        assert!(Instant::now() < end, "trial {trial} did not reach {at_least} episodes: {t}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn two_workers_finish_a_sweep_with_exactly_one_row_per_episode() {
    let dir = temp_dir("two-workers");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let mut a = c.worker("a", &[]);
    let mut b = c.worker("b", &[]);
    let id = c.post_sweep(&json!({
        "name": "two workers", "curricula": ["C1", "C3", "C5"], "tactile": ["none"], "objects": ["O1"],
        "seeds": 2, "episodes": 8, "steps_per_episode": 400, "lr_schedule": "piecewise"
    }));
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut a, &mut b]);
    assert_eq!(s["state"], "done", "{s}");
    assert_eq!(s["trials"]["done"], 6);
    assert_eq!(s["episodes_done"], 48);
    assert_eq!(s["episodes_total"], 48);

    let csv = c.get_text(&format!("/api/sweeps/{id}/episodes.csv"));
    let (header, _) = parse_csv(&csv);
    assert_eq!(&header[..6], ["trial_id", "curriculum", "tactile", "object", "seed", "episode"], "users' scripts rely on this");
    let rows = rows_by_key(&csv);
    assert_eq!(rows.len(), 48);
    for seed in ["1", "2"] {
        for cur in ["C1", "C3", "C5"] {
            let eps: BTreeSet<u32> = rows.keys().filter(|k| k.0 == cur && k.3 == seed).map(|k| k.4).collect();
            assert_eq!(eps, (1..=8).collect::<BTreeSet<u32>>(), "{cur} seed {seed}");
        }
    }
    let trials = c.get(&format!("/api/sweeps/{id}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).unwrap().clone();
    let workers: BTreeSet<String> = list.iter().map(|t| t["worker"].as_str().unwrap_or("").split(':').next().unwrap().to_string()).collect();
    assert_eq!(workers, BTreeSet::from(["a".to_string(), "b".to_string()]), "both workers should have run trials");
}

#[test]
fn worker_killed_mid_trial_is_resumed_from_its_checkpoint_with_identical_data() {
    let sweep = json!({
        "name": "kill", "curricula": ["C2"], "tactile": ["3d"], "objects": ["O1"], "seeds": [7],
        "episodes": 30, "steps_per_episode": 1000, "lr_schedule": "piecewise", "checkpoint_every": 3
    });
    let dir = temp_dir("kill-worker");
    let c = Coordinator::start(&dir, free_port(), &["--lease-ttl-s", "2"]);
    let id = c.post_sweep(&sweep);
    let trial = trial_of(&c, id)["id"].as_i64().unwrap();

    // Metrics sent after every episode, so the kill lands mid-trial however fast the machine.
    let mut first = c.worker("doomed", &["--batch-episodes", "1", "--checkpoint-interval-s", "0"]);
    wait_for_episodes(&c, trial, 7, Duration::from_secs(120));
    first.sigkill();
    let stored_at_kill = c.get(&format!("/api/trials/{trial}"))["episodes_stored"].as_u64().unwrap();
    assert!(stored_at_kill < 30, "the trial finished before the kill; make it longer");

    let mut second = c.worker("rescuer", &[]);
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut second]);
    assert_eq!(s["state"], "done", "{s}");
    let t = c.get(&format!("/api/trials/{trial}"));
    assert_eq!(t["attempts"], 1, "the expired lease counts one attempt: {t}");
    let log = second.log_text();
    let resumed_from: u64 = log
        .split("resuming after episode ")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the rescuer should resume from a checkpoint, log:\n{log}"));
    assert!(resumed_from > 0 && resumed_from.is_multiple_of(3) && resumed_from <= stored_at_kill, "resumed from {resumed_from}");

    let disturbed = rows_by_key(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    let calm = rows_by_key(&undisturbed_csv("kill-worker-calm", &sweep));
    assert_eq!(disturbed.len(), 30);
    assert_eq!(disturbed, calm, "a resumed trial must give the same metrics, bit for bit");
}

#[test]
fn coordinator_restarted_mid_sweep_loses_nothing() {
    let sweep = json!({
        "name": "restart", "curricula": ["C1", "C4"], "tactile": ["none"], "objects": ["O2"], "seeds": [3],
        "episodes": 24, "steps_per_episode": 800, "lr_schedule": "linear", "checkpoint_every": 2
    });
    let dir = temp_dir("restart-coordinator");
    let port = free_port();
    let mut c = Coordinator::start(&dir, port, &[]);
    let id = c.post_sweep(&sweep);
    let mut w = c.worker("steady", &["--batch-episodes", "1", "--checkpoint-interval-s", "0"]);
    // Let some episodes land, then take the coordinator away for a while, mid-trial.
    let end = Instant::now() + Duration::from_secs(120);
    let mut done_at_kill;
    loop {
        done_at_kill = c.get(&format!("/api/sweeps/{id}"))["episodes_done"].as_u64().unwrap();
        if done_at_kill >= 4 {
            break;
        }
        assert!(Instant::now() < end, "no progress");
        std::thread::sleep(Duration::from_millis(50));
    }
    c.proc.sigkill();
    assert!(done_at_kill < 24, "the first trial finished before the restart; make it longer");
    // Stay down until the worker has met the outage (its next metrics batch or heartbeat), so
    // the test does not depend on how fast episodes run on a loaded machine.
    let down_until = Instant::now() + Duration::from_secs(120);
    while !(w.log_text().contains("unreachable") || w.log_text().contains("could not send")) {
        assert!(Instant::now() < down_until, "the worker never noticed the coordinator was gone");
        std::thread::sleep(Duration::from_millis(100));
    }
    c = Coordinator::start(&dir, port, &[]);

    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    assert_eq!(s["episodes_done"], 48);
    let restarted = rows_by_key(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    let calm = rows_by_key(&undisturbed_csv("restart-calm", &sweep));
    assert_eq!(restarted.len(), 48);
    assert_eq!(restarted, calm);
}

#[test]
fn sigterm_checkpoints_and_releases_so_the_next_worker_resumes_without_an_attempt() {
    let dir = temp_dir("sigterm");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let id = c.post_sweep(&json!({
        "name": "sigterm", "curricula": ["C3"], "tactile": ["none"], "objects": ["O1"], "seeds": [2],
        "episodes": 40, "steps_per_episode": 1000, "checkpoint_every": 100
    }));
    let trial = trial_of(&c, id)["id"].as_i64().unwrap();
    let mut first = c.worker("polite", &["--batch-episodes", "1"]);
    wait_for_episodes(&c, trial, 1, Duration::from_secs(120));
    first.sigterm();
    let status = first.wait_exit(Duration::from_secs(60)).expect("worker exits on SIGTERM");
    assert!(status.success(), "{status}\n{}", first.log_text());
    let t = c.get(&format!("/api/trials/{trial}"));
    assert_eq!(t["state"], "queued", "released back to the queue: {t}");
    assert_eq!(t["attempts"], 0, "a release is not a failed attempt: {t}");

    let mut second = c.worker("next", &[]);
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut second]);
    assert_eq!(s["state"], "done", "{s}");
    assert!(second.log_text().contains("resuming after episode "), "{}", second.log_text());
    assert_eq!(c.get(&format!("/api/trials/{trial}"))["episodes_stored"], 40);
}

#[test]
fn c3_c4_c5_simulate_one_shared_first_half_and_give_the_rows_of_an_unforked_sweep() {
    let sweep = |fork: bool| {
        json!({
            "name": "forks", "curricula": ["C3", "C4", "C5"], "tactile": ["3d"], "objects": ["O1"], "seeds": [5],
            "episodes": 8, "steps_per_episode": 300, "lr_schedule": "piecewise", "checkpoint_every": 3, "fork": fork
        })
    };
    let dir = temp_dir("forks");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let id = c.post_sweep(&sweep(true));
    let mut w = c.worker("forker", &[]);
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    assert_eq!((s["episodes_total"].as_i64(), s["episodes_simulated"].as_i64()), (Some(24), Some(16)), "4 half-trials instead of 6: {s}");

    let trials = c.get(&format!("/api/sweeps/{id}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).unwrap().clone();
    let parent = list.iter().find(|t| t["curriculum"] == "C3").unwrap()["id"].clone();
    for branch in list.iter().filter(|t| t["curriculum"] != "C3") {
        assert_eq!(
            (&branch["fork_parent"], branch["fork_episode"].as_i64(), branch["fork_state"].as_str()),
            (&parent, Some(4), Some("forked")),
            "{branch}"
        );
        // Replays every 2 episodes: 2 and 4 are the parent's, 6 and 8 the branch's own.
        let replays = c.get(&format!("/api/trials/{}/replays", branch["id"]));
        let list = replays.as_array().or_else(|| replays["replays"].as_array()).expect("replay list").clone();
        let episodes: Vec<i64> = list.iter().map(|r| r["episode"].as_i64().unwrap()).collect();
        assert_eq!(episodes, [2, 4, 6, 8], "{replays}");
    }
    // The worker started both branches from the copy (it did not find it foreign and start over).
    let log = w.log_text();
    assert_eq!(log.matches("forking from the parent's checkpoint").count(), 2, "{log}");
    assert!(!log.contains("unusable"), "{log}");

    let forked = rows_by_key(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv")));
    let whole = rows_by_key(&undisturbed_csv("forks-off", &sweep(false)));
    assert_eq!(forked.len(), 24);
    assert_eq!(forked, whole, "a branch's rows must be those of the same trial run whole, bit for bit");
}

/// POSTs `body` to `path`; the status and the JSON answer.
fn post(c: &Coordinator, path: &str, body: &Value) -> (u16, Value) {
    let mut r = http().post(&format!("{}{path}", c.base)).send_json(body).unwrap();
    (r.status().as_u16(), r.body_mut().read_json().unwrap_or(Value::Null))
}

#[test]
fn a_sweep_started_from_another_sweeps_final_states_gives_the_rows_of_the_whole_trials() {
    // The first halves alone (C1's lift-only phase), both tactile modes, one seed.
    let first_half = json!({
        "name": "halves", "curricula": [{"id": "lift-only", "phases": [{"episodes": 4, "c_r": 0.0, "c_l": 0.49}]}],
        "tactile": ["none", "3d"], "objects": ["O1"], "seeds": [5], "episodes": 4, "steps_per_episode": 300,
        "lr_schedule": "constant", "checkpoint_every": 3
    });
    let whole = |start_from: Option<Value>| {
        let mut s = json!({
            "name": "whole", "curricula": ["C1"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": [5],
            "episodes": 8, "steps_per_episode": 300, "lr_schedule": "constant", "checkpoint_every": 3
        });
        if let Some(from) = start_from {
            s["start_from"] = from;
        }
        s
    };
    let dir = temp_dir("start-from");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let halves = c.post_sweep(&first_half);
    let mut w = c.worker("starter", &[]);
    assert_eq!(c.wait_sweep_end(halves, Duration::from_secs(300), &mut [&mut w])["state"], "done");

    // Refusals name the field and store nothing.
    // The sweeps' ids (their statuses carry live fields, such as the workers connected).
    let ids = || -> Vec<Value> {
        let v = c.get("/api/sweeps");
        v["sweeps"].as_array().or_else(|| v.as_array()).expect("sweep list").iter().map(|s| s["id"].clone()).collect()
    };
    let before = ids();
    for (from, field, says) in [
        (json!({"sweep": 999, "episode": 4}), "start_from.sweep", "does not exist"),
        (json!({"sweep": halves, "episode": 3}), "start_from.episode", "does not switch after episode 3"),
        (json!({"sweep": halves, "episode": 4, "trial": 1}), "start_from.trial", "is not a field here"),
    ] {
        let (status, v) = post(&c, "/api/sweeps", &whole(Some(from.clone())));
        assert_eq!(status, 422, "{from}: {v}");
        assert!(v.to_string().contains(field) && v.to_string().contains(says), "{from}: {v}");
    }
    let other_seed = json!({"seeds": [6], "start_from": {"sweep": halves, "episode": 4}});
    let mut body = whole(None);
    body.as_object_mut().unwrap().extend(other_seed.as_object().unwrap().clone());
    let (status, v) = post(&c, "/api/sweeps", &body);
    assert_eq!(status, 422, "{v}");
    assert!(v.to_string().contains("seed 6") && v.to_string().contains("\"start_from\""), "{v}");
    assert_eq!(ids(), before, "a refused sweep stores nothing");

    // Validate names each trial's source; the sweep simulates only the second halves.
    let from = json!({"sweep": halves, "episode": 4});
    let (status, v) = post(&c, "/api/sweeps/validate", &whole(Some(from.clone())));
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["episodes_simulated"], 8, "{v}");
    assert!(v["trial_list"].as_array().unwrap().iter().all(|t| t["started_from"]["episode"] == 4), "{v}");
    let started = c.post_sweep(&whole(Some(from)));
    // The source sweep may go: what was copied stays, and the copies still resume.
    let mut r = http().delete(&format!("{}/api/sweeps/{halves}", c.base)).header("X-Requested-With", "test").call().unwrap();
    assert_eq!(r.status().as_u16(), 200, "{}", r.body_mut().read_to_string().unwrap_or_default());
    let s = c.wait_sweep_end(started, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    assert_eq!((s["episodes_total"].as_i64(), s["episodes_simulated"].as_i64()), (Some(16), Some(8)), "{s}");
    let trials = c.get(&format!("/api/sweeps/{started}/trials"));
    for t in trials.as_array().or_else(|| trials["trials"].as_array()).unwrap() {
        assert!(t["started_from"].as_i64().is_some() && t["fork_episode"] == 4 && t["fork_state"] == "forked", "{t}");
    }
    let log = w.log_text();
    assert_eq!(log.matches("forking from the parent's checkpoint").count(), 2, "{log}");
    assert!(!log.contains("unusable"), "{log}");

    // More seeds need sources too: the deleted sweep has none, so nothing is added.
    let (status, v) = post(&c, &format!("/api/sweeps/{started}/seeds"), &json!({"seeds": [6]}));
    assert_eq!(status, 422, "{v}");
    assert!(v.to_string().contains("start_from.sweep") && v.to_string().contains("does not exist"), "{v}");
    assert_eq!(c.get(&format!("/api/sweeps/{started}"))["trials"]["done"], 2);

    let resumed = rows_by_key(&c.get_text(&format!("/api/sweeps/{started}/episodes.csv")));
    let alone = rows_by_key(&undisturbed_csv("start-from-off", &whole(None)));
    assert_eq!(resumed.len(), 16);
    assert_eq!(resumed, alone, "a trial started from another's state must give the rows of the same trial run whole, bit for bit");
}

#[test]
fn adaptive_phases_switch_on_their_criterion_or_at_their_longest_and_survive_kills() {
    // Two C1-like curricula whose lift-only phase (at most 16 of 24 episodes) ends on a
    // criterion: one met as soon as it is read (the mean highest lift of the last 3 episodes is
    // above -1 km, read from the 9th episode of the phase on), one never met (1 km).
    let adaptive = |id: &str, at_least: f64| {
        json!({"id": id, "phases": [
            {"episodes": 16, "c_r": 0.0, "c_l": 0.49,
             "until": {"metric": "max_lift_mm", "window": 3, "at_least": at_least, "min_episodes": 9}},
            {"episodes": 8, "c_r": 0.51, "c_l": 0.49}
        ]})
    };
    let sweep = json!({
        "name": "adaptive", "curricula": [adaptive("early", -1e6), adaptive("never", 1e6)], "tactile": ["3d"],
        "objects": ["O1"], "seeds": [7], "episodes": 24, "steps_per_episode": 1000, "lr_schedule": "piecewise",
        "checkpoint_every": 3
    });
    let dir = temp_dir("adaptive");
    let c = Coordinator::start(&dir, free_port(), &["--lease-ttl-s", "2"]);
    let id = c.post_sweep(&sweep);
    let trials = c.get(&format!("/api/sweeps/{id}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).expect("trial list").clone();
    let trial = |cur: &str| list.iter().find(|t| t["curriculum"] == cur).unwrap()["id"].as_i64().unwrap();
    let (early, never) = (trial("early"), trial("never"));

    // A worker killed inside each trial's adaptive phase (its criterion's window part full):
    // the next resumes from the checkpoint, which carries where the curriculum stands.
    let fast = ["--batch-episodes", "1", "--checkpoint-interval-s", "0"];
    for (name, t, at) in [("doomed-1", early, 7), ("doomed-2", never, 11)] {
        let mut w = c.worker(name, &fast);
        wait_for_episodes(&c, t, at, Duration::from_secs(120));
        w.sigkill();
        let stored = c.get(&format!("/api/trials/{t}"))["episodes_stored"].as_u64().unwrap();
        assert!(stored < 16, "trial {t} left its adaptive phase before the kill ({stored} episodes); make it longer");
        std::thread::sleep(Duration::from_millis(2500)); // the lease expires
    }
    let mut rescuer = c.worker("rescuer", &[]);
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut rescuer]);
    assert_eq!(s["state"], "done", "{s}");

    // The criterion met at the 9th episode switches there; the one never met at the longest.
    assert_eq!(c.get(&format!("/api/trials/{early}"))["switch_episodes"], json!([9]));
    assert_eq!(c.get(&format!("/api/trials/{never}"))["switch_episodes"], json!([16]));
    let csv = c.get_text(&format!("/api/sweeps/{id}/episodes.csv"));
    let (header, rows) = parse_csv(&csv);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for (cur, switch) in [("early", 9), ("never", 16)] {
        let c_r: Vec<(u32, String)> =
            rows.iter().filter(|r| r[col("curriculum")] == cur).map(|r| (r[col("episode")].parse().unwrap(), r[col("c_r")].clone())).collect();
        assert_eq!(c_r.len(), 24);
        for (episode, v) in c_r {
            assert_eq!(v == "0", episode <= switch, "{cur}: c_r {v} at episode {episode}");
        }
    }
    let summary = c.get(&format!("/api/sweeps/{id}/summary"));
    let switches: Vec<(String, Value)> = summary["trial_switches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t["curriculum"].as_str().unwrap().to_string(), t["switch_episodes"].clone()))
        .collect();
    assert_eq!(switches, [("early".to_string(), json!([9])), ("never".to_string(), json!([16]))]);
    assert!(c.get_text(&format!("/api/sweeps/{id}/figures/waddington.svg")).contains("data-switch-marks"));

    // Bit for bit what one undisturbed worker computes.
    let disturbed = rows_by_key(&csv);
    assert_eq!(disturbed.len(), 48);
    assert_eq!(disturbed, rows_by_key(&undisturbed_csv("adaptive-calm", &sweep)), "resumed adaptive trials must give the same rows");
}

/// A CSV's rows as (episode → column → value bits), for the columns named in `columns`.
fn rows_as_bits(csv: &str, columns: &[String]) -> BTreeMap<u32, Vec<(String, u64)>> {
    let (header, rows) = parse_csv(csv);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    let ep = col("episode");
    rows.iter()
        .map(|r| {
            let values = columns.iter().map(|c| (c.clone(), r[col(c)].parse::<f64>().map_or(u64::MAX, f64::to_bits))).collect();
            (r[ep].parse().unwrap(), values)
        })
        .collect()
}

#[test]
fn each_trials_train_command_reruns_it_locally_with_the_services_rows_bit_for_bit() {
    // A profile with overrides, a preset forked from a shared first half, a custom curriculum, a
    // custom ball and the piecewise scheduler with its own phase scales: what a study stores.
    let sweep = json!({
        "name": "rerun", "profile": "lift-norm", "ppo": {"target_kl": 0.01, "epochs": 3}, "world": {"link_mass_kg": 0.06},
        "curricula": ["C3", "C4", {"id": "mine 'two'", "phases": [{"episodes": 2, "c_r": 0.1, "c_l": 0.49}, {"episodes": 4, "c_r": 0.27, "c_l": 0.2}]}],
        "tactile": ["3d"], "objects": [{"id": "heavy", "mass_kg": 0.08, "radius_m": 0.035, "x_stiffness_n_per_m": 5.0,
            "x_damping_ns_per_m": 0.35, "z_damping_ns_per_m": 0.5, "rot_damping_nms_per_rad": 0.005}],
        "seeds": [9], "episodes": 6, "steps_per_episode": 200, "lr_schedule": "piecewise", "lr_phase_scales": [0.5, 1.5], "checkpoint_every": 2
    });
    let dir = temp_dir("rerun");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let id = c.post_sweep(&sweep);
    let mut w = c.worker("runner", &[]);
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");
    let trials = c.get(&format!("/api/sweeps/{id}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).unwrap().clone();
    assert_eq!(list.len(), 3);
    assert!(list.iter().any(|t| t["fork_state"] == "forked"), "C4 ran from C3's first half: {list:?}");
    let columns: Vec<String> = experiment::EpisodeMetrics::COLUMNS.iter().filter(|c| **c != "episode").map(|c| c.to_string()).collect();
    for t in &list {
        let trial = t["id"].as_i64().unwrap();
        let command = c.get(&format!("/api/trials/{trial}"))["train_command"].as_str().expect("a train command").to_string();
        let words = shlex::split(&command).expect("a POSIX shell reads it");
        assert_eq!(words[..2], ["waddington", "train"], "{command}");
        let out = dir.join(format!("local-{trial}.csv"));
        let run = std::process::Command::new(BIN).args(&words[1..]).arg("--out").arg(&out).output().unwrap();
        assert!(run.status.success(), "{command}\n{}", String::from_utf8_lossy(&run.stderr));
        let local = rows_as_bits(&std::fs::read_to_string(&out).unwrap(), &columns);
        let stored = rows_as_bits(&c.get_text(&format!("/api/sweeps/{id}/episodes.csv?trial={trial}")), &columns);
        assert_eq!(local.len(), 6, "{command}");
        assert_eq!(local, stored, "the command's rows are the service's, bit for bit: {command}");
    }
}
