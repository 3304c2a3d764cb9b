-- The oldest lease protocol a worker must speak to run the trial: 3 for adaptive curricula (a
-- phase's `until`, which a protocol-2 build reads without error and would run as a fixed
-- phase), 2 for every other trial. Claims skip trials the claiming worker's protocol is below.
ALTER TABLE trials ADD COLUMN needs_protocol INTEGER NOT NULL DEFAULT 2;
