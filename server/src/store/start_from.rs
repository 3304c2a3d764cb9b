//! Sweeps that start from another sweep's stored states (`experiment::sweep::StartFrom`): each
//! trial is matched, when the sweep is created or extended, with the trial of the other sweep
//! that computed the same first `episode` episodes (`TrialSpec::prefix_key`) and holds its
//! checkpoint after exactly that many; in the same transaction that trial's rows and replays up
//! to there become the new trial's, its summary points are rebuilt from those rows at the new
//! sweep's cadence, and a copy of the checkpoint (with the curriculum its header names: the source's own, or, for
//! a copy the source has not run on from yet, the one the copy names) is the
//! new trial's resume point. A worker then resumes it as it resumes a fork.

use std::collections::{BTreeSet, HashMap};

use experiment::sweep::{FieldError, StartFrom};
use experiment::TrialSpec;
use sqlx::SqliteConnection;

use super::{Store, StoreError, StoreResult, WriteTx};
use crate::model::{SweepId, TrialId};

/// A refusal names at most this many unmatched trials, then how many more there are.
const MAX_NAMED: usize = 10;

/// For each of `trials` (in order), the trial of sweep `from.sweep` it starts from; a trial
/// with none makes the whole answer a refusal naming `start_from` and why.
pub(super) async fn start_sources(conn: &mut SqliteConnection, from: StartFrom, trials: &[TrialSpec]) -> StoreResult<Vec<TrialId>> {
    let stored: Vec<(TrialId, String, Option<i64>)> = sqlx::query_as(
        "SELECT t.id, t.spec, c.episode FROM trials t LEFT JOIN checkpoints c ON c.trial_id = t.id WHERE t.sweep_id = ? ORDER BY t.idx",
    )
    .bind(from.sweep)
    .fetch_all(&mut *conn)
    .await?;
    if stored.is_empty() {
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = ?").bind(from.sweep).fetch_optional(&mut *conn).await?;
        let why = if exists.is_some() { "has no trials" } else { "does not exist" };
        return Err(StoreError::field("start_from.sweep", format!("sweep {} {why}", from.sweep)));
    }
    let k = from.episode;
    let mut by_key: HashMap<String, TrialId> = HashMap::new();
    let mut kept: BTreeSet<i64> = BTreeSet::new();
    for (id, spec, checkpoint) in stored {
        kept.extend(checkpoint);
        if checkpoint != Some(k as i64) {
            continue;
        }
        let spec: TrialSpec = serde_json::from_str(&spec).map_err(|e| StoreError::Corrupt(format!("stored spec of trial {id}: {e}")))?;
        if let Some(phases) = spec.phases_through(k) {
            by_key.entry(spec.prefix_key(phases)).or_insert(id);
        }
    }
    let mut sources = Vec::with_capacity(trials.len());
    let mut missing = Vec::new();
    for (idx, t) in trials.iter().enumerate() {
        let key = t.phases_through(k).map(|phases| t.prefix_key(phases));
        match key.and_then(|key| by_key.get(&key)) {
            Some(&id) => sources.push(id),
            None => missing.push(idx),
        }
    }
    if missing.is_empty() {
        return Ok(sources);
    }
    let held = if kept.is_empty() {
        "none of its trials holds a checkpoint (not stored yet, or pruned)".to_string()
    } else if !kept.contains(&(k as i64)) {
        let list: Vec<String> = kept.iter().map(i64::to_string).collect();
        format!("its trials hold checkpoints after episode {} only", list.join(", "))
    } else {
        format!("{} of its trials hold one after episode {k}, none of them computing this trial's first episodes", by_key.len())
    };
    let mut errors: Vec<FieldError> = missing
        .iter()
        .take(MAX_NAMED)
        .map(|&idx| FieldError {
            field: "start_from".to_string(),
            message: format!(
                "no trial of sweep {} computed the first {k} episodes of trial {idx} ({}) — the same seed, ball, tactile mode, world, learner, phases and learning rate — and holds its checkpoint there; {held}",
                from.sweep,
                describe(&trials[idx])
            ),
        })
        .collect();
    if missing.len() > MAX_NAMED {
        errors.push(FieldError { field: "start_from".to_string(), message: format!("and {} more trials like these", missing.len() - MAX_NAMED) });
    }
    Err(StoreError::Invalid(errors))
}

