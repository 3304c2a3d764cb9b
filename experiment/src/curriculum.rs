//! Curricula (specification §3, Table 1): a list of phases, each a number of episodes and the reward
//! coefficients (c_R for rotation, c_L for lift) used during it.

use serde::{Deserialize, Serialize};

use crate::names::is_printable_id;

/// The rotation coefficient of the paper's curricula.
pub const C_R: f64 = 0.51;
/// The lift coefficient of the paper's curricula.
pub const C_L: f64 = 0.49;

/// One phase of a curriculum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    pub episodes: u32,
    /// Weight of the rotation reward term (c_R).
    pub c_r: f64,
    /// Weight of the lift penalty term (c_L).
    pub c_l: f64,
}

/// A curriculum: named phases run one after another.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curriculum {
    pub id: String,
    pub phases: Vec<Phase>,
}

/// The coefficients in force for one episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseAt {
    /// 0-based index of the phase.
    pub index: usize,
    pub c_r: f64,
    pub c_l: f64,
}

/// Preset ids, in the paper's order.
pub const PRESET_IDS: [&str; 5] = ["C1", "C2", "C3", "C4", "C5"];

impl Curriculum {
    /// A paper preset C1–C5 spread over `episodes` episodes, switching at the halfway point
    /// (the first phase gets the smaller half when `episodes` is odd).
    pub fn preset(id: &str, episodes: u32) -> Option<Self> {
        let lift = (0.0, C_L);
        let rot = (C_R, 0.0);
        let both = (C_R, C_L);
        let (first, second) = match id.to_ascii_uppercase().as_str() {
            "C1" => (lift, both),
            "C2" => (rot, both),
            "C3" => (both, both),
            "C4" => (both, rot),
            "C5" => (both, lift),
            _ => return None,
        };
        let half = episodes / 2;
        Some(Curriculum {
            id: id.to_ascii_uppercase(),
            phases: vec![Phase { episodes: half, c_r: first.0, c_l: first.1 }, Phase { episodes: episodes - half, c_r: second.0, c_l: second.1 }],
        })
    }

    /// The paper's label, e.g. "[L | L+R]", derived from the phases.
    pub fn label(&self) -> String {
        let part = |p: &Phase| match (p.c_r > 0.0, p.c_l > 0.0) {
            (true, true) => "L+R",
            (false, true) => "L",
            (true, false) => "R",
            (false, false) => "-",
        };
        let parts: Vec<_> = self.phases.iter().map(part).collect();
        format!("[{}]", parts.join(" | "))
    }

    pub fn total_episodes(&self) -> u32 {
        self.phases.iter().map(|p| p.episodes).sum()
    }

    /// The coefficients for the 0-based episode `episode`. Episodes past the end use the
    /// last phase.
    pub fn at(&self, episode: u32) -> PhaseAt {
        let mut end = 0;
        for (index, p) in self.phases.iter().enumerate() {
            end += p.episodes;
            if episode < end {
                return PhaseAt { index, c_r: p.c_r, c_l: p.c_l };
            }
        }
        let index = self.phases.len().saturating_sub(1);
        let last = self.phases.last().copied().unwrap_or(Phase { episodes: 0, c_r: 0.0, c_l: 0.0 });
        PhaseAt { index, c_r: last.c_r, c_l: last.c_l }
    }

    /// 0-based episode indices at which a new phase begins (all but the first phase).
    pub fn switch_episodes(&self) -> Vec<u32> {
        let mut out = Vec::new();
        let mut end = 0;
        for p in &self.phases[..self.phases.len().saturating_sub(1)] {
            end += p.episodes;
            out.push(end);
        }
        out
    }

    /// Checks the phase list; returns (field, reason) pairs.
    pub fn validate(&self) -> Vec<(String, String)> {
        let mut errors = Vec::new();
        // The id names the curriculum in the CSV, figures and dashboard: the sweep names' rule.
        if self.id.chars().count() > 32 || !is_printable_id(&self.id) {
            errors.push(("id".to_string(), "must be 1 to 32 printable characters, not starting with = + - @".to_string()));
        }
        if self.phases.is_empty() || self.phases.len() > 16 {
            errors.push(("phases".to_string(), "must have 1 to 16 phases".to_string()));
        }
        for (i, p) in self.phases.iter().enumerate() {
            if p.episodes == 0 {
                errors.push((format!("phases[{i}].episodes"), "must be at least 1".to_string()));
            }
            for (name, v) in [("c_r", p.c_r), ("c_l", p.c_l)] {
                if !v.is_finite() || !(0.0..=10.0).contains(&v) {
                    errors.push((format!("phases[{i}].{name}"), format!("must be a finite number in [0, 10], got {v}")));
                }
            }
        }
        errors
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_curriculum_ids_must_be_printable_and_not_formulas() {
        let phase = Phase { episodes: 1, c_r: 0.5, c_l: 0.5 };
        for bad in ["", " ", "a\nb", "=1+1", "+x", "-x", "@x", &"x".repeat(33)] {
            let c = Curriculum { id: bad.to_string(), phases: vec![phase] };
            assert!(c.validate().iter().any(|(f, _)| f == "id"), "{bad:?} accepted");
        }
        let ok = Curriculum { id: "my-C1 (slow)".into(), phases: vec![phase] };
        assert!(ok.validate().is_empty());
    }

    #[test]
    fn c1_rewards_lift_only_then_both_and_switches_at_half() {
        let c = Curriculum::preset("c1", 2000).unwrap();
        assert_eq!(c.label(), "[L | L+R]");
        assert_eq!(c.at(999), PhaseAt { index: 0, c_r: 0.0, c_l: C_L });
        assert_eq!(c.at(1000), PhaseAt { index: 1, c_r: C_R, c_l: C_L });
        assert_eq!(c.switch_episodes(), vec![1000]);
        assert_eq!(c.total_episodes(), 2000);
    }

    #[test]
    fn every_preset_has_the_papers_label() {
        let labels: Vec<_> = PRESET_IDS.iter().map(|id| Curriculum::preset(id, 10).unwrap().label()).collect();
        assert_eq!(labels, ["[L | L+R]", "[R | L+R]", "[L+R | L+R]", "[L+R | R]", "[L+R | L]"]);
        assert!(Curriculum::preset("C6", 10).is_none());
    }
}
