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
    let (ok, _, err) = train(&dir, "y.csv", &["--ppo", "epochs=0"]);
    assert!(!ok && err.contains("ppo.epochs"), "{err}");
    let (ok, _, err) = train(&dir, "z.csv", &["--profile", "nope"]);
    assert!(!ok && err.contains("unknown profile"), "{err}");
}
