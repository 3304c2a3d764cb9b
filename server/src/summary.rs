//! The sweep summary of specification §6 and the figures' data, computed from the per-trial
//! checkpoint points written at ingestion (`trial_points`), never from a scan of all episodes.
//!
//! Completed rotations are clipped at 0 before averaging, as the figures do (specification §5).
//! The grasp (`grasp_pct`), which rows of workers older than the measure lack, is described and
//! tested over the trials that measured it; the other metrics over every trial.

use std::collections::{BTreeMap, HashMap};

use experiment::stats::{holm, one_way_anova, paired_t_p, two_way_anova, Describe};
use figures::TrialPoint;
use serde::Serialize;

use crate::model::{checkpoints, CellSums, SummaryMetrics, SweepId, SweepMeta, SweepState, TrialFinal};
use crate::store::{Store, StoreError, StoreResult, TrialRow};

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub sweep_id: SweepId,
    pub name: String,
    pub state: SweepState,
    pub every: u32,
    pub episodes_total: u32,
    pub checkpoints: Vec<u32>,
    pub switch_after_episodes: Vec<u32>,
    /// Trials of adaptive curricula, each with the switches it made (episodes done at each).
    pub trial_switches: Vec<figures::TrialSwitches>,
    pub rotations_clipped_at_zero: bool,
    pub groups: Vec<Group>,
    /// Each trial at its latest episode (the figures' type: one definition of a trial point).
    pub finals: Vec<TrialPoint>,
    pub anova: Vec<Anova>,
    pub paired: Vec<Paired>,
    /// Two-way ANOVA (curriculum × tactile, with interaction) at the last episode.
    pub anova2: Vec<Anova2>,
    /// No-tactile minus each other tactile mode, paired by seed, per curriculum.
    pub tactile_paired: Vec<TactilePaired>,
    /// Per curriculum of each cell, the interquartile mean of the final values with a 95 %
    /// bootstrap interval (rliable's aggregate for few runs).
    pub reliable: Vec<Reliable>,
    /// Per pair of curricula of each cell, the probability that a trial of A ends above one of B
    /// (ties count half), with a 95 % bootstrap interval.
    pub improvement: Vec<Improvement>,
}

use inference::aggregates::{REPORTED_RESAMPLES as RELIABLE_RESAMPLES, REPORTED_SEED as RELIABLE_SEED};
/// The metrics the reliable aggregates are given for.
const RELIABLE_METRICS: [&str; 2] = ["lift_success_pct", "rotations"];

