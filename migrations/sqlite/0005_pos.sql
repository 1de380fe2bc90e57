-- Probability of success (search theory) per step: the share of the
-- prior's target mass the fleet's looks have detected. Runs stored before
-- this column existed read 0.
ALTER TABLE steps ADD COLUMN pos REAL NOT NULL DEFAULT 0;
