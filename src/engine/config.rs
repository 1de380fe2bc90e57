//! What a run is made of, as the engine runs it: plain data with every
//! default filled in and every choice resolved (the objective and the
//! expert table of each vehicle type, the shape of each denied area).
//!
//! A [`Config`] comes from one place, `mission::Mission::compile`, which
//! validates the document first: the engine trusts it and checks nothing
//! here but what only the engine can (the jump range a vehicle type can
//! fly, [`super::sim::Simulation::new`]). Nothing here is serde: the
//! mission document is the only input format.

use super::area::Outline;
use super::baseline::Planner;
use super::belief::Prior;
use super::drift::Drift;
use super::expert::ExpertTable;
use super::potential::PotentialParams;
use super::sensor::Footprint;
use super::solver::ga::GaParams;
use super::threat::Geometry;

/// One run's configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// `L`, metres east-west.
    pub width: f64,
    /// `W`, metres north-south.
    pub height: f64,
    /// Cell side `r`, metres.
    pub cell: f64,
    /// The area when it is not the whole `L x W` rectangle (`engine::area`).
    pub outline: Option<Outline>,
    /// Decision interval `dt`, seconds.
    pub dt: f64,
    /// Steps to simulate (`duration / dt`).
    pub steps: u32,
    /// Prior knowledge (eq. 4) and the background under it.
    pub priors: Vec<Prior>,
    /// Prior knowledge by search segment (`engine::belief::added_map`).
    pub segments: Segments,
    /// Prior knowledge as a probability raster, resampled onto the grid
    /// (`engine::belief::added_map`).
    pub raster: Option<RasterPrior>,
    pub p_floor: f64,
    pub sensing: Sensing,
    pub targets: Targets,
    pub denied_areas: Vec<DeniedArea>,
    /// Targets that drift (`None`: they stay put, the paper's world).
    pub drift: Option<Drift>,
    /// Vehicle types in the document's order (by name).
    pub vehicle_types: Vec<VehicleType>,
    /// One entry per UAV; UAV ids are 1-based in this order.
    pub fleet: Vec<FleetEntry>,
    /// Where a vehicle with an endurance may land besides its own
    /// `launch`, metres.
    pub landing_sites: Vec<(f64, f64)>,
    pub comms: Comms,
    pub solver: Solver,
    pub planner: Planner,
    /// The lawnmower's track direction, degrees counter-clockwise from
    /// east (`None`: the area's narrowest direction on a shaped area,
    /// the strips of `engine::baseline::lawnmower` on a rectangle).
    pub survey_angle: Option<f64>,
    /// `w1, w2, w3` (eq. 13).
    pub weights: [f64; 3],
    /// The potentials of `hedac` and `guided_mpc`.
    pub guidance: Guidance,
    pub collision: Collision,
    pub safety: Safety,
}

/// Search segments: polygons (local metres) with a probability of area.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Segments {
    /// `(ring, POA)` per segment.
    pub segments: Vec<(Vec<[f64; 2]>, f64)>,
    /// The `p` the densest cell is given.
    pub peak: f64,
}

/// A raster prior: the probability mass it puts on each cell (the
/// mission resamples the raster onto the grid), and the `p` the densest
/// searched cell is given.
#[derive(Clone, Debug, PartialEq)]
pub struct RasterPrior {
    pub mass: std::sync::Arc<Vec<f64>>,
    pub peak: f64,
}

/// The long-range potentials (`engine::potential`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guidance {
    /// HEDAC's potential of the undetected probability.
    pub hedac: PotentialParams,
    /// The guided MPC's potential of the undetected probability.
    pub guided: PotentialParams,
    /// Steps of search each predicted state's potential stands for.
    pub weight: f64,
    /// The share of `w2` the guided MPC's searchers keep.
    pub environment: f64,
}

/// Detection model and confirmation (eqs. 3, 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensing {
    pub p_d: f64,
    pub p_f: f64,
    pub delta_p: f64,
    pub confirm_detections: u16,
    pub tentative_weight: f64,
}

