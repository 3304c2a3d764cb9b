//! A sweep's registered hypotheses decided look by look: [`evaluate`] takes every finished
//! trial's values ([`trial_value`]) and the sweep's [`Design`], and returns each hypothesis's
//! verdict, the look that decided it and the boundary it was held against, and which cells the
//! next look still needs ([`Claims::next`]). It is a pure function of the rows: the coordinator
//! calls it whenever asked, and the type-I-error simulation calls the same code.
//!
//! How a look decides (docs/statistics.md says the same for users):
//! - Look k uses, for each hypothesis, the first `looks[k]` seeds (in the sweep's seed order)
//!   that are complete in every cell it needs. A look is reached when every hypothesis still
//!   open has that many.
//! - Each test gives a z: Φ⁻¹(1 − p) of its one-sided p in the expected direction (for `differ`,
//!   of half the two-sided p; for `two-way-anova`, the estimate over its bootstrap standard
//!   error). It is held against the Lan–DeMets boundary at information n_k / n_max, computed
//!   for the hypothesis's share of α: two-sided α_h for `differ`, two-sided 2α_h (one side of
//!   it, so one-sided α_h) for a directional or equivalence test.
//! - Holm across hypotheses, as the graphical procedure of Maurer and Bretz (2013): each open
//!   hypothesis gets α / (m − r), r the hypotheses already shown (`holds`, `equivalent`); when one
//!   is shown, the others are re-tested at the same look with their larger share, until none
//!   changes. `opposite`, `not_equivalent` and `futile` close a hypothesis without passing its α on.
//! - Futility is non-binding: an open hypothesis whose conditional power at the last look (under
//!   the current trend) is below `futility_below` is closed as `futile`, as is every hypothesis
//!   still open after the last look.

use std::collections::HashMap;

use experiment::hypothesis::{
    Cells, Correction, Design, Expect, Factor, Hypothesis, Levels, Spending, Test, EPISODES_TO_BAND, EPISODES_TO_BAND_MEAN_EPISODES,
};
use experiment::{EpisodeMetrics, TrialSpec, LIFT_BAND_HALF_WIDTH_MM};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::aggregates::{percentile_interval, resample_into};
use crate::htest::{
    mean_interval, one_way, paired_t, seeds_for_80pct_power, seeds_for_80pct_power_anova, tost_paired, wilcoxon_signed_rank, Alternative,
};
use crate::sequential::{boundaries, conditional_power, nominal_p, z_of_p};

/// Resamples of every bootstrap interval the claims report.
pub const BOOTSTRAP_RESAMPLES: usize = 2_000;
/// Seed of the bootstrap's generator (ChaCha8), so the same rows give the same intervals.
pub const BOOTSTRAP_SEED: u64 = 1;
/// z of the two-sided 95 % normal interval, to read a bootstrap standard error off its interval.
const Z_975: f64 = 1.959_963_984_540_054;

/// One finished trial as the claims see it: its cell (every factor fixed, [`Cells::of`]), its
/// seed, and its value for each hypothesis in order (None when it has none: a window it did
/// not reach, a column its build did not measure).
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    pub cell: Cells,
    pub seed: u64,
    pub values: Vec<Option<f64>>,
}

/// A trial's value for `h` from its episode rows (any order): the mean of `h.metric` over the
/// window (each value first raised to `clip_below`), for `gap-change` that mean minus the
/// baseline window's, for `episodes_to_band` the episodes after the first switch until the
/// 50-episode mean lift is first within the band (the new phase's length + 1 when it never is).
/// None when a window's rows are not all there or a value is not a number.
pub fn trial_value(h: &Hypothesis, spec: &TrialSpec, rows: &[EpisodeMetrics]) -> Option<f64> {
    if h.metric == EPISODES_TO_BAND {
        return episodes_to_band(spec, rows).map(f64::from);
    }
    let column = EpisodeMetrics::COLUMNS.iter().position(|c| *c == h.metric)?;
    let window = |[first, last]: [u32; 2]| -> Option<f64> {
        let values: Vec<f64> = rows.iter().filter(|r| (first..=last).contains(&r.episode)).map(|r| r.values()[column]).collect();
        if values.len() != (last - first + 1) as usize || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let clip = h.clip_below.unwrap_or(f64::NEG_INFINITY);
        Some(values.iter().map(|v| v.max(clip)).sum::<f64>() / values.len() as f64)
    };
    let value = window(h.episodes?)?;
    match (h.test, h.baseline_episodes) {
        (Test::GapChange, Some(baseline)) => Some(value - window(baseline)?),
        _ => Some(value),
    }
}

/// Episodes after the trial's first fixed switch until the mean lift of the new phase's last 50
/// episodes is first within ±4 mm of the desired lift; the phase's length + 1 when it never is.
/// None when the curriculum has no fixed switch or rows are missing.
pub fn episodes_to_band(spec: &TrialSpec, rows: &[EpisodeMetrics]) -> Option<u32> {
    let switch = *spec.curriculum.fixed_switch_episodes().first()?;
    let mut after: Vec<(u32, f64)> = rows.iter().filter(|r| r.episode > switch).map(|r| (r.episode, r.mean_lift_mm)).collect();
    after.sort_by_key(|(e, _)| *e);
    if after.len() != (spec.episodes - switch) as usize {
        return None;
    }
    let desired = spec.object.desired_lift_mm();
    let span = EPISODES_TO_BAND_MEAN_EPISODES as usize;
    let lifts: Vec<f64> = after.iter().map(|(_, l)| *l).collect();
    let reached = (span..=lifts.len()).find(|&e| (lifts[e - span..e].iter().sum::<f64>() / span as f64 - desired).abs() <= LIFT_BAND_HALF_WIDTH_MM);
    Some(reached.unwrap_or(lifts.len() + 1) as u32)
}

/// Every hypothesis's value for one trial, in order.
pub fn trial_values(hypotheses: &[Hypothesis], spec: &TrialSpec, rows: &[EpisodeMetrics]) -> Vec<Option<f64>> {
    hypotheses.iter().map(|h| trial_value(h, spec, rows)).collect()
}

