//! The `waddington train …` line that runs a stored trial again, locally: the same spec, so the
//! same metrics bit for bit on the same build (checkpoints, replays and the sweep's variant
//! name do not change a trial's rows, and a local run takes neither).
//!
//! The line names the trial's profile and then only what differs from it: each world or PPO
//! field whose value is not the profile's becomes a `--world KEY=VALUE` or `--ppo KEY=VALUE`
//! (VALUE as JSON, exact for every float); a preset curriculum or ball is its id, any other
//! one its JSON. Arguments are quoted for a POSIX shell.

use serde::Serialize;
use serde_json::Value;

use crate::{Curriculum, ObjectSpec, TrialSpec};

/// The program name the line starts with.
pub const PROGRAM: &str = "waddington";

/// The `train` arguments that reproduce `spec` (after the subcommand; unquoted).
pub fn train_args(spec: &TrialSpec) -> Vec<String> {
    let mut args: Vec<String> = vec!["--profile".into(), spec.profile.as_str().into()];
    args.push("--curriculum".into());
    args.push(match Curriculum::preset(&spec.curriculum.id, spec.episodes) {
        Some(preset) if preset == spec.curriculum => spec.curriculum.id.clone(),
        _ => json(&spec.curriculum),
    });
    args.extend(["--tactile".into(), spec.tactile.as_str().into()]);
    args.push("--object".into());
    args.push(match ObjectSpec::preset(&spec.object.id) {
        Some(preset) if preset == spec.object => spec.object.id.clone(),
        _ => json(&spec.object),
    });
    args.extend(["--seed".into(), spec.seed.to_string(), "--episodes".into(), spec.episodes.to_string()]);
    args.extend(["--steps-per-episode".into(), spec.steps_per_episode.to_string()]);
    args.extend(["--lr-schedule".into(), spec.lr_schedule.as_str().into()]);
    if !spec.lr_phase_scales.is_empty() {
        args.extend(["--lr-phase-scales".into(), json(&spec.lr_phase_scales)]);
    }
    for (section, base, ours) in
        [("--world", to_value(&spec.profile.world()), to_value(&spec.world)), ("--ppo", to_value(&spec.profile.ppo()), to_value(&spec.ppo))]
    {
        for (key, value) in differences(&base, &ours) {
            args.push(section.into());
            args.push(format!("{key}={value}"));
        }
    }
    args
}

/// The whole line, quoted for a POSIX shell: `waddington train --profile … --seed …`.
pub fn train_command(spec: &TrialSpec) -> String {
    let mut words = vec![PROGRAM.to_string(), "train".to_string()];
    words.extend(train_args(spec));
    words.iter().map(|w| quote(w)).collect::<Vec<_>>().join(" ")
}

/// A word as a POSIX shell reads it back: bare when it is plain, else in single quotes. (shlex's
/// quoter would also quote `=` and `,`, so every `--ppo KEY=VALUE` of the line; after the
/// command name a POSIX shell reads them as plain characters.)
fn quote(word: &str) -> String {
    let plain = !word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "-_.,:=/+@%".contains(c));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

fn json<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("plain data serialises")
}

fn to_value<T: Serialize>(value: &T) -> Value {
    serde_json::to_value(value).expect("plain data serialises")
}

/// The top-level fields of `ours` whose values differ from `base`'s, in `ours`'s key order, as
/// JSON text.
fn differences(base: &Value, ours: &Value) -> Vec<(String, String)> {
    let (Value::Object(base), Value::Object(ours)) = (base, ours) else { return Vec::new() };
    ours.iter().filter(|(k, v)| base.get(*k) != Some(*v)).map(|(k, v)| (k.clone(), v.to_string())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Profile, TactileMode};

    fn c1() -> TrialSpec {
        TrialSpec::paper("C1", TactileMode::None, ObjectSpec::o1(), 7, 2000).unwrap().with_profile(Profile::LiftBatch)
    }

    #[test]
    fn a_profile_trial_is_its_presets_and_nothing_else() {
        assert_eq!(
            train_command(&c1()),
            "waddington train --profile lift-batch --curriculum C1 --tactile none --object O1 --seed 7 --episodes 2000 \
             --steps-per-episode 1000 --lr-schedule piecewise"
        );
    }

    #[test]
    fn only_the_fields_that_differ_from_the_profile_are_named_with_exact_values() {
        let mut spec = c1();
        spec.ppo.target_kl = Some(0.01);
        spec.ppo.learning_rate = 0.1 + 0.2; // not a short decimal: JSON keeps every bit
        spec.world.link_mass_kg = 0.05;
        let args = train_args(&spec);
        let named: Vec<&str> = args.iter().filter(|a| a.contains('=')).map(String::as_str).collect();
        assert_eq!(named, ["link_mass_kg=0.05", "learning_rate=0.30000000000000004", "target_kl=0.01"]);
    }

    #[test]
    fn a_custom_curriculum_or_ball_is_written_as_json_and_quoted() {
        let mut spec = c1();
        spec.curriculum = Curriculum { id: "C1 lift-only's".into(), phases: vec![spec.curriculum.phases[0].clone()] };
        spec.episodes = spec.curriculum.phases[0].episodes;
        spec.object.mass_kg = 0.06;
        let line = train_command(&spec);
        assert!(line.contains(r#"--curriculum '{"id":"C1 lift-only'\''s","phases":[{"#), "{line}");
        assert!(line.contains(r#"--object '{"id":"O1","mass_kg":0.06,"#), "{line}");
    }
}
