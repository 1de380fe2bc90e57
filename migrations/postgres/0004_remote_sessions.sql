-- External-world sessions across processes. A vehicle's report posted to
-- an API server travels to the worker that runs the session as a command
-- of kind 'telemetry' (orders are kind 'order'); the worker stores each
-- step's plan frame in `plans`, where an API server reads it for
-- GET /next and its streams, and the run's pacing and session state in
-- `live_state`.
ALTER TABLE commands ADD COLUMN kind TEXT NOT NULL DEFAULT 'order'
    CHECK (kind IN ('order', 'telemetry'));

-- The latest plan frame of an external session (one row a run).
CREATE TABLE plans (
    run_id  BIGINT  PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE,
    step    BIGINT  NOT NULL,
    body    TEXT    NOT NULL
);

-- A live run's pacing and, for an external session, the session's state,
-- as its worker last wrote them (JSON: paused, speed, session): what an
-- API server shows in GET /api/runs/{id}.
CREATE TABLE live_state (
    run_id  BIGINT  PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE,
    state   TEXT    NOT NULL
);
