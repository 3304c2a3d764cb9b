//! Reads of trials and their episode rows.

use experiment::protocol::Build;
use experiment::EpisodeMetrics;
use serde::Serialize;

use super::{Store, StoreError, StoreResult};
use crate::model::{LeaseState, SweepId, TrialFactors, TrialId, TrialState};

/// One trial as listed.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct TrialRow {
    pub id: TrialId,
    pub sweep_id: SweepId,
    pub idx: i64,
    /// Variant × object × tactile × curriculum × lr schedule combination, numbered in queue order.
    pub cell: i64,
    #[serde(flatten)]
    #[sqlx(flatten)]
    pub factors: TrialFactors,
    pub state: TrialState,
    pub attempts: i64,
    pub worker: Option<String>,
    pub last_episode: i64,
    #[sqlx(rename = "episodes_done")]
    pub episodes_stored: i64,
    pub episodes: i64,
    #[sqlx(json(nullable))]
    pub latest: Option<EpisodeMetrics>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fail_reason: Option<String>,
    pub checkpoint_episode: Option<i64>,
    /// The trial this one forks from (its first `fork_episode` episodes are that trial's), and
    /// where the fork stands: waiting, forked, or fallback (runs whole after all).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fork_parent: Option<TrialId>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fork_episode: Option<i64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fork_state: Option<String>,
    /// The trial of another sweep this one started from (`start_from`): its first
    /// `fork_episode` episodes and its checkpoint there are that trial's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started_from: Option<TrialId>,
}

const TRIAL_COLUMNS: &str = "id, sweep_id, idx, variant, curriculum, tactile, object, seed, lr_schedule, desired_lift_mm, state, attempts, worker,
     last_episode, episodes_done, episodes, latest, fail_reason, cell, fork_parent, fork_episode, fork_state, started_from,
     (SELECT c.episode FROM checkpoints c WHERE c.trial_id = trials.id) AS checkpoint_episode";

/// `COLUMNS` of [`EpisodeMetrics`], as a SQL column list.
pub(super) fn episode_columns() -> String {
    EpisodeMetrics::COLUMNS.join(", ")
}

#[derive(sqlx::FromRow)]
struct TrialWithSpec {
    #[sqlx(flatten)]
    row: TrialRow,
    spec: String,
}

impl Store {
    /// The sweep's trials in queue order (404 when the sweep does not exist), read in one
    /// transaction: one snapshot of the sweep, never a sweep deleted between the two reads
    /// listed as one without trials.
    pub async fn trials_of(&self, sweep: SweepId) -> StoreResult<Vec<TrialRow>> {
        let mut tx = self.reads.begin().await?;
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = ?").bind(sweep).fetch_optional(&mut *tx).await?;
        if exists.is_none() {
            return Err(StoreError::NotFound(format!("sweep {sweep}")));
        }
        let sql = format!("SELECT {TRIAL_COLUMNS} FROM trials WHERE sweep_id = ? ORDER BY idx");
        let trials = sqlx::query_as(&sql).bind(sweep).fetch_all(&mut *tx).await?;
        tx.commit().await?;
        Ok(trials)
    }

    /// One trial and its spec.
    pub async fn trial(&self, id: TrialId) -> StoreResult<(TrialRow, serde_json::Value)> {
        let sql = format!("SELECT {TRIAL_COLUMNS}, spec FROM trials WHERE id = ?");
        let t: TrialWithSpec =
            sqlx::query_as(&sql).bind(id).fetch_optional(&self.reads).await?.ok_or_else(|| StoreError::NotFound(format!("trial {id}")))?;
        Ok((t.row, serde_json::from_str(&t.spec).unwrap_or(serde_json::Value::Null)))
    }

    /// The builds that stored the trial's rows, in the order they began (a resumed trial's
    /// first build, then the one that resumed it); unknown builds have neither field.
    pub async fn builds_of(&self, id: TrialId) -> StoreResult<Vec<Build>> {
        let builds: Vec<String> = sqlx::query_scalar("SELECT build FROM trial_builds WHERE trial_id = ? ORDER BY first_episode, build")
            .bind(id)
            .fetch_all(&self.reads)
            .await?;
        Ok(builds.iter().map(|b| Build::parse(b)).collect())
    }

    /// Every stored episode of one trial, in order.
    pub async fn trial_episodes(&self, id: TrialId) -> StoreResult<Vec<EpisodeMetrics>> {
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM trials WHERE id = ?").bind(id).fetch_optional(&self.reads).await?;
        if exists.is_none() {
            return Err(StoreError::NotFound(format!("trial {id}")));
        }
        self.episodes_between(id, 0, u32::MAX).await
    }

