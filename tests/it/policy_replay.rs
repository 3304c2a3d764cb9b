//! A policy trained by `waddington train --save-policy` replays in `waddington sim
//! --controller policy` deterministically (mean action), and a mismatched tactile mode is
//! refused with a clear message.

use crate::common;

use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(common::BIN).args(args).output().unwrap()
}

#[test]
fn trained_policy_replays_identically_and_checks_its_tactile_mode() {
    let dir = common::temp_dir("policy-replay");
    let policy = dir.join("policy.safetensors");
    let metrics = dir.join("metrics.csv");
    let out = run(&[
        "train", "--curriculum", "C2", "--tactile", "3d", "--object", "O1", "--seed", "4", "--episodes", "2",
        "--steps-per-episode", "100", "--out", metrics.to_str().unwrap(), "--save-policy", policy.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let trace = |name: &str| {
        let path = dir.join(name);
        let out = run(&[
            "sim", "--controller", "policy", "--policy", policy.to_str().unwrap(), "--tactile", "3d", "--seconds", "2",
            "--out", path.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        std::fs::read_to_string(path).unwrap()
    };
    let a = trace("a.csv");
    let b = trace("b.csv");
    assert_eq!(a.lines().count(), 1 + 200, "2 s of 10 ms control steps plus the header");
    assert_eq!(a, b, "replay of the mean action is deterministic");
    // The policy moves the hand: the palm does not stay where the idle hand holds it.
    let palm: Vec<f64> = a.lines().skip(1).map(|l| l.split(',').nth(7).unwrap().parse().unwrap()).collect();
    assert!(palm.iter().any(|z| (z - palm[0]).abs() > 1e-4), "the policy should act on the palm");

    let refused = run(&["sim", "--controller", "policy", "--policy", policy.to_str().unwrap(), "--tactile", "none", "--out", "/dev/null"]);
    assert!(!refused.status.success());
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(msg.contains("observes 23 values") && msg.contains("gives 14"), "{msg}");
}
