-- A trial's cell: its object × tactile × curriculum × lr schedule combination, numbered per
-- sweep in queue order. Copied into trial_points so summaries group without a join.
ALTER TABLE trials ADD COLUMN cell INTEGER NOT NULL DEFAULT 0;
ALTER TABLE trial_points ADD COLUMN cell INTEGER NOT NULL DEFAULT 0;
-- Covering index for the summary: a few episode seeks, no table reads.
CREATE INDEX trial_points_by_episode
    ON trial_points (sweep_id, episode, cell, lift_success_pct, mean_lift_mm, rotations, cumulative_reward);
-- The latest episode's summary metrics as columns, so summaries read no JSON.
ALTER TABLE trials ADD COLUMN latest_reward REAL;
ALTER TABLE trials ADD COLUMN latest_lift_mm REAL;
ALTER TABLE trials ADD COLUMN latest_success_pct REAL;
ALTER TABLE trials ADD COLUMN latest_rotations REAL;
