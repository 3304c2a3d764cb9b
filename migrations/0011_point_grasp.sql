-- The summary's hold-versus-juggle measure: each trial's grasp_pct (steps in the band with at
-- least two fingers on the ball) at its checkpoint points; NULL where it was not measured
-- (rows recorded before the column existed). The covering index gains it, so the summary's
-- per-cell sums still read the index alone.
ALTER TABLE trial_points ADD COLUMN grasp_pct REAL;
DROP INDEX trial_points_by_episode;
CREATE INDEX trial_points_by_episode
    ON trial_points (sweep_id, episode, cell, lift_success_pct, mean_lift_mm, rotations, cumulative_reward, grasp_pct);
