//! The sweep summary of SPEC §6.1 and the figures' data, computed from the per-trial
//! checkpoint points written at ingestion (`trial_points`), never from a scan of all episodes.
//!
//! Completed rotations are clipped at 0 before averaging, as the figures do (SPEC §5).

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
    /// Seeds per cell used.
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
                variant: t.factors.variant.clone(),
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
    let (anova2, tactile_paired) = tactile_tests_at_last_episode(data);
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
        anova2,
        tactile_paired,
    }
}

/// One curriculum's trials in a cell: seed → the summary's metrics at the last episode.
type BySeed = BTreeMap<i64, SummaryMetrics>;

/// One-way ANOVA of curriculum and paired-by-seed differences between curricula, per
/// object × tactile × lr schedule, over trials that reached the last episode.
fn tests_at_last_episode(data: &SweepData) -> (Vec<Anova>, Vec<Paired>) {
    let last = data.meta.episodes;
    let mut cells: BTreeMap<(String, String, String, String), Vec<(String, BySeed)>> = BTreeMap::new();
    for t in &data.trials {
        let Some(m) = t.latest.filter(|_| t.last_episode == last) else { continue };
        let f = &t.factors;
        let cell = cells.entry((f.variant.clone(), f.object.clone(), f.tactile.clone(), f.lr_schedule.clone())).or_default();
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
    for ((variant, object, tactile, lr), curricula) in &cells {
        for (mi, &metric) in SummaryMetrics::NAMES.iter().enumerate() {
            let groups: Vec<Vec<f64>> = curricula.iter().map(|(_, seeds)| seeds.values().map(|v| v.values()[mi]).collect()).collect();
            let (f, p) = one_way_anova(&groups).map_or((None, None), |(f, p)| (Some(f), Some(p)));
            anova.push(Anova {
                variant: variant.clone(),
                object: object.clone(),
                tactile: tactile.clone(),
                lr_schedule: lr.clone(),
                metric,
                groups: groups.len(),
                n: groups.iter().map(Vec::len).sum(),
                f,
                p,
            });
            let family_start = paired.len();
            for i in 0..curricula.len() {
                for j in i + 1..curricula.len() {
                    let diffs: Vec<f64> =
                        curricula[i].1.iter().filter_map(|(seed, a)| curricula[j].1.get(seed).map(|b| a.values()[mi] - b.values()[mi])).collect();
                    if diffs.is_empty() {
                        continue;
                    }
                    paired.push(Paired {
                        variant: variant.clone(),
                        object: object.clone(),
                        tactile: tactile.clone(),
                        lr_schedule: lr.clone(),
                        metric,
                        a: curricula[i].0.clone(),
                        b: curricula[j].0.clone(),
                        difference: Describe::of(&diffs),
                        p: paired_t_p(&diffs),
                        p_holm: None,
                    });
                }
            }
            let family = &mut paired[family_start..];
            let adjusted = holm(&family.iter().map(|p| p.p).collect::<Vec<_>>());
            for (p, adj) in family.iter_mut().zip(adjusted) {
                p.p_holm = adj;
            }
        }
    }
    (anova, paired)
}

/// Curriculum × tactile at the last episode, per variant × object × lr schedule: the two-way
/// ANOVA over the seeds that finished in every curriculum and tactile mode (so the design is
/// balanced), and No-tactile minus each other mode paired by seed, per curriculum.
fn tactile_tests_at_last_episode(data: &SweepData) -> (Vec<Anova2>, Vec<TactilePaired>) {
    let last = data.meta.episodes;
    // (variant, object, lr) → curriculum → tactile → seed → metrics; curricula and modes in
    // queue order.
    type Grid = Vec<(String, Vec<(String, BySeed)>)>;
    let mut grids: BTreeMap<(String, String, String), Grid> = BTreeMap::new();
    for t in &data.trials {
        let Some(m) = t.latest.filter(|_| t.last_episode == last) else { continue };
        let f = &t.factors;
        let grid = grids.entry((f.variant.clone(), f.object.clone(), f.lr_schedule.clone())).or_default();
        let ci = grid.iter().position(|(c, _)| *c == f.curriculum).unwrap_or_else(|| {
            grid.push((f.curriculum.clone(), Vec::new()));
            grid.len() - 1
        });
        let modes = &mut grid[ci].1;
        let ti = modes.iter().position(|(m, _)| *m == f.tactile).unwrap_or_else(|| {
            modes.push((f.tactile.clone(), BTreeMap::new()));
            modes.len() - 1
        });
        modes[ti].1.insert(f.seed, SummaryMetrics { rotations: m.rotations.max(0.0), ..m });
    }
    let mut anova2 = Vec::new();
    let mut tactile_paired = Vec::new();
    for ((variant, object, lr), grid) in &grids {
        let mut modes: Vec<String> = Vec::new();
        for (_, ms) in grid {
            for (m, _) in ms {
                if !modes.contains(m) {
                    modes.push(m.clone());
                }
            }
        }
        // Only curricula that have finished trials in every mode take part in the two-way
        // design (a running sweep has some cells still empty); seeds present in every cell.
        let complete: Vec<&(String, Vec<(String, BySeed)>)> = grid.iter().filter(|(_, ms)| modes.iter().all(|m| ms.iter().any(|(mm, _)| mm == m))).collect();
        let seeds: Vec<i64> = complete
            .first()
            .and_then(|(_, ms)| ms.first())
            .map(|(_, s)| s.keys().copied().collect::<Vec<_>>())
            .unwrap_or_default()
            .into_iter()
            .filter(|seed| complete.iter().all(|(_, ms)| modes.iter().all(|m| ms.iter().any(|(mm, s)| mm == m && s.contains_key(seed)))))
            .collect();
        for (mi, &metric) in SummaryMetrics::NAMES.iter().enumerate() {
            let cells: Vec<Vec<Vec<f64>>> = complete
                .iter()
                .map(|(_, ms)| {
                    modes
                        .iter()
                        .map(|m| {
                            let by_seed = &ms.iter().find(|(mm, _)| mm == m).expect("every mode present").1;
                            seeds.iter().map(|s| by_seed[s].values()[mi]).collect()
                        })
                        .collect()
                })
                .collect();
            if let Some(r) = two_way_anova(&cells) {
                for (effect, e) in [("curriculum", r.a), ("tactile", r.b), ("interaction", r.interaction)] {
                    anova2.push(Anova2 {
                        variant: variant.clone(),
                        object: object.clone(),
                        lr_schedule: lr.clone(),
                        metric,
                        effect,
                        df: e.df,
                        df_error: r.df_error,
                        f: e.f,
                        p: e.p,
                        partial_eta_sq: e.partial_eta_sq,
                        seeds: seeds.len(),
                    });
                }
            }
            for (curriculum, ms) in grid {
                let Some((_, none)) = ms.iter().find(|(m, _)| m == "none") else { continue };
                for (mode, other) in ms.iter().filter(|(m, _)| m != "none") {
                    let diffs: Vec<f64> = none.iter().filter_map(|(seed, a)| other.get(seed).map(|b| a.values()[mi] - b.values()[mi])).collect();
                    if diffs.is_empty() {
                        continue;
                    }
                    tactile_paired.push(TactilePaired {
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
        }
    }
    (anova2, tactile_paired)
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
