//! The stated limits every accepted mission keeps, so that no mission can
//! exhaust memory or run for hours. They are checked by
//! `Mission::validate`; the numbers are part of the service's contract.

/// Largest mission document, bytes.
pub const MAX_DOCUMENT_BYTES: usize = 1 << 20;
/// Cells of the grid (`Lx * Wy`).
pub const MAX_CELLS: usize = 1_000_000;
/// Bytes of a run's maps: every UAV keeps its own (and the global
/// observer one), 13 bytes a cell, 41 when they predict a drift
/// (`engine::belief`). 128 UAVs on 1,000,000 cells need 1.68 GB.
pub const MAX_MAP_BYTES: f64 = 1.7e9;
/// Bytes a map keeps per cell, without and with a predicted drift.
pub const MAP_BYTES_PER_CELL: f64 = 13.0;
pub const PREDICTING_MAP_BYTES_PER_CELL: f64 = 41.0;
/// UAVs in a fleet.
pub const MAX_FLEET: usize = 128;
/// Prediction horizon `m`.
pub const MAX_HORIZON: usize = 12;
/// Blocks a side of a potential's grid (`engine::potential`: a solve
/// costs `nx ny log(nx ny)` on a rectangle, conjugate-gradient iterations
/// of `nx ny` each on an outlined area, and every searcher keeps its
/// field).
pub const MAX_POTENTIAL_BLOCKS: usize = 256;
/// Simulated duration, seconds.
pub const MAX_DURATION: f64 = 7_200.0;
/// Decision steps (`duration / dt`).
pub const MAX_STEPS: u32 = 72_000;
/// Decision interval bounds, seconds.
pub const MIN_DT: f64 = 0.1;
pub const MAX_DT: f64 = 10.0;
/// Priors, denied areas, vertices per polygon, explicit targets.
pub const MAX_PRIORS: usize = 1_000;
pub const MAX_DENIED_AREAS: usize = 256;
/// Landing sites besides the vehicles' own launch points.
pub const MAX_LANDING_SITES: usize = 32;
pub const MAX_POLYGON_POINTS: usize = 64;
pub const MAX_TARGETS: usize = 1_000;
/// History length `H` of a message package.
pub const MAX_HISTORY: usize = 1_000;
/// Cells of one footprint (sensor or planning).
pub const MAX_FOOTPRINT_CELLS: usize = 40_000;
/// Genetic algorithm: population and generations.
pub const MAX_POPULATION: usize = 1_000;
pub const MAX_GENERATIONS: usize = 1_000;
/// Variants in a mission.
pub const MAX_VARIANTS: usize = 64;
/// Vehicle types in a mission.
pub const MAX_VEHICLE_TYPES: usize = 16;
/// Upper bound of search nodes over a whole run: steps x UAVs x the
/// decision tree at the largest horizon the mission can ask for. At the
/// engine's tens of nanoseconds per node this keeps any run to minutes.
pub const MAX_SEARCH_NODES: f64 = 6e9;

/// Nodes of a drift's velocity field.
pub const MAX_DRIFT_FIELD_NODES: usize = 65_536;
/// Cell updates of a drift's transport over a whole run (maps x cells x
/// substeps x steps): at a few nanoseconds each, about a minute.
pub const MAX_DRIFT_WORK: f64 = 2e10;

/// Runs per variant of one experiment on the command line.
pub const MAX_EXPERIMENT_RUNS: usize = 1_000;
/// Runs per variant of one experiment over the service's API.
pub const MAX_SERVICE_EXPERIMENT_RUNS: usize = 100;
/// Variants (and pairs) of one experiment over the service's API.
pub const MAX_SERVICE_EXPERIMENT_VARIANTS: usize = 16;
/// Simulated steps (runs x variants x steps) of one experiment over the
/// service's API: about 300 paper-dynamic runs, minutes on two cores, so
/// that one request cannot hold a worker for hours.
pub const MAX_SERVICE_EXPERIMENT_STEPS: u64 = 270_000;
