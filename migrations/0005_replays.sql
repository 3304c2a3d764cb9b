-- One evaluation replay per trial and checkpoint episode (experiment::replay::Replay as JSON,
-- about 63 kB for a 1,000-step episode), with its headline figures for the listing, and with
-- the trial's last replay the policy that played it (ppo's safetensors, about 26 kB).
CREATE TABLE replays (
    trial_id INTEGER NOT NULL REFERENCES trials(id),
    episode INTEGER NOT NULL,
    lift_success_pct REAL NOT NULL,
    rotations REAL NOT NULL,
    mean_lift_mm REAL NOT NULL,
    frames INTEGER NOT NULL,
    replay TEXT NOT NULL,
    policy BLOB,
    created_at REAL NOT NULL,
    PRIMARY KEY (trial_id, episode)
);
