-- The sweep variant a trial belongs to ('' when its sweep lists none): a factor like the
-- curriculum, part of the trial's cell.
ALTER TABLE trials ADD COLUMN variant TEXT NOT NULL DEFAULT '';