    /// The switches trial `id` (of `spec`) has made so far, episodes done at each: an adaptive
    /// curriculum's replayed over the stored rows with the worker's rule
    /// (`Curriculum::switches_in`), a fixed one's those the stored rows have passed.
    pub async fn switches_of(&self, id: TrialId, spec: &experiment::TrialSpec, episodes_stored: i64) -> StoreResult<Vec<u32>> {
        if spec.curriculum.is_adaptive() {
            return Ok(spec.curriculum.switches_in(&self.episodes_between(id, 0, u32::MAX).await?));
        }
        Ok(spec.curriculum.fixed_tracker(u32::try_from(episodes_stored).unwrap_or(0)).switches)
    }

    /// The sweep's trials of adaptive curricula (in queue order, of one variant when given),
    /// each with its switches so far; empty, and no rows read, when no curriculum is adaptive.
    pub async fn adaptive_switches(&self, sweep: SweepId, variant: Option<&str>) -> StoreResult<Vec<figures::TrialSwitches>> {
        let specs: Vec<(i64, String)> =
            sqlx::query_as("SELECT id, spec FROM trials WHERE sweep_id = ? ORDER BY idx").bind(sweep).fetch_all(&self.reads).await?;
        let mut out = Vec::new();
        for (id, text) in specs {
            let spec: experiment::TrialSpec =
                serde_json::from_str(&text).map_err(|e| StoreError::Corrupt(format!("stored spec of trial {id}: {e}")))?;
            if !spec.curriculum.is_adaptive() || variant.is_some_and(|v| v != spec.variant) {
                continue;
            }
            let rows = self.episodes_between(TrialId(id), 0, u32::MAX).await?;
            out.push(figures::TrialSwitches {
                trial_id: id,
                variant: spec.variant.clone(),
                curriculum: spec.curriculum.id.clone(),
                tactile: spec.tactile.as_str().to_string(),
                object: spec.object.id.clone(),
                seed: spec.seed,
                lr_schedule: spec.lr_schedule.as_str().to_string(),
                switch_episodes: spec.curriculum.switches_in(&rows),
            });
        }
        Ok(out)
    }

    /// The sweep's finished trials (`done`) with their specs, in queue order.
    pub async fn done_trial_specs(&self, sweep: SweepId) -> StoreResult<Vec<(TrialId, experiment::TrialSpec)>> {
        let rows: Vec<(i64, String)> = sqlx::query_as("SELECT id, spec FROM trials WHERE sweep_id = ? AND state = ? ORDER BY idx")
            .bind(sweep)
            .bind(TrialState::Done)
            .fetch_all(&self.reads)
            .await?;
        rows.into_iter()
            .map(|(id, spec)| Ok((TrialId(id), serde_json::from_str(&spec).map_err(|e| StoreError::Corrupt(format!("trial {id}'s spec: {e}")))?)))
            .collect()
    }

    /// Episodes `from..=to` of one trial, in order.
    pub async fn episodes_between(&self, id: TrialId, from: u32, to: u32) -> StoreResult<Vec<EpisodeMetrics>> {
        let sql = format!("SELECT {} FROM episodes WHERE trial_id = ? AND episode BETWEEN ? AND ? ORDER BY episode", episode_columns());
        Ok(sqlx::query_as(&sql).bind(id).bind(from as i64).bind(to as i64).fetch_all(&self.reads).await?)
    }
}

/// A running trial and the worker holding it (`GET /api/workers`).
#[derive(Debug, Clone, sqlx::FromRow)]
pub struct HeldTrial {
    pub worker: String,
    pub slot: Option<u32>,
    pub trial_id: i64,
    pub sweep_id: i64,
    /// The lease's expiry (Unix s): its last renewal plus the TTL.
    pub expires_at: f64,
}

impl Store {
    /// Every running trial with its worker, slot and lease expiry.
    pub async fn running_trials_by_worker(&self) -> StoreResult<Vec<HeldTrial>> {
        Ok(sqlx::query_as(
            "SELECT t.worker AS worker, t.slot AS slot, t.id AS trial_id, t.sweep_id AS sweep_id, l.expires_at AS expires_at
             FROM trials t JOIN leases l ON l.id = t.lease_id
             WHERE t.state = ? AND l.state = ? AND t.worker IS NOT NULL ORDER BY t.worker, t.slot",
        )
        .bind(TrialState::Running)
        .bind(LeaseState::Active)
        .fetch_all(&self.reads)
        .await?)
    }
}
