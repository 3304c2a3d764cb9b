//! Curricula (specification §3, Table 1): a list of phases, each a number of episodes and the reward
//! coefficients (c_R for rotation, c_L for lift) used during it. A phase may also end early, on a
//! criterion over the trial's own episode metrics (an adaptive curriculum, [`Criterion`]); the
//! trial's length stays fixed and the last phase takes the episodes that are left.

use serde::{Deserialize, Serialize};

use crate::metrics::EpisodeMetrics;
use crate::names::is_printable_id;

/// The rotation coefficient of the paper's curricula.
pub const C_R: f64 = 0.51;
/// The lift coefficient of the paper's curricula.
pub const C_L: f64 = 0.49;

/// One phase of a curriculum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    /// The phase's length in episodes; with `until`, its longest.
    pub episodes: u32,
    /// Weight of the rotation reward term (c_R).
    pub c_r: f64,
    /// Weight of the lift penalty term (c_L).
    pub c_l: f64,
    /// End the phase as soon as this criterion is met (at the latest after `episodes`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<Criterion>,
}

impl Phase {
    /// A phase of fixed length.
    pub fn fixed(episodes: u32, c_r: f64, c_l: f64) -> Self {
        Phase { episodes, c_r, c_l, until: None }
    }
}

/// Episode measures a criterion may watch: the columns of [`EpisodeMetrics`] that describe
/// what the hand did (not the update's statistics).
pub const CRITERION_METRICS: [&str; 9] =
    ["cumulative_reward", "reward_rot", "reward_lift", "mean_lift_mm", "max_lift_mm", "lift_success_pct", "rotations", "contact_pct", "grasp_pct"];

/// When an adaptive phase ends: after the first episode at which the mean of `metric` over the
/// phase's last `window` episodes is at least `at_least`, or, with `plateau`, at which the means
/// of its last `plateau.windows` consecutive windows span less than `plateau.epsilon` (the skill
/// stopped changing). Never before the phase has run `min_episodes` episodes (and the windows
/// the rule reads); never after its `episodes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// One of [`CRITERION_METRICS`].
    pub metric: String,
    /// Episodes per window mean.
    pub window: u32,
    /// Threshold on the last window's mean (in the metric's units: %, mm, turns, reward).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_least: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<Plateau>,
    /// Episodes the phase runs before the rule is read.
    #[serde(default)]
    pub min_episodes: u32,
}

/// The plateau rule of a [`Criterion`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plateau {
    /// Largest spread (max − min) of the window means that counts as flat, in the metric's units.
    pub epsilon: f64,
    /// Consecutive windows compared (2 to 16).
    pub windows: u32,
}

impl Criterion {
    /// The metric's value in one episode's row (NaN when the row does not carry it, so a
    /// criterion on it is never met).
    pub fn value(&self, m: &EpisodeMetrics) -> f64 {
        match self.metric.as_str() {
            "cumulative_reward" => m.cumulative_reward,
            "reward_rot" => m.reward_rot,
            "reward_lift" => m.reward_lift,
            "mean_lift_mm" => m.mean_lift_mm,
            "max_lift_mm" => m.max_lift_mm,
            "lift_success_pct" => m.lift_success_pct,
            "rotations" => m.rotations,
            "contact_pct" => m.contact_pct,
            "grasp_pct" => m.grasp_pct.unwrap_or(f64::NAN),
            _ => f64::NAN,
        }
    }

    /// How many of the phase's latest values the rule reads.
    pub fn span(&self) -> usize {
        self.window as usize * self.plateau.map_or(1, |p| p.windows as usize)
    }

