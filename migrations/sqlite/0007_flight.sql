-- Batteries (vehicle types with an endurance): where the vehicle is
-- ('flying', 'returning', 'landed'), seconds of flight left on the battery
-- in use, seconds in the air so far and returns started so far. All NULL
-- for a vehicle that flies as long as the mission lasts.
ALTER TABLE uav_steps ADD COLUMN flight TEXT
    CHECK (flight IS NULL OR flight IN ('flying', 'returning', 'landed'));
ALTER TABLE uav_steps ADD COLUMN endurance REAL;
ALTER TABLE uav_steps ADD COLUMN flight_time REAL;
ALTER TABLE uav_steps ADD COLUMN returns INTEGER;
