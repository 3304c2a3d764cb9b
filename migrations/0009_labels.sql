-- A sweep's tags (a JSON array of strings) and note: how a researcher finds and remembers it.
-- Changeable after creation (PATCH /api/sweeps/{id}); never part of its definition.
ALTER TABLE sweeps ADD COLUMN tags TEXT NOT NULL DEFAULT '[]';
ALTER TABLE sweeps ADD COLUMN note TEXT NOT NULL DEFAULT '';
