//! Registered hypotheses on the coordinator: the claims of a sweep, computed from its finished
//! trials' rows by `inference::claims::evaluate` whenever they are asked for, and the looks —
//! when a sweep with a design is done, the coordinator evaluates it and, if a hypothesis is still
//! open and a look remains, adds the next look's seeds for the cells the open hypotheses need.
//!
//! **Architecture Invariant:** the claims are a pure function of the stored rows and the
//! registered definition: nothing about a look is stored but the seeds it added (the sweep's
//! `seed_blocks`), so any coordinator serving a copy of the database gives the same answer.

use std::fmt::Write as _;

use experiment::hypothesis::{Cells, Correction, Levels, Spending};
use experiment::sweep::{SeedBlock, SweepDef};
use inference::claims::{evaluate, trial_values, Claims, Finished, Verdict};
use serde::Serialize;

use crate::model::{SweepId, SweepState};
use crate::store::{Store, StoreError, StoreResult};

/// `GET /api/sweeps/{id}/claims`: the registration, the design and every hypothesis's claim.
#[derive(Debug, Clone, Serialize)]
pub struct SweepClaims {
    pub sweep_id: SweepId,
    pub name: String,
    pub state: SweepState,
    pub registration: Option<experiment::hypothesis::Registration>,
    pub design: experiment::hypothesis::Design,
    /// Trials finished and used.
    pub trials_done: usize,
    #[serde(flatten)]
    pub claims: Claims,
}

/// The sweep's levels, as its hypotheses name them.
pub fn levels_of(def: &SweepDef) -> Levels {
    let variants: Vec<String> = def.variants.iter().map(|v| v.name.clone()).collect();
    Levels::new(&def.curricula, &def.tactile, &def.objects, &def.lr_schedules, &variants)
}

/// The claims of sweep `id` from its rows (409 when it registers no hypotheses; 404 when there is no such sweep).
pub async fn claims(store: &Store, id: SweepId) -> StoreResult<SweepClaims> {
    let (state, def) = store.sweep_definition(id).await?;
    let Some(design) = def.design.clone() else {
        return Err(StoreError::Conflict(format!("sweep {id} registers no hypotheses: it has no claims")));
    };
    // Only the episodes some hypothesis reads: its windows (or, for episodes to the band, all
    // after the first switch), merged into ranges.
    let ranges = episode_ranges(&def);
    let mut finished = Vec::new();
    for (trial, spec) in store.done_trial_specs(id).await? {
        let mut rows = Vec::new();
        for &(first, last) in &ranges {
            rows.extend(store.episodes_between(trial, first, last).await?);
        }
        finished.push(Finished { cell: Cells::of(&spec), seed: spec.seed, values: trial_values(&def.hypotheses, &spec, &rows) });
    }
    let trials_done = finished.len();
    let (name, registration) = (def.name.clone(), def.registration.clone());
    let registered = design.clone();
    let claims = tokio::task::spawn_blocking(move || {
        let levels = levels_of(&def);
        evaluate(&def.hypotheses, &registered, &levels, &def.all_seeds(), &finished)
    })
    .await
    .map_err(|e| StoreError::Corrupt(format!("evaluating the claims: {e}")))?;
    Ok(SweepClaims { sweep_id: id, name, state, registration, design, trials_done, claims })
}

/// The episode ranges the sweep's hypotheses read, merged and sorted.
fn episode_ranges(def: &SweepDef) -> Vec<(u32, u32)> {
    let switch = def.switch_after_episodes().first().copied().unwrap_or(0);
    let mut ranges: Vec<(u32, u32)> = Vec::new();
    for h in &def.hypotheses {
        if h.metric == experiment::hypothesis::EPISODES_TO_BAND {
            ranges.push((switch + 1, def.episodes));
        }
        ranges.extend(h.episodes.iter().chain(&h.baseline_episodes).map(|w| (w[0], w[1])));
    }
    ranges.sort_unstable();
    let mut merged: Vec<(u32, u32)> = Vec::new();
    for (first, last) in ranges {
        match merged.last_mut() {
            Some(m) if first <= m.1.saturating_add(1) => m.1 = m.1.max(last),
            _ => merged.push((first, last)),
        }
    }
    merged
}

/// If sweep `id` is done, registers hypotheses and one is still open before its last look: adds
/// the next look's seeds (after the sweep's largest) for the cells the open hypotheses need.
/// Idempotent: a look's seeds are added once however often it is called. The trials added.
pub async fn advance(store: &Store, id: SweepId, now: f64) -> StoreResult<u64> {
    let (state, def) = store.sweep_definition(id).await?;
    let Some(design) = def.design.as_ref() else { return Ok(0) };
    if state != SweepState::Done {
        return Ok(0);
    }
    let answer = claims(store, id).await?;
    let Some(next) = answer.claims.next else { return Ok(0) };
    // Look k (1-based) was reached with k − 1 blocks; its block is the k-th.
    let blocks_before = next.look - 2;
    if def.seed_blocks.len() != blocks_before {
        return Ok(0);
    }
    let count = (design.looks[next.look - 1] - design.looks[next.look - 2]) as u64;
    let largest = def.all_seeds().into_iter().max().unwrap_or(0);
    let block = SeedBlock { seeds: (largest + 1..=largest + count).collect(), cells: next.cells.clone() };
    let added = store.add_seed_block(id, blocks_before, block, now).await?;
    if added > 0 {
        let open: Vec<&str> = answer.claims.claims.iter().filter(|c| c.verdict == Verdict::Undecided).map(|c| c.id.as_str()).collect();
        tracing::info!(sweep = id.0, look = next.look - 1, next_seeds = count, cells = next.cells.len(), trials = added, open = ?open, "look reached; seeds added for the open hypotheses");
    }
    Ok(added)
}

