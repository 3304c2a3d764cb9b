//! `waddington demo --keep-serving` under a service manager: SIGTERM (as systemd or `timeout`
//! sends it) must stop the worker and the coordinator it started, not leave them running.

use crate::common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One process as /proc/PID/stat tells it.
struct ProcStat {
    pid: i32,
    ppid: i32,
    pgid: i32,
}

/// Every process on the machine (those that vanish while being read are skipped).
fn processes() -> Vec<ProcStat> {
    let mut all = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|n| n.parse::<i32>().ok()) else { continue };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        // "pid (comm) state ppid pgrp …"; comm may hold spaces and parentheses.
        let Some(after) = stat.rfind(')').map(|i| &stat[i + 1..]) else { continue };
        let fields: Vec<&str> = after.split_whitespace().collect();
        if let [_state, ppid, pgid, ..] = fields[..] {
            all.push(ProcStat { pid, ppid: ppid.parse().unwrap(), pgid: pgid.parse().unwrap() });
        }
    }
    all
}

#[test]
fn demo_keep_serving_stops_its_worker_and_coordinator_on_sigterm() {
    let dir = common::temp_dir("demo-sigterm");
    let sweep = dir.join("tiny.json");
    std::fs::write(
        &sweep,
        r#"{"name": "tiny demo", "curricula": ["C1"], "tactile": ["3d"], "objects": ["O1"],
            "seeds": 1, "episodes": 4, "steps_per_episode": 100}"#,
    )
    .unwrap();
    let out_dir = dir.join("out");
    let mut demo = Command::new(common::BIN)
        .args(["demo", "--keep-serving", "--port", "0", "--slots", "1", "--out-dir", out_dir.to_str().unwrap(), "--sweep", sweep.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(dir.join("demo.log")).unwrap())
        .spawn()
        .unwrap();
    let demo_pid = demo.id() as i32;

    // Wait until it says it serves (the sweep has ended and the worker idles).
    let (lines, heard) = mpsc::channel();
    let stdout = demo.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = lines.send(line);
        }
    });
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut said = Vec::new();
    while !said.iter().any(|l: &String| l.starts_with("Serving the dashboard at")) {
        let left = deadline.saturating_duration_since(Instant::now());
        match heard.recv_timeout(left) {
            Ok(line) => said.push(line),
            Err(_) => {
                let _ = demo.kill();
                panic!("the demo did not start serving: {said:?}\n{}", std::fs::read_to_string(dir.join("demo.log")).unwrap_or_default());
            }
        }
    }

    // Its children: the coordinator and the worker, in one process group of their own.
    let children: Vec<ProcStat> = processes().into_iter().filter(|p| p.ppid == demo_pid).collect();
    assert_eq!(children.len(), 2, "the demo should have started a coordinator and a worker");
    let group = children[0].pgid;
    assert!(children.iter().all(|c| c.pgid == group), "the children share one process group");
    assert_ne!(group, processes().iter().find(|p| p.pid == demo_pid).unwrap().pgid, "the children's group is not the demo's");
    assert!(children.iter().any(|c| c.pid == group), "one child leads the group");

    // SAFETY: kill(2) on the child this test started.
    unsafe {
        libc::kill(demo_pid, libc::SIGTERM);
    }
    let deadline = Instant::now() + Duration::from_secs(40);
    let status = loop {
        if let Some(s) = demo.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = demo.kill();
            panic!("the demo did not exit within 40 s of SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "the demo should exit cleanly on SIGTERM, not {status}");
    let left: Vec<i32> = processes().iter().filter(|p| p.pgid == group).map(|p| p.pid).collect();
    if !left.is_empty() {
        // Leave nothing behind for the next test, then fail.
        // SAFETY: kill(2) on the group the demo's children were seen in.
        unsafe {
            libc::kill(-group, libc::SIGKILL);
        }
        panic!("processes the demo started are still running after it exited: {left:?}");
    }
}