#[derive(Debug, Clone, Serialize)]
pub struct Reliable {
    pub variant: String,
    pub object: String,
    pub tactile: String,
    pub lr_schedule: String,
    pub metric: &'static str,
    pub curriculum: String,
    /// Trials finished.
    pub n: usize,
    pub iqm: Option<f64>,
    pub interval: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Improvement {
    pub variant: String,
    pub object: String,
    pub tactile: String,
    pub lr_schedule: String,
    pub metric: &'static str,
    pub a: String,
    pub b: String,
    /// P(X_a > X_b) + ½ P(X_a = X_b) over the finished trials of each.
    pub probability: Option<f64>,
    pub interval: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Group {
    pub variant: String,
    pub object: String,
    pub tactile: String,
    pub curriculum: String,
    pub lr_schedule: String,
    pub points: Vec<GroupPoint>,
}

#[derive(Debug, Clone, Serialize)]
pub struct GroupPoint {
    pub episode: u32,
    pub lift_success_pct: Describe,
    pub mean_lift_mm: Describe,
    pub rotations: Describe,
    pub cumulative_reward: Describe,
    /// Steps in the band with at least two fingers on the ball (%): a hold, not a juggle.
    /// Over the trials whose rows measured it (`count` 0 for sweeps recorded before it was).
    pub grasp_pct: Describe,
}

impl GroupPoint {
    /// Mean, spread and CI of each metric over a cell's trials at one checkpoint episode.
    fn of(c: &CellSums) -> Self {
        let d = |sum: f64, sq: f64| Describe::from_sums(c.count, sum, sq);
        let (s, q) = (&c.sum, &c.sum_sq);
        GroupPoint {
            episode: c.episode,
            lift_success_pct: d(s.lift_success_pct, q.lift_success_pct),
            mean_lift_mm: d(s.mean_lift_mm, q.mean_lift_mm),
            rotations: d(s.rotations, q.rotations),
            cumulative_reward: d(s.cumulative_reward, q.cumulative_reward),
            grasp_pct: Describe::from_sums(c.grasp_count, s.grasp_pct.unwrap_or(0.0), q.grasp_pct.unwrap_or(0.0)),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Anova {
    pub variant: String,
    pub object: String,
    pub tactile: String,
    pub lr_schedule: String,
    pub metric: &'static str,
    pub groups: usize,
    pub n: usize,
    pub f: Option<f64>,
    pub p: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Paired {
    pub variant: String,
    pub object: String,
    pub tactile: String,
    pub lr_schedule: String,
    pub metric: &'static str,
    pub a: String,
    pub b: String,
    /// Of a − b over the seeds both curricula finished.
    pub difference: Describe,
    /// Two-sided paired t-test of the difference (None below two seeds or without variance).
    pub p: Option<f64>,
    /// `p` after Holm's correction over every curriculum pair of the same variant, object,
    /// tactile mode, schedule and metric.
    pub p_holm: Option<f64>,
}

/// One effect of a two-way ANOVA of curriculum × tactile mode (balanced over the seeds every
/// curriculum and tactile mode finished).
#[derive(Debug, Clone, Serialize)]
pub struct Anova2 {
    pub variant: String,
    pub object: String,
    pub lr_schedule: String,
    pub metric: &'static str,
    /// "curriculum", "tactile" or "interaction".
    pub effect: &'static str,
    pub df: f64,
    pub df_error: f64,
    pub f: f64,
    pub p: f64,
    pub partial_eta_sq: f64,
    /// Seeds per cell used (for the grasp, those that measured it in every cell).
    pub seeds: usize,
}

/// No-tactile minus another tactile mode for one curriculum, paired by seed.
#[derive(Debug, Clone, Serialize)]
pub struct TactilePaired {
    pub variant: String,
    pub object: String,
    pub lr_schedule: String,
    pub curriculum: String,
    pub metric: &'static str,
    pub a: String,
    pub b: String,
    pub difference: Describe,
    pub p: Option<f64>,
}

/// Everything read from the store for one sweep's summary.
pub struct SweepData {
    pub meta: SweepMeta,
    pub every: u32,
    pub trials: Vec<TrialFinal>,
    pub cells: Vec<CellSums>,
    /// Adaptive trials' own switches (empty when no curriculum is adaptive).
    pub switches: Vec<figures::TrialSwitches>,
}

fn resolve_every(meta: &SweepMeta, every: Option<u32>) -> StoreResult<u32> {
    match every {
        None => Ok(meta.default_every()),
        Some(0) => Err(StoreError::field("every", "must be at least 1")),
        Some(e) if e > experiment::sweep::MAX_EPISODES => {
            Err(StoreError::field("every", format!("must be at most {}", experiment::sweep::MAX_EPISODES)))
        }
        // Longer than the trial: only the last episode, as api.yaml says.
        Some(e) if e > meta.episodes => Ok(meta.episodes),
        Some(e) => Ok(e),
    }
}

pub async fn load(store: &Store, sweep: SweepId, every: Option<u32>) -> StoreResult<SweepData> {
    let meta = store.sweep_meta(sweep).await?;
    let every = resolve_every(&meta, every)?;
    let trials = store.trial_finals(sweep).await?;
    let cells = store.cell_sums(&meta, every).await?;
    let switches = store.adaptive_switches(sweep, None).await?;
    Ok(SweepData { meta, every, trials, cells, switches })
}

pub fn summarise(data: &SweepData) -> Summary {
    let meta = &data.meta;
    // Cells in queue order, named by their first trial.
    let mut names: BTreeMap<i64, &TrialFinal> = BTreeMap::new();
    for t in &data.trials {
        names.entry(t.cell).or_insert(t);
    }
    let mut by_cell: BTreeMap<i64, Vec<&CellSums>> = BTreeMap::new();
    for c in &data.cells {
        by_cell.entry(c.cell).or_default().push(c);
    }
    let cps = checkpoints(data.every, meta.episodes);
    let groups = names
        .iter()
        .map(|(cell, t)| {
            let mut sums: Vec<&CellSums> = by_cell.get(cell).cloned().unwrap_or_default();
            sums.sort_by_key(|c| c.episode);
            Group {
                variant: t.factors.variant.clone(),
                object: t.factors.object.clone(),
                tactile: t.factors.tactile.clone(),
                curriculum: t.factors.curriculum.clone(),
                lr_schedule: t.factors.lr_schedule.clone(),
                points: sums.into_iter().map(GroupPoint::of).collect(),
            }
        })
        .collect();

    let finals: Vec<TrialPoint> = data
        .trials
        .iter()
        .filter_map(|t| {
            let m = t.latest?;
            Some(t.factors.point(t.id, t.last_episode, m))
        })
        .collect();

    let (anova, paired) = tests_at_last_episode(data);
    let (anova2, tactile_paired) = tactile_tests_at_last_episode(data);
    let (reliable, improvement) = reliable_aggregates(data);
    Summary {
        sweep_id: meta.id,
        name: meta.name.clone(),
        state: meta.state,
        every: data.every,
        episodes_total: meta.episodes,
        checkpoints: cps,
        switch_after_episodes: meta.switch_after.clone(),
        trial_switches: data.switches.clone(),
        rotations_clipped_at_zero: true,
        groups,
        finals,
        anova,
        paired,
        anova2,
        tactile_paired,
        reliable,
        improvement,
    }
}

/// IQM per curriculum and probability of improvement per pair of curricula, per cell, of the
/// final lift success and rotations (clipped at 0, as everywhere in the summary).
fn reliable_aggregates(data: &SweepData) -> (Vec<Reliable>, Vec<Improvement>) {
    use inference::aggregates::{iqm_interval, probability_of_improvement};
    let cells = curricula_by_cell(data);
    let (mut reliable, mut improvement) = (Vec::new(), Vec::new());
    for ((variant, object, tactile, lr), curricula) in &cells {
        for metric in RELIABLE_METRICS {
            let mi = SummaryMetrics::NAMES.iter().position(|n| *n == metric).unwrap_or(0);
            let values: Vec<Vec<f64>> = curricula
                .iter()
                .map(|(_, seeds)| seeds.values().filter_map(|v| v.values()[mi]).map(|v| if metric == "rotations" { v.max(0.0) } else { v }).collect())
                .collect();
            for ((curriculum, _), v) in curricula.iter().zip(&values) {
                let r = iqm_interval(v, RELIABLE_RESAMPLES, RELIABLE_SEED, 0.95);
                reliable.push(Reliable {
                    variant: variant.clone(),
                    object: object.clone(),
                    tactile: tactile.clone(),
                    lr_schedule: lr.clone(),
                    metric,
                    curriculum: curriculum.clone(),
                    n: v.len(),
                    iqm: r.map(|r| r.0),
                    interval: r.map(|r| [r.1, r.2]),
                });
            }
            for i in 0..curricula.len() {
                for j in i + 1..curricula.len() {
                    let p = probability_of_improvement(&values[i], &values[j], RELIABLE_RESAMPLES, RELIABLE_SEED, 0.95);
                    improvement.push(Improvement {
                        variant: variant.clone(),
                        object: object.clone(),
                        tactile: tactile.clone(),
                        lr_schedule: lr.clone(),
                        metric,
                        a: curricula[i].0.clone(),
                        b: curricula[j].0.clone(),
                        probability: p.map(|p| p.0),
                        interval: p.map(|p| [p.1, p.2]),
                    });
                }
            }
        }
    }
    (reliable, improvement)
}

/// One curriculum's trials in a cell: seed → the summary's metrics at the last episode.
type BySeed = BTreeMap<i64, SummaryMetrics>;

/// The entry of `list` that `is` picks, or `new()` pushed at its end: entries stay in the order
/// they were first seen (the queue's order, for curricula and tactile modes).
fn find_or_push<T>(list: &mut Vec<T>, is: impl Fn(&T) -> bool, new: impl FnOnce() -> T) -> &mut T {
    let i = match list.iter().position(is) {
        Some(i) => i,
        None => {
            list.push(new());
            list.len() - 1
        }
    };
    &mut list[i]
}

/// The trials that reached the last episode, with their metrics there (rotations clipped at 0).
fn finished(data: &SweepData) -> impl Iterator<Item = (&TrialFinal, SummaryMetrics)> {
    let last = data.meta.episodes;
    data.trials.iter().filter_map(move |t| {
        let m = t.latest.filter(|_| t.last_episode == last)?;
        Some((t, SummaryMetrics { rotations: m.rotations.max(0.0), ..m }))
    })
}

/// Metric `mi` of `a` minus the same seed's of `b`, over the seeds both have it for.
fn paired_differences(a: &BySeed, b: &BySeed, mi: usize) -> Vec<f64> {
    a.iter().filter_map(|(seed, x)| Some(x.values()[mi]? - b.get(seed)?.values()[mi]?)).collect()
}

/// (variant, object, tactile, lr schedule): where curricula are compared with each other.
type CellKey = (String, String, String, String);

/// One-way ANOVA of curriculum and paired-by-seed differences between curricula, per
/// object × tactile × lr schedule and metric, over trials that reached the last episode (for the
/// grasp, those of them that measured it).
/// The finished trials' last-episode metrics by cell (variant, object, tactile, schedule), then
/// by curriculum in queue order, then by seed.
fn curricula_by_cell(data: &SweepData) -> BTreeMap<CellKey, Vec<(String, BySeed)>> {
    let mut cells: BTreeMap<CellKey, Vec<(String, BySeed)>> = BTreeMap::new();
    for (t, m) in finished(data) {
        let f = &t.factors;
        let cell = cells.entry((f.variant.clone(), f.object.clone(), f.tactile.clone(), f.lr_schedule.clone())).or_default();
        let (_, seeds) = find_or_push(cell, |(c, _)| *c == f.curriculum, || (f.curriculum.clone(), BTreeMap::new()));
        seeds.insert(f.seed, m);
    }
    cells
}

fn tests_at_last_episode(data: &SweepData) -> (Vec<Anova>, Vec<Paired>) {
    let cells = curricula_by_cell(data);
    let mut anova = Vec::new();
    let mut paired = Vec::new();
    for (key, curricula) in &cells {
        for (mi, &metric) in SummaryMetrics::NAMES.iter().enumerate() {
            anova.extend(one_way(key, curricula, mi, metric));
            paired.extend(curriculum_pairs(key, curricula, mi, metric));
        }
    }
    (anova, paired)
}

/// The one-way ANOVA of metric `mi` over the curricula of one cell that measured it; None when
/// no trial of the cell did (a grasp in rows of older workers).
fn one_way(key: &CellKey, curricula: &[(String, BySeed)], mi: usize, metric: &'static str) -> Option<Anova> {
    let (variant, object, tactile, lr) = key;
    let groups: Vec<Vec<f64>> =
        curricula.iter().map(|(_, seeds)| seeds.values().filter_map(|v| v.values()[mi]).collect::<Vec<f64>>()).filter(|g| !g.is_empty()).collect();
    if groups.is_empty() {
        return None;
    }
    let (f, p) = one_way_anova(&groups).map_or((None, None), |(f, p)| (Some(f), Some(p)));
    Some(Anova {
        variant: variant.clone(),
        object: object.clone(),
        tactile: tactile.clone(),
        lr_schedule: lr.clone(),
        metric,
        groups: groups.len(),
        n: groups.iter().map(Vec::len).sum(),
        f,
        p,
    })
}

/// Every pair of curricula of one cell compared by seed on metric `mi`, Holm-corrected as one
/// family.
fn curriculum_pairs(key: &CellKey, curricula: &[(String, BySeed)], mi: usize, metric: &'static str) -> Vec<Paired> {
    let (variant, object, tactile, lr) = key;
    let mut family = Vec::new();
    for (i, (a, a_seeds)) in curricula.iter().enumerate() {
        for (b, b_seeds) in &curricula[i + 1..] {
            let diffs = paired_differences(a_seeds, b_seeds, mi);
            if diffs.is_empty() {
                continue;
            }
            family.push(Paired {
                variant: variant.clone(),
                object: object.clone(),
                tactile: tactile.clone(),
                lr_schedule: lr.clone(),
                metric,
                a: a.clone(),
                b: b.clone(),
                difference: Describe::of(&diffs),
                p: paired_t_p(&diffs),
                p_holm: None,
            });
        }
    }
    let adjusted = holm(&family.iter().map(|p| p.p).collect::<Vec<_>>());
    for (p, adj) in family.iter_mut().zip(adjusted) {
        p.p_holm = adj;
    }
    family
}

/// (variant, object, lr schedule): where curriculum and tactile mode are crossed.
type DesignKey = (String, String, String);

/// One curriculum's tactile modes: mode → seed → metrics, modes in queue order.
type Modes = Vec<(String, BySeed)>;

/// Curriculum × tactile at the last episode, per variant × object × lr schedule: the two-way
/// ANOVA over the seeds that finished in every curriculum and tactile mode (so the design is
/// balanced), and No-tactile minus each other mode paired by seed, per curriculum.
fn tactile_tests_at_last_episode(data: &SweepData) -> (Vec<Anova2>, Vec<TactilePaired>) {
    // Curricula in queue order, each with its modes.
    let mut grids: BTreeMap<DesignKey, Vec<(String, Modes)>> = BTreeMap::new();
    for (t, m) in finished(data) {
        let f = &t.factors;
        let grid = grids.entry((f.variant.clone(), f.object.clone(), f.lr_schedule.clone())).or_default();
        let (_, modes) = find_or_push(grid, |(c, _)| *c == f.curriculum, || (f.curriculum.clone(), Vec::new()));
        let (_, seeds) = find_or_push(modes, |(mode, _)| *mode == f.tactile, || (f.tactile.clone(), BTreeMap::new()));
        seeds.insert(f.seed, m);
    }
    let mut anova2 = Vec::new();
    let mut tactile_paired = Vec::new();
    for (key, grid) in &grids {
        let design = Balanced::of(grid);
        for (mi, &metric) in SummaryMetrics::NAMES.iter().enumerate() {
            anova2.extend(two_way(key, &design, mi, metric));
            tactile_paired.extend(none_minus_others(key, grid, mi, metric));
        }
    }
    (anova2, tactile_paired)
}

/// The balanced part of a curriculum × tactile grid: the curricula with finished trials in
/// every mode (a running sweep has some cells still empty) and the seeds present in every one
/// of their cells.
struct Balanced<'a> {
    modes: Vec<&'a str>,
    curricula: Vec<&'a Modes>,
    seeds: Vec<i64>,
}

impl<'a> Balanced<'a> {
    fn of(grid: &'a [(String, Modes)]) -> Self {
        let mut modes: Vec<&str> = Vec::new();
        for (mode, _) in grid.iter().flat_map(|(_, ms)| ms) {
            find_or_push(&mut modes, |m| *m == mode.as_str(), || mode.as_str());
        }
        let has = |ms: &Modes, mode: &str, seed: Option<&i64>| ms.iter().any(|(m, s)| m == mode && seed.is_none_or(|seed| s.contains_key(seed)));
        let curricula: Vec<&Modes> = grid.iter().map(|(_, ms)| ms).filter(|ms| modes.iter().all(|m| has(ms, m, None))).collect();
        let first_cell = curricula.first().and_then(|ms| ms.first()).map(|(_, s)| s.keys().copied().collect::<Vec<_>>());
        let seeds = first_cell
            .unwrap_or_default()
            .into_iter()
            .filter(|seed| curricula.iter().all(|ms| modes.iter().all(|m| has(ms, m, Some(seed)))))
            .collect();
        Balanced { modes, curricula, seeds }
    }

    /// Metric `mi` as cells[curriculum][mode][seed], over the seeds whose trials measured it in
    /// every cell (all of the design's but for the grasp), and how many those are.
    fn cells(&self, mi: usize) -> (Vec<Vec<Vec<f64>>>, usize) {
        let value = |ms: &Modes, mode: &str, seed: &i64| ms.iter().find(|(m, _)| m == mode).expect("every mode present").1[seed].values()[mi];
        let seeds: Vec<&i64> =
            self.seeds.iter().filter(|s| self.curricula.iter().all(|ms| self.modes.iter().all(|m| value(ms, m, s).is_some()))).collect();
        let cell = |ms: &Modes, mode: &str| -> Vec<f64> { seeds.iter().filter_map(|s| value(ms, mode, s)).collect() };
        let cells = self.curricula.iter().map(|ms| self.modes.iter().map(|m| cell(ms, m)).collect()).collect();
        (cells, seeds.len())
    }
}

/// The two-way ANOVA's three effects on metric `mi`, if the balanced design allows one.
fn two_way(key: &DesignKey, design: &Balanced, mi: usize, metric: &'static str) -> Vec<Anova2> {
    let (variant, object, lr) = key;
    let (cells, seeds) = design.cells(mi);
    let Some(r) = two_way_anova(&cells) else { return Vec::new() };
    let df_error = r.df_error;
    [("curriculum", r.a), ("tactile", r.b), ("interaction", r.interaction)]
        .into_iter()
        .map(|(effect, e)| Anova2 {
            variant: variant.clone(),
            object: object.clone(),
            lr_schedule: lr.clone(),
            metric,
            effect,
            df: e.df,
            df_error,
            f: e.f,
            p: e.p,
            partial_eta_sq: e.partial_eta_sq,
            seeds,
        })
        .collect()
}

/// No-tactile minus each other mode on metric `mi`, paired by seed, for each curriculum.
fn none_minus_others(key: &DesignKey, grid: &[(String, Modes)], mi: usize, metric: &'static str) -> Vec<TactilePaired> {
    let (variant, object, lr) = key;
    let mut out = Vec::new();
    for (curriculum, modes) in grid {
        let Some((_, none)) = modes.iter().find(|(m, _)| m == "none") else { continue };
        for (mode, other) in modes.iter().filter(|(m, _)| m != "none") {
            let diffs = paired_differences(none, other, mi);
            if diffs.is_empty() {
                continue;
            }
            out.push(TactilePaired {
                variant: variant.clone(),
                object: object.clone(),
                lr_schedule: lr.clone(),
                curriculum: curriculum.clone(),
                metric,
                a: "none".to_string(),
                b: mode.clone(),
                difference: Describe::of(&diffs),
                p: paired_t_p(&diffs),
            });
        }
    }
    out
}

/// The figures' input, from the same data as the summary plus per-episode lift bands read at
/// the sweep's finer point interval. A sweep with variants is drawn one variant at a time:
/// `variant`, or the first in queue order.
pub async fn figure_data(store: &Store, sweep: SweepId, variant: Option<&str>) -> StoreResult<figures::FigureData> {
    let meta = store.sweep_meta(sweep).await?;
    let mut trials = store.trials_of(sweep).await?;
    let mut variants: Vec<String> = Vec::new();
    for t in &trials {
        if !variants.contains(&t.factors.variant) {
            variants.push(t.factors.variant.clone());
        }
    }
    let chosen = match variant {
        Some(v) if !variants.iter().any(|k| k == v) => {
            return Err(StoreError::field("variant", format!("no variant {v:?} in this sweep; it has {variants:?}")));
        }
        Some(v) => v.to_string(),
        None => variants.first().cloned().unwrap_or_default(),
    };
    trials.retain(|t| t.factors.variant == chosen);
    let sweep_name = if variants.len() > 1 { format!("{} — variant {chosen}", meta.name) } else { meta.name.clone() };
    let points = store.points(&meta, meta.default_every()).await?;
    let by_id: HashMap<_, &TrialRow> = trials.iter().map(|t| (t.id, t)).collect();
    let point = |t: &TrialRow, episode: u32, m: SummaryMetrics| t.factors.point(t.id, episode, m);
    let mut checkpoints: Vec<TrialPoint> = points.iter().filter_map(|p| by_id.get(&p.trial_id).map(|t| point(t, p.episode, p.metrics))).collect();
    checkpoints.sort_by_key(|p| (p.trial_id, p.episode));
    // While the sweep runs, each trial's latest episode is its "final" so far (the figures say
    // so); once it has ended, only trials that reached the last episode are final points, so
    // a trial that failed half-way is not drawn as an end point.
    let running = meta.state.is_open();
    let finals = trials
        .iter()
        .filter(|t| running || t.last_episode == i64::from(meta.episodes))
        .filter_map(|t| t.latest.as_ref().map(|m| point(t, m.episode, SummaryMetrics::of(m))))
        .collect();

    let fine = store.points(&meta, meta.point_every.max(1)).await?;
    let mut bands: BTreeMap<(i64, u32), (u64, f64, f64)> = BTreeMap::new();
    let mut first_of_cell: HashMap<i64, &TrialRow> = HashMap::new();
    for t in &trials {
        first_of_cell.entry(t.cell).or_insert(t);
    }
    for p in &fine {
        let Some(t) = by_id.get(&p.trial_id) else { continue };
        let s = bands.entry((t.cell, p.episode)).or_default();
        s.0 += 1;
        s.1 += p.metrics.mean_lift_mm;
        s.2 += p.metrics.mean_lift_mm * p.metrics.mean_lift_mm;
    }
    let lift_bands = bands
        .into_iter()
        .map(|((g, episode), (n, sum, sq))| {
            let t = first_of_cell[&g];
            let d = Describe::from_sums(n, sum, sq);
            figures::EpisodeBand {
                curriculum: t.factors.curriculum.clone(),
                tactile: t.factors.tactile.clone(),
                object: t.factors.object.clone(),
                lr_schedule: t.factors.lr_schedule.clone(),
                episode,
                count: n,
                mean_lift_mm: d.mean,
                sd_lift_mm: d.sd,
                desired_lift_mm: t.factors.desired_lift_mm,
            }
        })
        .collect();
    Ok(figures::FigureData {
        sweep_name,
        complete: !meta.state.is_open(),
        episodes_total: meta.episodes,
        switch_after_episodes: meta.switch_after.clone(),
        trial_switches: store.adaptive_switches(sweep, Some(&chosen)).await?,
        checkpoints,
        finals,
        lift_bands,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_always_include_the_last_episode() {
        assert_eq!(checkpoints(250, 2000), [250, 500, 750, 1000, 1250, 1500, 1750, 2000]);
        assert_eq!(checkpoints(4, 10), [4, 8, 10]);
    }
}
