-- The claim columns of the PostgreSQL schema (migrations/postgres/0002),
-- so that both backends hold the same tables. A SQLite database has one
-- process (serve --role all), which claims nothing: generation stays 0
-- and the other columns NULL.
ALTER TABLE runs ADD COLUMN claimed_by TEXT;
ALTER TABLE runs ADD COLUMN lease_until TEXT;
ALTER TABLE runs ADD COLUMN generation INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;

CREATE TABLE workers (
    id            TEXT    PRIMARY KEY,
    role          TEXT    NOT NULL CHECK (role IN ('all', 'api', 'worker')),
    host          TEXT    NOT NULL,
    pid           INTEGER NOT NULL,
    started_at    TEXT    NOT NULL,
    heartbeat_at  TEXT    NOT NULL,
    stopped_at    TEXT
);

CREATE TABLE experiment_runs (
    experiment_id  INTEGER NOT NULL REFERENCES experiments(id) ON DELETE CASCADE,
    job            INTEGER NOT NULL,
    variant        INTEGER NOT NULL,
    seed           INTEGER NOT NULL,
    status         TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'done')),
    claimed_by     TEXT,
    lease_until    TEXT,
    generation     INTEGER NOT NULL DEFAULT 0,
    output         TEXT,
    PRIMARY KEY (experiment_id, job)
);
