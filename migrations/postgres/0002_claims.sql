-- Runs claimed by workers (serve --role worker): who holds a run, until
-- when its lease runs, and the claim's generation, which every write of a
-- claimed run must match (fencing: a worker that lost its lease has its
-- later writes refused). An operator's cancel of a run a worker holds is
-- a flag the worker's heartbeat reads.
ALTER TABLE runs ADD COLUMN claimed_by TEXT;
ALTER TABLE runs ADD COLUMN lease_until TIMESTAMPTZ;
ALTER TABLE runs ADD COLUMN generation BIGINT NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN cancel_requested BOOLEAN NOT NULL DEFAULT FALSE;
-- What a worker looks for: queued runs, and running runs whose lease ran out.
CREATE INDEX runs_claimable ON runs (id) WHERE status IN ('queued', 'running');

-- The processes attached to the database, with their last heartbeat.
CREATE TABLE workers (
    id            TEXT    PRIMARY KEY,
    role          TEXT    NOT NULL CHECK (role IN ('all', 'api', 'worker')),
    host          TEXT    NOT NULL,
    pid           BIGINT  NOT NULL,
    started_at    TEXT    NOT NULL,
    heartbeat_at  TIMESTAMPTZ NOT NULL,
    stopped_at    TEXT
);

-- The runs of an experiment queued by an API server, each a job of its
-- own for the workers, claimed like runs; `output` holds what assembling
-- the experiment reads of the run (summary and global series, JSON).
CREATE TABLE experiment_runs (
    experiment_id  BIGINT  NOT NULL REFERENCES experiments(id) ON DELETE CASCADE,
    job            BIGINT  NOT NULL,
    variant        BIGINT  NOT NULL,
    seed           BIGINT  NOT NULL,
    status         TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'done')),
    claimed_by     TEXT,
    lease_until    TIMESTAMPTZ,
    generation     BIGINT  NOT NULL DEFAULT 0,
    output         TEXT,
    PRIMARY KEY (experiment_id, job)
);
CREATE INDEX experiment_runs_claimable ON experiment_runs (experiment_id, job)
    WHERE status IN ('queued', 'running');