/// What a look said of a hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Shown in the expected direction at a look's boundary.
    Holds,
    /// Significant the other way, at the same boundary.
    Opposite,
    /// Shown equivalent within the margin.
    Equivalent,
    /// Shown to differ by more than the margin.
    NotEquivalent,
    /// Cannot be decided within the design's last look: conditional power below the threshold,
    /// or the last look passed without a decision.
    Futile,
    /// Still open: the next look will test it again.
    Undecided,
}

/// One pair of an ANOVA's groups: paired t-test, Holm over the pairs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairTest {
    pub a: String,
    pub b: String,
    /// Mean of A − B over seeds.
    pub mean_difference: f64,
    pub p: f64,
    pub p_holm: f64,
}

/// A two-way ANOVA's partial η² and p per factor (and their interaction).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TwoWayDetail {
    pub partial_eta_sq: [f64; 3],
    pub p: [f64; 3],
}

/// The statistics of one hypothesis on one set of seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Statistics {
    /// Seeds per cell.
    pub n: usize,
    /// Mean of A − B (paired t, TOST, gap change), median of A − B (Wilcoxon), η² (ANOVA), partial
    /// η² of the first factor minus the second's (two-way ANOVA); in the metric's units where it has them.
    pub effect: f64,
    /// Its interval: 95 % t (paired t, gap change), 90 % t (TOST, the equivalence test's dual), 95 %
    /// percentile bootstrap (Wilcoxon's median, ANOVA's η², two-way's difference).
    pub interval: Option<[f64; 2]>,
    pub interval_level: f64,
    /// The test's own p: one-sided in the expected direction, two-sided for `differ`, TOST's larger
    /// one-sided p for `equivalent`.
    pub p: f64,
    /// The sequential statistic, positive towards what is expected ([`Verdict::Holds`] /
    /// [`Verdict::Equivalent`] when it reaches the boundary).
    pub z: f64,
    /// TOST only: the statistic of "differs by more than the margin".
    pub z_against: Option<f64>,
    /// Seeds per cell for 80 % power at α 0.05 (fixed sample) if the observed effect were true;
    /// None when no number would do (no effect, or beyond an equivalence margin).
    pub seeds_for_80pct_power: Option<u64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pairs: Vec<PairTest>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub two_way: Option<TwoWayDetail>,
}

/// One look's test of a hypothesis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LookTest {
    /// 1-based look number.
    pub look: usize,
    /// The share of α the hypothesis was tested at (after Holm's recycling at this look).
    pub alpha: f64,
    /// The efficacy boundary in z, and its nominal one-sided p (two-sided for `differ`).
    pub boundary_z: f64,
    pub boundary_p: f64,
    /// Conditional power at the last look under the current trend (None at the last look).
    pub conditional_power: Option<f64>,
    #[serde(flatten)]
    pub statistics: Statistics,
}

/// A hypothesis's state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    pub id: String,
    pub says: String,
    pub test: Test,
    pub metric: String,
    pub expect: Expect,
    /// The cells compared (A, B; or the groups), as labels.
    pub cells: Vec<String>,
    pub verdict: Verdict,
    /// The look that closed it (1-based), if closed.
    pub decided_at_look: Option<usize>,
    /// The latest statistics: at the deciding look when closed, at the last reached look when open,
    /// or on the seeds finished so far when no look is reached yet (`interim`).
    #[serde(flatten)]
    pub latest: Option<LookTest>,
    /// True when `latest` is an interim computation between looks, not a look's test.
    pub interim: bool,
    /// Holm's adjustment of every hypothesis's latest `p` (descriptive, as a fixed-sample analysis
    /// of the same seeds would give; the verdict follows the boundaries).
    pub p_adjusted: Option<f64>,
    /// Every look's test, in order.
    pub looks: Vec<LookTest>,
}

/// One look of the design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Look {
    pub look: usize,
    pub seeds_per_cell: u32,
    pub reached: bool,
    /// The boundary at the full two-sided α (one hypothesis, no correction): z and nominal p.
    pub boundary_z: f64,
    pub boundary_p: f64,
}

/// The seeds and cells the next look needs (what the coordinator adds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NextLook {
    pub look: usize,
    pub seeds_per_cell: u32,
    pub cells: Vec<Cells>,
}

/// Every hypothesis of a sweep at its latest look.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claims {
    pub looks: Vec<Look>,
    pub claims: Vec<Claim>,
    /// Hypotheses still open.
    pub open: usize,
    /// Looks reached.
    pub looks_reached: usize,
    /// What the next look needs; None when every hypothesis is closed or the last look is passed
    /// (or when the current look is not reached yet).
    pub next: Option<NextLook>,
    /// Every hypothesis closed.
    pub decided: bool,
}

/// Boundaries already computed, by spending function, two-sided α and the looks' information.
#[derive(Debug, Default)]
pub struct BoundaryCache(HashMap<(Spending, u64, Vec<u64>), Vec<f64>>);

impl BoundaryCache {
    /// The boundaries of every look at two-sided `alpha` for `fractions` (the design's information);
    /// infinite (nothing can be shown) when the design is refused, which `resolve_design` prevents.
    fn get(&mut self, spending: Spending, alpha: f64, fractions: &[f64]) -> &[f64] {
        let key = (spending, alpha.to_bits(), fractions.iter().map(|f| f.to_bits()).collect());
        self.0.entry(key).or_insert_with(|| boundaries(spending, alpha, fractions).unwrap_or_else(|_| vec![f64::INFINITY; fractions.len()]))
    }
}

