-- What the WebSocket stream needs beyond steps, uav_steps and events, so
-- that a run can be streamed from storage exactly as it streamed live.
CREATE TABLE frames (
    run_id  INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    step    INTEGER NOT NULL,
    links   TEXT    NOT NULL,   -- JSON [[sender, receiver], ...] of links that delivered
    areas   TEXT    NOT NULL,   -- JSON denied-area geometries at this step
    -- Global-map cells whose quantised values (round(v * 255)) changed at
    -- this step, as runs of consecutive indices: per run a little-endian
    -- u32 first index and u16 length, then that many p bytes, then as many
    -- chi bytes. Step 0 holds every cell.
    cells   BLOB    NOT NULL,
    PRIMARY KEY (run_id, step)
);
