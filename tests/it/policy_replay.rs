//! A policy trained by `waddington train --save-policy` names its trial and replays in it with
//! `waddington sim --controller policy` and no flags, deterministically (mean action); a flag
//! that contradicts it is refused naming both values. A trial run by a real worker uploads a replay at each
//! checkpoint and at the end, and its downloadable final policy replays in `sim` bit for bit
//! as the uploaded trace.

use crate::common;

use std::process::Command;
use std::time::Duration;

use experiment::replay::{frame_steps, Replay, EVAL_SEED, REPLAY_COLUMNS};
use serde_json::json;

/// The coordinator reads a policy's trial under the learner's metadata key without linking it.
#[test]
fn the_coordinator_reads_a_policys_trial_under_the_learners_key() {
    assert_eq!(server::store::POLICY_TRIAL_SPEC_KEY, ppo::policy::TRIAL_SPEC_KEY);
}

fn run(args: &[&str]) -> std::process::Output {
    Command::new(common::BIN).args(args).output().unwrap()
}

#[test]
fn a_trained_policy_names_its_trial_replays_in_it_without_flags_and_refuses_contradicting_flags() {
    let dir = common::temp_dir("policy-replay");
    let policy = dir.join("policy.safetensors");
    let metrics = dir.join("metrics.csv");
    let out = run(&[
        "train",
        "--profile",
        "lift-norm",
        "--curriculum",
        "C2",
        "--tactile",
        "none",
        "--object",
        "O1",
        "--seed",
        "4",
        "--episodes",
        "2",
        "--steps-per-episode",
        "200",
        "--out",
        metrics.to_str().unwrap(),
        "--save-policy",
        policy.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let sim = |extra: &[&str], name: &str| {
        let path = dir.join(name);
        let mut args = vec!["sim", "--controller", "policy", "--policy", policy.to_str().unwrap(), "--out", path.to_str().unwrap()];
        args.extend_from_slice(extra);
        (run(&args), path)
    };
    let trace = |extra: &[&str], name: &str| {
        let (out, path) = sim(extra, name);
        let said = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{said}");
        (std::fs::read_to_string(path).unwrap(), said)
    };
    // No flags: the policy's own trial (lift-norm's world, No-tactile, 200-step episodes).
    let (a, said) = trace(&[], "a.csv");
    assert_eq!(a.lines().count(), 1 + 200, "the trial's 200 control steps plus the header");
    assert!(said.contains("tactile=none") && said.contains("steps=200"), "{said}");
    let (b, _) = trace(&["--profile", "lift-norm", "--tactile", "none", "--object", "O1", "--seconds", "2"], "b.csv");
    assert_eq!(a, b, "flags that agree change nothing, and the replay of the mean action is deterministic");
    // The policy moves the hand: the palm does not stay where the idle hand holds it.
    let palm: Vec<f64> = a.lines().skip(1).map(|l| l.split(',').nth(7).unwrap().parse().unwrap()).collect();
    assert!(palm.iter().any(|z| (z - palm[0]).abs() > 1e-4), "the policy should act on the palm");

    for (flags, names) in [
        (vec!["--profile", "paper"], ["--profile paper", "lift-norm"]),
        (vec!["--tactile", "3d"], ["--tactile 3d", "none"]),
        (vec!["--seconds", "10"], ["--seconds 10", "200 steps"]),
        (vec!["--world", "link_mass_kg=0.034"], ["--world link_mass_kg=0.034", "its trial's world"]),
    ] {
        let (refused, _) = sim(&flags, "refused.csv");
        let msg = String::from_utf8_lossy(&refused.stderr);
        assert!(!refused.status.success(), "{flags:?} should be refused");
        assert!(names.iter().all(|n| msg.contains(n)), "{flags:?}: {msg}");
    }
}

#[test]
fn worker_uploads_replays_and_the_final_policy_replays_in_sim_bit_identically() {
    let dir = common::temp_dir("replays");
    let c = common::Coordinator::start(&dir, common::free_port(), &[]);
    let id = c.post_sweep(&json!({
        "name": "replays", "curricula": ["C3"], "tactile": ["3d"], "objects": ["O1"], "seeds": 1,
        "episodes": 5, "steps_per_episode": 200, "lr_schedule": "constant", "checkpoint_every": 2, "replay_every": 3
    }));
    let mut w = c.worker("replayer", &["--exit-when-idle"]);
    let s = c.wait_sweep_end(id, Duration::from_secs(300), &mut [&mut w]);
    assert_eq!(s["state"], "done", "{s}");

    let trial = c.get(&format!("/api/sweeps/{id}/trials"))["trials"][0]["id"].as_i64().unwrap();
    let list = c.get(&format!("/api/trials/{trial}/replays"));
    let episodes: Vec<u64> = list["replays"].as_array().unwrap().iter().map(|r| r["episode"].as_u64().unwrap()).collect();
    assert_eq!(episodes, [3, 5], "{list}");
    assert_eq!(list["replays"][1]["has_policy"], true);
    let replay: Replay = serde_json::from_value(c.get(&format!("/api/trials/{trial}/replays/5"))).unwrap();
    assert_eq!((replay.eval_seed, replay.steps, replay.frames.len()), (EVAL_SEED, 200, 40));

    // The final policy and the trial's spec, downloaded, drive `sim`.
    let mut r = common::http().get(&format!("{}/api/trials/{trial}/policy.safetensors", c.base)).call().unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers().get("x-policy-episode").unwrap(), "5");
    let policy = dir.join("policy.safetensors");
    std::fs::write(&policy, r.body_mut().read_to_vec().unwrap()).unwrap();
    let spec = dir.join("trial.json");
    std::fs::write(&spec, c.get_text(&format!("/api/trials/{trial}"))).unwrap();
    let trace = dir.join("trace.csv");
    let seed = EVAL_SEED.to_string();
    let out = run(&[
        "sim",
        "--controller",
        "policy",
        "--policy",
        policy.to_str().unwrap(),
        "--trial-spec",
        spec.to_str().unwrap(),
        "--seed",
        &seed,
        "--out",
        trace.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&trace).unwrap();
    let (header, rows) = common::parse_csv(&text);
    assert_eq!(rows.len(), 200);
    let cols: Vec<usize> = REPLAY_COLUMNS.iter().map(|c| header.iter().position(|h| h == c).unwrap()).collect();
    for (frame, step) in replay.frames.iter().zip(frame_steps(200, replay.every)) {
        let row = &rows[step as usize - 1];
        let sim: Vec<u32> = cols.iter().map(|&i| (row[i].parse::<f64>().unwrap() as f32).to_bits()).collect();
        let uploaded: Vec<u32> = frame.iter().map(|v| v.to_bits()).collect();
        assert_eq!(sim, uploaded, "step {step}: sim {row:?} vs uploaded {frame:?}");
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("lift_success_pct={:.1}", replay.lift_success_pct)), "{stderr} vs {}", replay.lift_success_pct);
}