    /// Whether the rule is met after `in_phase` episodes of the phase, `recent` holding the
    /// metric over (at least) its last [`Criterion::span`] of them, oldest first.
    pub fn met(&self, in_phase: u32, recent: &[f64]) -> bool {
        let span = self.span();
        if in_phase < self.min_episodes || recent.len() < span {
            return false;
        }
        let w = self.window as usize;
        let mean = |k: usize| {
            let end = recent.len() - k * w;
            recent[end - w..end].iter().sum::<f64>() / w as f64
        };
        match (self.at_least, self.plateau) {
            (Some(t), _) => mean(0) >= t,
            (None, Some(p)) => {
                let means: Vec<f64> = (0..p.windows as usize).map(mean).collect();
                let (lo, hi) = means.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &m| (lo.min(m), hi.max(m)));
                hi - lo < p.epsilon
            }
            (None, None) => false,
        }
    }

    fn validate(&self, at: &str, phase_episodes: u32, errors: &mut Vec<(String, String)>) {
        let mut err = |f: &str, m: String| errors.push((format!("{at}.{f}"), m));
        if !CRITERION_METRICS.contains(&self.metric.as_str()) {
            err("metric", format!("unknown metric {:?}; one of {}", self.metric, CRITERION_METRICS.join(", ")));
        }
        if !(1..=1000).contains(&self.window) {
            err("window", format!("must be 1 to 1000 episodes, got {}", self.window));
        }
        match (self.at_least, self.plateau) {
            (Some(_), Some(_)) | (None, None) => {
                errors.push((at.to_string(), "needs exactly one rule: at_least (a threshold) or plateau".to_string()))
            }
            (Some(t), None) if !t.is_finite() => errors.push((format!("{at}.at_least"), format!("must be a finite number, got {t}"))),
            (None, Some(p)) => {
                if !p.epsilon.is_finite() || p.epsilon <= 0.0 {
                    errors.push((format!("{at}.plateau.epsilon"), format!("must be a finite number above 0, got {}", p.epsilon)));
                }
                if !(2..=16).contains(&p.windows) {
                    errors.push((format!("{at}.plateau.windows"), format!("must be 2 to 16, got {}", p.windows)));
                }
            }
            _ => {}
        }
        let needs = (self.span() as u64).max(self.min_episodes as u64);
        if (1..=1000).contains(&self.window) && needs > phase_episodes as u64 {
            errors.push((
                at.to_string(),
                format!("reads {needs} episodes but the phase lasts at most {phase_episodes}, so it could never end the phase"),
            ));
        }
    }
}

/// Where a trial is in its curriculum: the episodes done when each ended phase ended, and the
/// current phase's recent values of its criterion's metric. The worker keeps one per trial
/// (checkpoints carry it); [`Curriculum::switches_in`] replays one over stored rows.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseTracker {
    /// Episodes done at each switch (the CSV's coefficients change on the next row).
    pub switches: Vec<u32>,
    /// The current phase's latest values of its criterion's metric (at most its span).
    pub recent: Vec<f64>,
}

impl PhaseTracker {
    /// The coefficients of the current phase.
    pub fn current(&self, c: &Curriculum) -> PhaseAt {
        let index = self.switches.len().min(c.phases.len().saturating_sub(1));
        let p = &c.phases[index];
        PhaseAt { index, c_r: p.c_r, c_l: p.c_l }
    }

    /// Records the episode that made `episodes_done` episodes (its row `m`); true when it ended
    /// its phase. The last phase never ends: it takes the episodes that are left.
    pub fn after_episode(&mut self, c: &Curriculum, episodes_done: u32, m: &EpisodeMetrics) -> bool {
        let index = self.switches.len();
        if index + 1 >= c.phases.len() {
            return false;
        }
        let phase = &c.phases[index];
        let in_phase = episodes_done - self.switches.last().copied().unwrap_or(0);
        let ended = match &phase.until {
            None => in_phase >= phase.episodes,
            Some(rule) => {
                self.recent.push(rule.value(m));
                let excess = self.recent.len().saturating_sub(rule.span());
                self.recent.drain(..excess);
                in_phase >= phase.episodes || rule.met(in_phase, &self.recent)
            }
        };
        if ended {
            self.switches.push(episodes_done);
            self.recent.clear();
        }
        ended
    }
}

/// A curriculum: named phases run one after another.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

/// Adaptive presets: C1 and C5 whose first phase ends when its skill is learnt, at the latest
/// at the middle episode. C1a: when lift success averages at least 85 % over the last 50
/// episodes (the hold). C5a: when the return (both skills rewarded) has stopped improving — the
/// means of the last three 50-episode windows within 50 of each other — and not before episode
/// 250 (the paper's skills take ≈ 250 episodes to saturate; before it the flat start would count).
pub const ADAPTIVE_PRESET_IDS: [&str; 2] = ["C1a", "C5a"];

/// C1a's rule (see [`ADAPTIVE_PRESET_IDS`]).
pub fn hold_learnt() -> Criterion {
    Criterion { metric: "lift_success_pct".into(), window: 50, at_least: Some(85.0), plateau: None, min_episodes: 0 }
}

