-- The commands table of the PostgreSQL schema (migrations/postgres/0003),
-- so that both backends hold the same tables; one SQLite process hands
-- orders to its runs directly and leaves it empty.
CREATE TABLE commands (
    id          INTEGER PRIMARY KEY,
    run_id      INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    body        TEXT    NOT NULL,
    status      TEXT    NOT NULL CHECK (status IN ('pending', 'taken', 'answered')),
    reply       TEXT,
    created_at  TEXT    NOT NULL
);
