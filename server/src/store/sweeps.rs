//! Sweeps: creating one (its trials numbered in queue order and grouped into cells), its
//! status, cancelling it, and closing it once no trial is left to run.

use std::collections::HashMap;

use experiment::sweep::{Labels, SeedBlock, Seeds, SweepDef, MAX_SEED, MAX_TRIALS};
use serde::Serialize;

use super::{json_text, Store, StoreError, StoreResult, WriteTx};
use crate::model::{LeaseState, SweepId, SweepMeta, SweepState, TrialId, TrialState};

/// `trials.fork_state` (migration 0008): a branch waiting for its parent's checkpoint at the
/// boundary, one started from its copy, and one that runs from its first episode after all.
pub(super) const FORK_WAITING: &str = "waiting";
pub(super) const FORK_FORKED: &str = "forked";
pub(super) const FORK_FALLBACK: &str = "fallback";

/// Counts of a sweep's trials by state.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrialCounts {
    pub total: i64,
    pub queued: i64,
    pub running: i64,
    pub done: i64,
    pub failed: i64,
    pub cancelled: i64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepStatus {
    pub id: SweepId,
    pub name: String,
    pub state: SweepState,
    pub created_at: f64,
    pub finished_at: Option<f64>,
    pub trials: TrialCounts,
    pub episodes_done: i64,
    pub episodes_total: i64,
    /// Episodes the sweep's trials simulate: `episodes_total` less the prefixes forks share.
    pub episodes_simulated: i64,
    pub episodes_per_trial: i64,
    pub throughput_episodes_per_s: f64,
    pub eta_s: Option<f64>,
    /// Workers the coordinator heard from within the lease TTL (idle ones included; filled in
    /// by `Events::with_rates`), and the distinct workers running this sweep's trials.
    pub workers_connected: i64,
    pub workers_running: i64,
    /// The sweep as resolved; left out of the event stream's updates unless it changed
    /// (`Events::send_status`).
    #[serde(skip_serializing_if = "serde_json::Value::is_null")]
    pub definition: serde_json::Value,
    pub tags: Vec<String>,
    pub note: String,
}

#[derive(sqlx::FromRow)]
struct SweepRecord {
    name: String,
    state: SweepState,
    created_at: f64,
    finished_at: Option<f64>,
    episodes_per_trial: i64,
    trial_count: i64,
    definition: String,
    tags: String,
    note: String,
}

#[derive(sqlx::FromRow)]
struct MetaRecord {
    name: String,
    state: SweepState,
    episodes_per_trial: i64,
    point_every: i64,
    switch_after: String,
}

#[derive(sqlx::FromRow)]
struct StateCount {
    state: TrialState,
    n: i64,
    episodes_done: Option<i64>,
}

/// The query for the id a new row of `table` (`sweeps` or `trials`) gets: past every row there
/// is and every one deleted (migrations/0015).
pub(super) fn next_id_query(table: &str) -> String {
    format!("SELECT MAX(COALESCE((SELECT MAX(id) FROM {table}), 0), COALESCE((SELECT max_id FROM retired_ids WHERE tbl = '{table}'), 0)) + 1")
}

/// A sweep grown by seeds: its new definition, all its trials expanded with their forks, and
/// where the new trials begin.
struct Growth {
    def: SweepDef,
    trials: Vec<experiment::TrialSpec>,
    forks: Vec<Option<experiment::fork::Fork>>,
    first: usize,
}

/// Expands `after` (the sweep `before` with seeds added) and plans its forks, off the runtime
/// and before any writer's turn is taken (`crate::planning`).
async fn plan_growth(before: SweepDef, after: SweepDef) -> StoreResult<Growth> {
    crate::planning::off_runtime(move || {
        let first = before.expand().len();
        let trials = after.expand();
        if trials.len() as u64 > MAX_TRIALS {
            return Err(StoreError::field("seeds", format!("the sweep would have {} trials; at most {MAX_TRIALS} are allowed", trials.len())));
        }
        let forks = after.forks(&trials);
        Ok(Growth { def: after, trials, forks, first })
    })
    .await
}

