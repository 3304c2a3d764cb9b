//! The study's vocabulary as the dashboard shows it (`GET /api/vocabulary`): the curricula,
//! tactile modes, objects and learning-rate schedules with the names and colours of the SVG
//! figures (`figures::palette`), and the presets' values the new-sweep form fills in
//! (`experiment::sweep::SweepRequest`'s presets, resolved as the coordinator applies them).
//!
//! **Architecture Invariant:** web/app.js defines none of these itself; it reads them here, so
//! the dashboard and the figures cannot drift apart.

use std::sync::OnceLock;

use experiment::schedule::LrSchedule;
use experiment::sweep::SweepRequest;
use experiment::trial::TactileMode;
use experiment::ObjectSpec;
use serde::Serialize;

/// The presets in the order the form offers them, each with its one-line description. A preset
/// that registers hypotheses (`paper-claims`) is not among them: the form's fields cannot carry
/// a registration, so it is submitted as JSON, `{"preset": "paper-claims"}`.
pub const PRESET_SUMMARIES: [(&str, &str); 6] = [
    ("quick", "C1 and C2, one seed: a few minutes on 2 cores"),
    ("paper", "the full study (2,400 trials), the paper's text"),
    ("paper-lift", "the full study in the lift profile"),
    ("paper-lift-norm", "the full study in the lift-norm profile"),
    ("paper-lift-kl", "the full study in the lift-kl profile"),
    ("paper-lift-wide", "the full study in the lift-wide profile (the learner that holds the ball most often)"),
];

#[derive(Debug, Clone, Serialize)]
pub struct Vocabulary {
    /// The paper's curricula C1–C5, in order.
    pub curricula: Vec<Named>,
    /// A curriculum not listed above takes `extra_colours[h % len]`, h the FNV-1a 64-bit hash
    /// of its id's UTF-8 bytes (`figures::curriculum_colour_hex`).
    pub extra_colours: Vec<&'static str>,
    /// Fill of the desired lift band.
    pub band_colour: &'static str,
    pub tactile: Vec<Named>,
    pub objects: Vec<Object>,
    pub lr_schedules: Vec<Named>,
    pub presets: Vec<Preset>,
}

/// An id with its display name and, where the figures give it one, its colour (`#rrggbb`).
#[derive(Debug, Clone, Serialize)]
pub struct Named {
    pub id: String,
    pub label: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub colour: Option<&'static str>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Object {
    pub id: String,
    pub mass_g: f64,
    pub radius_mm: f64,
}

/// A preset's values in the form's fields. A sweep created from a preset names it and carries
/// only the fields the user changed; these are shown, not sent.
#[derive(Debug, Clone, Serialize)]
pub struct Preset {
    pub id: &'static str,
    pub summary: &'static str,
    pub name: String,
    pub curricula: Vec<String>,
    pub tactile: Vec<&'static str>,
    pub objects: Vec<String>,
    /// n: seeds 1..=n.
    pub seeds: usize,
    pub episodes: u32,
    pub steps_per_episode: u32,
    pub lr_schedule: Vec<&'static str>,
    pub checkpoint_every: u32,
    /// The study profile (world and learner) its trials run in.
    pub profile: &'static str,
}

impl Preset {
    fn of(id: &'static str, summary: &'static str) -> Self {
        let def = SweepRequest::preset_named(id).and_then(|r| r.resolve().ok()).unwrap_or_else(|| panic!("preset {id} resolves"));
        let profile = def.variants.first().map_or(experiment::Profile::Paper, |v| v.profile).as_str();
        Preset {
            id,
            profile,
            summary,
            name: def.name,
            curricula: def.curricula.into_iter().map(|c| c.id).collect(),
            tactile: def.tactile.into_iter().map(TactileMode::as_str).collect(),
            objects: def.objects.into_iter().map(|o| o.id).collect(),
            seeds: def.seeds.len(),
            episodes: def.episodes,
            steps_per_episode: def.steps_per_episode,
            lr_schedule: def.lr_schedules.into_iter().map(LrSchedule::as_str).collect(),
            checkpoint_every: def.checkpoint_every,
        }
    }
}

/// Built once: every value is a constant of the study.
pub fn vocabulary() -> &'static Vocabulary {
    static VOCABULARY: OnceLock<Vocabulary> = OnceLock::new();
    VOCABULARY.get_or_init(|| Vocabulary {
        curricula: figures::CURRICULUM_COLOURS
            .iter()
            .map(|&(id, hex)| Named { id: id.to_string(), label: figures::curriculum_label(id), colour: Some(hex) })
            .collect(),
        extra_colours: figures::EXTRA_COLOURS.to_vec(),
        band_colour: figures::BAND_HEX,
        tactile: TactileMode::ALL
            .iter()
            .map(|m| Named { id: m.as_str().to_string(), label: figures::tactile_label(m.as_str()), colour: None })
            .collect(),
        objects: ObjectSpec::presets().into_iter().map(|o| Object { mass_g: o.mass_kg * 1000.0, radius_mm: o.radius_m * 1000.0, id: o.id }).collect(),
        lr_schedules: figures::palette::SCHEDULE_COLOURS
            .iter()
            .map(|&(id, hex)| Named { id: id.to_string(), label: figures::palette::schedule_label(id), colour: Some(hex) })
            .collect(),
        presets: PRESET_SUMMARIES.iter().map(|&(id, summary)| Preset::of(id, summary)).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_form_offers_every_preset_once_with_seeds_one_to_n() {
        let mut offered: Vec<&str> = PRESET_SUMMARIES.iter().map(|(id, _)| *id).collect();
        offered.sort_unstable();
        let registers = |id: &str| !SweepRequest::preset_named(id).unwrap().resolve().unwrap().hypotheses.is_empty();
        let formable: Vec<&str> = experiment::sweep::PRESETS.into_iter().filter(|id| !registers(id)).collect();
        assert_eq!(offered, formable, "every preset the form can carry, and only those");
        assert!(registers("paper-claims"));
        for (id, _) in PRESET_SUMMARIES {
            let def = SweepRequest::preset_named(id).unwrap().resolve().unwrap();
            let n = def.seeds.len() as u64;
            assert_eq!(def.seeds, (1..=n).collect::<Vec<_>>(), "{id}: the form shows seeds as a count");
        }
    }

    #[test]
    fn every_schedule_and_tactile_mode_of_the_study_is_named() {
        let v = vocabulary();
        let schedules: Vec<&str> = v.lr_schedules.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(schedules, LrSchedule::ALL.map(LrSchedule::as_str));
        assert_eq!(v.tactile.len(), TactileMode::ALL.len());
        assert_eq!(v.curricula.iter().map(|c| c.id.as_str()).collect::<Vec<_>>(), experiment::curriculum::PRESET_IDS);
    }
}