/// Every done sweep with a design, advanced (at startup: a look reached while the coordinator was down).
pub async fn advance_all(store: &Store, now: f64) {
    match store.done_sweeps_with_design().await {
        Ok(ids) => {
            for id in ids {
                if let Err(e) = advance(store, id, now).await {
                    tracing::warn!(sweep = id.0, error = %e, "could not evaluate the sweep's look");
                }
            }
        }
        Err(e) => tracing::warn!(error = %e, "could not list the sweeps with hypotheses"),
    }
}

fn verdict_text(v: Verdict) -> &'static str {
    match v {
        Verdict::Holds => "**holds**",
        Verdict::Opposite => "opposite",
        Verdict::Equivalent => "**equivalent**",
        Verdict::NotEquivalent => "not equivalent",
        Verdict::Futile => "futile",
        Verdict::Undecided => "undecided",
    }
}

fn num(x: f64) -> String {
    if !x.is_finite() {
        "–".to_string()
    } else if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:.1e}")
    } else {
        format!("{x:.3}")
    }
}

/// `claims.md`: the claims as a Markdown table, one row per hypothesis.
pub fn markdown(c: &SweepClaims) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# Claims of sweep {} ({})\n", c.sweep_id.0, c.name);
    if let Some(r) = &c.registration {
        let _ = writeln!(out, "Registered at {:.0} (Unix s), SHA-256 `{}`.", r.registered_at, r.sha256);
    }
    let d = &c.design;
    let looks: Vec<String> = c
        .claims
        .looks
        .iter()
        .map(|l| format!("{} seeds (z {}{})", l.seeds_per_cell, num(l.boundary_z), if l.reached { ", reached" } else { "" }))
        .collect();
    let _ = writeln!(
        out,
        "Design: two-sided α {}, {} correction, {} spending, futility below conditional power {}; looks {}. {} trials used; {} of {} hypotheses open.\n",
        d.alpha,
        match d.correction {
            Correction::Holm => "Holm",
            Correction::None => "no",
        },
        match d.spending {
            Spending::OBrienFleming => "O'Brien–Fleming",
            Spending::Pocock => "Pocock",
        },
        d.futility_below,
        looks.join(", "),
        c.trials_done,
        c.claims.open,
        c.claims.claims.len()
    );
    let _ = writeln!(out, "| id | says | verdict | look | n | effect [interval] | p | p (Holm) | z / boundary | seeds for 80 % power |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|");
    for h in &c.claims.claims {
        let (n, effect, p, z) = match &h.latest {
            Some(l) => {
                let s = &l.statistics;
                let interval = s.interval.map_or(String::new(), |[a, b]| format!(" [{}, {}] ({:.0} %)", num(a), num(b), 100.0 * s.interval_level));
                let z = if l.boundary_z.is_finite() { format!("{} / {}", num(s.z), num(l.boundary_z)) } else { format!("{} (interim)", num(s.z)) };
                (s.n.to_string(), format!("{}{interval}", num(s.effect)), num(s.p), z)
            }
            None => ("0".into(), "–".into(), "–".into(), "–".into()),
        };
        let power = h.latest.as_ref().and_then(|l| l.statistics.seeds_for_80pct_power).map_or("–".to_string(), |n| n.to_string());
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            h.id,
            h.says.replace('|', "\\|"),
            verdict_text(h.verdict),
            h.decided_at_look.map_or("–".to_string(), |k| k.to_string()),
            n,
            effect,
            p,
            h.p_adjusted.map_or("–".to_string(), num),
            z,
            power
        );
    }
    out
}

/// What `validate` says of a design: its looks with their boundaries (two-sided α, one
/// hypothesis: a hypothesis's own share under Holm is smaller), and the most seeds per cell.
#[derive(Debug, Clone, Serialize)]
pub struct DesignPreview {
    pub hypotheses: usize,
    pub alpha: f64,
    pub correction: experiment::hypothesis::Correction,
    pub spending: experiment::hypothesis::Spending,
    pub futility_below: f64,
    pub looks: Vec<LookPreview>,
    pub max_seeds_per_cell: u32,
    /// Trials if every cell ran to the last look (the sweep's largest possible size).
    pub trials_at_most: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LookPreview {
    pub seeds_per_cell: u32,
    pub information: f64,
    pub boundary_z: f64,
    pub boundary_p: f64,
}

pub fn preview(def: &SweepDef) -> Option<DesignPreview> {
    let d = def.design.as_ref()?;
    let max = d.max_seeds() as f64;
    let information: Vec<f64> = d.looks.iter().map(|&n| n as f64 / max).collect();
    let bounds = inference::sequential::boundaries(d.spending, d.alpha, &information).ok()?;
    let per_seed = def.expand().len() as u64 / def.seeds.len().max(1) as u64;
    Some(DesignPreview {
        hypotheses: def.hypotheses.len(),
        alpha: d.alpha,
        correction: d.correction,
        spending: d.spending,
        futility_below: d.futility_below,
        looks: d
            .looks
            .iter()
            .zip(information.iter().zip(&bounds))
            .map(|(&n, (&t, &c))| LookPreview { seeds_per_cell: n, information: t, boundary_z: c, boundary_p: inference::sequential::nominal_p(c) })
            .collect(),
        max_seeds_per_cell: d.max_seeds(),
        trials_at_most: per_seed * d.max_seeds() as u64,
    })
}
