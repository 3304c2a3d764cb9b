//! Registered hypotheses: what a sweep sets out to show, stated before its first trial
//! (`hypotheses` in a [`crate::sweep::SweepRequest`]), and the sequential design that decides
//! them ([`Design`]: α, the family-wise correction, the looks and the α-spending function).
//!
//! A hypothesis names a per-trial value (the mean of an episode-row column over a window of
//! episodes, or the episodes a trial took to reach the lift band after its switch), the cells
//! it compares ([`Cells`]: a selector over the sweep's factors), the test and what is expected.
//! This module only states and checks them; `inference` computes them and the coordinator
//! runs the looks.
//!
//! **Architecture Invariant:** a registered hypothesis never changes: the coordinator stores
//! the definition with the SHA-256 of its hypotheses and design ([`Registration`]), and no
//! route rewrites either.

use serde::{Deserialize, Serialize};

use crate::{Curriculum, EpisodeMetrics, LrSchedule, ObjectSpec, TactileMode, TrialSpec};

/// Most hypotheses one sweep may register.
pub const MAX_HYPOTHESES: usize = 64;
/// Most looks of a sequential design.
pub const MAX_LOOKS: usize = 10;
/// Episodes a window covers by default: the last 100 of the trial.
pub const DEFAULT_WINDOW_EPISODES: u32 = 100;
/// The per-trial value that is not a column: episodes after the trial's first phase switch
/// until its 50-episode mean lift is first within the band ([`EPISODES_TO_BAND_MEAN_EPISODES`]).
pub const EPISODES_TO_BAND: &str = "episodes_to_band";
/// Episodes the running mean of [`EPISODES_TO_BAND`] covers (the new phase's episodes only).
pub const EPISODES_TO_BAND_MEAN_EPISODES: u32 = 50;

/// A factor of a sweep, as hypotheses name them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Factor {
    Curriculum,
    Tactile,
    Object,
    LrSchedule,
    Variant,
}

/// A selection of cells: the levels named are fixed, the others free. Empty selects all.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cells {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tactile: Option<TactileMode>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_schedule: Option<LrSchedule>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
}

impl Cells {
    /// The one cell `t` belongs to, every factor fixed.
    pub fn of(t: &TrialSpec) -> Cells {
        Cells {
            curriculum: Some(t.curriculum.id.clone()),
            tactile: Some(t.tactile),
            object: Some(t.object.id.clone()),
            lr_schedule: Some(t.lr_schedule),
            variant: Some(t.variant.clone()),
        }
    }

    pub fn matches(&self, t: &TrialSpec) -> bool {
        self.curriculum.as_ref().is_none_or(|c| *c == t.curriculum.id)
            && self.tactile.is_none_or(|m| m == t.tactile)
            && self.object.as_ref().is_none_or(|o| *o == t.object.id)
            && self.lr_schedule.is_none_or(|s| s == t.lr_schedule)
            && self.variant.as_ref().is_none_or(|v| *v == t.variant)
    }

    /// `self` with `factor` fixed at `level` (a level as [`Levels::names`] spells it).
    pub fn with(&self, factor: Factor, level: &str) -> Cells {
        let mut c = self.clone();
        match factor {
            Factor::Curriculum => c.curriculum = Some(level.to_string()),
            Factor::Tactile => c.tactile = serde_json::from_value(serde_json::Value::String(level.to_string())).ok(),
            Factor::Object => c.object = Some(level.to_string()),
            Factor::LrSchedule => c.lr_schedule = serde_json::from_value(serde_json::Value::String(level.to_string())).ok(),
            Factor::Variant => c.variant = Some(level.to_string()),
        }
        c
    }

    /// A short label: the fixed levels joined by " · " ("C3 · none").
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if let Some(v) = self.variant.as_ref().filter(|v| !v.is_empty()) {
            parts.push(v.clone());
        }
        parts.extend(self.curriculum.clone());
        parts.extend(self.tactile.map(|m| m.as_str().to_string()));
        parts.extend(self.object.clone());
        parts.extend(self.lr_schedule.map(|s| s.as_str().to_string()));
        if parts.is_empty() {
            "all cells".to_string()
        } else {
            parts.join(" · ")
        }
    }
}