/// Where the true targets are.
#[derive(Clone, Debug, PartialEq)]
pub enum Targets {
    /// Given positions, metres.
    Explicit(Vec<(f64, f64)>),
    /// One per prior, drawn by the run's seed from the prior's Gaussian.
    FromPriors,
    /// This many, drawn by the run's seed from the whole prior map (blobs,
    /// segments, raster and floor): a cell with probability proportional
    /// to its `p`, a point uniformly in it (`engine::world`).
    Drawn(usize),
}

/// Constant-velocity motion that bounces off the area boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// m/s.
    pub speed: f64,
    /// Degrees counterclockwise from east; `None`: drawn from the seed.
    pub heading: Option<f64>,
}

/// A denied area at time 0.
#[derive(Clone, Debug, PartialEq)]
pub struct DeniedArea {
    pub geometry: Geometry,
    pub motion: Option<Motion>,
    /// Highest altitude it affects, metres; `None` for all.
    pub ceiling: Option<f64>,
}

/// A vehicle's role.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Rotor,
    FixedWing,
}

/// What a vehicle optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// Eq. 13 over its sensor footprint.
    Search,
    /// Eq. 13's search terms over a wide planning footprint.
    Loiter,
    /// Age-of-information relay reward.
    Relay,
}

/// How a vehicle type picks `j`, `m` and `kw`.
#[derive(Clone, Debug, PartialEq)]
pub enum Expert {
    /// Expert systems off: fixed `j` and `m`.
    Fixed { j: i32, m: usize },
    /// Both expert systems with this table.
    Table(ExpertTable),
}

/// A vehicle type.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleType {
    pub name: String,
    pub role: Role,
    /// Flight altitude, metres.
    pub altitude: f64,
    pub speed_min: f64,
    pub speed_max: f64,
    /// `a_max` of eq. 16, m/s^2.
    pub accel_max: f64,
    /// Search sensor.
    pub sensor: Option<Footprint>,
    /// The footprint the planner scores (the sensor, a loiter footprint,
    /// or none for the relay).
    pub scored: Option<Footprint>,
    pub comm_range: f64,
    pub perception_range: f64,
    pub objective: Objective,
    pub expert: Expert,
    /// Flight time on one battery, s, and the reserve it keeps for
    /// landing (`None`: it flies for as long as the mission lasts).
    pub endurance: Option<Endurance>,
}

/// A vehicle type's battery.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Endurance {
    /// Seconds of flight on a full battery.
    pub seconds: f64,
    /// Seconds left on landing that the return keeps in hand.
    pub reserve: f64,
}

/// One UAV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FleetEntry {
    /// Index into [`Config::vehicle_types`].
    pub kind: usize,
    pub x: f64,
    pub y: f64,
    /// Degrees counterclockwise from east.
    pub heading: f64,
    /// Scheduled loss, seconds.
    pub lost_at: Option<f64>,
    /// Where it lands to swap batteries, metres.
    pub launch: (f64, f64),
    /// Whether it flies again after a landing.
    pub relaunch: bool,
    /// Seconds on the ground to swap batteries.
    pub turnaround: f64,
}

/// Communication model (spec 7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comms {
    /// Everyone hears everyone every step (the paper's S1); otherwise
    /// directed, range-limited links.
    pub ideal: bool,
    /// History length `H` of each message package.
    pub history: usize,
    /// Probability that a whole message is lost.
    pub packet_loss: f64,
    /// Rotors forward everyone's records (`true`) or only their own.
    pub forward_all: bool,
}

/// Which solver decides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Solver {
    /// Depth-first search with pruning: the optimum.
    Exact,
    /// The paper's genetic algorithm.
    Ga(GaParams),
}

/// Virtual repulsion between UAVs (eq. 7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collision {
    pub k: f64,
    pub mu: f64,
    pub d_max: f64,
    /// UAVs whose altitudes differ by more than this do not repel.
    pub altitude_band: f64,
}

/// Safety margins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Safety {
    /// Planned cells keep this many cells from the area's edge.
    pub border_cells: i32,
    /// Denied areas are grown by this many metres for planning.
    pub denied_margin: f64,
    /// Two UAVs in one altitude band closer than this are a near miss.
    pub near_miss: f64,
}

/// What went wrong building a run from a configuration the mission's
/// validation let through (a vehicle type whose speeds leave no usable
/// jump, eqs. 17 and 20).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ConfigError {
    /// Where: `vehicle_types.NAME`.
    pub field: String,
    pub message: String,
}
