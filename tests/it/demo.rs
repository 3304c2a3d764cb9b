//! `waddington demo` end to end, on a tiny sweep so it takes seconds: it must start its own
//! coordinator and worker (whatever tokens the shell exports), follow the sweep to the end, and
//! leave the CSV, the summary and the figures where it says.

use crate::common;

use std::process::Command;

#[test]
fn demo_runs_a_sweep_to_the_end_and_saves_csv_summary_and_figures() {
    let dir = common::temp_dir("demo");
    let sweep = dir.join("tiny.json");
    std::fs::write(
        &sweep,
        r#"{"name": "tiny demo", "curricula": ["C1", "C2"], "tactile": ["3d"], "objects": ["O1"],
            "seeds": 1, "episodes": 4, "steps_per_episode": 100}"#,
    )
    .unwrap();
    let out_dir = dir.join("out");
    // In a shell set up for a real study (the README's tokens exported): the demo's own
    // coordinator and worker must not take them.
    let out = Command::new(common::BIN)
        .args(["demo", "--port", "0", "--slots", "2", "--out-dir", out_dir.to_str().unwrap(), "--sweep", sweep.to_str().unwrap()])
        .env("WADDINGTON_ADMIN_TOKEN", "an-admin-token")
        .env("WADDINGTON_WORKER_TOKEN", "a-worker-token")
        .env("WADDINGTON_READ_TOKEN", "a-read-token")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "demo failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("Dashboard: http://127.0.0.1:"), "{stdout}");
    assert!(stdout.contains("ended: done"), "{stdout}");

    let csv = std::fs::read_to_string(out_dir.join("episodes.csv")).unwrap();
    assert!(csv.starts_with("trial_id,curriculum,tactile,object,seed,episode"));
    assert_eq!(csv.lines().count(), 1 + 2 * 4, "one row per episode");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert!(summary.is_object());
    let waddington = std::fs::read_to_string(out_dir.join("figures/waddington.svg")).unwrap();
    assert!(waddington.starts_with("<svg") || waddington.contains("<svg"));
    for name in ["waddington.svg", "joint.svg", "reward-boxplots.svg", "violins.svg", "hold.svg", "reliable.svg"] {
        assert!(stdout.contains(name), "the demo should say where {name} is:\n{stdout}");
    }

    // The hold-vs-juggle plane: the worker measures the grasp, so both trials are dots, each
    // at the final grasp and lift success the summary lists for it.
    let hold = std::fs::read_to_string(out_dir.join("figures/hold.svg")).unwrap();
    assert!(hold.contains("class=\"wadd-figure\" data-figure=\"hold\" data-complete=\"true\""), "{hold}");
    let attr = |tag: &str, name: &str| -> String {
        let from = tag.find(&format!(" {name}=\"")).unwrap_or_else(|| panic!("no {name} in {tag}")) + name.len() + 3;
        tag[from..from + tag[from..].find('"').unwrap()].to_string()
    };
    let dots: Vec<&str> = hold.split("<g class=\"trial-dot\"").skip(1).map(|rest| &rest[..rest.find('>').unwrap()]).collect();
    let finals = summary["finals"].as_array().unwrap();
    assert_eq!((dots.len(), finals.len()), (2, 2), "{hold}");
    assert!(!hold.contains("left out"), "every trial measured its grasp");
    for f in finals {
        let id = f["trial_id"].to_string();
        let dot = dots.iter().find(|d| attr(d, "data-trial") == id).unwrap_or_else(|| panic!("no dot for trial {id}: {hold}"));
        assert_eq!((attr(dot, "data-curriculum"), attr(dot, "data-tactile")), (f["curriculum"].as_str().unwrap().to_string(), "3d".to_string()));
        let grasp = f["grasp_pct"].as_f64().unwrap_or_else(|| panic!("the summary lists the final grasp: {f}"));
        assert!((0.0..=100.0).contains(&grasp));
        assert_eq!(attr(dot, "data-grasp-pct").parse::<f64>().unwrap(), grasp);
        assert_eq!(attr(dot, "data-lift-success-pct").parse::<f64>().unwrap(), f["lift_success_pct"].as_f64().unwrap());
    }
}