/// The cells a hypothesis reads, in order: [A, B] for paired tests, the groups of an ANOVA, the
/// two-way table row by row (first factor's levels outer).
pub fn cells_of(h: &Hypothesis, levels: &Levels) -> Vec<Cells> {
    match h.test {
        Test::Anova => {
            let f = h.across.unwrap_or(Factor::Curriculum);
            levels.names(f).iter().map(|l| h.within.with(f, l)).collect()
        }
        Test::TwoWayAnova => {
            let [a, b] = h.factors.unwrap_or([Factor::Curriculum, Factor::Tactile]);
            levels
                .names(a)
                .iter()
                .flat_map(|la| levels.names(b).into_iter().map(move |lb| (la.clone(), lb)))
                .map(|(la, lb)| h.within.with(a, &la).with(b, &lb))
                .collect()
        }
        _ => h.compare.clone().map(|c| c.to_vec()).unwrap_or_default(),
    }
}

/// Whether the selector `sel` covers the full cell `cell`.
fn covers(sel: &Cells, cell: &Cells) -> bool {
    fn one<T: PartialEq>(s: &Option<T>, c: &Option<T>) -> bool {
        s.is_none() || s == c
    }
    one(&sel.curriculum, &cell.curriculum)
        && one(&sel.tactile, &cell.tactile)
        && one(&sel.object, &cell.object)
        && one(&sel.lr_schedule, &cell.lr_schedule)
        && one(&sel.variant, &cell.variant)
}

/// Per seed complete in every cell of `h` (in `seed_order`), the values by cell.
fn complete_rows(index: usize, units: &[Cells], seed_order: &[u64], trials: &[Finished]) -> Vec<Vec<f64>> {
    let mut by_seed: HashMap<u64, Vec<Option<f64>>> = HashMap::new();
    for t in trials {
        let Some(u) = units.iter().position(|u| covers(u, &t.cell)) else { continue };
        let row = by_seed.entry(t.seed).or_insert_with(|| vec![None; units.len()]);
        row[u] = t.values.get(index).copied().flatten();
    }
    seed_order.iter().filter_map(|s| by_seed.get(s)).filter_map(|row| row.iter().copied().collect::<Option<Vec<f64>>>()).collect()
}

