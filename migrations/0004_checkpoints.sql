-- Checkpoints in their own table, one per trial: the latest resume point, the lease that
-- stored it (a later lease's checkpoint replaces it whatever its episode: that lease did not
-- resume from it), and the contiguous run of stored episodes it was accepted against.
CREATE TABLE checkpoints (
    trial_id INTEGER PRIMARY KEY REFERENCES trials(id),
    lease_id INTEGER NOT NULL,
    episode INTEGER NOT NULL CHECK (episode >= 1),
    bytes BLOB NOT NULL,
    stored_at REAL NOT NULL
);
INSERT INTO checkpoints (trial_id, lease_id, episode, bytes, stored_at)
    SELECT id, COALESCE(lease_id, 0), checkpoint_episode, checkpoint, updated_at FROM trials
    WHERE checkpoint IS NOT NULL AND checkpoint_episode >= 1;
ALTER TABLE trials DROP COLUMN checkpoint;
ALTER TABLE trials DROP COLUMN checkpoint_episode;