/// C5a's rule (see [`ADAPTIVE_PRESET_IDS`]).
pub fn return_flat() -> Criterion {
    Criterion {
        metric: "cumulative_reward".into(),
        window: 50,
        at_least: None,
        plateau: Some(Plateau { epsilon: 50.0, windows: 3 }),
        min_episodes: 250,
    }
}

impl Curriculum {
    /// A preset spread over `episodes` episodes: the paper's C1–C5, switching at the halfway point
    /// (the first phase gets the smaller half when `episodes` is odd), or an adaptive C1a / C5a
    /// whose first phase ends on its criterion, at the latest there. A criterion that reads more
    /// episodes than the first half has (trials under 150 or 500 episodes) ends at the half.
    pub fn preset(id: &str, episodes: u32) -> Option<Self> {
        if let Some(id) = ADAPTIVE_PRESET_IDS.iter().find(|a| a.eq_ignore_ascii_case(id)) {
            let mut c = Curriculum::preset(&id[..2], episodes)?;
            let rule = if id.starts_with("C1") { hold_learnt() } else { return_flat() };
            let reads = (rule.span() as u32).max(rule.min_episodes);
            c.id = id.to_string();
            c.phases[0].until = (reads <= c.phases[0].episodes).then_some(rule);
            return Some(c);
        }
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
            phases: vec![Phase::fixed(half, first.0, first.1), Phase::fixed(episodes - half, second.0, second.1)],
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
        let (c_r, c_l) = self.phases.last().map_or((0.0, 0.0), |p| (p.c_r, p.c_l));
        PhaseAt { index, c_r, c_l }
    }

    /// Whether a phase may end on a criterion.
    pub fn is_adaptive(&self) -> bool {
        self.phases.iter().any(|p| p.until.is_some())
    }

    /// The phase ends that every trial of this curriculum shares: those of the fixed phases
    /// before the first adaptive one (all of them for a fixed curriculum). Forks, `start_from`
    /// and the sweep's switch lines use these; an adaptive trial's own are in its rows.
    pub fn fixed_switch_episodes(&self) -> Vec<u32> {
        let fixed = self.phases.iter().position(|p| p.until.is_some()).unwrap_or(self.phases.len());
        let mut out = self.switch_episodes();
        out.truncate(fixed);
        out
    }

    /// Where a trial stands after `episodes_done` episodes while every phase so far is fixed:
    /// the switches passed (the tracker a checkpoint without one stands for).
    pub fn fixed_tracker(&self, episodes_done: u32) -> PhaseTracker {
        let switches = self.switch_episodes().into_iter().take_while(|&s| s <= episodes_done).collect();
        PhaseTracker { switches, recent: Vec::new() }
    }

    /// The switches a trial of this curriculum made, replayed over its rows in episode order
    /// (the worker's own rule on the same values, so the same episodes).
    pub fn switches_in(&self, rows: &[EpisodeMetrics]) -> Vec<u32> {
        let mut tracker = PhaseTracker::default();
        for (k, row) in rows.iter().enumerate() {
            tracker.after_episode(self, k as u32 + 1, row);
        }
        tracker.switches
    }

