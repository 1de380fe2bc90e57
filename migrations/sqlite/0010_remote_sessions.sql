-- The PostgreSQL schema's 0004 (commands of kind 'telemetry', the latest
-- plan of each external session), so that both backends hold the same
-- tables. One SQLite process writes the plans too (a session's state on
-- disk) and leaves the commands empty.
ALTER TABLE commands ADD COLUMN kind TEXT NOT NULL DEFAULT 'order'
    CHECK (kind IN ('order', 'telemetry'));

CREATE TABLE plans (
    run_id  INTEGER PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE,
    step    INTEGER NOT NULL,
    body    TEXT    NOT NULL
);

-- A live run's pacing and, for an external session, the session's state,
-- as its worker last wrote them (JSON: paused, speed, session): what an
-- API server shows in GET /api/runs/{id}.
CREATE TABLE live_state (
    run_id  INTEGER  PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE,
    state   TEXT    NOT NULL
);
