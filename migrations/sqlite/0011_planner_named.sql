-- The default planner of a mission document without `planner` became
-- `guided_mpc` (issue 13's evidence). Documents stored before named the
-- paper's MPC by leaving the field out; they now say so, so that a stored
-- mission, a queued or interrupted run and a queued experiment mean what
-- they meant when they were accepted. Every document written from here on
-- names its planner. The field goes first in the text; the rest of it is
-- kept byte for byte (no re-rendering of its numbers).
UPDATE missions
    SET document = '{"planner":"mpc",' || substr(document, 2)
    WHERE json_valid(document) AND json_type(document) = 'object'
      AND json_type(document, '$.planner') IS NULL
      AND document LIKE '{"%';
UPDATE runs
    SET mission = '{"planner":"mpc",' || substr(mission, 2)
    WHERE json_valid(mission) AND json_type(mission) = 'object'
      AND json_type(mission, '$.planner') IS NULL
      AND mission LIKE '{"%';
-- An experiment's request holds a mission document under `mission` (or
-- names a stored mission or a scenario, which say their planner above or
-- in the code).
UPDATE experiments
    SET request = json_set(request, '$.mission.planner', 'mpc')
    WHERE json_valid(request) AND json_type(request, '$.mission') = 'object'
      AND json_type(request, '$.mission.planner') IS NULL;
