//! The sweep summary of SPEC §6.1 and the figures' data, computed from the per-trial
//! checkpoint points written at ingestion (`trial_points`), never from a scan of all episodes.
//!
//! Completed rotations are clipped at 0 before averaging, as the figures do (SPEC §5).

use std::collections::{BTreeMap, HashMap};

use experiment::stats::Describe;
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
    pub rotations_clipped_at_zero: bool,
    pub groups: Vec<Group>,
    /// Each trial at its latest episode (the figures' type: one definition of a trial point).
    pub finals: Vec<TrialPoint>,
    pub anova: Vec<Anova>,
    pub paired: Vec<Paired>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Group {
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
}

#[derive(Debug, Clone, Serialize)]
pub struct Anova {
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
    pub object: String,
    pub tactile: String,
    pub lr_schedule: String,
    pub metric: &'static str,
    pub a: String,
    pub b: String,
    /// Of a − b over the seeds both curricula finished.
    pub difference: Describe,
}

/// Everything read from the store for one sweep's summary.
pub struct SweepData {
    pub meta: SweepMeta,
    pub every: u32,
    pub trials: Vec<TrialFinal>,
    pub cells: Vec<CellSums>,
}

fn resolve_every(meta: &SweepMeta, every: Option<u32>) -> StoreResult<u32> {
    match every {
        None => Ok(meta.default_every()),
        Some(0) => Err(StoreError::field("every", "must be at least 1")),
        Some(e) if e > meta.episodes => Err(StoreError::field("every", format!("must be at most the trial length {}", meta.episodes))),
        Some(e) => Ok(e),
    }
}

pub async fn load(store: &Store, sweep: SweepId, every: Option<u32>) -> StoreResult<SweepData> {
    let meta = store.sweep_meta(sweep).await?;
    let every = resolve_every(&meta, every)?;
    let trials = store.trial_finals(sweep).await?;
    let cells = store.cell_sums(&meta, every).await?;
    Ok(SweepData { meta, every, trials, cells })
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
                object: t.factors.object.clone(),
                tactile: t.factors.tactile.clone(),
                curriculum: t.factors.curriculum.clone(),
                lr_schedule: t.factors.lr_schedule.clone(),
                points: sums
                    .iter()
                    .map(|c| {
                        let d = |sum: f64, sq: f64| Describe::from_sums(c.count, sum, sq);
                        let (s, q) = (&c.sum, &c.sum_sq);
                        GroupPoint {
                            episode: c.episode,
                            lift_success_pct: d(s.lift_success_pct, q.lift_success_pct),
                            mean_lift_mm: d(s.mean_lift_mm, q.mean_lift_mm),
                            rotations: d(s.rotations, q.rotations),
                            cumulative_reward: d(s.cumulative_reward, q.cumulative_reward),
                        }
                    })
                    .collect(),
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
    Summary {
        sweep_id: meta.id,
        name: meta.name.clone(),
        state: meta.state,
        every: data.every,
        episodes_total: meta.episodes,
        checkpoints: cps,
        switch_after_episodes: meta.switch_after.clone(),
        rotations_clipped_at_zero: true,
        groups,
        finals,
        anova,
        paired,
    }
}

/// One curriculum's trials in a cell: seed → the summary's metrics at the last episode.
type BySeed = BTreeMap<i64, SummaryMetrics>;

