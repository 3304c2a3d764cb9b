-- Sweeps that start from another sweep's stored states (experiment::sweep::StartFrom): the
-- trial whose checkpoint and first fork_episode rows a trial started from. No foreign key: the
-- other sweep may be deleted later, and what was copied stays.
ALTER TABLE trials ADD COLUMN started_from INTEGER;
-- The curriculum named in a copied checkpoint's header (its trial's), kept with the copy so it
-- does not depend on that trial still being stored.
ALTER TABLE checkpoints ADD COLUMN from_curriculum TEXT;
