-- uavsearch storage. Times are RFC 3339 UTC text; documents are JSON text.

CREATE TABLE missions (
    id          INTEGER PRIMARY KEY,
    name        TEXT    NOT NULL,
    created_at  TEXT    NOT NULL,
    document    TEXT    NOT NULL          -- the validated mission, JSON
);

CREATE TABLE runs (
    id           INTEGER PRIMARY KEY,
    mission_id   INTEGER REFERENCES missions(id),
    scenario     TEXT,                    -- built-in scenario name, if any
    variant      TEXT,
    seed         INTEGER NOT NULL,
    mode         TEXT    NOT NULL CHECK (mode IN ('batch', 'live')),
    speed        REAL    NOT NULL,
    status       TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled', 'interrupted')),
    steps_total  INTEGER NOT NULL,
    steps_done   INTEGER NOT NULL DEFAULT 0,
    mission      TEXT    NOT NULL,        -- the resolved mission that runs, JSON
    summary      TEXT,                    -- JSON, when finished
    error        TEXT,
    created_at   TEXT    NOT NULL,
    started_at   TEXT,
    finished_at  TEXT
);
CREATE INDEX runs_by_mission ON runs (mission_id, id);
CREATE INDEX runs_by_status ON runs (status, id);

-- One row per run and step: the global figures of the model's section 9.
CREATE TABLE steps (
    run_id                INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    step                  INTEGER NOT NULL,
    t                     REAL    NOT NULL,
    uncertainty           REAL    NOT NULL,
    residual_probability  REAL    NOT NULL,
    targets_found         INTEGER NOT NULL,
    false_confirmations   INTEGER NOT NULL,
    coverage              REAL    NOT NULL,
    repeated_looks        INTEGER NOT NULL,
    messages              INTEGER NOT NULL,
    bytes_sent            INTEGER NOT NULL,
    PRIMARY KEY (run_id, step)
) WITHOUT ROWID;

-- One row per run, step and UAV.
CREATE TABLE uav_steps (
    run_id                INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    step                  INTEGER NOT NULL,
    uav                   INTEGER NOT NULL,
    type                  TEXT    NOT NULL,
    x                     REAL    NOT NULL,
    y                     REAL    NOT NULL,
    heading               REAL    NOT NULL,
    j                     INTEGER NOT NULL,
    m                     INTEGER NOT NULL,
    kw1                   REAL    NOT NULL,
    kw2                   REAL    NOT NULL,
    kw3                   REAL    NOT NULL,
    active                INTEGER NOT NULL,
    uncertainty           REAL    NOT NULL,
    residual_probability  REAL    NOT NULL,
    messages_sent         INTEGER NOT NULL,
    messages_received     INTEGER NOT NULL,
    bytes_sent            INTEGER NOT NULL,
    bytes_received        INTEGER NOT NULL,
    decision_ms           REAL    NOT NULL,
    plan_value            REAL,
    PRIMARY KEY (run_id, step, uav)
) WITHOUT ROWID;

CREATE TABLE events (
    id      INTEGER PRIMARY KEY,
    run_id  INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    step    INTEGER NOT NULL,
    t       REAL    NOT NULL,
    kind    TEXT    NOT NULL,
    data    TEXT    NOT NULL              -- the whole event, JSON
);
CREATE INDEX events_by_run ON events (run_id, step);