/// The statistical test a hypothesis is decided by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Test {
    /// One-way ANOVA over the levels of `across` (within `within`), pairs by paired t with Holm.
    Anova,
    /// Two-way ANOVA over `factors` with interaction; the effect is partial η² of the first
    /// factor minus that of the second, with a bootstrap interval.
    TwoWayAnova,
    /// Paired two one-sided tests: is |mean(A − B)| within `margin`?
    Tost,
    /// Paired t-test of A − B.
    PairedT,
    /// Paired Wilcoxon signed-rank test of A − B.
    Wilcoxon,
    /// Paired t-test of the change of the gap A − B from `baseline_episodes` to `episodes`.
    GapChange,
}

impl Test {
    /// Whether the test compares two cells (`compare`) paired by seed.
    pub fn is_paired(self) -> bool {
        matches!(self, Test::Tost | Test::PairedT | Test::Wilcoxon | Test::GapChange)
    }
}

/// What a hypothesis expects of its effect (A − B for paired tests; for `two-way-anova`, the
/// first factor's partial η² minus the second's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expect {
    Greater,
    Less,
    Differ,
    Equivalent,
}

/// How two cells' trials are paired: by seed (the only way: a seed is the same start in every cell).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairedBy {
    Seed,
}

/// One registered hypothesis, as posted and, with its defaults filled in, as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hypothesis {
    /// Short, unique within the sweep: "d-none-C3".
    pub id: String,
    /// The sentence being tested.
    pub says: String,
    pub test: Test,
    /// An episode-row column (`lift_success_pct`, `rotations`, …) or `episodes_to_band`.
    pub metric: String,
    /// First and last episode (1-based, inclusive) of the window whose mean is a trial's
    /// value; default the last 100. Not used by `episodes_to_band`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<[u32; 2]>,
    /// `gap-change` only: the window the gap is compared against.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline_episodes: Option<[u32; 2]>,
    /// Per-episode values below this are raised to it before the mean (rotations: 0, so a ball
    /// turned backwards counts as not turned, as the figures show it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clip_below: Option<f64>,
    /// Paired tests: the cells A and B (one cell each), effect A − B.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<[Cells; 2]>,
    /// `anova`: the factor whose levels are the groups.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub across: Option<Factor>,
    /// `two-way-anova`: the two factors, effect partial η² of the first minus the second's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factors: Option<[Factor; 2]>,
    /// ANOVAs: the cells the groups are drawn from (the other factors fixed here).
    #[serde(default, skip_serializing_if = "is_all")]
    pub within: Cells,
    /// Paired tests: "seed" (the default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paired_by: Option<PairedBy>,
    pub expect: Expect,
    /// `equivalent` only: the margin, in the metric's units (points of %, turns, episodes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
}

fn is_all(c: &Cells) -> bool {
    *c == Cells::default()
}

/// The α-spending function of a sequential design (Lan–DeMets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Spending {
    /// O'Brien–Fleming type: almost nothing spent early, nearly α at the last look.
    #[serde(rename = "obrien-fleming", alias = "o-brien-fleming")]
    OBrienFleming,
    /// Pocock type: α spent evenly.
    #[serde(rename = "pocock")]
    Pocock,
}

/// Correction across the sweep's hypotheses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Correction {
    /// Holm's step-down over all hypotheses, α recycled as hypotheses are rejected, at every
    /// look (the group-sequential Holm of Maurer & Bretz 2013).
    #[default]
    Holm,
    /// Each hypothesis at α.
    None,
}

/// The sequential part of a request: when to look and how α is spent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequentialRequest {
    /// Seeds per cell at each look, increasing; the first is the sweep's seeds, the last the
    /// most any cell will run (`max_seeds`).
    pub looks: Vec<u32>,
    #[serde(default)]
    pub spending: Option<Spending>,
    /// A hypothesis whose conditional power at the last look (under the trend seen so far)
    /// falls below this is closed as futile; default 0.1, 0 turns futility off.
    #[serde(default)]
    pub futility_below: Option<f64>,
}

