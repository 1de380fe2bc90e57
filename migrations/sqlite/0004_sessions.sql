-- External-world sessions (live planning for real vehicles): the world a
-- run senses, and what the vehicles reported, stored as the run's input.
ALTER TABLE runs ADD COLUMN world TEXT NOT NULL DEFAULT 'simulated'
    CHECK (world IN ('simulated', 'external'));
-- Seconds of silence after which a vehicle of an external session is
-- marked lost.
ALTER TABLE runs ADD COLUMN heartbeat_timeout REAL;

-- One row per step of an external session: the engine's input for that
-- step (JSON {"lost": [uav, ...], "reports": [{uav, x, y, heading,
-- detections: [cell, ...]}, ...]}). Replaying these with the run's seed
-- and its command events gives the same steps and plans.
CREATE TABLE session_inputs (
    run_id  INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    step    INTEGER NOT NULL,
    input   TEXT    NOT NULL,
    PRIMARY KEY (run_id, step)
) WITHOUT ROWID;
