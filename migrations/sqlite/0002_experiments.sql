-- Monte Carlo experiments run by the service.
CREATE TABLE experiments (
    id           INTEGER PRIMARY KEY,
    status       TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'done', 'failed', 'interrupted')),
    request      TEXT    NOT NULL,        -- the request as accepted, JSON
    runs_total   INTEGER NOT NULL,
    result       TEXT,                    -- the experiment output, JSON, when done
    error        TEXT,
    created_at   TEXT    NOT NULL,
    finished_at  TEXT
);
