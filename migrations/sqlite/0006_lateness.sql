-- How late a live run's step was published after it was due, ms
-- (NULL for batch runs and for steps written before this column).
ALTER TABLE steps ADD COLUMN late_ms REAL;