/// "curriculum C1, none, ball O1, seed 3" (and the variant, when it has a name).
fn describe(t: &TrialSpec) -> String {
    let variant = if t.variant.is_empty() { String::new() } else { format!(", variant {}", t.variant) };
    format!("curriculum {}, {}, ball {}, seed {}{variant}", t.curriculum.id, t.tactile.as_str(), t.object.id, t.seed)
}

impl Store {
    /// Starts trials `first..` of sweep `id` (`trials` is the whole sweep, expanded) from their
    /// sources in `from.sweep` (module docs), its summary points at the sweep's cadence.
    pub(super) async fn start_trials(
        &self,
        tx: &mut WriteTx,
        id: SweepId,
        from: StartFrom,
        trials: &[TrialSpec],
        first: usize,
        now: f64,
    ) -> StoreResult<()> {
        let sources = start_sources(tx, from, &trials[first..]).await?;
        let point_every: i64 = sqlx::query_scalar("SELECT point_every FROM sweeps WHERE id = ?").bind(id).fetch_one(&mut **tx).await?;
        let ids: Vec<TrialId> = sqlx::query_scalar("SELECT id FROM trials WHERE sweep_id = ? AND idx >= ? ORDER BY idx")
            .bind(id)
            .bind(first as i64)
            .fetch_all(&mut **tx)
            .await?;
        let k = from.episode as i64;
        for (trial, source) in ids.into_iter().zip(sources) {
            self.adopt_prefix(tx, trial, source, from.episode, now).await?;
            sqlx::query(
                "INSERT INTO trial_points (sweep_id, trial_id, cell, episode, cumulative_reward, mean_lift_mm, lift_success_pct, rotations, grasp_pct)
                 SELECT b.sweep_id, b.id, b.cell, e.episode, e.cumulative_reward, e.mean_lift_mm, e.lift_success_pct, e.rotations, e.grasp_pct
                 FROM episodes e JOIN trials b ON b.id = ?1 WHERE e.trial_id = ?1 AND e.episode <= ?2 AND e.episode % ?3 = 0
                 ON CONFLICT DO NOTHING",
            )
            .bind(trial)
            .bind(k)
            .bind(point_every.max(1))
            .execute(&mut **tx)
            .await?;
            sqlx::query(
                "INSERT INTO checkpoints (trial_id, lease_id, episode, bytes, stored_at, from_trial, from_curriculum)
                 SELECT ?1, 0, c.episode, c.bytes, ?3, ?2,
                     CASE WHEN c.from_trial IS NULL THEN s.curriculum
                          ELSE coalesce(c.from_curriculum, (SELECT curriculum FROM trials WHERE id = c.from_trial)) END
                 FROM checkpoints c JOIN trials s ON s.id = c.trial_id WHERE c.trial_id = ?2",
            )
            .bind(trial)
            .bind(source)
            .bind(now)
            .execute(&mut **tx)
            .await?;
            sqlx::query("UPDATE trials SET fork_episode = ?, started_from = ? WHERE id = ?")
                .bind(k)
                .bind(source)
                .bind(trial)
                .execute(&mut **tx)
                .await?;
        }
        Ok(())
    }

    /// For `validate`: the trial each of `trials` would start from, or the refusal creating
    /// the sweep would give.
    pub async fn plan_start(&self, from: StartFrom, trials: &[TrialSpec]) -> StoreResult<Vec<TrialId>> {
        let mut conn = self.reads.acquire().await?;
        start_sources(&mut conn, from, trials).await
    }
}
