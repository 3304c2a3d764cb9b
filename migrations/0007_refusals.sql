-- Why each lease ended (a worker's failure or refusal, an expiry), and whether the worker
-- refused the trial (its build cannot read the spec): a refused trial is never leased to that
-- worker again, and a trial failed after its attempts names every worker's reason.
ALTER TABLE leases ADD COLUMN end_reason TEXT;
ALTER TABLE leases ADD COLUMN refused INTEGER NOT NULL DEFAULT 0;
CREATE INDEX leases_refused ON leases (worker, trial_id) WHERE refused = 1;
