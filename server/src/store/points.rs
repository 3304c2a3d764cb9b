//! The summary's and figures' inputs: per-trial metrics at checkpoint episodes, each trial's
//! latest metrics, and per-cell sums, read from `trial_points` (written at ingestion) when the
//! interval allows and otherwise, slowly, from the episode rows.

use sqlx::{QueryBuilder, Sqlite};

use super::{Store, StoreResult};
use crate::model::{checkpoints, CellSums, PointRow, SummaryMetrics, SweepId, SweepMeta, TrialFactors, TrialFinal, TrialId};

#[derive(sqlx::FromRow)]
struct FinalRecord {
    id: TrialId,
    cell: i64,
    #[sqlx(flatten)]
    factors: TrialFactors,
    last_episode: u32,
    latest_success_pct: Option<f64>,
    latest_lift_mm: Option<f64>,
    latest_rotations: Option<f64>,
    latest_reward: Option<f64>,
    /// Read from the `latest` JSON (NULL when its row did not measure the grasp).
    latest_grasp_pct: Option<f64>,
}

/// One cell at one episode: the count, and Σx, Σx² of each summary metric.
#[derive(sqlx::FromRow)]
struct SumsRecord {
    cell: i64,
    episode: u32,
    count: i64,
    success_sum: f64,
    success_sq: f64,
    lift_sum: f64,
    lift_sq: f64,
    rotations_sum: f64,
    rotations_sq: f64,
    reward_sum: f64,
    reward_sq: f64,
    /// Over the trials whose grasp was measured (NULL is skipped).
    grasp_count: i64,
    grasp_sum: Option<f64>,
    grasp_sq: Option<f64>,
}

/// Aggregates over rows that carry the summary's four metrics, rotations clipped at 0, and the
/// grasp where it was measured.
const SUMS: &str = "count(*) AS count,
     sum(lift_success_pct) AS success_sum, sum(lift_success_pct * lift_success_pct) AS success_sq,
     sum(mean_lift_mm) AS lift_sum, sum(mean_lift_mm * mean_lift_mm) AS lift_sq,
     sum(max(rotations, 0.0)) AS rotations_sum, sum(max(rotations, 0.0) * max(rotations, 0.0)) AS rotations_sq,
     sum(cumulative_reward) AS reward_sum, sum(cumulative_reward * cumulative_reward) AS reward_sq,
     count(grasp_pct) AS grasp_count, sum(grasp_pct) AS grasp_sum, sum(grasp_pct * grasp_pct) AS grasp_sq";

impl Store {
    /// Every trial's metrics at the checkpoint episodes `every, 2·every, …` and `last`.
    /// Read from trial_points when `every` is a multiple of the sweep's point interval,
    /// otherwise (slowly) from the episode rows.
    pub async fn points(&self, meta: &SweepMeta, every: u32) -> StoreResult<Vec<PointRow>> {
        let sql = if every.is_multiple_of(meta.point_every.max(1)) {
            "SELECT trial_id, episode, cumulative_reward, mean_lift_mm, lift_success_pct, rotations, grasp_pct FROM trial_points
             WHERE sweep_id = ? AND (episode % ? = 0 OR episode = ?)"
        } else {
            "SELECT e.trial_id, e.episode, e.cumulative_reward, e.mean_lift_mm, e.lift_success_pct, e.rotations, e.grasp_pct
             FROM trials t JOIN episodes e ON e.trial_id = t.id
             WHERE t.sweep_id = ? AND (e.episode % ? = 0 OR e.episode = ?)"
        };
        Ok(sqlx::query_as(sql).bind(meta.id).bind(every as i64).bind(meta.episodes as i64).fetch_all(&self.reads).await?)
    }

    /// Every trial's factors and latest summary metrics, in queue order.
    pub async fn trial_finals(&self, sweep: SweepId) -> StoreResult<Vec<TrialFinal>> {
        let rows: Vec<FinalRecord> = sqlx::query_as(
            "SELECT id, cell, variant, curriculum, tactile, object, seed, lr_schedule, desired_lift_mm, last_episode,
                    latest_reward, latest_lift_mm, latest_success_pct, latest_rotations,
                    CAST(json_extract(latest, '$.grasp_pct') AS REAL) AS latest_grasp_pct
             FROM trials WHERE sweep_id = ? ORDER BY idx",
        )
        .bind(sweep)
        .fetch_all(&self.reads)
        .await?;
        Ok(rows
            .into_iter()
            .map(|r| {
                let latest = match (r.latest_success_pct, r.latest_lift_mm, r.latest_rotations, r.latest_reward) {
                    (Some(lift_success_pct), Some(mean_lift_mm), Some(rotations), Some(cumulative_reward)) => {
                        Some(SummaryMetrics { lift_success_pct, mean_lift_mm, rotations, cumulative_reward, grasp_pct: r.latest_grasp_pct })
                    }
                    _ => None,
                };
                TrialFinal { id: r.id, cell: r.cell, factors: r.factors, last_episode: r.last_episode, latest }
            })
            .collect())
    }

    /// Per cell and checkpoint episode (`every, 2·every, …` and the last), the count, sums and
    /// sums of squares of the summary's metrics over trials, rotations clipped at 0.
    /// Aggregated in SQL from trial_points' covering index when `every` is a multiple of the
    /// sweep's point interval, otherwise (slowly) from the episode rows.
    pub async fn cell_sums(&self, meta: &SweepMeta, every: u32) -> StoreResult<Vec<CellSums>> {
        let rows: Vec<SumsRecord> = if every.is_multiple_of(meta.point_every.max(1)) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(format!("SELECT cell, episode, {SUMS} FROM trial_points WHERE sweep_id = "));
            q.push_bind(meta.id).push(" AND episode IN (");
            let mut list = q.separated(", ");
            for e in checkpoints(every, meta.episodes) {
                list.push_bind(e as i64);
            }
            q.push(") GROUP BY cell, episode");
            q.build_query_as().fetch_all(&self.reads).await?
        } else {
            let sql = format!(
                "SELECT cell, episode, {SUMS} FROM
                     (SELECT t.cell AS cell, e.episode AS episode, e.lift_success_pct AS lift_success_pct, e.mean_lift_mm AS mean_lift_mm,
                             e.rotations AS rotations, e.cumulative_reward AS cumulative_reward, e.grasp_pct AS grasp_pct
                      FROM trials t JOIN episodes e ON e.trial_id = t.id
                      WHERE t.sweep_id = ?1 AND (e.episode % ?2 = 0 OR e.episode = ?3))
                 GROUP BY cell, episode"
            );
            sqlx::query_as(&sql).bind(meta.id).bind(every as i64).bind(meta.episodes as i64).fetch_all(&self.reads).await?
        };
        Ok(rows
            .into_iter()
            .map(|r| CellSums {
                cell: r.cell,
                episode: r.episode,
                count: r.count as u64,
                sum: SummaryMetrics {
                    lift_success_pct: r.success_sum,
                    mean_lift_mm: r.lift_sum,
                    rotations: r.rotations_sum,
                    cumulative_reward: r.reward_sum,
                    grasp_pct: r.grasp_sum,
                },
                sum_sq: SummaryMetrics {
                    lift_success_pct: r.success_sq,
                    mean_lift_mm: r.lift_sq,
                    rotations: r.rotations_sq,
                    cumulative_reward: r.reward_sq,
                    grasp_pct: r.grasp_sq,
                },
                grasp_count: r.grasp_count as u64,
            })
            .collect())
    }
}
