//! Forked prefixes (`experiment::fork`): a branch waits, unclaimable, until its parent stores
//! its checkpoint at the boundary; in that same transaction the parent's rows up to there, its
//! summary points and replays become the branch's, the checkpoint becomes the branch's resume
//! point, and the branch is queued like any trial resuming from a checkpoint. Should the
//! parent end, fail or pass the boundary without that checkpoint (a worker that ignores
//! `checkpoint_at`), its waiting branches fall back to running from their first episode.

use experiment::EpisodeMetrics;

use super::sweeps::{FORK_FALLBACK, FORK_FORKED, FORK_WAITING};
use super::trials::episode_columns;
use super::{Store, StoreResult, WriteTx};
use crate::model::{TrialId, TrialState};

impl Store {
    /// The parent stored its checkpoint after `episode` episodes: branches waiting at exactly
    /// that boundary start from copies; those waiting at an earlier one can no longer and fall back.
    pub(super) async fn fork_branches(&self, tx: &mut WriteTx, parent: TrialId, episode: u32, bytes: &[u8], now: f64) -> StoreResult<()> {
        // One lookup on the partial index: a trial nobody forks from (most) costs only this.
        let waiting: Vec<(TrialId, i64, TrialState)> =
            sqlx::query_as("SELECT id, fork_episode, state FROM trials WHERE fork_parent = ? AND fork_state = ?")
                .bind(parent)
                .bind(FORK_WAITING)
                .fetch_all(&mut **tx)
                .await?;
        if waiting.iter().any(|&(_, at, _)| at < episode as i64) {
            self.fork_fallback(tx, parent, Some(episode)).await?;
        }
        let branches = waiting.into_iter().filter(|&(_, at, state)| at == episode as i64 && state == TrialState::Queued).map(|(id, ..)| id);
        for branch in branches {
            self.adopt_prefix(tx, branch, parent, episode, now).await?;
            sqlx::query(
                "INSERT INTO trial_points (sweep_id, trial_id, cell, episode, cumulative_reward, mean_lift_mm, lift_success_pct, rotations, grasp_pct)
                 SELECT b.sweep_id, b.id, b.cell, p.episode, p.cumulative_reward, p.mean_lift_mm, p.lift_success_pct, p.rotations, p.grasp_pct
                 FROM trial_points p JOIN trials b ON b.id = ?1 WHERE p.trial_id = ?2 AND p.episode <= ?3 ON CONFLICT DO NOTHING",
            )
            .bind(branch)
            .bind(parent)
            .bind(episode as i64)
            .execute(&mut **tx)
            .await?;
            sqlx::query(
                "INSERT INTO checkpoints (trial_id, lease_id, episode, bytes, stored_at, from_trial) VALUES (?, 0, ?, ?, ?, ?)
                 ON CONFLICT (trial_id) DO UPDATE SET lease_id = 0, episode = excluded.episode, bytes = excluded.bytes,
                     stored_at = excluded.stored_at, from_trial = excluded.from_trial, from_curriculum = NULL",
            )
            .bind(branch)
            .bind(episode as i64)
            .bind(bytes)
            .bind(now)
            .bind(parent)
            .execute(&mut **tx)
            .await?;
        }
        Ok(())
    }