/// `def` with its hypotheses' registration stamped (their SHA-256 and `now`), if it has any
/// and was not stamped before.
fn registered(def: &SweepDef, now: f64) -> SweepDef {
    use sha2::Digest;
    let mut def = def.clone();
    if let (Some(design), None) = (&def.design, &def.registration) {
        let digest = sha2::Sha256::digest(experiment::hypothesis::registration_text(&def.hypotheses, design).as_bytes());
        def.registration = Some(experiment::hypothesis::Registration { sha256: format!("{digest:x}"), registered_at: now });
    }
    def
}

impl Store {
    /// Stores a validated sweep and its trials; returns its id.
    pub async fn create_sweep(&self, def: &SweepDef, now: f64) -> StoreResult<SweepId> {
        self.create_labelled_sweep(def, &Labels::default(), now).await
    }

    /// A new sweep with its tags and note (checked by the caller: `Labels::validate`).
    pub async fn create_labelled_sweep(&self, def: &SweepDef, labels: &Labels, now: f64) -> StoreResult<SweepId> {
        // Expanded and planned off the runtime, before the writer's turn is taken (`planning`).
        let given = def.clone();
        let (def, trials, forks) = crate::planning::off_runtime(move || {
            let def = registered(&given, now);
            let trials = def.expand();
            let forks = def.forks(&trials);
            (def, trials, forks)
        })
        .await;
        let def = &def;
        let point_every = (def.episodes / 40).max(1);
        let definition = json_text(def)?;
        let switch_after = serde_json::to_string(&def.switch_after_episodes()).unwrap_or_else(|_| "[]".into());
        let mut tx = self.begin_immediate().await?;
        let id: SweepId = sqlx::query_scalar(&format!(
            "INSERT INTO sweeps (id, name, definition, episodes_per_trial, trial_count, point_every, switch_after, created_at, tags, note)
             VALUES (({}), ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
            next_id_query("sweeps")
        ))
        .bind(&def.name)
        .bind(&definition)
        .bind(def.episodes as i64)
        .bind(trials.len() as i64)
        .bind(point_every as i64)
        .bind(&switch_after)
        .bind(now)
        .bind(json_text(&labels.tags.clone().unwrap_or_default())?)
        .bind(labels.note.clone().unwrap_or_default())
        .fetch_one(&mut *tx)
        .await?;
        insert_trials(&mut tx, id, &trials, &forks, 0, now).await?;
        if let Some(from) = def.start_from {
            self.start_trials(&mut tx, id, from, &trials, 0, now).await?;
        }
        tx.commit().await?;
        Ok(id)
    }

    pub async fn sweep_ids(&self) -> StoreResult<Vec<SweepId>> {
        self.sweep_ids_where(None, None).await
    }

    /// The sweeps, newest first, in `state` (if given) and tagged `tag` (if given).
    pub async fn sweep_ids_where(&self, state: Option<SweepState>, tag: Option<&str>) -> StoreResult<Vec<SweepId>> {
        Ok(sqlx::query_scalar(
            "SELECT id FROM sweeps WHERE (?1 IS NULL OR state = ?1)
               AND (?2 IS NULL OR EXISTS (SELECT 1 FROM json_each(sweeps.tags) WHERE value = ?2))
             ORDER BY id DESC",
        )
        .bind(state)
        .bind(tag)
        .fetch_all(&self.reads)
        .await?)
    }

    /// Sets the tags and/or the note of a sweep (an absent field stays as it is).
    pub async fn set_labels(&self, id: SweepId, labels: &Labels) -> StoreResult<()> {
        let tags = labels.tags.as_ref().map(json_text).transpose()?;
        let mut tx = self.begin_immediate().await?;
        let done = sqlx::query("UPDATE sweeps SET tags = coalesce(?, tags), note = coalesce(?, note) WHERE id = ?")
            .bind(tags)
            .bind(labels.note.as_deref())
            .bind(id)
            .execute(&mut *tx)
            .await?;
        if done.rows_affected() == 0 {
            return Err(StoreError::NotFound(format!("sweep {id}")));
        }
        tx.commit().await?;
        Ok(())
    }

    pub async fn sweep_meta(&self, id: SweepId) -> StoreResult<SweepMeta> {
        let r: MetaRecord = sqlx::query_as("SELECT name, state, episodes_per_trial, point_every, switch_after FROM sweeps WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.reads)
            .await?
            .ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))?;
        Ok(SweepMeta {
            id,
            name: r.name,
            state: r.state,
            episodes: r.episodes_per_trial as u32,
            point_every: r.point_every as u32,
            switch_after: serde_json::from_str(&r.switch_after).unwrap_or_default(),
        })
    }

