-- The update's minibatch steps (EpisodeMetrics::minibatch_steps): how many Adam steps the update
-- after the episode took, fewer than epochs x minibatches when a KL limit ended it early. Rows
-- stored before it existed keep NULL (not recorded).
ALTER TABLE episodes ADD COLUMN minibatch_steps INTEGER;