    /// Makes `source`'s rows, their builds and replays up to `episode` the branch's, sets its
    /// counters and latest row from them and marks it forked (its checkpoint and summary points
    /// are the caller's: a fork copies the parent's, a start from another sweep rebuilds them).
    pub(super) async fn adopt_prefix(&self, tx: &mut WriteTx, branch: TrialId, source: TrialId, episode: u32, now: f64) -> StoreResult<()> {
        let columns = episode_columns();
        let copy_rows = format!(
            "INSERT INTO episodes (trial_id, {columns}) SELECT ?1, {columns} FROM episodes WHERE trial_id = ?2 AND episode <= ?3 ON CONFLICT DO NOTHING"
        );
        sqlx::query(&copy_rows).bind(branch).bind(source).bind(episode as i64).execute(&mut **tx).await?;
        // The builds that stored those rows: the source's that began at or before the boundary.
        sqlx::query(
            "INSERT INTO trial_builds (trial_id, build, first_episode) SELECT ?1, build, first_episode FROM trial_builds
             WHERE trial_id = ?2 AND first_episode <= ?3 ON CONFLICT DO NOTHING",
        )
        .bind(branch)
        .bind(source)
        .bind(episode as i64)
        .execute(&mut **tx)
        .await?;
        sqlx::query(
            "INSERT INTO replays (trial_id, episode, lift_success_pct, rotations, mean_lift_mm, frames, replay, created_at)
             SELECT ?1, episode, lift_success_pct, rotations, mean_lift_mm, frames, replay, ?4 FROM replays
             WHERE trial_id = ?2 AND episode <= ?3 ON CONFLICT DO NOTHING",
        )
        .bind(branch)
        .bind(source)
        .bind(episode as i64)
        .bind(now)
        .execute(&mut **tx)
        .await?;
        let last_row = format!("SELECT {columns} FROM episodes WHERE trial_id = ? AND episode = ?");
        let latest: Option<EpisodeMetrics> = sqlx::query_as(&last_row).bind(branch).bind(episode as i64).fetch_optional(&mut **tx).await?;
        let latest_json = latest.as_ref().and_then(|m| serde_json::to_string(m).ok());
        sqlx::query(
            "UPDATE trials SET
                 episodes_done = (SELECT count(*) FROM episodes WHERE trial_id = ?1),
                 last_episode = (SELECT coalesce(max(episode), 0) FROM episodes WHERE trial_id = ?1),
                 latest = ?2, latest_reward = ?3, latest_lift_mm = ?4, latest_success_pct = ?5, latest_rotations = ?6,
                 fork_state = ?7, updated_at = ?8
             WHERE id = ?1",
        )
        .bind(branch)
        .bind(latest_json)
        .bind(latest.map(|m| m.cumulative_reward))
        .bind(latest.map(|m| m.mean_lift_mm))
        .bind(latest.map(|m| m.lift_success_pct))
        .bind(latest.map(|m| m.rotations))
        .bind(FORK_FORKED)
        .bind(now)
        .execute(&mut **tx)
        .await?;
        Ok(())
    }

    /// Branches of `parent` still waiting (at a boundary before `passed`, or at any when None)
    /// run from their first episode instead.
    pub(super) async fn fork_fallback(&self, tx: &mut WriteTx, parent: TrialId, passed: Option<u32>) -> StoreResult<()> {
        sqlx::query("UPDATE trials SET fork_state = ? WHERE fork_parent = ? AND fork_state = ? AND (?4 IS NULL OR fork_episode < ?4)")
            .bind(FORK_FALLBACK)
            .bind(parent)
            .bind(FORK_WAITING)
            .bind(passed.map(|e| e as i64))
            .execute(&mut **tx)
            .await?;
        Ok(())
    }

    /// The parent stored its replay of `episode`: branches forked at or after it get it too
    /// (a replay may arrive after the checkpoint the fork copied).
    pub(super) async fn fork_replay(&self, tx: &mut WriteTx, parent: TrialId, episode: u32, now: f64) -> StoreResult<()> {
        sqlx::query(
            "INSERT INTO replays (trial_id, episode, lift_success_pct, rotations, mean_lift_mm, frames, replay, created_at)
             SELECT b.id, r.episode, r.lift_success_pct, r.rotations, r.mean_lift_mm, r.frames, r.replay, ?4
             FROM replays r JOIN trials b ON b.fork_parent = r.trial_id AND b.fork_state = ?3 AND b.fork_episode >= r.episode
             WHERE r.trial_id = ?1 AND r.episode = ?2
             ON CONFLICT DO NOTHING",
        )
        .bind(parent)
        .bind(episode as i64)
        .bind(FORK_FORKED)
        .bind(now)
        .execute(&mut **tx)
        .await?;
        Ok(())
    }
}