/// The statistics of `h` on `rows` (one row per seed, one value per cell of [`cells_of`]).
pub fn statistics(h: &Hypothesis, levels: &Levels, rows: &[Vec<f64>], resamples: usize) -> Option<Statistics> {
    let n = rows.len();
    let column = |j: usize| -> Vec<f64> { rows.iter().map(|r| r[j]).collect() };
    let diffs: Vec<f64> = rows.iter().map(|r| r[0] - r.get(1).copied().unwrap_or(f64::NAN)).collect();
    let alternative = match h.expect {
        Expect::Greater => Alternative::Greater,
        Expect::Less => Alternative::Less,
        _ => Alternative::TwoSided,
    };
    // z of a p: one-sided towards the expectation, or the two-sided p's half for `differ`.
    let z_of = |p: f64| if alternative == Alternative::TwoSided { z_of_p(p / 2.0) } else { z_of_p(p) };
    // Mean and sample sd (n − 1), as every test here reads them.
    let standardised = |d: &[f64]| {
        let d = experiment::stats::Describe::of(d);
        (d.mean, d.sd)
    };
    let empty = Statistics {
        n,
        effect: f64::NAN,
        interval: None,
        interval_level: 0.95,
        p: f64::NAN,
        z: f64::NAN,
        z_against: None,
        seeds_for_80pct_power: None,
        pairs: vec![],
        two_way: None,
    };
    if n < 2 {
        return None;
    }
    let stats = match h.test {
        Test::PairedT | Test::GapChange => {
            let (mean, sd) = standardised(&diffs);
            let p = match paired_t(&diffs, alternative) {
                Some(t) => t.p,
                None => constant_p(mean, alternative),
            };
            Statistics {
                effect: mean,
                interval: mean_interval(&diffs, 0.95).map(|(a, b)| [a, b]),
                p,
                z: z_of(p),
                seeds_for_80pct_power: seeds_for_80pct_power(mean / sd),
                ..empty
            }
        }
        Test::Wilcoxon => {
            let (mean, sd) = standardised(&diffs);
            let w = wilcoxon_signed_rank(&diffs, alternative)?;
            let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
            let mut sample = Vec::with_capacity(n);
            let mut medians: Vec<f64> = (0..resamples)
                .map(|_| {
                    resample_into(&diffs, &mut sample, &mut rng);
                    crate::htest::median(&sample)
                })
                .collect();
            Statistics {
                effect: w.median,
                interval: percentile_interval(&mut medians, 0.95).map(|(a, b)| [a, b]),
                p: w.p,
                z: z_of(w.p),
                seeds_for_80pct_power: seeds_for_80pct_power(mean / sd),
                ..empty
            }
        }
        Test::Tost => {
            let margin = h.margin?;
            let t = tost_paired(&diffs, margin)?;
            let (mean, sd) = standardised(&diffs);
            // "Differs by more than the margin": one-sided t of |A − B| > margin, on the side of the mean.
            let against = if mean >= 0.0 {
                paired_t(&diffs.iter().map(|d| d - margin).collect::<Vec<_>>(), Alternative::Greater)
            } else {
                paired_t(&diffs.iter().map(|d| d + margin).collect::<Vec<_>>(), Alternative::Less)
            };
            let p_against = against.map_or(if mean.abs() > margin { 0.0 } else { 1.0 }, |t| t.p);
            let normal = statrs::distribution::Normal::standard();
            let z_sum = {
                use statrs::distribution::ContinuousCDF;
                normal.inverse_cdf(0.95) + normal.inverse_cdf(0.8)
            };
            let need = (mean.abs() < margin && sd.is_finite() && sd > 0.0).then(|| ((z_sum * sd / (margin - mean.abs())).powi(2)).ceil() as u64);
            Statistics {
                effect: t.mean,
                interval: Some([t.interval_90.0, t.interval_90.1]),
                interval_level: 0.90,
                p: t.p,
                z: z_of_p(t.p),
                z_against: Some(z_of_p(p_against)),
                seeds_for_80pct_power: need,
                ..empty
            }
        }
        Test::Anova => {
            let k = rows.first().map_or(0, Vec::len);
            let groups: Vec<Vec<f64>> = (0..k).map(column).collect();
            let a = one_way(&groups)?;
            let labels: Vec<String> = cells_of(h, levels).iter().map(|c| group_label(c, h.across)).collect();
            let mut pairs = Vec::new();
            for i in 0..k {
                for j in i + 1..k {
                    let d: Vec<f64> = rows.iter().map(|r| r[i] - r[j]).collect();
                    let (mean, _) = standardised(&d);
                    let p = paired_t(&d, Alternative::TwoSided).map_or(constant_p(mean, Alternative::TwoSided), |t| t.p);
                    pairs.push(PairTest { a: labels[i].clone(), b: labels[j].clone(), mean_difference: mean, p, p_holm: f64::NAN });
                }
            }
            let adjusted = holm(&pairs.iter().map(|p| p.p).collect::<Vec<_>>());
            for (pair, q) in pairs.iter_mut().zip(adjusted) {
                pair.p_holm = q;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
            let mut resampled = groups.clone();
            let mut etas: Vec<f64> = (0..resamples)
                .filter_map(|_| {
                    for (g, r) in groups.iter().zip(&mut resampled) {
                        resample_into(g, r, &mut rng);
                    }
                    one_way(&resampled).map(|o| o.eta_sq)
                })
                .collect();
            Statistics {
                effect: a.eta_sq,
                interval: percentile_interval(&mut etas, 0.95).map(|(a, b)| [a, b]),
                p: a.p,
                z: z_of_p(a.p / 2.0),
                seeds_for_80pct_power: seeds_for_80pct_power_anova(a.eta_sq, k),
                pairs,
                ..empty
            }
        }
        Test::TwoWayAnova => {
            let [fa, fb] = h.factors?;
            let (la, lb) = (levels.names(fa).len(), levels.names(fb).len());
            let table: Vec<Vec<Vec<f64>>> = (0..la).map(|i| (0..lb).map(|j| column(i * lb + j)).collect()).collect();
            let anova = experiment::stats::two_way_anova(&table)?;
            let (est, lo, hi) = crate::htest::partial_eta_difference(&table, resamples, BOOTSTRAP_SEED, 0.95)?;
            let se = (hi - lo) / (2.0 * Z_975);
            let z = match h.expect {
                Expect::Less => -est / se,
                Expect::Differ => est.abs() / se,
                _ => est / se,
            };
            let z = if se > 0.0 {
                z
            } else if est == 0.0 {
                0.0
            } else {
                f64::INFINITY * z.signum()
            };
            let tail = crate::sequential::nominal_p(z) / 2.0;
            Statistics {
                effect: est,
                interval: Some([lo, hi]),
                p: if h.expect == Expect::Differ { 2.0 * tail } else { tail },
                z,
                two_way: Some(TwoWayDetail {
                    partial_eta_sq: [anova.a.partial_eta_sq, anova.b.partial_eta_sq, anova.interaction.partial_eta_sq],
                    p: [anova.a.p, anova.b.p, anova.interaction.p],
                }),
                ..empty
            }
        }
    };
    Some(stats)
}

/// The p of a test whose differences are all the same (no variance, where t is undefined): 0
/// when they lie on the expected side, 1 on the other, and ½ one-sided (1 two-sided) when they
/// are all 0 — no evidence either way.
fn constant_p(mean: f64, alternative: Alternative) -> f64 {
    match alternative {
        _ if mean == 0.0 && alternative == Alternative::TwoSided => 1.0,
        _ if mean == 0.0 => 0.5,
        Alternative::Greater if mean > 0.0 => 0.0,
        Alternative::Less if mean < 0.0 => 0.0,
        Alternative::TwoSided => 0.0,
        _ => 1.0,
    }
}

fn group_label(c: &Cells, across: Option<Factor>) -> String {
    let only = match across {
        Some(Factor::Curriculum) => c.curriculum.clone(),
        Some(Factor::Tactile) => c.tactile.map(|m| m.as_str().to_string()),
        Some(Factor::Object) => c.object.clone(),
        Some(Factor::LrSchedule) => c.lr_schedule.map(|s| s.as_str().to_string()),
        Some(Factor::Variant) => c.variant.clone(),
        None => None,
    };
    only.unwrap_or_else(|| c.label())
}

/// Holm's step-down adjustment ([`experiment::stats::holm`]) of p values that are all present.
pub fn holm(ps: &[f64]) -> Vec<f64> {
    let some: Vec<Option<f64>> = ps.iter().map(|&p| Some(p)).collect();
    experiment::stats::holm(&some).into_iter().map(|q| q.unwrap_or(f64::NAN)).collect()
}

/// Whether a test's z is one-sided: every expectation but `differ`.
fn one_sided(h: &Hypothesis) -> bool {
    h.expect != Expect::Differ
}

/// Decides every hypothesis of `hypotheses` under `design` from the finished trials. `seed_order`
/// is the sweep's seeds in the order they were added (its first seeds, then each look's).
pub fn evaluate(hypotheses: &[Hypothesis], design: &Design, levels: &Levels, seed_order: &[u64], trials: &[Finished]) -> Claims {
    evaluate_with(&mut BoundaryCache::default(), BOOTSTRAP_RESAMPLES, hypotheses, design, levels, seed_order, trials)
}

/// [`evaluate`] with a cache of boundaries kept between calls and `resamples` bootstrap resamples
/// (the type-I simulation's thousands of studies use 0: no bootstrap intervals, and so no
/// `two-way-anova`, whose z is read off its bootstrap).
pub fn evaluate_with(
    cache: &mut BoundaryCache,
    resamples: usize,
    hypotheses: &[Hypothesis],
    design: &Design,
    levels: &Levels,
    seed_order: &[u64],
    trials: &[Finished],
) -> Claims {
    let m = hypotheses.len();
    let last = design.looks.len();
    let max_seeds = design.max_seeds() as f64;
    let fractions: Vec<f64> = design.looks.iter().map(|&n| n as f64 / max_seeds).collect();
    let units: Vec<Vec<Cells>> = hypotheses.iter().map(|h| cells_of(h, levels)).collect();
    let rows: Vec<Vec<Vec<f64>>> = (0..m).map(|i| complete_rows(i, &units[i], seed_order, trials)).collect();
    let mut verdicts = vec![Verdict::Undecided; m];
    let mut decided_at = vec![None; m];
    let mut tests: Vec<Vec<LookTest>> = vec![Vec::new(); m];
    let mut shown = 0usize;
    let mut reached = 0usize;
    // The share of α of an open hypothesis, after `shown` were shown.
    let share = |shown: usize| match design.correction {
        Correction::Holm => design.alpha / (m - shown).max(1) as f64,
        Correction::None => design.alpha,
    };
    for k in 0..last {
        let n_k = design.looks[k] as usize;
        let open: Vec<usize> = (0..m).filter(|&i| verdicts[i] == Verdict::Undecided).collect();
        if open.is_empty() || open.iter().any(|&i| rows[i].len() < n_k) {
            break;
        }
        reached = k + 1;
        let stats: HashMap<usize, Option<Statistics>> =
            open.iter().map(|&i| (i, statistics(&hypotheses[i], levels, &rows[i][..n_k], resamples))).collect();
        let mut tested: HashMap<usize, LookTest> = HashMap::new();
        // Test at this look until no more is shown (Holm passes α on within the look).
        loop {
            let alpha_h = share(shown);
            let mut newly = false;
            for &i in &open {
                if verdicts[i] != Verdict::Undecided {
                    continue;
                }
                let h = &hypotheses[i];
                let two_sided_alpha = if one_sided(h) { (2.0 * alpha_h).min(0.999) } else { alpha_h };
                let bounds = cache.get(design.spending, two_sided_alpha, &fractions).to_vec();
                let c = bounds[k];
                let Some(s) = stats[&i].clone() else {
                    continue;
                };
                let cp = (k + 1 < last).then(|| conditional_power(s.z, fractions[k], bounds[last - 1]));
                let boundary_p = if one_sided(h) { nominal_p(c) / 2.0 } else { nominal_p(c) };
                tested.insert(i, LookTest { look: k + 1, alpha: alpha_h, boundary_z: c, boundary_p, conditional_power: cp, statistics: s.clone() });
                let verdict = if s.z >= c {
                    if h.expect == Expect::Equivalent {
                        Verdict::Equivalent
                    } else {
                        Verdict::Holds
                    }
                } else if h.test == Test::Tost && s.z_against.is_some_and(|z| z >= c) {
                    Verdict::NotEquivalent
                } else if one_sided(h) && h.test != Test::Tost && s.z <= -c {
                    Verdict::Opposite
                } else {
                    Verdict::Undecided
                };
                if verdict != Verdict::Undecided {
                    verdicts[i] = verdict;
                    decided_at[i] = Some(k + 1);
                    if matches!(verdict, Verdict::Holds | Verdict::Equivalent) {
                        shown += 1;
                        newly = true;
                    }
                }
            }
            if !newly {
                break;
            }
        }
        for &i in &open {
            if let Some(t) = tested.remove(&i) {
                if verdicts[i] == Verdict::Undecided && (k + 1 == last || t.conditional_power.is_some_and(|cp| cp < design.futility_below)) {
                    verdicts[i] = Verdict::Futile;
                    decided_at[i] = Some(k + 1);
                }
                tests[i].push(t);
            } else if k + 1 == last {
                // No statistic (no variance at all): nothing can be shown at the last look.
                verdicts[i] = Verdict::Futile;
                decided_at[i] = Some(k + 1);
            }
        }
    }
    let open = verdicts.iter().filter(|v| **v == Verdict::Undecided).count();
    // Interim statistics for hypotheses not tested at any look yet (the first look not reached).
    let mut claims: Vec<Claim> = hypotheses
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let (latest, interim) = match tests[i].last() {
                Some(t) if verdicts[i] != Verdict::Undecided || rows[i].len() <= t.statistics.n => (Some(t.clone()), false),
                _ => {
                    let s = statistics(h, levels, &rows[i], resamples);
                    (
                        s.map(|s| LookTest {
                            look: reached + 1,
                            alpha: share(shown),
                            boundary_z: f64::NAN,
                            boundary_p: f64::NAN,
                            conditional_power: None,
                            statistics: s,
                        }),
                        true,
                    )
                }
            };
            Claim {
                id: h.id.clone(),
                says: h.says.clone(),
                test: h.test,
                metric: h.metric.clone(),
                expect: h.expect,
                cells: units[i].iter().map(Cells::label).collect(),
                verdict: verdicts[i],
                decided_at_look: decided_at[i],
                latest,
                interim,
                p_adjusted: None,
                looks: tests[i].clone(),
            }
        })
        .collect();
    let ps: Vec<(usize, f64)> =
        claims.iter().enumerate().filter_map(|(i, c)| c.latest.as_ref().map(|l| (i, l.statistics.p)).filter(|(_, p)| p.is_finite())).collect();
    for ((i, _), q) in ps.iter().zip(holm(&ps.iter().map(|(_, p)| *p).collect::<Vec<_>>())) {
        claims[*i].p_adjusted = Some(q);
    }
    let full = cache.get(design.spending, design.alpha, &fractions).to_vec();
    let looks = design
        .looks
        .iter()
        .enumerate()
        .map(|(k, &n)| Look { look: k + 1, seeds_per_cell: n, reached: k < reached, boundary_z: full[k], boundary_p: nominal_p(full[k]) })
        .collect();
    let next = (open > 0 && reached > 0 && reached < last).then(|| {
        let mut cells: Vec<Cells> = Vec::new();
        for i in (0..m).filter(|&i| verdicts[i] == Verdict::Undecided) {
            for c in &units[i] {
                if !cells.contains(c) {
                    cells.push(c.clone());
                }
            }
        }
        NextLook { look: reached + 1, seeds_per_cell: design.looks[reached], cells }
    });
    Claims { looks, claims, open, looks_reached: reached, decided: open == 0, next }
}

