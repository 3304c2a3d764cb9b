-- Forked prefixes (experiment::fork): a trial whose first phases are the same computation as an
-- earlier trial's of its sweep (its fork parent) waits until the parent stores its checkpoint
-- at the boundary (fork_episode), then starts from a copy of it and of the parent's rows up to
-- there. fork_state: NULL, not a branch; 'waiting'; 'forked' (copied); 'fallback' (the parent
-- ended or passed the boundary without that checkpoint: the trial runs from its first episode).
ALTER TABLE trials ADD COLUMN fork_parent INTEGER REFERENCES trials(id);
ALTER TABLE trials ADD COLUMN fork_episode INTEGER;
ALTER TABLE trials ADD COLUMN fork_state TEXT CHECK (fork_state IN ('waiting', 'forked', 'fallback'));
CREATE INDEX trials_by_fork_parent ON trials (fork_parent) WHERE fork_parent IS NOT NULL;
-- The trial whose checkpoint this is, when it is a fork's copy of its parent's (NULL: the
-- trial's own); the worker is then told the parent's curriculum, which the header names.
ALTER TABLE checkpoints ADD COLUMN from_trial INTEGER;