    /// Status without the in-memory throughput (the caller fills it in).
    pub async fn sweep_status(&self, id: SweepId) -> StoreResult<SweepStatus> {
        let r: SweepRecord = sqlx::query_as(
            "SELECT name, state, created_at, finished_at, episodes_per_trial, trial_count, definition, tags, note FROM sweeps WHERE id = ?",
        )
        .bind(id)
        .fetch_optional(&self.reads)
        .await?
        .ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))?;
        let mut counts = TrialCounts { total: r.trial_count, ..Default::default() };
        let mut episodes_done = 0;
        let by_state: Vec<StateCount> =
            sqlx::query_as("SELECT state, count(*) AS n, sum(episodes_done) AS episodes_done FROM trials WHERE sweep_id = ? GROUP BY state")
                .bind(id)
                .fetch_all(&self.reads)
                .await?;
        for c in by_state {
            episodes_done += c.episodes_done.unwrap_or(0);
            let slot = match c.state {
                TrialState::Queued => &mut counts.queued,
                TrialState::Running => &mut counts.running,
                TrialState::Done => &mut counts.done,
                TrialState::Failed => &mut counts.failed,
                TrialState::Cancelled => &mut counts.cancelled,
            };
            *slot = c.n;
        }
        let shared: Option<i64> = sqlx::query_scalar("SELECT sum(fork_episode) FROM trials WHERE sweep_id = ? AND fork_state IN (?, ?)")
            .bind(id)
            .bind(FORK_WAITING)
            .bind(FORK_FORKED)
            .fetch_one(&self.reads)
            .await?;
        let episodes_total = r.episodes_per_trial * r.trial_count;
        let workers_running: i64 = sqlx::query_scalar("SELECT count(DISTINCT worker) FROM trials WHERE sweep_id = ? AND state = ?")
            .bind(id)
            .bind(TrialState::Running)
            .fetch_one(&self.reads)
            .await?;
        Ok(SweepStatus {
            id,
            name: r.name,
            state: r.state,
            created_at: r.created_at,
            finished_at: r.finished_at,
            trials: counts,
            episodes_done,
            episodes_total,
            episodes_simulated: episodes_total - shared.unwrap_or(0),
            episodes_per_trial: r.episodes_per_trial,
            throughput_episodes_per_s: 0.0,
            eta_s: None,
            workers_connected: workers_running,
            workers_running,
            definition: serde_json::from_str(&r.definition).unwrap_or(serde_json::Value::Null),
            tags: serde_json::from_str(&r.tags).unwrap_or_default(),
            note: r.note,
        })
    }

    /// Cancels a queued or running sweep: its unfinished trials become cancelled and their
    /// leases stop being current.
    pub async fn cancel_sweep(&self, id: SweepId, now: f64) -> StoreResult<()> {
        let mut tx = self.begin_immediate().await?;
        let state: Option<SweepState> = sqlx::query_scalar("SELECT state FROM sweeps WHERE id = ?").bind(id).fetch_optional(&mut *tx).await?;
        match state {
            None => return Err(StoreError::NotFound(format!("sweep {id}"))),
            Some(s) if s.is_open() => {}
            Some(s) => return Err(StoreError::Conflict(format!("sweep {id} is already {s}"))),
        }
        sqlx::query(
            "UPDATE leases SET state = ?, ended_at = ?
             WHERE state = ? AND trial_id IN (SELECT id FROM trials WHERE sweep_id = ?)",
        )
        .bind(LeaseState::Cancelled)
        .bind(now)
        .bind(LeaseState::Active)
        .bind(id)
        .execute(&mut *tx)
        .await?;
        sqlx::query(
            "UPDATE trials SET state = ?, lease_id = NULL, updated_at = ?
             WHERE sweep_id = ? AND state IN (?, ?)",
        )
        .bind(TrialState::Cancelled)
        .bind(now)
        .bind(id)
        .bind(TrialState::Queued)
        .bind(TrialState::Running)
        .execute(&mut *tx)
        .await?;
        sqlx::query("UPDATE sweeps SET state = ?, finished_at = ? WHERE id = ?")
            .bind(SweepState::Cancelled)
            .bind(now)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Deletes the checkpoints of the sweep's finished trials (done, failed, cancelled), which
    /// no lease will resume from; returns (checkpoints, bytes) deleted. Queued and running
    /// trials keep theirs. The file's freed pages are reused by later rows.
    /// Requeues the sweep's cancelled and failed trials with their attempts reset; the sweep is
    /// open again. 409 when it has none.
    pub async fn resume_sweep(&self, id: SweepId, now: f64) -> StoreResult<u64> {
        let mut tx = self.begin_immediate().await?;
        let exists: Option<SweepState> = sqlx::query_scalar("SELECT state FROM sweeps WHERE id = ?").bind(id).fetch_optional(&mut *tx).await?;
        if exists.is_none() {
            return Err(StoreError::NotFound(format!("sweep {id}")));
        }
        let requeued = sqlx::query(
            "UPDATE trials SET state = ?, attempts = 0, fail_reason = NULL, lease_id = NULL, updated_at = ?
             WHERE sweep_id = ? AND state IN (?, ?)",
        )
        .bind(TrialState::Queued)
        .bind(now)
        .bind(id)
        .bind(TrialState::Cancelled)
        .bind(TrialState::Failed)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if requeued == 0 {
            return Err(StoreError::Conflict(format!("sweep {id} has no cancelled or failed trial to resume")));
        }
        sqlx::query(
            "UPDATE sweeps SET finished_at = NULL,
                 state = CASE WHEN EXISTS (SELECT 1 FROM trials WHERE sweep_id = ?1 AND (state = ?2 OR episodes_done > 0)) THEN ?3 ELSE ?4 END
             WHERE id = ?1",
        )
        .bind(id)
        .bind(TrialState::Done)
        .bind(SweepState::Running)
        .bind(SweepState::Queued)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(requeued)
    }

    /// Adds seeds to a sweep that is not cancelled — a list, or a count of seeds after its
    /// largest: their trials are appended to its queue (forks planned among them as at
    /// creation), its definition lists them, and a finished sweep is open again. Returns the
    /// trials added and the seeds.
    pub async fn extend_sweep(&self, id: SweepId, given: &Seeds, now: f64) -> StoreResult<(u64, Vec<u64>)> {
        // Read and checked without the writer's turn, planned off the runtime, then stored in
        // one transaction that first makes sure the definition is still the one planned from.
        let (state, definition) = self.definition_text(id).await?;
        if state == SweepState::Cancelled {
            return Err(StoreError::Conflict(format!("sweep {id} is cancelled: resume it before adding seeds")));
        }
        let before: SweepDef = serde_json::from_str(&definition).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        if before.design.is_some() {
            return Err(StoreError::Conflict(format!(
                "sweep {id} registers hypotheses: its design adds seeds at its looks, to the cells an open hypothesis needs"
            )));
        }
        let field = |message: String| StoreError::field("seeds", message);
        let seeds: Vec<u64> = match given {
            Seeds::Count(n) if *n == 0 || *n > MAX_TRIALS => return Err(field(format!("a count must be 1 to {MAX_TRIALS}, got {n}"))),
            Seeds::List(list) if list.is_empty() || list.len() as u64 > MAX_TRIALS => {
                return Err(field(format!("a list must hold 1 to {MAX_TRIALS} seeds")))
            }
            Seeds::List(list) => list.clone(),
            Seeds::Count(n) => {
                let largest = before.all_seeds().into_iter().max().unwrap_or(0);
                if largest.saturating_add(*n) > MAX_SEED {
                    return Err(field(format!(
                        "{n} seeds after the sweep's largest, {largest}, would pass the largest allowed, {MAX_SEED}; give a list of seeds instead"
                    )));
                }
                (largest + 1..=largest + n).collect()
            }
        };
        if seeds.contains(&0) {
            return Err(field("seeds start at 1 (a count n gives seeds 1 to n), got 0".to_string()));
        }
        if let Some(s) = seeds.iter().find(|&&s| s > MAX_SEED) {
            return Err(field(format!("a seed must be at most {MAX_SEED}, got {s}")));
        }
        if let Some(s) = seeds.iter().find(|s| before.all_seeds().contains(s)) {
            return Err(field(format!("seed {s} is already in the sweep")));
        }
        let mut unique = seeds.to_vec();
        unique.sort_unstable();
        unique.dedup();
        if unique.len() != seeds.len() {
            return Err(field("a seed is listed twice".into()));
        }
        let mut after = before.clone();
        after.seeds.extend_from_slice(&seeds);
        let planned = plan_growth(before, after).await?;
        let mut tx = self.begin_immediate().await?;
        match self.definition_in(&mut tx, id).await? {
            (SweepState::Cancelled, _) => return Err(StoreError::Conflict(format!("sweep {id} is cancelled: resume it before adding seeds"))),
            (_, now_stored) if now_stored != definition => {
                return Err(StoreError::Conflict(format!("sweep {id} changed while its new trials were planned (seeds added meanwhile); try again")))
            }
            _ => {}
        }
        let added = self.append_trials(&mut tx, id, planned, now).await?;
        tx.commit().await?;
        Ok((added, seeds))
    }

    /// Appends `block` to a sweep's seed blocks (a look's seeds for the cells an open hypothesis
    /// still needs) and queues their trials — only if the sweep has exactly `blocks_before`
    /// blocks and is done, so two callers deciding the same look add it once. The trials added.
    pub async fn add_seed_block(&self, id: SweepId, blocks_before: usize, block: SeedBlock, now: f64) -> StoreResult<u64> {
        let (state, definition) = self.definition_text(id).await?;
        let before: SweepDef = serde_json::from_str(&definition).map_err(|e| StoreError::Corrupt(e.to_string()))?;
        if state != SweepState::Done || before.seed_blocks.len() != blocks_before {
            return Ok(0);
        }
        let mut after = before.clone();
        after.seed_blocks.push(block);
        let planned = plan_growth(before, after).await?;
        let mut tx = self.begin_immediate().await?;
        // Another caller added this look's block meanwhile (or the sweep changed): nothing to do.
        if self.definition_in(&mut tx, id).await? != (SweepState::Done, definition) {
            return Ok(0);
        }
        let added = self.append_trials(&mut tx, id, planned, now).await?;
        tx.commit().await?;
        Ok(added)
    }

    /// A sweep's state and its stored definition's text, read without the writer's turn.
    async fn definition_text(&self, id: SweepId) -> StoreResult<(SweepState, String)> {
        let row: Option<(SweepState, String)> =
            sqlx::query_as("SELECT state, definition FROM sweeps WHERE id = ?").bind(id).fetch_optional(&self.pool).await?;
        row.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))
    }

    /// The same, inside a write transaction.
    async fn definition_in(&self, tx: &mut WriteTx, id: SweepId) -> StoreResult<(SweepState, String)> {
        let row: Option<(SweepState, String)> =
            sqlx::query_as("SELECT state, definition FROM sweeps WHERE id = ?").bind(id).fetch_optional(&mut **tx).await?;
        row.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))
    }

    /// A sweep's state and its stored definition.
    pub async fn sweep_definition(&self, id: SweepId) -> StoreResult<(SweepState, SweepDef)> {
        let row: Option<(SweepState, String)> =
            sqlx::query_as("SELECT state, definition FROM sweeps WHERE id = ?").bind(id).fetch_optional(&self.reads).await?;
        let (state, definition) = row.ok_or_else(|| StoreError::NotFound(format!("sweep {id}")))?;
        Ok((state, serde_json::from_str(&definition).map_err(|e| StoreError::Corrupt(e.to_string()))?))
    }

    /// The sweeps that register hypotheses and are done (the looks the coordinator may owe).
    pub async fn done_sweeps_with_design(&self) -> StoreResult<Vec<SweepId>> {
        let ids: Vec<i64> =
            sqlx::query_scalar("SELECT id FROM sweeps WHERE state = ? AND json_extract(definition, '$.design') IS NOT NULL ORDER BY id")
                .bind(SweepState::Done)
                .fetch_all(&self.reads)
                .await?;
        Ok(ids.into_iter().map(SweepId).collect())
    }

    /// Stores the planned definition as the sweep's, inserts its trials from index `first` with
    /// their forks, and opens the sweep again if it had ended.
    async fn append_trials(&self, tx: &mut WriteTx, id: SweepId, planned: Growth, now: f64) -> StoreResult<u64> {
        let Growth { def, trials, forks, first } = planned;
        insert_trials(tx, id, &trials, &forks, first, now).await?;
        if let Some(from) = def.start_from {
            self.start_trials(tx, id, from, &trials, first, now).await?;
        }
        sqlx::query(
            "UPDATE sweeps SET definition = ?, trial_count = ?, finished_at = NULL,
                 state = CASE WHEN state IN (?, ?) THEN ? ELSE state END
             WHERE id = ?",
        )
        .bind(json_text(&def)?)
        .bind(trials.len() as i64)
        .bind(SweepState::Done)
        .bind(SweepState::Failed)
        .bind(SweepState::Running)
        .bind(id)
        .execute(&mut **tx)
        .await?;
        Ok((trials.len() - first) as u64)
    }

    /// Deletes a sweep that is not open, with everything stored for it; (trials, episode rows).
    pub async fn delete_sweep(&self, id: SweepId) -> StoreResult<(u64, u64)> {
        let mut tx = self.begin_immediate().await?;
        let state: Option<SweepState> = sqlx::query_scalar("SELECT state FROM sweeps WHERE id = ?").bind(id).fetch_optional(&mut *tx).await?;
        match state {
            None => return Err(StoreError::NotFound(format!("sweep {id}"))),
            Some(s) if s.is_open() => return Err(StoreError::Conflict(format!("sweep {id} is {s}: cancel it before deleting it"))),
            Some(_) => {}
        }
        let mut episodes = 0;
        for (table, column) in
            [("episodes", "trial_id"), ("trial_builds", "trial_id"), ("replays", "trial_id"), ("checkpoints", "trial_id"), ("leases", "trial_id")]
        {
            let r = sqlx::query(&format!("DELETE FROM {table} WHERE {column} IN (SELECT id FROM trials WHERE sweep_id = ?)"))
                .bind(id)
                .execute(&mut *tx)
                .await?;
            if table == "episodes" {
                episodes = r.rows_affected();
            }
        }
        sqlx::query("DELETE FROM trial_points WHERE sweep_id = ?").bind(id).execute(&mut *tx).await?;
        // Its ids are not given out again (migrations/0015).
        for (tbl, max) in [("trials", "SELECT MAX(id) AS m FROM trials WHERE sweep_id = ?"), ("sweeps", "SELECT ? AS m")] {
            sqlx::query(&format!(
                "INSERT INTO retired_ids (tbl, max_id) SELECT '{tbl}', m FROM ({max}) WHERE m IS NOT NULL
                 ON CONFLICT (tbl) DO UPDATE SET max_id = MAX(max_id, excluded.max_id)"
            ))
            .bind(id)
            .execute(&mut *tx)
            .await?;
        }
        let trials = sqlx::query("DELETE FROM trials WHERE sweep_id = ?").bind(id).execute(&mut *tx).await?.rows_affected();
        sqlx::query("DELETE FROM sweeps WHERE id = ?").bind(id).execute(&mut *tx).await?;
        tx.commit().await?;
        Ok((trials, episodes))
    }

    /// Deletes the checkpoints of the sweep's done trials; returns how many and their bytes.
    /// Failed and cancelled trials keep theirs: `resume` requeues them from there.
    pub async fn prune_checkpoints(&self, id: SweepId) -> StoreResult<(u64, u64)> {
        let mut tx = self.begin_immediate().await?;
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = ?").bind(id).fetch_optional(&mut *tx).await?;
        if exists.is_none() {
            return Err(StoreError::NotFound(format!("sweep {id}")));
        }
        let sizes: Vec<i64> = sqlx::query_scalar(
            "DELETE FROM checkpoints WHERE trial_id IN (SELECT id FROM trials WHERE sweep_id = ? AND state = ?) RETURNING length(bytes)",
        )
        .bind(id)
        .bind(TrialState::Done)
        .fetch_all(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok((sizes.len() as u64, sizes.iter().map(|&b| b as u64).sum()))
    }

    /// Marks the sweep done (or failed, when no trial succeeded) once no trial is left to run.
    pub(super) async fn finish_sweep_if_done(&self, tx: &mut WriteTx, sweep_id: SweepId, now: f64) -> StoreResult<()> {
        sqlx::query(
            "UPDATE sweeps SET
                 state = CASE WHEN EXISTS (SELECT 1 FROM trials WHERE sweep_id = ?1 AND state = ?3) THEN ?4 ELSE ?5 END,
                 finished_at = ?2
             WHERE id = ?1 AND state IN (?6, ?7)
               AND NOT EXISTS (SELECT 1 FROM trials WHERE sweep_id = ?1 AND state IN (?8, ?9))",
        )
        .bind(sweep_id)
        .bind(now)
        .bind(TrialState::Done)
        .bind(SweepState::Done)
        .bind(SweepState::Failed)
        .bind(SweepState::Queued)
        .bind(SweepState::Running)
        .bind(TrialState::Queued)
        .bind(TrialState::Running)
        .execute(&mut **tx)
        .await?;
        Ok(())
    }
}

