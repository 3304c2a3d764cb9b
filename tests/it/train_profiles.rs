//! `waddington train` in each study profile: the profile reaches the trial, runs are
//! bit-identical, and `--world` / `--ppo` overrides are applied or refused by name.

use std::process::Command;

use crate::common;

fn train(dir: &std::path::Path, name: &str, extra: &[&str]) -> (bool, String, String) {
    let out = dir.join(name);
    let mut args = vec!["train", "--curriculum", "C3", "--episodes", "4", "--steps-per-episode", "300", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let run = Command::new(common::BIN).args(&args).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr).to_string();
    (run.status.success(), std::fs::read_to_string(&out).unwrap_or_default(), stderr)
}

#[test]
fn train_in_the_authors_profile_is_its_own_world_and_bit_identical_across_runs() {
    let dir = common::temp_dir("train-profiles");
    let (ok, authors, err) = train(&dir, "a.csv", &["--profile", "authors"]);
    assert!(ok, "{err}");
    assert_eq!(authors.lines().count(), 1 + 4, "a header and 4 rows:\n{authors}");
    let (ok, again, err) = train(&dir, "b.csv", &["--profile", "authors"]);
    assert!(ok, "{err}");
    assert_eq!(authors, again, "same profile, spec and seed: the same rows, bit for bit");
    let (ok, paper, err) = train(&dir, "p.csv", &["--profile", "paper"]);
    assert!(ok, "{err}");
    assert_ne!(authors, paper);
    // A single override changes the run; a bad one is refused by name.
    let (ok, light, err) = train(&dir, "l.csv", &["--profile", "authors", "--world", "link_mass_kg=0.034", "--ppo", "rollout_steps=100"]);
    assert!(ok, "{err}");
    assert_ne!(light, authors);
    let (ok, _, err) = train(&dir, "x.csv", &["--profile", "authors", "--world", "link_mass=1"]);
    assert!(!ok && err.contains("world.link_mass"), "{err}");
    // 4 × 300 steps never fill lift-wide's 4,000-step rollout: refused, naming the setting.
    let (ok, _, err) = train(&dir, "w.csv", &["--profile", "lift-wide"]);
    assert!(!ok && err.contains("ppo.rollout_steps") && err.contains("never be updated"), "{err}");
    let (ok, _, err) = train(&dir, "y.csv", &["--ppo", "epochs=0"]);
    assert!(!ok && err.contains("ppo.epochs"), "{err}");
    let (ok, _, err) = train(&dir, "z.csv", &["--profile", "nope"]);
    assert!(!ok && err.contains("invalid value 'nope' for '--profile"), "{err}");
    for p in experiment::Profile::ALL {
        assert!(err.contains(p.as_str()), "the refusal lists every profile, {} among them: {err}", p.as_str());
    }
}

#[test]
fn bench_trial_takes_world_overrides_and_reports_the_median_of_repeats() {
    let bench = |extra: &[&str]| {
        let mut args = vec!["bench", "trial", "--episodes", "2", "--steps-per-episode", "50"];
        args.extend_from_slice(extra);
        let run = Command::new(common::BIN).args(&args).output().unwrap();
        (run.status.success(), String::from_utf8_lossy(&run.stdout).to_string(), String::from_utf8_lossy(&run.stderr).to_string())
    };
    let (ok, out, err) = bench(&["--repeat", "3", "--world", "planar_body_locks=false"]);
    assert!(ok, "{err}");
    assert_eq!(out.matches("us_per_sample: physics=").count(), 3, "{out}");
    let runs = out.lines().find(|l| l.starts_with("runs=3 ")).unwrap_or_else(|| panic!("no runs line:\n{out}"));
    let field = |line: &str, key: &str| -> f64 { line.split(' ').find_map(|kv| kv.strip_prefix(key)).unwrap().parse().unwrap() };
    let (min, median, max) = (field(runs, "samples_per_s_min="), field(runs, "median="), field(runs, "max="));
    assert!(min <= median && median <= max && min > 0.0, "{runs}");
    let last = out.lines().last().unwrap();
    assert_eq!(field(last, "samples_per_s="), median, "the last line is the median:\n{out}");
    let (ok, _, err) = bench(&["--world", "planar_body_locks=maybe"]);
    assert!(!ok && err.contains("world.planar_body_locks"), "{err}");
}

#[test]
fn planar_body_locks_change_the_trajectory_and_false_is_the_joint_row_world() {
    // The same trial in the two formulations of the hand: different physics, each
    // bit-identical on rerun, and the planar locks are the default.
    let dir = common::temp_dir("train-planar");
    let (ok, planar, err) = train(&dir, "p.csv", &[]);
    assert!(ok, "{err}");
    let (ok, planar_named, err) = train(&dir, "p2.csv", &["--world", "planar_body_locks=true"]);
    assert!(ok, "{err}");
    assert_eq!(planar, planar_named, "the default is the planar world");
    let (ok, rows, err) = train(&dir, "r.csv", &["--world", "planar_body_locks=false"]);
    assert!(ok, "{err}");
    let (ok, rows_again, err) = train(&dir, "r2.csv", &["--world", "planar_body_locks=false"]);
    assert!(ok, "{err}");
    assert_eq!(rows, rows_again);
    assert_ne!(planar, rows, "the body locks are a different solve");
}