/// One-way ANOVA of curriculum and paired-by-seed differences between curricula, per
/// object × tactile × lr schedule, over trials that reached the last episode.
fn tests_at_last_episode(data: &SweepData) -> (Vec<Anova>, Vec<Paired>) {
    let last = data.meta.episodes;
    let mut cells: BTreeMap<(String, String, String), Vec<(String, BySeed)>> = BTreeMap::new();
    for t in &data.trials {
        let Some(m) = t.latest.filter(|_| t.last_episode == last) else { continue };
        let cell = cells.entry((t.factors.object.clone(), t.factors.tactile.clone(), t.factors.lr_schedule.clone())).or_default();
        let idx = match cell.iter().position(|(c, _)| *c == t.factors.curriculum) {
            Some(i) => i,
            None => {
                cell.push((t.factors.curriculum.clone(), BTreeMap::new()));
                cell.len() - 1
            }
        };
        cell[idx].1.insert(t.factors.seed, SummaryMetrics { rotations: m.rotations.max(0.0), ..m });
    }
    let mut anova = Vec::new();
    let mut paired = Vec::new();
    for ((object, tactile, lr), curricula) in &cells {
        for (mi, &metric) in SummaryMetrics::NAMES.iter().enumerate() {
            let groups: Vec<Vec<f64>> = curricula.iter().map(|(_, seeds)| seeds.values().map(|v| v.values()[mi]).collect()).collect();
            let (f, p) = one_way_anova(&groups).map_or((None, None), |(f, p)| (Some(f), Some(p)));
            anova.push(Anova {
                object: object.clone(),
                tactile: tactile.clone(),
                lr_schedule: lr.clone(),
                metric,
                groups: groups.len(),
                n: groups.iter().map(Vec::len).sum(),
                f,
                p,
            });
            for i in 0..curricula.len() {
                for j in i + 1..curricula.len() {
                    let diffs: Vec<f64> =
                        curricula[i].1.iter().filter_map(|(seed, a)| curricula[j].1.get(seed).map(|b| a.values()[mi] - b.values()[mi])).collect();
                    if diffs.is_empty() {
                        continue;
                    }
                    paired.push(Paired {
                        object: object.clone(),
                        tactile: tactile.clone(),
                        lr_schedule: lr.clone(),
                        metric,
                        a: curricula[i].0.clone(),
                        b: curricula[j].0.clone(),
                        difference: Describe::of(&diffs),
                    });
                }
            }
        }
    }
    (anova, paired)
}

/// One-way ANOVA: (F, p). None with fewer than two groups, or no residual degrees of freedom,
/// or no variance at all.
pub fn one_way_anova(groups: &[Vec<f64>]) -> Option<(f64, f64)> {
    let groups: Vec<&Vec<f64>> = groups.iter().filter(|g| !g.is_empty()).collect();
    let k = groups.len();
    let n: usize = groups.iter().map(|g| g.len()).sum();
    if k < 2 || n <= k {
        return None;
    }
    let grand = groups.iter().flat_map(|g| g.iter()).sum::<f64>() / n as f64;
    let mut ss_between = 0.0;
    let mut ss_within = 0.0;
    for g in &groups {
        let m = g.iter().sum::<f64>() / g.len() as f64;
        ss_between += g.len() as f64 * (m - grand) * (m - grand);
        ss_within += g.iter().map(|x| (x - m) * (x - m)).sum::<f64>();
    }
    let df1 = (k - 1) as f64;
    let df2 = (n - k) as f64;
    if ss_within <= 0.0 {
        return if ss_between > 0.0 { Some((f64::INFINITY, 0.0)) } else { None };
    }
    let f = (ss_between / df1) / (ss_within / df2);
    // P(F' > f) = I_{df2/(df2 + df1 f)}(df2/2, df1/2).
    let p = regularized_incomplete_beta(df2 / 2.0, df1 / 2.0, df2 / (df2 + df1 * f));
    Some((f, p.clamp(0.0, 1.0)))
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos approximation (g = 7, n = 9), accurate to ~1e-15 for x > 0.
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// I_x(a, b) by the continued fraction (Numerical Recipes' betacf).
pub fn regularized_incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-14 {
            break;
        }
    }
    h
}

/// The figures' input, from the same data as the summary plus per-episode lift bands read at
/// the sweep's finer point interval.
pub async fn figure_data(store: &Store, sweep: SweepId) -> StoreResult<figures::FigureData> {
    let meta = store.sweep_meta(sweep).await?;
    let trials = store.trials_of(sweep).await?;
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
        sweep_name: meta.name.clone(),
        complete: !meta.state.is_open(),
        episodes_total: meta.episodes,
        switch_after_episodes: meta.switch_after.clone(),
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

    #[test]
    fn anova_matches_a_hand_computed_example() {
        // Groups {1,2,3}, {4,5,6}: SSB = 13.5 (df 1), SSW = 4 (df 4), F = 13.5.
        let (f, p) = one_way_anova(&[vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]).unwrap();
        assert!((f - 13.5).abs() < 1e-12);
        // For F(1, 4) = 13.5, p = 0.02131 (a t-test with t = sqrt(13.5) on 4 df).
        assert!((p - 0.02131).abs() < 1e-4, "{p}");
        assert!(one_way_anova(&[vec![1.0, 2.0]]).is_none());
    }
}