/// A resolved design: every hypothesis is tested at each look against boundaries that spend
/// `alpha` by `spending` over the looks' information fractions (seeds at the look / seeds at
/// the last look), with `correction` across hypotheses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Family-wise error rate: a two-sided test is held at α two-sided, a one-sided one
    /// (`greater`, `less`, each side of `equivalent`) at α one-sided.
    pub alpha: f64,
    pub correction: Correction,
    /// Seeds per cell at each look (a single look: the sweep's seeds).
    pub looks: Vec<u32>,
    pub spending: Spending,
    pub futility_below: f64,
}

impl Design {
    pub fn max_seeds(&self) -> u32 {
        self.looks.last().copied().unwrap_or(0)
    }
}

/// The record of a registration, set by the coordinator when the sweep is created.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Registration {
    /// SHA-256 (hex) of the canonical JSON of `{"hypotheses": …, "design": …}` as stored.
    pub sha256: String,
    /// Unix seconds.
    pub registered_at: f64,
}

/// The canonical text a registration's SHA-256 is taken over.
pub fn registration_text(hypotheses: &[Hypothesis], design: &Design) -> String {
    serde_json::json!({"hypotheses": hypotheses, "design": design}).to_string()
}

/// The factors' levels of a sweep, as hypotheses name them.
#[derive(Debug, Clone, Default)]
pub struct Levels {
    pub curricula: Vec<String>,
    pub tactile: Vec<TactileMode>,
    pub objects: Vec<String>,
    pub lr_schedules: Vec<LrSchedule>,
    pub variants: Vec<String>,
}

impl Levels {
    pub fn new(curricula: &[Curriculum], tactile: &[TactileMode], objects: &[ObjectSpec], lr_schedules: &[LrSchedule], variants: &[String]) -> Self {
        Levels {
            curricula: curricula.iter().map(|c| c.id.clone()).collect(),
            tactile: tactile.to_vec(),
            objects: objects.iter().map(|o| o.id.clone()).collect(),
            lr_schedules: lr_schedules.to_vec(),
            variants: variants.to_vec(),
        }
    }

    /// A factor's levels, spelt as in requests.
    pub fn names(&self, f: Factor) -> Vec<String> {
        match f {
            Factor::Curriculum => self.curricula.clone(),
            Factor::Tactile => self.tactile.iter().map(|m| m.as_str().to_string()).collect(),
            Factor::Object => self.objects.clone(),
            Factor::LrSchedule => self.lr_schedules.iter().map(|s| s.as_str().to_string()).collect(),
            Factor::Variant => self.variants.clone(),
        }
    }

    /// How many of the sweep's cells `c` selects.
    pub fn count(&self, c: &Cells) -> usize {
        let n = |fixed: bool, all: usize| if fixed { 1 } else { all };
        n(c.curriculum.is_some(), self.curricula.len())
            * n(c.tactile.is_some(), self.tactile.len())
            * n(c.object.is_some(), self.objects.len())
            * n(c.lr_schedule.is_some(), self.lr_schedules.len())
            * n(c.variant.is_some(), self.variants.len())
    }

    /// Problems with `c`: a level the sweep does not have.
    fn check(&self, c: &Cells, at: &str, err: &mut impl FnMut(&str, String)) {
        let mut bad = |field: &str, level: String, f: Factor| {
            let names = self.names(f);
            if !names.contains(&level) {
                err(&format!("{at}.{field}"), format!("{level:?} is not one of the sweep's levels {names:?}"));
            }
        };
        if let Some(v) = &c.curriculum {
            bad("curriculum", v.clone(), Factor::Curriculum);
        }
        if let Some(v) = c.tactile {
            bad("tactile", v.as_str().to_string(), Factor::Tactile);
        }
        if let Some(v) = &c.object {
            bad("object", v.clone(), Factor::Object);
        }
        if let Some(v) = c.lr_schedule {
            bad("lr_schedule", v.as_str().to_string(), Factor::LrSchedule);
        }
        if let Some(v) = &c.variant {
            bad("variant", v.clone(), Factor::Variant);
        }
    }

    /// `c` must select exactly one cell.
    fn check_one(&self, c: &Cells, at: &str, err: &mut impl FnMut(&str, String)) {
        self.check(c, at, err);
        let n = self.count(c);
        if n != 1 {
            err(at, format!("must select exactly one cell (fix every factor with more than one level); it selects {n}"));
        }
    }

