//! A sweep with registered hypotheses and two looks, run by real workers: it is decided where
//! the rows decide it, extends itself at its look only for the cells an open hypothesis needs,
//! stops at its last look, and answers `claims` from the rows (recomputed here from the CSV).

use std::collections::BTreeMap;
use std::time::Duration;

use serde_json::{json, Value};

use crate::common::{free_port, http, parse_csv, temp_dir, Coordinator};

/// Per (curriculum, seed), the mean of `column` over episodes `first..=last` in the CSV.
fn window_means(csv: &str, column: &str, first: u32, last: u32) -> BTreeMap<(String, u64), f64> {
    let (header, rows) = parse_csv(csv);
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (cur, seed, episode, col) = (at("curriculum"), at("seed"), at("episode"), at(column));
    let mut sums: BTreeMap<(String, u64), (f64, u32)> = BTreeMap::new();
    for r in rows {
        let e: u32 = r[episode].parse().unwrap();
        if (first..=last).contains(&e) {
            let s = sums.entry((r[cur].clone(), r[seed].parse().unwrap())).or_default();
            s.0 += r[col].parse::<f64>().unwrap();
            s.1 += 1;
        }
    }
    sums.into_iter().map(|(k, (sum, n))| (k, sum / n as f64)).collect()
}

fn cell(curriculum: &str) -> Value {
    json!({"curriculum": curriculum, "tactile": "none"})
}

