//! World and learner parameters as data: a partial JSON object of overrides laid over a full
//! configuration (a profile's), with every unknown key and every bad value named by its path.
//!
//! Both [`crate::SimConfig`] and [`crate::PpoConfig`] are serde structs with
//! `deny_unknown_fields` and a `validate()` that names each bad field, so one mechanism serves
//! the sweep's `"world"` and `"ppo"` objects, its variants, and the CLI's `--world KEY=VALUE` /
//! `--ppo KEY=VALUE` flags.

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

/// Field → value, as given in a request (`{"link_mass_kg": 0.068}`).
pub type Overrides = Map<String, Value>;

/// `base` with every key of `overrides` replaced. On failure, (key, reason) for every key that
/// is unknown or whose value does not have the field's type; keys are reported without prefix.
pub fn apply<T: Serialize + DeserializeOwned>(base: &T, overrides: &Overrides) -> Result<T, Vec<(String, String)>> {
    let Value::Object(mut merged) = serde_json::to_value(base).expect("configs serialise to objects") else {
        unreachable!("configs are structs");
    };
    let known: Vec<String> = merged.keys().cloned().collect();
    let mut errors = Vec::new();
    for (key, value) in overrides {
        if !merged.contains_key(key) {
            errors.push((key.clone(), format!("unknown key; known keys are {}", known.join(", "))));
            continue;
        }
        // Check this key alone, so a type error names its own field.
        let mut one = merged.clone();
        one.insert(key.clone(), value.clone());
        if let Err(e) = serde_json::from_value::<T>(Value::Object(one)) {
            errors.push((key.clone(), format!("bad value {value}: {}", strip_position(&e.to_string()))));
            continue;
        }
        merged.insert(key.clone(), value.clone());
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    serde_json::from_value(Value::Object(merged)).map_err(|e| vec![(String::new(), e.to_string())])
}

/// Later maps win, key by key.
pub fn merge(base: &Overrides, over: &Overrides) -> Overrides {
    let mut out = base.clone();
    for (k, v) in over {
        out.insert(k.clone(), v.clone());
    }
    out
}

/// Parses `KEY=VALUE` (the CLI's `--world` / `--ppo`): VALUE as JSON, else as a string.
pub fn parse_assignment(text: &str) -> Result<(String, Value), String> {
    let (key, value) = text.split_once('=').ok_or_else(|| format!("expected KEY=VALUE, got {text:?}"))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("empty key in {text:?}"));
    }
    let value = serde_json::from_str(value.trim()).unwrap_or_else(|_| Value::String(value.trim().to_string()));
    Ok((key.to_string(), value))
}

/// `base` with each `KEY=VALUE` of `assignments` applied (the CLI's `--world` / `--ppo`),
/// validated; errors name the key, prefixed with `section` (`world.link_mass_kg: …`).
pub fn apply_assignments<T: Serialize + DeserializeOwned>(base: &T, assignments: &[String], section: &str) -> Result<T, String> {
    let mut overrides = Overrides::new();
    for a in assignments {
        let (k, v) = parse_assignment(a).map_err(|e| format!("--{section}: {e}"))?;
        overrides.insert(k, v);
    }
    apply(base, &overrides).map_err(|errors| errors.iter().map(|(k, m)| format!("{section}.{k}: {m}")).collect::<Vec<_>>().join("; "))
}

fn strip_position(message: &str) -> String {
    match message.find(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PpoConfig, SimConfig};

    fn map(json: &str) -> Overrides {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn overrides_replace_only_the_keys_given() {
        let w = apply(&SimConfig::default(), &map(r#"{"link_mass_kg": 0.068, "substeps": 4}"#)).unwrap();
        assert_eq!(w.link_mass_kg, 0.068);
        assert_eq!(w.substeps, 4);
        assert_eq!(w.palm_mass_kg, SimConfig::default().palm_mass_kg);
    }

    #[test]
    fn unknown_keys_and_bad_types_are_named() {
        let errors = apply(&PpoConfig::default(), &map(r#"{"lr": 1, "epochs": "ten", "lambda": 0.9}"#)).unwrap_err();
        let keys: Vec<&str> = errors.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["epochs", "lr"], "{errors:?}");
        assert!(errors[1].1.contains("unknown key"));
    }

    #[test]
    fn every_field_of_both_configs_can_be_overridden() {
        // A key the base does not serialise could never be set: every field must be present.
        let keys = |v: serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
        assert!(keys(serde_json::to_value(PpoConfig::default()).unwrap()).contains(&"lr_phase_end_samples".to_string()));
        assert!(keys(serde_json::to_value(PpoConfig::default()).unwrap()).contains(&"log_std_range".to_string()));
        let p = apply(&PpoConfig::default(), &map(r#"{"lr_phase_end_samples": [1000000, 2000000], "log_std_range": [-3, 1]}"#)).unwrap();
        assert_eq!(p.lr_phase_end_samples, [1_000_000, 2_000_000]);
        assert_eq!(p.log_std_range, Some([-3.0, 1.0]));
    }

    #[test]
    fn backprop_is_a_named_choice() {
        use crate::ppo_config::Backprop;
        assert_eq!(apply(&PpoConfig::default(), &map(r#"{"backprop": "candle"}"#)).unwrap().backprop, Backprop::Candle);
        assert_eq!(PpoConfig::default().backprop, Backprop::Fused);
        let errors = apply(&PpoConfig::default(), &map(r#"{"backprop": "gpu"}"#)).unwrap_err();
        assert_eq!(errors[0].0, "backprop", "{errors:?}");
    }

    #[test]
    fn a_world_stored_before_planar_locks_reads_as_the_world_it_ran_in() {
        let mut stored = serde_json::to_value(SimConfig::default()).unwrap();
        stored.as_object_mut().unwrap().remove("planar_body_locks");
        let old: SimConfig = serde_json::from_value(stored).unwrap();
        assert!(!old.planar_body_locks);
        assert!(SimConfig::default().planar_body_locks);
        // Overrides lay keys over a whole world, so a sweep that does not name it gets the default.
        assert!(apply(&SimConfig::default(), &map(r#"{"substeps": 4}"#)).unwrap().planar_body_locks);
        assert!(!apply(&SimConfig::default(), &map(r#"{"planar_body_locks": false}"#)).unwrap().planar_body_locks);
    }

    #[test]
    fn assignments_parse_json_then_strings() {
        assert_eq!(parse_assignment("link_mass_kg=0.068").unwrap(), ("link_mass_kg".into(), serde_json::json!(0.068)));
        assert_eq!(parse_assignment("init=orthogonal").unwrap(), ("init".into(), serde_json::json!("orthogonal")));
        assert_eq!(parse_assignment("slide_range_m=[-0.1, 0.0]").unwrap().1, serde_json::json!([-0.1, 0.0]));
        assert!(parse_assignment("novalue").is_err());
    }
}