    fn fixes(c: &Cells, f: Factor) -> bool {
        match f {
            Factor::Curriculum => c.curriculum.is_some(),
            Factor::Tactile => c.tactile.is_some(),
            Factor::Object => c.object.is_some(),
            Factor::LrSchedule => c.lr_schedule.is_some(),
            Factor::Variant => c.variant.is_some(),
        }
    }
}

/// A window of episodes, 1-based and inclusive.
pub fn window_or_default(given: Option<[u32; 2]>, episodes: u32) -> [u32; 2] {
    given.unwrap_or([episodes.saturating_sub(DEFAULT_WINDOW_EPISODES - 1).max(1), episodes])
}

/// Checks `given` hypotheses against the sweep's levels and fills their defaults; every
/// problem is reported through `err`, named by its path (`hypotheses[3].compare[1].curriculum`).
pub fn resolve_hypotheses(
    given: &[Hypothesis],
    levels: &Levels,
    curricula: &[Curriculum],
    episodes: u32,
    err: &mut impl FnMut(&str, String),
) -> Vec<Hypothesis> {
    if given.len() > MAX_HYPOTHESES {
        err("hypotheses", format!("at most {MAX_HYPOTHESES} hypotheses, got {}", given.len()));
    }
    let mut out = Vec::with_capacity(given.len());
    for (i, h) in given.iter().enumerate() {
        let at = format!("hypotheses[{i}]");
        let mut e = |field: &str, message: String| err(&format!("{at}.{field}"), message);
        let mut h = h.clone();
        if !crate::names::is_printable_id(&h.id) || h.id.chars().count() > 40 {
            e("id", "must be 1 to 40 printable characters, not starting with = + - @".to_string());
        } else if given[..i].iter().any(|o| o.id == h.id) {
            e("id", format!("{:?} is used by an earlier hypothesis", h.id));
        }
        if h.says.trim().is_empty() || h.says.chars().count() > 500 || !crate::names::is_printable_text(&h.says) {
            e(
                "says",
                "must be a sentence of 1 to 500 characters without control, line-separator, bidirectional or zero-width characters".to_string(),
            );
        }
        let columns = &EpisodeMetrics::COLUMNS[1..];
        let to_band = h.metric == EPISODES_TO_BAND;
        if !to_band && !columns.contains(&h.metric.as_str()) {
            e("metric", format!("{:?} is not an episode column ({}) or {EPISODES_TO_BAND:?}", h.metric, columns.join(", ")));
        }
        let mut window = |field: &str, w: [u32; 2]| {
            if w[0] < 1 || w[0] > w[1] || w[1] > episodes {
                e(field, format!("must be [first, last] with 1 ≤ first ≤ last ≤ {episodes} (the trials' episodes), got {w:?}"));
            }
        };
        if to_band {
            if h.episodes.is_some() {
                window("episodes", [0, 0]);
            }
        } else {
            let w = window_or_default(h.episodes, episodes);
            window("episodes", w);
            h.episodes = Some(w);
        }
        match (h.test, h.baseline_episodes) {
            (Test::GapChange, None) => e("baseline_episodes", "is required by gap-change: the window the gap is compared against".to_string()),
            (Test::GapChange, Some(w)) => window("baseline_episodes", w),
            (_, Some(_)) => e("baseline_episodes", "is used by gap-change only".to_string()),
            (_, None) => {}
        }
        if to_band && !matches!(h.test, Test::PairedT | Test::Wilcoxon | Test::Tost) {
            e("metric", format!("{EPISODES_TO_BAND} is a per-trial count: test it with paired-t, wilcoxon or tost"));
        }
        if h.clip_below.is_some_and(|c| !c.is_finite()) {
            e("clip_below", "must be a finite number".to_string());
        }
        resolve_test(&mut h, levels, &mut e);
        if to_band {
            for (j, c) in h.compare.iter().flatten().enumerate() {
                let has_switch =
                    curricula.iter().filter(|k| c.curriculum.as_ref().is_none_or(|id| *id == k.id)).all(|k| !k.fixed_switch_episodes().is_empty());
                if !has_switch {
                    e(
                        &format!("compare[{j}].curriculum"),
                        format!("{EPISODES_TO_BAND} counts from a phase switch; this cell's curriculum has no fixed switch"),
                    );
                }
            }
        }
        out.push(h);
    }
    out
}

