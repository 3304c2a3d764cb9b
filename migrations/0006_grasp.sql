-- The grasp measure (EpisodeMetrics::grasp_pct): % of steps with the ball in the band and at
-- least two pads on it. Rows stored before it existed keep NULL (not measured).
ALTER TABLE episodes ADD COLUMN grasp_pct REAL;
