-- The build of the worker that claimed the lease, as its X-Waddington-Build header names it
-- ("0.1.0+<commit>"; the version alone from builds before the commit was sent); NULL when it
-- sent none, and for leases from before this column.
ALTER TABLE leases ADD COLUMN build TEXT;
-- The builds that stored each trial's episode rows ('' when unknown), each with the first
-- episode it stored: a trial resumed by another build has two, in that order. A branch (fork or
-- start_from) also has its source's builds that began at or before its boundary.
CREATE TABLE trial_builds (
    trial_id INTEGER NOT NULL REFERENCES trials(id),
    build TEXT NOT NULL,
    first_episode INTEGER NOT NULL,
    PRIMARY KEY (trial_id, build)
) WITHOUT ROWID;
-- Rows stored before builds were recorded: by a build nobody knows, from the first episode.
INSERT INTO trial_builds (trial_id, build, first_episode) SELECT id, '', 1 FROM trials WHERE episodes_done > 0;