    /// Episodes done at the end of each phase but the last, at the phases' full lengths (an
    /// adaptive phase's latest end).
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
            if let Some(rule) = &p.until {
                if i + 1 == self.phases.len() {
                    errors.push((format!("phases[{i}].until"), "the last phase takes the episodes that are left; no criterion ends it".to_string()));
                } else {
                    rule.validate(&format!("phases[{i}].until"), p.episodes, &mut errors);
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
        let phase = Phase::fixed(1, 0.5, 0.5);
        for bad in ["", " ", "a\nb", "=1+1", "+x", "-x", "@x", &"x".repeat(33)] {
            let c = Curriculum { id: bad.to_string(), phases: vec![phase.clone()] };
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

    fn row(value: f64) -> EpisodeMetrics {
        EpisodeMetrics { lift_success_pct: value, cumulative_reward: value, ..EpisodeMetrics::default() }
    }

    fn adaptive(rule: Criterion, longest: u32) -> Curriculum {
        Curriculum { id: "a".into(), phases: vec![Phase { until: Some(rule), ..Phase::fixed(longest, 0.0, C_L) }, Phase::fixed(10, C_R, C_L)] }
    }

    #[test]
    fn a_threshold_ends_the_phase_at_the_first_window_that_reaches_it() {
        let c = adaptive(hold_learnt(), 500);
        // 60 episodes at 80 %, then 95 %: the last 50 average ≥ 85 % from the 17th at 95 % on
        // (33 × 80 + 17 × 95 = 4,255 ≥ 4,250; 16 give 4,240).
        let rows: Vec<_> = (0..200).map(|k| row(if k < 60 { 80.0 } else { 95.0 })).collect();
        assert_eq!(c.switches_in(&rows), [77]);
        // Never reached: at the phase's longest; the last phase never switches.
        assert_eq!(c.switches_in(&vec![row(84.9); 700]), [500]);
    }

    #[test]
    fn a_plateau_needs_its_windows_and_its_minimum() {
        let c = adaptive(return_flat(), 1000);
        // Flat from the start: not before episode 250.
        assert_eq!(c.switches_in(&vec![row(-1100.0); 400]), [250]);
        // Rising by 2 per episode (100 per window) until 400, then flat: three flat windows
        // (episodes 401–550) end it.
        let rows: Vec<_> = (0..800).map(|k| row(if k < 400 { 2.0 * k as f64 } else { 800.0 })).collect();
        let at = c.switches_in(&rows)[0];
        assert!((500..=550).contains(&at), "{at}");
        let mut t = PhaseTracker::default();
        for (k, r) in rows.iter().enumerate().take(at as usize) {
            t.after_episode(&c, k as u32 + 1, r);
            assert!(t.recent.len() <= 150, "keeps only the windows it reads");
        }
        assert_eq!(t.switches, [at]);
    }

    #[test]
    fn adaptive_presets_end_their_first_phase_by_the_middle_and_share_no_boundary() {
        let c1a = Curriculum::preset("c1a", 2000).unwrap();
        assert_eq!((c1a.id.as_str(), c1a.label()), ("C1a", "[L | L+R]".to_string()));
        assert_eq!(c1a.phases[0].until, Some(hold_learnt()));
        assert_eq!(c1a.switch_episodes(), [1000]);
        assert!(c1a.fixed_switch_episodes().is_empty() && c1a.is_adaptive() && c1a.validate().is_empty());
        let c5a = Curriculum::preset("C5A", 2000).unwrap();
        assert_eq!((c5a.id.as_str(), c5a.phases[0].until.clone()), ("C5a", Some(return_flat())));
        // Too short for C5a's rule: the fixed C5 under another name.
        assert_eq!(Curriculum::preset("C5a", 400).unwrap().phases[0].until, None);
        assert_eq!(Curriculum::preset("C1", 2000).unwrap().fixed_switch_episodes(), [1000]);
    }

    #[test]
    fn criteria_name_each_bad_field() {
        let fields = |rule: Criterion, longest: u32| adaptive(rule, longest).validate().into_iter().map(|e| e.0).collect::<Vec<_>>();
        let ok = hold_learnt();
        assert!(fields(ok.clone(), 100).is_empty());
        assert_eq!(fields(Criterion { metric: "lift".into(), ..ok.clone() }, 100), ["phases[0].until.metric"]);
        assert_eq!(fields(Criterion { window: 0, ..ok.clone() }, 100), ["phases[0].until.window"]);
        assert_eq!(fields(Criterion { at_least: None, ..ok.clone() }, 100), ["phases[0].until"]);
        assert_eq!(fields(Criterion { plateau: Some(Plateau { epsilon: 1.0, windows: 2 }), ..ok.clone() }, 100), ["phases[0].until"]);
        assert_eq!(fields(Criterion { at_least: Some(f64::INFINITY), ..ok.clone() }, 100), ["phases[0].until.at_least"]);
        assert_eq!(fields(ok.clone(), 40), ["phases[0].until"], "a 50-episode window in a 40-episode phase");
        let bad_plateau = Criterion { at_least: None, plateau: Some(Plateau { epsilon: 0.0, windows: 1 }), ..ok.clone() };
        assert_eq!(fields(bad_plateau, 1000), ["phases[0].until.plateau.epsilon", "phases[0].until.plateau.windows"]);
        let last = Curriculum { id: "b".into(), phases: vec![Phase { until: Some(ok), ..Phase::fixed(100, 0.0, C_L) }] };
        assert_eq!(last.validate().into_iter().map(|e| e.0).collect::<Vec<_>>(), ["phases[0].until"]);
    }
}