/// The checks that depend on the test: which cell fields it takes, what it may expect.
fn resolve_test(h: &mut Hypothesis, levels: &Levels, e: &mut impl FnMut(&str, String)) {
    let forbid = |e: &mut dyn FnMut(&str, String), field: &str, present: bool, test: Test| {
        if present {
            e(field, format!("is not used by {}", serde_json::to_value(test).unwrap_or_default().as_str().unwrap_or("this test")));
        }
    };
    let test = h.test;
    if test.is_paired() {
        forbid(e, "across", h.across.is_some(), test);
        forbid(e, "factors", h.factors.is_some(), test);
        forbid(e, "within", h.within != Cells::default(), test);
        h.paired_by.get_or_insert(PairedBy::Seed);
        match &h.compare {
            None => e("compare", "is required: the two cells [A, B] whose paired difference A − B is tested".to_string()),
            Some([a, b]) => {
                levels.check_one(a, "compare[0]", e);
                levels.check_one(b, "compare[1]", e);
                if a == b {
                    e("compare", "names the same cell twice".to_string());
                }
            }
        }
    } else {
        forbid(e, "compare", h.compare.is_some(), test);
        forbid(e, "paired_by", h.paired_by.is_some(), test);
        levels.check(&h.within, "within", e);
    }
    let groups_of = |f: Factor| levels.names(f).len();
    match test {
        Test::Anova => {
            forbid(e, "factors", h.factors.is_some(), test);
            match h.across {
                None => e("across", "is required: the factor whose levels are compared".to_string()),
                Some(f) if Levels::fixes(&h.within, f) => e("within", format!("fixes {f:?}, the factor compared across")),
                Some(f) if groups_of(f) < 2 => e("across", format!("the sweep has {} level(s) of {f:?}; an ANOVA needs 2 or more", groups_of(f))),
                Some(f) => {
                    let one = levels.count(&h.within.with(f, &levels.names(f)[0]));
                    if one != 1 {
                        e("within", format!("must fix every factor but {f:?} that has more than one level; each group would hold {one} cells"));
                    }
                }
            }
            if h.expect != Expect::Differ {
                e("expect", "anova tests whether the groups differ: expect \"differ\"".to_string());
            }
        }
        Test::TwoWayAnova => {
            forbid(e, "across", h.across.is_some(), test);
            match h.factors {
                None => e("factors", "is required: the two factors [A, B] whose partial η² are compared".to_string()),
                Some([a, b]) if a == b => e("factors", "must name two different factors".to_string()),
                Some([a, b]) => {
                    for (j, f) in [a, b].into_iter().enumerate() {
                        if Levels::fixes(&h.within, f) {
                            e("within", format!("fixes {f:?}, a factor of the ANOVA"));
                        } else if groups_of(f) < 2 {
                            e(&format!("factors[{j}]"), format!("the sweep has {} level(s) of {f:?}; 2 or more are needed", groups_of(f)));
                        }
                    }
                    let names = |f| levels.names(f);
                    if let (Some(la), Some(lb)) = (names(a).first().cloned(), names(b).first().cloned()) {
                        let one = levels.count(&h.within.with(a, &la).with(b, &lb));
                        if one != 1 {
                            e("within", format!("must fix every other factor with more than one level; each cell would hold {one} cells"));
                        }
                    }
                }
            }
            if h.expect == Expect::Equivalent {
                e("expect", "two-way-anova compares partial η²: expect greater, less or differ".to_string());
            }
        }
        Test::Tost => {
            if h.expect != Expect::Equivalent {
                e("expect", "tost tests equivalence: expect \"equivalent\"".to_string());
            }
            match h.margin {
                None => e("margin", "is required by tost: the largest difference counted as equivalent, in the metric's units".to_string()),
                Some(m) if !(m.is_finite() && m > 0.0) => e("margin", format!("must be a positive number, got {m}")),
                Some(_) => {}
            }
        }
        Test::PairedT | Test::Wilcoxon | Test::GapChange => {
            if h.expect == Expect::Equivalent {
                e("expect", "equivalence is tested by tost; expect greater, less or differ".to_string());
            }
        }
    }
    if test != Test::Tost && h.margin.is_some() {
        e("margin", "is used by tost only".to_string());
    }
}