#[cfg(test)]
mod tests {
    use super::*;
    use experiment::hypothesis::Spending;
    use experiment::{LrSchedule, TactileMode};
    use rand::Rng;

    /// A standard normal draw (Box–Muller).
    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    const CURRICULA: [&str; 5] = ["C1", "C2", "C3", "C4", "C5"];

    fn levels() -> Levels {
        Levels {
            curricula: CURRICULA.iter().map(|c| c.to_string()).collect(),
            tactile: vec![TactileMode::None, TactileMode::Force3d],
            objects: vec!["O1".into()],
            lr_schedules: vec![LrSchedule::Constant],
            variants: vec![String::new()],
        }
    }

    fn cell(curriculum: &str, tactile: TactileMode) -> Cells {
        Cells {
            curriculum: Some(curriculum.into()),
            tactile: Some(tactile),
            object: Some("O1".into()),
            lr_schedule: Some(LrSchedule::Constant),
            variant: Some(String::new()),
        }
    }

    fn hypothesis(json: serde_json::Value) -> Hypothesis {
        let mut base = serde_json::json!({"says": "a sentence", "metric": "lift_success_pct", "episodes": [1, 100]});
        base.as_object_mut().unwrap().extend(json.as_object().unwrap().clone());
        serde_json::from_value(base).unwrap()
    }

