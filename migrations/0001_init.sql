-- The coordinator's schema. Times are unix seconds (REAL).

CREATE TABLE sweeps (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    -- experiment::sweep::SweepDef as JSON (presets and defaults applied).
    definition TEXT NOT NULL,
    state TEXT NOT NULL DEFAULT 'queued' CHECK (state IN ('queued', 'running', 'done', 'cancelled', 'failed')),
    episodes_per_trial INTEGER NOT NULL,
    trial_count INTEGER NOT NULL,
    -- trial_points holds every trial's metrics at episodes that are multiples of this, and at the last.
    point_every INTEGER NOT NULL,
    -- JSON array of 1-based episodes after which a curriculum switches phase.
    switch_after TEXT NOT NULL,
    created_at REAL NOT NULL,
    finished_at REAL
);

CREATE TABLE trials (
    id INTEGER PRIMARY KEY,
    sweep_id INTEGER NOT NULL REFERENCES sweeps(id),
    -- Position in the sweep's queue (seeds vary slowest).
    idx INTEGER NOT NULL,
    curriculum TEXT NOT NULL,
    tactile TEXT NOT NULL,
    object TEXT NOT NULL,
    seed INTEGER NOT NULL,
    lr_schedule TEXT NOT NULL,
    desired_lift_mm REAL NOT NULL,
    -- experiment::TrialSpec as JSON.
    spec TEXT NOT NULL,
    episodes INTEGER NOT NULL,
    state TEXT NOT NULL DEFAULT 'queued' CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    -- Failed attempts so far (expired or failed leases; a release does not count).
    attempts INTEGER NOT NULL DEFAULT 0,
    lease_id INTEGER,
    worker TEXT,
    slot INTEGER,
    -- Distinct episodes stored, and the highest.
    episodes_done INTEGER NOT NULL DEFAULT 0,
    last_episode INTEGER NOT NULL DEFAULT 0,
    -- experiment::EpisodeMetrics of last_episode, as JSON.
    latest TEXT,
    fail_reason TEXT,
    checkpoint BLOB,
    checkpoint_episode INTEGER,
    updated_at REAL NOT NULL,
    UNIQUE (sweep_id, idx)
);
CREATE INDEX trials_by_state ON trials (state, sweep_id, idx);

CREATE TABLE leases (
    id INTEGER PRIMARY KEY,
    trial_id INTEGER NOT NULL REFERENCES trials(id),
    token TEXT NOT NULL,
    worker TEXT NOT NULL,
    slot INTEGER NOT NULL,
    state TEXT NOT NULL CHECK (state IN ('active', 'expired', 'released', 'completed', 'failed', 'cancelled')),
    created_at REAL NOT NULL,
    expires_at REAL NOT NULL,
    ended_at REAL
);
CREATE INDEX leases_active ON leases (state, expires_at);
CREATE INDEX leases_by_trial ON leases (trial_id);

-- One row per trial and episode, whatever is re-sent.
CREATE TABLE episodes (
    trial_id INTEGER NOT NULL,
    episode INTEGER NOT NULL,
    c_r REAL NOT NULL,
    c_l REAL NOT NULL,
    lr_mult REAL NOT NULL,
    cumulative_reward REAL NOT NULL,
    reward_rot REAL NOT NULL,
    reward_lift REAL NOT NULL,
    mean_lift_mm REAL NOT NULL,
    max_lift_mm REAL NOT NULL,
    lift_success_pct REAL NOT NULL,
    rotations REAL NOT NULL,
    contact_pct REAL NOT NULL,
    policy_loss REAL NOT NULL,
    value_loss REAL NOT NULL,
    entropy REAL NOT NULL,
    approx_kl REAL NOT NULL,
    clip_frac REAL NOT NULL,
    PRIMARY KEY (trial_id, episode)
) WITHOUT ROWID;

-- The summary's source: each trial's metrics at checkpoint episodes, written at ingestion
-- alongside the episode row (same idempotence), so summaries never scan `episodes`.
CREATE TABLE trial_points (
    sweep_id INTEGER NOT NULL,
    trial_id INTEGER NOT NULL,
    episode INTEGER NOT NULL,
    cumulative_reward REAL NOT NULL,
    mean_lift_mm REAL NOT NULL,
    lift_success_pct REAL NOT NULL,
    rotations REAL NOT NULL,
    PRIMARY KEY (sweep_id, trial_id, episode)
) WITHOUT ROWID;