/// Checks a request's design for `seeds` first-look seeds; None when there are no hypotheses.
pub fn resolve_design(
    hypotheses: usize,
    alpha: Option<f64>,
    correction: Option<Correction>,
    sequential: Option<&SequentialRequest>,
    seeds: usize,
    err: &mut impl FnMut(&str, String),
) -> Option<Design> {
    if hypotheses == 0 {
        for (field, given) in [("alpha", alpha.is_some()), ("correction", correction.is_some()), ("sequential", sequential.is_some())] {
            if given {
                err(field, "is part of a hypothesis design; the sweep registers no hypotheses".to_string());
            }
        }
        return None;
    }
    let alpha = alpha.unwrap_or(0.05);
    if !(alpha > 0.0 && alpha < 0.5) {
        err("alpha", format!("must be in (0, 0.5), got {alpha}"));
    }
    let (looks, spending, futility_below) = match sequential {
        None => (vec![seeds as u32], Spending::OBrienFleming, 0.0),
        Some(s) => {
            if s.looks.is_empty() || s.looks.len() > MAX_LOOKS {
                err("sequential.looks", format!("must list 1 to {MAX_LOOKS} looks, got {}", s.looks.len()));
            }
            if s.looks.first().is_some_and(|&n| n < 2) || s.looks.windows(2).any(|w| w[0] >= w[1]) {
                err("sequential.looks", format!("must be increasing seeds per cell, the first 2 or more, got {:?}", s.looks));
            }
            if s.looks.last().is_some_and(|&n| n as u64 > crate::sweep::MAX_TRIALS) {
                err("sequential.looks", format!("the last look may have at most {} seeds", crate::sweep::MAX_TRIALS));
            }
            if s.looks.first().is_some_and(|&n| n as usize != seeds) {
                err("seeds", format!("the first look is at {} seeds per cell: the sweep must start with that many, got {seeds}", s.looks[0]));
            }
            let futility = s.futility_below.unwrap_or(0.1);
            if !(0.0..1.0).contains(&futility) {
                err("sequential.futility_below", format!("must be in [0, 1), got {futility}"));
            }
            (s.looks.clone(), s.spending.unwrap_or(Spending::OBrienFleming), futility)
        }
    };
    Some(Design { alpha, correction: correction.unwrap_or_default(), looks, spending, futility_below })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{FieldError, SweepRequest};

    fn request(hypotheses: &str) -> SweepRequest {
        serde_json::from_str(&format!(
            r#"{{"name": "h", "curricula": ["C1", "C2", "C3"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 4, "episodes": 200, "steps_per_episode": 50,
                "lr_schedule": "constant", "hypotheses": {hypotheses}}}"#
        ))
        .unwrap()
    }

    fn fields(r: Result<crate::sweep::SweepDef, Vec<FieldError>>) -> Vec<String> {
        r.err().unwrap_or_default().into_iter().map(|e| e.field).collect()
    }

    #[test]
    fn a_paired_hypothesis_gets_the_last_hundred_episodes_and_seed_pairing_by_default() {
        let def = request(
            r#"[{"id": "d", "says": "C3 turns more than C2", "test": "paired-t", "metric": "rotations", "clip_below": 0,
              "compare": [{"curriculum": "C3", "tactile": "none"}, {"curriculum": "C2", "tactile": "none"}], "expect": "greater"}]"#,
        )
        .resolve()
        .unwrap();
        let h = &def.hypotheses[0];
        assert_eq!(h.episodes, Some([101, 200]));
        assert_eq!(h.paired_by, Some(PairedBy::Seed));
        let design = def.design.unwrap();
        assert_eq!((design.looks.clone(), design.correction, design.alpha), (vec![4], Correction::Holm, 0.05));
    }

    #[test]
    fn every_bad_hypothesis_field_is_named() {
        let r = request(
            r#"[{"id": "x", "says": "", "test": "paired-t", "metric": "height", "compare": [{"curriculum": "C9", "tactile": "none"}, {"curriculum": "C2"}], "expect": "equivalent", "margin": 3},
                {"id": "x", "says": "s", "test": "anova", "metric": "rotations", "expect": "greater", "episodes": [150, 300]},
                {"id": "t", "says": "s", "test": "tost", "metric": "rotations", "compare": [{"curriculum": "C1", "tactile": "3d"}, {"curriculum": "C1", "tactile": "3d"}], "expect": "equivalent"},
                {"id": "g", "says": "s", "test": "gap-change", "metric": "rotations", "compare": [{"curriculum": "C1", "tactile": "3d"}, {"curriculum": "C1", "tactile": "none"}], "expect": "less"},
                {"id": "w", "says": "s", "test": "two-way-anova", "metric": "rotations", "factors": ["curriculum", "curriculum"], "expect": "greater"}]"#,
        )
        .resolve();
        let f = fields(r);
        for want in [
            "hypotheses[0].says",
            "hypotheses[0].metric",
            "hypotheses[0].compare[0].curriculum",
            "hypotheses[0].compare[1]",
            "hypotheses[0].expect",
            "hypotheses[0].margin",
            "hypotheses[1].id",
            "hypotheses[1].across",
            "hypotheses[1].expect",
            "hypotheses[1].episodes",
            "hypotheses[2].compare",
            "hypotheses[2].margin",
            "hypotheses[3].baseline_episodes",
            "hypotheses[4].factors",
        ] {
            assert!(f.contains(&want.to_string()), "{want} missing from {f:?}");
        }
    }

    #[test]
    fn an_anova_must_fix_the_other_factors_and_a_design_needs_hypotheses() {
        let anova = |within: &str| {
            request(&format!(
                r#"[{{"id": "a", "says": "s", "test": "anova", "metric": "rotations", "across": "curriculum", "within": {within}, "expect": "differ"}}]"#
            ))
        };
        assert!(anova(r#"{"tactile": "none"}"#).resolve().is_ok());
        assert_eq!(fields(anova("{}").resolve()), vec!["hypotheses[0].within"]);
        assert_eq!(fields(anova(r#"{"curriculum": "C1", "tactile": "none"}"#).resolve()), vec!["hypotheses[0].within"]);
        let no_hypotheses = SweepRequest { alpha: Some(0.05), ..request("[]") };
        assert_eq!(fields(no_hypotheses.resolve()), vec!["alpha"]);
    }

    #[test]
    fn a_sequential_design_starts_at_its_first_look_and_looks_increase() {
        let seq = |looks: &str, seeds: u64| SweepRequest {
            sequential: Some(serde_json::from_str(&format!(r#"{{"looks": {looks}}}"#)).unwrap()),
            seeds: Some(crate::sweep::Seeds::Count(seeds)),
            ..request(
                r#"[{"id": "d", "says": "s", "test": "paired-t", "metric": "rotations", "compare": [{"curriculum": "C3", "tactile": "none"}, {"curriculum": "C2", "tactile": "none"}], "expect": "greater"}]"#,
            )
        };
        let def = seq("[4, 8, 12]", 4).resolve().unwrap();
        let d = def.design.unwrap();
        assert_eq!((d.looks, d.spending, d.futility_below), (vec![4, 8, 12], Spending::OBrienFleming, 0.1));
        assert_eq!(fields(seq("[4, 8, 12]", 5).resolve()), vec!["seeds"]);
        assert_eq!(fields(seq("[4, 4]", 4).resolve()), vec!["sequential.looks"]);
    }

    #[test]
    fn the_registration_text_changes_with_any_hypothesis_field() {
        let def = request(r#"[{"id": "d", "says": "s", "test": "paired-t", "metric": "rotations", "compare": [{"curriculum": "C3", "tactile": "none"}, {"curriculum": "C2", "tactile": "none"}], "expect": "greater"}]"#)
            .resolve()
            .unwrap();
        let design = def.design.clone().unwrap();
        let mut other = def.hypotheses.clone();
        other[0].expect = Expect::Less;
        assert_ne!(registration_text(&def.hypotheses, &design), registration_text(&other, &design));
        assert_eq!(registration_text(&def.hypotheses, &design), registration_text(&def.hypotheses.clone(), &design));
    }
}
