//! The coordinator's statistics on the pilot's committed finals reproduce the pilot's analysis
//! (docs/results/core-o1-wide/claims.json, computed with scipy by docs/results/claims.py from
//! the same trials): the `paper-claims` preset's lift-success hypotheses, fed the last-100-episode
//! means of docs/results/core-o1-wide/trials.csv. Rotation hypotheses are not compared: the
//! registered ones clip each episode's rotations at 0 before the mean, which the committed
//! finals (means of unclipped rotations) cannot give; (g) needs windows the finals do not hold.

use std::collections::HashMap;

use experiment::hypothesis::{Cells, Hypothesis, Levels};
use experiment::sweep::SweepRequest;
use inference::claims::{cells_of, statistics};

const RESULTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results/core-o1-wide");

fn finals() -> HashMap<(String, String, u64), f64> {
    let text = std::fs::read_to_string(format!("{RESULTS}/trials.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c, t, o, s, state, lift) = (at("curriculum"), at("tactile"), at("object"), at("seed"), at("state"), at("lift_success_pct_last100"));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[o] == "O1" && r[state] == "done")
        .map(|r| ((r[c].to_string(), r[t].to_string(), r[s].parse().unwrap()), r[lift].parse().unwrap()))
        .collect()
}

fn rows(h: &Hypothesis, levels: &Levels, finals: &HashMap<(String, String, u64), f64>) -> Vec<Vec<f64>> {
    let key = |c: &Cells, seed: u64| (c.curriculum.clone().unwrap(), c.tactile.unwrap().as_str().to_string(), seed);
    (1..=10).map(|seed| cells_of(h, levels).iter().map(|c| finals[&key(c, seed)]).collect()).collect()
}

fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-9 * want.abs().max(1e-12) || (got - want).abs() < 1e-12
}

#[test]
fn the_pilots_lift_tests_are_reproduced_from_its_finals() {
    let def = SweepRequest::preset_named("paper-claims").unwrap().resolve().unwrap();
    let variants: Vec<String> = def.variants.iter().map(|v| v.name.clone()).collect();
    let levels = Levels::new(&def.curricula, &def.tactile, &def.objects, &def.lr_schedules, &variants);
    let pilot: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(format!("{RESULTS}/claims.json")).unwrap()).unwrap();
    let claims = &pilot["claims"];
    let finals = finals();
    let hypothesis = |id: &str| def.hypotheses.iter().find(|h| h.id == id).unwrap_or_else(|| panic!("{id}"));
    let stats = |id: &str| statistics(hypothesis(id), &levels, &rows(hypothesis(id), &levels, &finals), 2_000).unwrap();
    let mut compared = 0;

    // (a): one-way ANOVA of final lift success across C1–C5, per tactile mode.
    for test in claims["a"]["tests"].as_array().unwrap().iter().filter(|t| t["metric"] == "lift") {
        let s = stats(&format!("a-lift-{}", test["tactile"].as_str().unwrap()));
        assert!(close(s.p, test["p"].as_f64().unwrap()), "(a) {test}: p {}", s.p);
        assert!(close(s.effect, test["eta2"].as_f64().unwrap()), "(a) {test}: η² {}", s.effect);
        assert_eq!(s.seeds_for_80pct_power, test["seeds_for_power"].as_u64());
        let differing: Vec<String> = s.pairs.iter().filter(|p| p.p_holm < 0.05).map(|p| format!("{}–{}", p.a, p.b)).collect();
        let want: Vec<String> = test["pairs_differing"].as_array().unwrap().iter().map(|p| p.as_str().unwrap().to_string()).collect();
        assert_eq!(differing, want, "(a) pairs by paired t, Holm over 10");
        compared += 1;
    }
    // (b): TOST of No-tactile − 3D-force within ±10 points, per curriculum.
    for test in claims["b"]["tests"].as_array().unwrap().iter().filter(|t| t["metric"] == "lift") {
        let s = stats(&format!("b-{}-lift", test["curriculum"].as_str().unwrap()));
        assert!(close(s.p, test["p_tost"].as_f64().unwrap()), "(b) {test}: p {}", s.p);
        assert!(close(s.effect, test["mean_none_minus_3d"].as_f64().unwrap()));
        let [lo, hi] = s.interval.unwrap();
        assert!(close(lo, test["ci90"][0].as_f64().unwrap()) && close(hi, test["ci90"][1].as_f64().unwrap()), "(b) {test}: [{lo}, {hi}]");
        let need = test["seeds_for_power"].as_u64();
        assert_eq!(s.seeds_for_80pct_power, need, "(b) {test}");
        compared += 1;
    }
    // (f): one-sided paired t: 3D − None in C1, None − 3D in C3.
    for test in claims["f"]["tests"].as_array().unwrap() {
        let s = stats(&format!("f-{}", test["curriculum"].as_str().unwrap()));
        assert!(close(s.p, test["p"].as_f64().unwrap()), "(f) {test}: p {}", s.p);
        assert!(close(s.effect, test["mean_difference"].as_f64().unwrap()));
        assert_eq!(s.seeds_for_80pct_power, test["seeds_for_power"].as_u64());
        compared += 1;
    }
    assert_eq!(compared, 2 + 5 + 2);
}
