//! The new-sweep form shows each preset's values before the user changes them; they must be the
//! presets the coordinator applies (experiment::sweep::SweepRequest::quick/paper).

use experiment::sweep::SweepRequest;
use serde_json::Value;

/// The JavaScript object literal of preset `name` in web/app.js's `PRESETS`, as one string.
fn js_preset(name: &str) -> String {
    let js = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/web/app.js")).unwrap();
    let table = &js[js.find("const PRESETS = {").expect("PRESETS in app.js")..];
    let start = table.find(&format!("  {name}: {{")).unwrap_or_else(|| panic!("preset {name} in app.js"));
    let body = &table[start..];
    body[..body.find("},").unwrap()].split_whitespace().collect::<Vec<_>>().join(" ")
}

fn js_list(values: &Value) -> String {
    let items: Vec<String> = values.as_array().unwrap().iter().map(|v| format!("\"{}\"", v.as_str().unwrap())).collect();
    format!("[{}]", items.join(", "))
}

#[test]
fn form_presets_show_the_coordinators_preset_values() {
    for (name, preset) in [("quick", SweepRequest::quick()), ("paper", SweepRequest::paper()), ("\"paper-lift\"", SweepRequest::paper_lift()), ("\"paper-lift-norm\"", SweepRequest::paper_lift_norm())] {
        let js = js_preset(name);
        let v = serde_json::to_value(&preset).unwrap();
        for key in ["seeds", "episodes", "steps_per_episode", "checkpoint_every"] {
            let want = format!("{key}: {}", v[key]);
            assert!(js.contains(&want), "{name}: app.js shows `{js}`, the preset has `{want}`");
        }
        for key in ["curricula", "tactile", "objects"] {
            let want = format!("{key}: {}", js_list(&v[key]));
            // The paper preset's objects are written as the OBJECTS constant.
            let alt = format!("{key}: OBJECTS");
            assert!(js.contains(&want) || (key == "objects" && js.contains(&alt) && v[key].as_array().unwrap().len() == 4), "{name}: app.js shows `{js}`, the preset has `{want}`");
        }
        let lr = match &v["lr_schedule"] {
            Value::String(s) => format!("[\"{s}\"]"),
            list => js_list(list),
        };
        assert!(js.contains(&format!("lr_schedule: {lr}")), "{name}: lr_schedule {lr} vs `{js}`");
    }
}
