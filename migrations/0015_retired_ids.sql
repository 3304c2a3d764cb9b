-- The largest sweep and trial ids a deletion has freed: SQLite gives a new row the largest id
-- in the table plus one, so deleting the newest sweep would hand its id (and its trials' ids)
-- to the next one, and a `start_from`, a link or a page that named the deleted sweep would
-- silently mean another. New rows are numbered past these.
CREATE TABLE retired_ids (
    tbl TEXT PRIMARY KEY,
    max_id INTEGER NOT NULL
);