#[test]
fn a_sequential_sweep_extends_only_the_open_cells_and_stops_at_its_last_look() {
    let dir = temp_dir("hypotheses");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let mut a = c.worker("a", &[]);
    let mut b = c.worker("b", &[]);
    // Phase 1 is episodes 1–4: C2 is rewarded for rotation (c_r 0.51) where C1 is not (0): shown
    // at the first look. C3 and C4 share their first phase: their c_l are equal, equivalent at
    // the first look and never different (open to the last look, with no futility rule).
    let id = c.post_sweep(&json!({
        "name": "hypotheses", "curricula": ["C1", "C2", "C3", "C4"], "tactile": ["none"], "objects": ["O1"],
        "seeds": 2, "episodes": 8, "steps_per_episode": 300, "lr_schedule": "piecewise", "fork": false,
        "hypotheses": [
            {"id": "rot-reward", "says": "C2 rewards rotation in phase 1, C1 does not", "test": "paired-t", "metric": "c_r",
             "episodes": [1, 4], "compare": [cell("C2"), cell("C1")], "expect": "greater"},
            {"id": "same-lift", "says": "C3 and C4 reward lift alike in phase 1", "test": "tost", "metric": "c_l",
             "episodes": [1, 4], "compare": [cell("C3"), cell("C4")], "expect": "equivalent", "margin": 0.1},
            {"id": "lift-more", "says": "C3 rewards lift more than C4 in phase 1", "test": "paired-t", "metric": "c_l",
             "episodes": [1, 4], "compare": [cell("C3"), cell("C4")], "expect": "greater"},
            {"id": "reward", "says": "C1 and C2 end with different rewards", "test": "paired-t", "metric": "cumulative_reward",
             "episodes": [5, 8], "compare": [cell("C1"), cell("C2")], "expect": "differ"}
        ],
        "sequential": {"looks": [2, 3], "futility_below": 0.0}
    }));
    let status = c.get(&format!("/api/sweeps/{id}"));
    let registration = &status["definition"]["registration"];
    assert_eq!(registration["sha256"].as_str().unwrap().len(), 64, "{status}");

    // Registered hypotheses cannot be changed, nor seeds added by hand.
    let mut r = http().patch(&format!("{}/api/sweeps/{id}", c.base)).send_json(json!({"hypotheses": []})).unwrap();
    let body: Value = r.body_mut().read_json().unwrap();
    assert_eq!(r.status().as_u16(), 422, "{body}");
    assert!(body.to_string().contains("hypotheses"), "{body}");
    let mut r = http().post(&format!("{}/api/sweeps/{id}/seeds", c.base)).send_json(json!({"seeds": 1})).unwrap();
    let body: Value = r.body_mut().read_json().unwrap();
    assert_eq!(r.status().as_u16(), 409, "{body}");

    // The first look is 8 trials; when it is done the coordinator adds seed 3 for the open cells.
    let end = std::time::Instant::now() + Duration::from_secs(600);
    let claims = loop {
        let claims = c.get(&format!("/api/sweeps/{id}/claims"));
        if claims["looks_reached"] == 2 && c.get(&format!("/api/sweeps/{id}"))["state"] == "done" {
            break claims;
        }
        assert!(std::time::Instant::now() < end, "the sweep did not reach its last look: {claims}\n{}", a.log_text());
        std::thread::sleep(Duration::from_millis(300));
    };
    let by_id: BTreeMap<String, &Value> = claims["claims"].as_array().unwrap().iter().map(|h| (h["id"].as_str().unwrap().to_string(), h)).collect();
    assert_eq!((by_id["rot-reward"]["verdict"].as_str(), by_id["rot-reward"]["decided_at_look"].as_u64()), (Some("holds"), Some(1)), "{claims}");
    assert_eq!(by_id["rot-reward"]["n"], 2);
    assert_eq!((by_id["same-lift"]["verdict"].as_str(), by_id["same-lift"]["decided_at_look"].as_u64()), (Some("equivalent"), Some(1)));
    assert_eq!((by_id["lift-more"]["verdict"].as_str(), by_id["lift-more"]["decided_at_look"].as_u64()), (Some("futile"), Some(2)));
    assert_eq!(by_id["lift-more"]["n"], 3, "tested again with the third seed");
    assert_eq!(claims["decided"], true);
    for h in by_id.values() {
        for field in ["effect", "p", "z", "boundary_z", "p_adjusted", "looks"] {
            assert!(h.get(field).is_some(), "{field} missing in {h}");
        }
    }

    // Seed 3 ran in the cells of the hypotheses open after the first look, and only there.
    let open_after_first: Vec<&str> = by_id.iter().filter(|(_, h)| h["decided_at_look"] != 1).map(|(k, _)| k.as_str()).collect();
    let mut wanted: Vec<String> = vec!["C3".into(), "C4".into()];
    if open_after_first.contains(&"reward") {
        wanted.extend(["C1".to_string(), "C2".to_string()]);
    }
    wanted.sort();
    let trials = c.get(&format!("/api/sweeps/{id}/trials"));
    let list = trials.as_array().or_else(|| trials["trials"].as_array()).unwrap();
    let mut third: Vec<String> = list.iter().filter(|t| t["seed"] == 3).map(|t| t["curriculum"].as_str().unwrap().to_string()).collect();
    third.sort();
    assert_eq!(third, wanted, "{claims}");
    assert_eq!(list.len(), 8 + wanted.len());

    // The "reward" claim's p is the paired t-test of the downloaded rows at its look's seeds.
    let csv = c.get_text(&format!("/api/sweeps/{id}/episodes.csv"));
    let means = window_means(&csv, "cumulative_reward", 5, 8);
    let reward = by_id["reward"];
    let n = reward["n"].as_u64().unwrap();
    let diffs: Vec<f64> = (1..=n).map(|s| means[&("C1".to_string(), s)] - means[&("C2".to_string(), s)]).collect();
    let t = inference::htest::paired_t(&diffs, inference::htest::Alternative::TwoSided).unwrap();
    assert!((reward["p"].as_f64().unwrap() - t.p).abs() < 1e-12, "claims {reward}, from the CSV {t:?}");
    assert!((reward["effect"].as_f64().unwrap() - t.mean).abs() < 1e-9);

    let md = c.get_text(&format!("/api/sweeps/{id}/claims.md"));
    assert!(md.contains("| rot-reward |") && md.contains("**holds**"), "{md}");
    let s = c.wait_sweep_end(id, Duration::from_secs(60), &mut [&mut a, &mut b]);
    assert_eq!(s["state"], "done");

    // `sweep download` keeps the claims with the rows.
    let out = dir.join("download");
    let done = std::process::Command::new(crate::common::BIN)
        .args(["sweep", "download", &id.to_string(), "--out", out.to_str().unwrap(), "--server", &c.base])
        .output()
        .unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let downloaded: Value = serde_json::from_str(&std::fs::read_to_string(out.join("claims.json")).unwrap()).unwrap();
    assert_eq!(downloaded["claims"], claims["claims"], "the same claims from the same rows");
    assert_eq!(std::fs::read_to_string(out.join("claims.md")).unwrap(), md);
}
