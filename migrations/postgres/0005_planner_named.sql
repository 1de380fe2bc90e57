-- The default planner of a mission document without `planner` became
-- `guided_mpc` (issue 13's evidence). Documents stored before named the
-- paper's MPC by leaving the field out; they now say so, so that a stored
-- mission, a queued or interrupted run and a queued experiment mean what
-- they meant when they were accepted. Every document written from here on
-- names its planner. The field goes first in the text; the rest of it is
-- kept byte for byte (no re-rendering of its numbers). The SQLite
-- schema's 0011.
UPDATE missions
    SET document = '{"planner":"mpc",' || substr(document, 2)
    WHERE document LIKE '{"%' AND NOT (document::jsonb ? 'planner');
UPDATE runs
    SET mission = '{"planner":"mpc",' || substr(mission, 2)
    WHERE mission LIKE '{"%' AND NOT (mission::jsonb ? 'planner');
UPDATE experiments
    SET request = jsonb_set(request::jsonb, '{mission,planner}', '"mpc"')::text
    WHERE jsonb_typeof(request::jsonb -> 'mission') = 'object'
      AND NOT ((request::jsonb -> 'mission') ? 'planner');