/// Inserts `trials[first..]` of sweep `id` (`trials` is the whole sweep, expanded, and `forks`
/// its plan): cells are numbered over the whole sweep in queue order, and a parent precedes its
/// branches, so every fork parent is an earlier trial of the same sweep.
async fn insert_trials(
    tx: &mut WriteTx,
    id: SweepId,
    trials: &[experiment::TrialSpec],
    forks: &[Option<experiment::fork::Fork>],
    first: usize,
    now: f64,
) -> StoreResult<()> {
    let mut cells: HashMap<(&str, String, &str, String, &str), usize> = HashMap::new();
    let mut ids: Vec<Option<TrialId>> = vec![None; trials.len()];
    if first > 0 {
        let known: Vec<(i64, TrialId)> = sqlx::query_as("SELECT idx, id FROM trials WHERE sweep_id = ?").bind(id).fetch_all(&mut **tx).await?;
        for (idx, trial_id) in known {
            if let Some(slot) = ids.get_mut(idx as usize) {
                *slot = Some(trial_id);
            }
        }
    }
    for ((idx, spec), fork) in trials.iter().enumerate().zip(forks) {
        let key = (spec.variant.as_str(), spec.object.id.clone(), spec.tactile.as_str(), spec.curriculum.id.clone(), spec.lr_schedule.as_str());
        let next = cells.len();
        let cell = *cells.entry(key).or_insert(next);
        if idx < first {
            continue;
        }
        let spec_json = json_text(spec)?;
        let parent = fork.and_then(|f| ids[f.parent]);
        let trial_id: TrialId = sqlx::query_scalar(&format!(
            "INSERT INTO trials (id, sweep_id, idx, cell, variant, curriculum, tactile, object, seed, lr_schedule, desired_lift_mm, spec, episodes, updated_at,
                 fork_parent, fork_episode, fork_state, needs_protocol)
             VALUES (({}), ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
            next_id_query("trials")
        ))
        .bind(id)
        .bind(idx as i64)
        .bind(cell as i64)
        .bind(&spec.variant)
        .bind(&spec.curriculum.id)
        .bind(spec.tactile.as_str())
        .bind(&spec.object.id)
        .bind(spec.seed as i64)
        .bind(spec.lr_schedule.as_str())
        .bind(spec.object.desired_lift_mm())
        .bind(&spec_json)
        .bind(spec.episodes as i64)
        .bind(now)
        .bind(parent)
        .bind(fork.map(|f| f.episode as i64))
        .bind(fork.map(|_| FORK_WAITING))
        .bind(experiment::protocol::spec_protocol(spec) as i64)
        .fetch_one(&mut **tx)
        .await?;
        ids[idx] = Some(trial_id);
    }
    Ok(())
}
