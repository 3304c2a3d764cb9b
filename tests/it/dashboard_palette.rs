//! The dashboard draws with the figures' vocabulary: `GET /api/vocabulary` on the real
//! coordinator serves `figures::palette`'s colours and names and, for each preset, the values
//! the coordinator applies when a sweep names that preset. (That the rendered page uses them is
//! checked in Chromium by tests/browser/dashboard.js.)

use experiment::trial::TactileMode;
use experiment::ObjectSpec;
use figures::palette::{schedule_label, SCHEDULE_COLOURS};
use figures::{curriculum_label, tactile_label, BAND_HEX, CURRICULUM_COLOURS, EXTRA_COLOURS};
use serde_json::{json, Value};

use crate::common::{free_port, http, temp_dir, Coordinator};

fn ids(list: &Value) -> Vec<&str> {
    list.as_array().unwrap().iter().map(|e| e.as_str().or_else(|| e["id"].as_str()).unwrap()).collect()
}

#[test]
fn vocabulary_serves_the_figures_colours_and_names() {
    let dir = temp_dir("vocabulary");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let v = c.get("/api/vocabulary");

    let curricula: Vec<Value> = CURRICULUM_COLOURS.iter().map(|(id, hex)| json!({"id": id, "label": curriculum_label(id), "colour": hex})).collect();
    assert_eq!(v["curricula"], json!(curricula));
    assert_eq!(v["curricula"][0]["label"], "C1 [L | L+R]");
    assert_eq!(v["extra_colours"], json!(EXTRA_COLOURS));
    assert_eq!(v["band_colour"], BAND_HEX);
    let tactile: Vec<Value> = TactileMode::ALL.iter().map(|m| json!({"id": m.as_str(), "label": tactile_label(m.as_str())})).collect();
    assert_eq!(v["tactile"], json!(tactile));
    let objects: Vec<Value> =
        ObjectSpec::presets().iter().map(|o| json!({"id": o.id, "mass_g": o.mass_kg * 1000.0, "radius_mm": o.radius_m * 1000.0})).collect();
    assert_eq!(v["objects"], json!(objects));
    let schedules: Vec<Value> = SCHEDULE_COLOURS.iter().map(|(id, hex)| json!({"id": id, "label": schedule_label(id), "colour": hex})).collect();
    assert_eq!(v["lr_schedules"], json!(schedules));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vocabulary_presets_show_what_the_coordinator_applies() {
    let dir = temp_dir("vocabulary-presets");
    let c = Coordinator::start(&dir, free_port(), &[]);
    let presets = c.get("/api/vocabulary")["presets"].clone();
    let mut offered = ids(&presets);
    assert_eq!(offered[0], "quick", "the form starts on the quick preset");
    offered.sort_unstable();
    let formable: Vec<&str> = experiment::sweep::PRESETS
        .into_iter()
        .filter(|id| experiment::sweep::SweepRequest::preset_named(id).unwrap().resolve().unwrap().hypotheses.is_empty())
        .collect();
    assert_eq!(offered, formable, "the form offers every preset once, but those registering hypotheses (submitted as JSON)");

    for p in presets.as_array().unwrap() {
        // A sweep that names only the preset: the coordinator's own resolution of it.
        let mut r = http().post(&format!("{}/api/sweeps", c.base)).send_json(json!({"preset": p["id"]})).unwrap();
        assert_eq!(r.status().as_u16(), 201, "preset {}", p["id"]);
        let def = r.body_mut().read_json::<Value>().unwrap()["definition"].clone();
        let id = &p["id"];
        assert_eq!(p["name"], def["name"], "{id}");
        assert_eq!(ids(&p["curricula"]), ids(&def["curricula"]), "{id}");
        assert_eq!(p["tactile"], def["tactile"], "{id}");
        assert_eq!(ids(&p["objects"]), ids(&def["objects"]), "{id}");
        let n = p["seeds"].as_u64().unwrap();
        assert_eq!(def["seeds"], json!((1..=n).collect::<Vec<_>>()), "{id}");
        for key in ["episodes", "steps_per_episode", "checkpoint_every"] {
            assert_eq!(p[key], def[key], "{id}: {key}");
        }
        assert_eq!(p["lr_schedule"], def["lr_schedules"], "{id}");
        assert_eq!(p["profile"], def["variants"][0]["profile"], "{id}: the profile it runs in");
        assert!(!p["summary"].as_str().unwrap().is_empty());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