    fn paired(id: &str, test: &str, a: (&str, &str), b: (&str, &str), expect: &str) -> Hypothesis {
        hypothesis(serde_json::json!({"id": id, "test": test, "expect": expect,
            "compare": [{"curriculum": a.0, "tactile": a.1}, {"curriculum": b.0, "tactile": b.1}]}))
    }

    fn design(looks: &[u32], correction: Correction) -> Design {
        Design { alpha: 0.05, correction, looks: looks.to_vec(), spending: Spending::OBrienFleming, futility_below: 0.1 }
    }

    /// Trials of every cell × `seeds`, with value `f(cell, seed)` for every hypothesis.
    fn trials(seeds: &[u64], hypotheses: usize, mut f: impl FnMut(&Cells, u64) -> f64) -> Vec<Finished> {
        let mut out = Vec::new();
        for &seed in seeds {
            for c in CURRICULA {
                for m in [TactileMode::None, TactileMode::Force3d] {
                    let cell = cell(c, m);
                    let v = f(&cell, seed);
                    out.push(Finished { cell, seed, values: vec![Some(v); hypotheses] });
                }
            }
        }
        out
    }

    #[test]
    fn differences_without_variance_are_shown_on_their_side_and_zero_says_nothing() {
        let h = paired("x", "paired-t", ("C3", "none"), ("C4", "none"), "greater");
        let p = |rows: &[Vec<f64>]| statistics(&h, &levels(), rows, 0).unwrap().p;
        assert_eq!(p(&[vec![0.49, 0.49], vec![0.49, 0.49]]), 0.5);
        assert_eq!(p(&[vec![0.5, 0.49], vec![0.5, 0.49]]), 0.0);
        assert_eq!(p(&[vec![0.49, 0.5], vec![0.49, 0.5]]), 1.0);
    }

    #[test]
    fn holm_matches_statsmodels_multipletests() {
        // statsmodels.stats.multitest.multipletests([0.01, 0.04, 0.03, 0.005], method="holm")[1]
        let got = holm(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.03, 0.06, 0.06, 0.02];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{got:?}");
        }
        assert_eq!(holm(&[0.6, 0.9]), vec![1.0, 1.0]);
    }

    #[test]
    fn a_clear_effect_holds_at_the_first_look_and_asks_for_no_more_seeds() {
        let h = vec![paired("d", "paired-t", ("C3", "none"), ("C2", "none"), "greater")];
        let seeds: Vec<u64> = (1..=10).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let t = trials(&seeds, 1, |c, _| {
            let noise = normal(&mut rng);
            noise + if c.curriculum.as_deref() == Some("C3") { 5.0 } else { 0.0 }
        });
        let claims = evaluate(&h, &design(&[10, 20, 30, 40], Correction::Holm), &levels(), &seeds, &t);
        let c = &claims.claims[0];
        assert_eq!((c.verdict, c.decided_at_look, claims.looks_reached, claims.decided), (Verdict::Holds, Some(1), 1, true));
        let latest = c.latest.as_ref().unwrap();
        // One hypothesis, one-sided at 0.05: the first boundary of two-sided 0.10 at information 1/4,
        // Φ⁻¹(1 − (2 − 2Φ(z_0.975 / √0.25)) / 2) (gsDesign's sfLDOF, one side).
        assert!((latest.boundary_z - 3.7496).abs() < 2e-3, "{}", latest.boundary_z);
        assert_eq!(latest.statistics.n, 10);
        assert!(claims.next.is_none());
        assert!((claims.looks[0].boundary_z - 4.3326).abs() < 2e-3, "the looks' boundaries are at the full two-sided α");
    }

    #[test]
    fn an_open_hypothesis_asks_for_its_cells_only_and_is_tested_again_when_they_come() {
        let h = vec![
            paired("clear", "paired-t", ("C3", "none"), ("C2", "none"), "greater"),
            paired("faint", "paired-t", ("C4", "3d"), ("C1", "3d"), "greater"),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut value = move |c: &Cells, _seed: u64| {
            let noise = normal(&mut rng);
            noise
                + match (c.curriculum.as_deref(), c.tactile) {
                    (Some("C3"), Some(TactileMode::None)) => 6.0,
                    (Some("C4"), Some(TactileMode::Force3d)) => 0.8,
                    _ => 0.0,
                }
        };
        let d = design(&[10, 20, 30, 40], Correction::Holm);
        let first: Vec<u64> = (1..=10).collect();
        let mut t = trials(&first, 2, &mut value);
        let at_first = evaluate(&h, &d, &levels(), &first, &t);
        assert_eq!(at_first.claims[0].verdict, Verdict::Holds);
        assert_eq!(at_first.claims[1].verdict, Verdict::Undecided, "{:?}", at_first.claims[1].latest);
        let next = at_first.next.clone().expect("the faint one is open");
        assert_eq!((next.look, next.seeds_per_cell), (2, 20));
        let selector = |c: &str| Cells { curriculum: Some(c.into()), tactile: Some(TactileMode::Force3d), ..Cells::default() };
        assert_eq!(next.cells, vec![selector("C4"), selector("C1")]);
        // The coordinator runs seeds 11–20 of those two cells only.
        let more: Vec<u64> = (11..=20).collect();
        t.extend(trials(&more, 2, &mut value).into_iter().filter(|f| next.cells.iter().any(|c| covers(c, &f.cell))));
        let order: Vec<u64> = (1..=20).collect();
        let at_second = evaluate(&h, &d, &levels(), &order, &t);
        assert_eq!(at_second.looks_reached, 2);
        assert_eq!(at_second.claims[0].decided_at_look, Some(1), "a closed hypothesis keeps its look");
        assert_eq!(at_second.claims[1].looks.len(), 2);
        assert_eq!(at_second.claims[1].latest.as_ref().unwrap().statistics.n, 20);
        // Holm passed α on: the faint one is tested at the full α, one-sided.
        assert!((at_second.claims[1].looks[1].alpha - 0.05).abs() < 1e-15);
        assert!((at_second.claims[1].looks[0].alpha - 0.025).abs() < 1e-15 || at_second.claims[1].looks[0].alpha == 0.05);
    }

    #[test]
    fn the_other_way_is_opposite_equivalence_and_its_failure_are_told_apart() {
        let h = vec![
            paired("wrong-way", "paired-t", ("C1", "none"), ("C2", "none"), "greater"),
            hypothesis(serde_json::json!({"id": "same", "test": "tost", "expect": "equivalent", "margin": 1.0,
                "compare": [{"curriculum": "C3", "tactile": "none"}, {"curriculum": "C3", "tactile": "3d"}]})),
            hypothesis(serde_json::json!({"id": "far", "test": "tost", "expect": "equivalent", "margin": 1.0,
                "compare": [{"curriculum": "C4", "tactile": "none"}, {"curriculum": "C4", "tactile": "3d"}]})),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let seeds: Vec<u64> = (1..=10).collect();
        let t = trials(&seeds, 3, |c, _| {
            let noise = normal(&mut rng);
            let shift = match (c.curriculum.as_deref(), c.tactile) {
                (Some("C2"), Some(TactileMode::None)) => 8.0,
                (Some("C4"), Some(TactileMode::None)) => 9.0,
                _ => 0.0,
            };
            0.05 * noise + shift
        });
        let claims = evaluate(&h, &design(&[10, 20], Correction::Holm), &levels(), &seeds, &t);
        let verdicts: Vec<Verdict> = claims.claims.iter().map(|c| c.verdict).collect();
        assert_eq!(verdicts, vec![Verdict::Opposite, Verdict::Equivalent, Verdict::NotEquivalent]);
        assert_eq!(claims.claims[1].latest.as_ref().unwrap().statistics.interval_level, 0.90);
    }

    #[test]
    fn nothing_is_decided_before_the_first_look_but_interim_figures_are_given() {
        let h = vec![paired("d", "paired-t", ("C3", "none"), ("C2", "none"), "greater")];
        let seeds: Vec<u64> = (1..=6).collect();
        let t = trials(&seeds, 1, |c, s| s as f64 + if c.curriculum.as_deref() == Some("C3") { 1.0 + (s % 3) as f64 } else { 0.0 });
        let claims = evaluate(&h, &design(&[10, 20], Correction::Holm), &levels(), &seeds, &t);
        let c = &claims.claims[0];
        assert_eq!((c.verdict, claims.looks_reached, c.interim), (Verdict::Undecided, 0, true));
        assert_eq!(c.latest.as_ref().unwrap().statistics.n, 6);
        assert!(claims.next.is_none(), "the coordinator adds seeds only at a look");
    }

    #[test]
    fn a_null_effect_is_futile_when_the_last_look_cannot_reach_it() {
        let h = vec![paired("null", "paired-t", ("C3", "none"), ("C2", "none"), "greater")];
        let seeds: Vec<u64> = (1..=10).collect();
        // The differences are −0.2 on average: the trend points away.
        let t = trials(&seeds, 1, |c, s| if c.curriculum.as_deref() == Some("C3") { -0.2 + 0.3 * ((s * 7 % 5) as f64 - 2.0) } else { 0.0 });
        let claims = evaluate(&h, &design(&[10, 20, 30, 40], Correction::Holm), &levels(), &seeds, &t);
        let c = &claims.claims[0];
        assert_eq!(c.verdict, Verdict::Futile, "{:?}", c.latest);
        assert!(c.latest.as_ref().unwrap().conditional_power.unwrap() < 0.1);
    }

    #[test]
    fn anova_reports_eta_and_holm_pairs_and_two_way_its_partial_difference() {
        let h = vec![
            hypothesis(serde_json::json!({"id": "a", "test": "anova", "across": "curriculum", "within": {"tactile": "none"}, "expect": "differ"})),
            hypothesis(serde_json::json!({"id": "a2", "test": "two-way-anova", "factors": ["curriculum", "tactile"], "expect": "greater"})),
        ];
        let seeds: Vec<u64> = (1..=10).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let t = trials(&seeds, 2, |c, _| {
            let noise = normal(&mut rng);
            noise + 3.0 * CURRICULA.iter().position(|k| Some(*k) == c.curriculum.as_deref()).unwrap() as f64
        });
        let claims = evaluate(&h, &design(&[10], Correction::Holm), &levels(), &seeds, &t);
        let a = claims.claims[0].latest.as_ref().unwrap();
        assert_eq!(claims.claims[0].verdict, Verdict::Holds);
        assert_eq!(a.statistics.pairs.len(), 10);
        assert!(a.statistics.effect > 0.8 && a.statistics.interval.is_some());
        assert_eq!(claims.claims[0].cells.len(), 5);
        let two = claims.claims[1].latest.as_ref().unwrap();
        assert_eq!(claims.claims[1].verdict, Verdict::Holds, "{two:?}");
        let detail = two.statistics.two_way.as_ref().unwrap();
        assert!((two.statistics.effect - (detail.partial_eta_sq[0] - detail.partial_eta_sq[1])).abs() < 1e-12);
        assert_eq!(claims.claims[1].cells.len(), 10);
    }

    /// The family-wise error of the design, by simulation: 10,000 studies of true nulls (synthetic
    /// finals, every cell N(0, 1) by seed, the TOST's difference exactly at its margin) through
    /// [`evaluate_with`], four looks, O'Brien–Fleming, Holm, futility 0.1. A study errs when any
    /// hypothesis is said to hold (or be equivalent). The rate must be ≤ α + 3 Monte-Carlo s.e.
    #[test]
    fn a_true_null_family_is_rejected_at_most_at_alpha() {
        let h = vec![
            paired("g1", "paired-t", ("C2", "none"), ("C1", "none"), "greater"),
            paired("g2", "paired-t", ("C3", "none"), ("C1", "none"), "greater"),
            paired("l1", "paired-t", ("C4", "3d"), ("C2", "3d"), "less"),
            paired("d1", "paired-t", ("C4", "none"), ("C3", "none"), "differ"),
            paired("w1", "wilcoxon", ("C1", "3d"), ("C2", "none"), "greater"),
            hypothesis(serde_json::json!({"id": "an", "test": "anova", "across": "curriculum", "within": {"tactile": "3d"}, "expect": "differ"})),
            hypothesis(serde_json::json!({"id": "eq", "test": "tost", "expect": "equivalent", "margin": 1.0,
                "compare": [{"curriculum": "C5", "tactile": "none"}, {"curriculum": "C5", "tactile": "3d"}]})),
        ];
        let d = design(&[10, 20, 30, 40], Correction::Holm);
        let seeds: Vec<u64> = (1..=40).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(2026);
        let mut cache = BoundaryCache::default();
        const STUDIES: usize = 10_000;
        let mut erred = 0;
        for _ in 0..STUDIES {
            let t = trials(&seeds, h.len(), |c, _| {
                let v = normal(&mut rng);
                // The TOST's null at its edge: C5 none − C5 3d has mean exactly +1.0.
                v + if c.curriculum.as_deref() == Some("C5") && c.tactile == Some(TactileMode::None) { 1.0 } else { 0.0 }
            });
            let claims = evaluate_with(&mut cache, 0, &h, &d, &levels(), &seeds, &t);
            erred += claims.claims.iter().any(|c| matches!(c.verdict, Verdict::Holds | Verdict::Equivalent)) as usize;
            assert!(claims.decided, "every hypothesis closes by the last look");
        }
        let rate = erred as f64 / STUDIES as f64;
        let se = (0.05f64 * 0.95 / STUDIES as f64).sqrt();
        eprintln!("family-wise error over {STUDIES} null studies: {rate} (bound {:.4})", 0.05 + 3.0 * se);
        assert!(rate <= 0.05 + 3.0 * se, "family-wise error {rate} over {STUDIES} null studies (bound {})", 0.05 + 3.0 * se);
        assert!(rate > 0.0, "a design that never rejects is not tested by this");
    }

    #[test]
    fn trial_values_are_window_means_gap_changes_and_episodes_to_band() {
        let spec = experiment::sweep::SweepRequest::preset_named("paper-claims")
            .unwrap()
            .resolve()
            .unwrap()
            .expand()
            .into_iter()
            .find(|t| t.curriculum.id == "C5")
            .unwrap();
        let desired = spec.object.desired_lift_mm();
        let rows: Vec<EpisodeMetrics> = (1..=spec.episodes)
            .map(|e| EpisodeMetrics {
                episode: e,
                rotations: if e % 2 == 0 { 1.0 } else { -1.0 },
                lift_success_pct: e as f64,
                mean_lift_mm: if e > 1_000 + 120 { desired } else { 0.0 },
                ..Default::default()
            })
            .collect();
        let mean = hypothesis(serde_json::json!({"id": "m", "test": "paired-t", "expect": "greater", "episodes": [1, 10],
            "compare": [{"curriculum": "C5", "tactile": "none"}, {"curriculum": "C5", "tactile": "3d"}]}));
        assert_eq!(trial_value(&mean, &spec, &rows), Some(5.5));
        let clipped = Hypothesis { metric: "rotations".into(), clip_below: Some(0.0), ..mean.clone() };
        assert_eq!(trial_value(&clipped, &spec, &rows), Some(0.5));
        let gap = Hypothesis { test: Test::GapChange, baseline_episodes: Some([11, 20]), ..mean.clone() };
        assert_eq!(trial_value(&gap, &spec, &rows), Some(5.5 - 15.5));
        let band = Hypothesis { metric: EPISODES_TO_BAND.into(), episodes: None, ..mean.clone() };
        // From episode 1,121 the lift is the desired one: the 50-episode mean is within 4 mm once
        // fewer than 50 · 4 / desired of its episodes are before it.
        let first_in = 120 + (50.0 * (1.0 - LIFT_BAND_HALF_WIDTH_MM / desired)).ceil() as u32;
        assert_eq!(trial_value(&band, &spec, &rows), Some(first_in as f64));
        let never: Vec<EpisodeMetrics> = rows.iter().map(|r| EpisodeMetrics { mean_lift_mm: 0.0, ..*r }).collect();
        assert_eq!(trial_value(&band, &spec, &never), Some(1_001.0), "never in the band: the phase's length + 1");
        assert_eq!(trial_value(&mean, &spec, &rows[..5]), None, "a window not all there has no value");
    }
}
