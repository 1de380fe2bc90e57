//! The mission document: what a user sends (model spec sections 1-9,
//! service spec "Missions").
//!
//! A mission is one JSON document. Every struct here rejects unknown fields,
//! fills documented defaults, and is checked by [`Mission::validate`], which
//! names the field that is wrong and enforces the [`limits`] that keep any
//! accepted mission within memory and time. Variants are named partial
//! overrides applied as JSON merge patches (RFC 7386): objects merge, every
//! other value — arrays included — replaces.
//!
//! This module holds plain data and checks; it never runs anything.

mod command;
mod compile;
pub mod defaults;
mod drift;
pub mod features;
mod fleet;
pub mod geo;
pub mod import;
mod kml;
pub mod limits;
pub mod outline;
pub mod raster;
pub mod scenarios;
mod validate;

pub use command::Command;
pub use drift::{Current, DriftSpec, FieldSpec};
pub use fleet::{
    DEFAULT_RESERVE_SHARE, DEFAULT_TURNAROUND, ExpertSpec, FleetEntry, Objective, Role, VehicleType,
};

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::engine::grid::Grid;
use crate::engine::sim::Simulation;
use crate::engine::world::TrueTarget;

pub use crate::engine::baseline::Planner;
pub use crate::engine::belief::Prior;
use crate::engine::potential::PotentialParams;
pub use crate::engine::sensor::Footprint;
/// Why an operator's command was refused.
pub use crate::engine::sim::CommandError;

/// What is wrong with a mission, and where.
#[derive(Clone, Debug, PartialEq, thiserror::Error, Serialize)]
#[error("{field}: {message}")]
pub struct MissionError {
    /// JSON path of the offending field (`fleet[2].x`), empty for the whole.
    pub field: String,
    pub message: String,
}

impl MissionError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        MissionError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// The whole mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub area: Area,
    /// Decision interval `dt`, seconds.
    #[serde(default = "defaults::dt")]
    pub dt: f64,
    /// Simulated duration, seconds.
    #[serde(default = "defaults::duration")]
    pub duration: f64,
    /// Prior knowledge of where targets may be (eq. 4).
    #[serde(default)]
    pub priors: Vec<Prior>,
    /// Prior knowledge by search segment: polygons with a probability of
    /// area (`outline`, issue 12).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<outline::SegmentSpec>,
    /// The `p` of the densest segment cell.
    #[serde(
        default = "defaults::segment_peak",
        skip_serializing_if = "defaults::is_segment_peak"
    )]
    pub segment_peak: f64,
    /// Prior knowledge as a probability raster from another tool
    /// (`raster`, issue 12).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raster: Option<raster::RasterSpec>,
    /// Background probability under every prior (spec 2).
    #[serde(default = "defaults::p_floor")]
    pub p_floor: f64,
    #[serde(default)]
    pub sensing: Sensing,
    /// The true targets of a simulation.
    #[serde(default)]
    pub targets: Targets,
    #[serde(default)]
    pub denied_areas: Vec<DeniedAreaSpec>,
    /// Targets that drift, and maps that predict it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift: Option<DriftSpec>,
    /// Vehicle types by name.
    pub vehicle_types: BTreeMap<String, VehicleType>,
    /// One entry per UAV; UAV ids are 1-based in this order.
    pub fleet: Vec<FleetEntry>,
    /// Where a vehicle with an `endurance` may also land (a pad, a ship, a
    /// shore base), besides its own `launch`: it turns home for the
    /// quickest of them and relaunches where it landed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub landing_sites: Vec<Point>,
    #[serde(default)]
    pub comms: Comms,
    #[serde(default)]
    pub solver: Solver,
    /// Who decides where the searching rotors fly: the guided MPC
    /// (default), the paper's MPC, HEDAC or a survey pattern to compare
    /// them against (`engine::baseline`). Always written, so that a stored
    /// document means the same planner whatever a later default is.
    #[serde(default)]
    pub planner: Planner,
    /// The lawnmower's track direction, degrees counter-clockwise from
    /// east (absent: across the area's narrowest width on an area with a
    /// boundary; the strips of the paper's rectangle otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub survey_angle: Option<f64>,
    #[serde(default)]
    pub weights: Weights,
    /// The potential `planner: "hedac"` climbs (`engine::potential`).
    #[serde(default, skip_serializing_if = "Hedac::is_default")]
    pub hedac: Hedac,
    /// The long-range term of `planner: "guided_mpc"`.
    #[serde(default, skip_serializing_if = "Guided::is_default")]
    pub guided: Guided,
    #[serde(default)]
    pub collision: Collision,
    #[serde(default)]
    pub safety: Safety,
    /// Named partial overrides (JSON merge patches of this document).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub variants: BTreeMap<String, serde_json::Value>,
}

/// The task area.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Area {
    /// `L`, metres east-west (set from a lon/lat `boundary` when absent).
    #[serde(default)]
    pub width: f64,
    /// `W`, metres north-south.
    #[serde(default)]
    pub height: f64,
    /// Cell side `r`, metres.
    #[serde(default = "defaults::cell")]
    pub cell: f64,
    /// WGS84 position of the south-west corner.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<GeoOrigin>,
    /// The area's outline when it is not the whole rectangle (`outline`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary: Option<outline::Boundary>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoOrigin {
    pub lat: f64,
    pub lon: f64,
}

impl GeoOrigin {
    /// The origin used for missions that give none: 0° N, 0° E. Exports
    /// are then valid GeoJSON, placed at the equator on the prime meridian.
    pub const DEFAULT: GeoOrigin = GeoOrigin { lat: 0.0, lon: 0.0 };
}

/// Detection model and confirmation (eqs. 3, 5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensing {
    #[serde(default = "defaults::p_d")]
    pub p_d: f64,
    #[serde(default = "defaults::p_f")]
    pub p_f: f64,
    /// `delta_P` of eq. 3.
    #[serde(default = "defaults::delta_p")]
    pub delta_p: f64,
    /// Detections a cell needs before it counts as a target (see
    /// `engine::belief`); 1 is the paper's eq. 3 alone.
    #[serde(default = "defaults::confirm_detections")]
    pub confirm_detections: u16,
    /// How many times the planner counts the probability of a cell that is
    /// above `delta_p` on fewer detections (see `engine::belief`).
    #[serde(default = "defaults::tentative_weight")]
    pub tentative_weight: f64,
}

impl Default for Sensing {
    fn default() -> Self {
        Sensing {
            p_d: defaults::p_d(),
            p_f: defaults::p_f(),
            delta_p: defaults::delta_p(),
            confirm_detections: defaults::confirm_detections(),
            tentative_weight: defaults::tentative_weight(),
        }
    }
}

/// A point in the local frame, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

/// Where the true targets are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Targets {
    /// Given positions.
    Explicit { positions: Vec<Point> },
    /// One target per prior, drawn by the run's seed from the prior's
    /// Gaussian (`sigma = v / sqrt 2`), so the priors are off the truth.
    FromPriors,
    /// `count` targets drawn by the run's seed from the whole prior map
    /// (blobs, segments, raster, floor): where a SAR planner's POA says
    /// the subject is (`engine::world`).
    Drawn { count: usize },
}

impl Default for Targets {
    fn default() -> Self {
        Targets::Explicit {
            positions: Vec::new(),
        }
    }
}

/// A denied area (obstacle, threat).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeniedAreaSpec {
    pub shape: Shape,
    /// Constant-velocity motion; absent for a static area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<Motion>,
    /// Highest altitude it affects, metres; absent for all altitudes. The
    /// paper's denied areas are obstacles for the rotors at 40 m: its
    /// fixed-wing at 200 m avoids only the area's boundary (sec. VII B).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<f64>,
}

/// The shape of a denied area at time 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    Circle {
        x: f64,
        y: f64,
        radius: f64,
    },
    /// A simple polygon, vertices `[x, y]` in order.
    Polygon {
        points: Vec<[f64; 2]>,
    },
}

/// Constant-velocity motion that bounces off the area boundary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// m/s.
    pub speed: f64,
    /// Degrees; absent = drawn from the run's seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
}

/// Communication model (spec 7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comms {
    #[serde(default = "defaults::comms_mode")]
    pub mode: CommsMode,
    /// History length `H` of each message package.
    #[serde(default = "defaults::history")]
    pub history: usize,
    /// Probability that a whole message is lost.
    #[serde(default)]
    pub packet_loss: f64,
    /// Whose records a UAV forwards.
    #[serde(default = "defaults::forward")]
    pub forward: Forward,
}

impl Default for Comms {
    fn default() -> Self {
        Comms {
            mode: defaults::comms_mode(),
            history: defaults::history(),
            packet_loss: 0.0,
            forward: defaults::forward(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommsMode {
    /// Everyone hears everyone every step (the paper's S1).
    Ideal,
    /// Directed, range-limited links.
    Range,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Forward {
    /// Everyone's records (the paper's multi-hop transmission).
    All,
    /// Rotors forward only their own records; fixed-wings everyone's
    /// (the authors' published code).
    Own,
}

/// Which solver decides.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Solver {
    /// Depth-first search with pruning: the true optimum.
    #[default]
    Exact,
    /// The paper's genetic algorithm.
    Ga(crate::engine::solver::ga::GaParams),
}

/// Objective weights `w1, w2, w3` (eq. 13).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    #[serde(default = "defaults::w1")]
    pub w1: f64,
    #[serde(default = "defaults::w2")]
    pub w2: f64,
    #[serde(default = "defaults::w3")]
    pub w3: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            w1: defaults::w1(),
            w2: defaults::w2(),
            w3: defaults::w3(),
        }
    }
}

/// HEDAC's potential (`engine::potential`): `alpha laplacian(u) - beta u
/// = -s` with `s` the map's undetected probability, solved on blocks of
/// `cell` metres and re-solved every `every` seconds by each vehicle on
/// its own map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hedac {
    /// m^2; with `beta = 1` the length scale is `sqrt(alpha)`.
    #[serde(default = "defaults::hedac_alpha")]
    pub alpha: f64,
    #[serde(default = "defaults::potential_beta")]
    pub beta: f64,
    #[serde(default = "defaults::potential_cell")]
    pub cell: f64,
    #[serde(default = "defaults::potential_every")]
    pub every: f64,
}

impl Default for Hedac {
    fn default() -> Self {
        Hedac {
            alpha: defaults::hedac_alpha(),
            beta: defaults::potential_beta(),
            cell: defaults::potential_cell(),
            every: defaults::potential_every(),
        }
    }
}

impl Hedac {
    pub fn is_default(&self) -> bool {
        *self == Hedac::default()
    }

    /// The engine's parameters.
    pub fn params(&self) -> PotentialParams {
        PotentialParams {
            alpha: self.alpha,
            beta: self.beta,
            cell: self.cell,
            every: self.every,
        }
    }
}

/// The guided MPC's long-range term: every predicted state earns, on top
/// of eq. 13, `weight` steps of search at the potential of the map's
/// undetected probability (HEDAC's, with its own length scale).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guided {
    #[serde(default = "defaults::guided_alpha")]
    pub alpha: f64,
    #[serde(default = "defaults::potential_beta")]
    pub beta: f64,
    #[serde(default = "defaults::guided_cell")]
    pub cell: f64,
    #[serde(default = "defaults::potential_every")]
    pub every: f64,
    /// Steps of search each predicted state's potential stands for.
    #[serde(default = "defaults::guided_weight")]
    pub weight: f64,
    /// The share of eq. 13's environment weight `w2` the guided MPC's
    /// searchers keep: the potential does their looking beyond the
    /// horizon. `weight = 0` with `environment = 1` is the paper's MPC
    /// exactly.
    #[serde(default = "defaults::guided_environment")]
    pub environment: f64,
}

impl Default for Guided {
    fn default() -> Self {
        Guided {
            alpha: defaults::guided_alpha(),
            beta: defaults::potential_beta(),
            cell: defaults::guided_cell(),
            every: defaults::potential_every(),
            weight: defaults::guided_weight(),
            environment: defaults::guided_environment(),
        }
    }
}

impl Guided {
    pub fn is_default(&self) -> bool {
        *self == Guided::default()
    }

    /// The engine's parameters of the potential (the weight aside).
    pub fn params(&self) -> PotentialParams {
        PotentialParams {
            alpha: self.alpha,
            beta: self.beta,
            cell: self.cell,
            every: self.every,
        }
    }
}

/// Virtual repulsion between UAVs (eq. 7, Table 3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Collision {
    #[serde(default = "defaults::k")]
    pub k: f64,
    #[serde(default = "defaults::mu")]
    pub mu: f64,
    #[serde(default = "defaults::d_max")]
    pub d_max: f64,
    /// UAVs whose altitudes differ by more than this do not repel.
    #[serde(default = "defaults::altitude_band")]
    pub altitude_band: f64,
}

impl Default for Collision {
    fn default() -> Self {
        Collision {
            k: defaults::k(),
            mu: defaults::mu(),
            d_max: defaults::d_max(),
            altitude_band: defaults::altitude_band(),
        }
    }
}

/// Safety margins (spec 5.2, 9).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// Planned cells keep this many cells from the area's edge.
    #[serde(default = "defaults::border_cells")]
    pub border_cells: i32,
    /// Denied areas are grown by this many metres for planning.
    #[serde(default = "defaults::denied_margin")]
    pub denied_margin: f64,
    /// Two UAVs in one altitude band closer than this are a near miss.
    #[serde(default = "defaults::near_miss")]
    pub near_miss: f64,
}

impl Default for Safety {
    fn default() -> Self {
        Safety {
            border_cells: defaults::border_cells(),
            denied_margin: defaults::denied_margin(),
            near_miss: defaults::near_miss(),
        }
    }
}

/// RFC 7386 merge patch.
pub fn merge_patch(target: &mut serde_json::Value, patch: &serde_json::Value) {
    use serde_json::Value;
    match patch {
        Value::Object(p) => {
            if !target.is_object() {
                *target = Value::Object(Default::default());
            }
            let t = target.as_object_mut().expect("made an object above");
            for (k, v) in p {
                if v.is_null() {
                    t.remove(k);
                } else {
                    merge_patch(t.entry(k.clone()).or_insert(Value::Null), v);
                }
            }
        }
        other => *target = other.clone(),
    }
}

/// Deserialises a mission from a JSON value, naming the failing field.
pub fn from_value(mut value: serde_json::Value) -> Result<Mission, MissionError> {
    outline::resolve_positions(&mut value)?;
    let mut m: Mission = serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { String::new() } else { path };
        MissionError::new(field, e.into_inner().to_string())
    })?;
    m.resolve_area()?;
    Ok(m)
}

impl Mission {
    /// Parses and validates a mission document.
    pub fn from_json(text: &str) -> Result<Mission, MissionError> {
        if text.len() > limits::MAX_DOCUMENT_BYTES {
            return Err(MissionError::new(
                "",
                format!(
                    "document is larger than {} bytes",
                    limits::MAX_DOCUMENT_BYTES
                ),
            ));
        }
        let mut de = serde_json::Deserializer::from_str(text);
        let parsed: Result<Mission, MissionError> = serde_path_to_error::deserialize(&mut de)
            .map_err(|e| {
                let path = e.path().to_string();
                let field = if path == "." { String::new() } else { path };
                MissionError::new(field, e.into_inner().to_string())
            });
        let mut mission = match parsed {
            Ok(m) => {
                de.end()
                    .map_err(|e| MissionError::new("", format!("trailing characters: {e}")))?;
                m
            }
            // Positions in lon/lat are not fields of the types: they are
            // projected on the document (`outline::resolve_positions`).
            Err(e) => {
                let Ok(mut value) = serde_json::from_str::<serde_json::Value>(text) else {
                    return Err(e);
                };
                if !outline::resolve_positions(&mut value)? {
                    return Err(e);
                }
                from_value(value)?
            }
        };
        mission.resolve_area()?;
        mission.validate()?;
        Ok(mission)
    }

    /// Names of the variants, in order.
    pub fn variant_names(&self) -> Vec<String> {
        self.variants.keys().cloned().collect()
    }

    /// The mission with variant `name` applied (and no variants left).
    pub fn with_variant(&self, name: &str) -> Result<Mission, MissionError> {
        let patch = self.variants.get(name).ok_or_else(|| {
            MissionError::new(
                "variant",
                format!(
                    "unknown variant {name:?}; this mission has {:?}",
                    self.variant_names()
                ),
            )
        })?;
        let mut base = self.clone();
        base.variants.clear();
        let mut value = serde_json::to_value(&base).expect("a mission always serialises");
        merge_patch(&mut value, patch);
        let mut m = from_value(value)
            .map_err(|e| MissionError::new(format!("variants.{name}.{}", e.field), e.message))?;
        m.variants.clear();
        m.validate()
            .map_err(|e| MissionError::new(format!("variants.{name}: {}", e.field), e.message))?;
        Ok(m)
    }

    /// A simulated run of this mission from `seed`, at step 0.
    pub fn simulation(&self, seed: u64) -> Result<Simulation, MissionError> {
        Simulation::new(&self.compile()?, seed).map_err(|e| MissionError::new(e.field, e.message))
    }

    /// A session of this mission whose world is outside the engine (real
    /// or emulated vehicles report; no simulated truth). `seed` drives
    /// what the engine itself draws (packet loss, the genetic solver).
    pub fn external_session(&self, seed: u64) -> Result<Simulation, MissionError> {
        Simulation::external(&self.compile()?, seed)
            .map_err(|e| MissionError::new(e.field, e.message))
    }

    /// The true targets a simulation of this mission from `seed` has
    /// (given, or drawn from the priors).
    pub fn true_targets(&self, seed: u64) -> Result<Vec<TrueTarget>, MissionError> {
        let config = self.compile()?;
        let grid = Grid::new(config.width, config.height, config.cell);
        Ok(crate::engine::sim::aged_world(&config, &grid, seed).targets)
    }

    /// The vehicle type of UAV `index` (0-based); validated missions only.
    pub fn vehicle(&self, index: usize) -> &VehicleType {
        &self.vehicle_types[&self.fleet[index].vehicle_type]
    }

    /// Number of decision steps.
    pub fn steps(&self) -> u32 {
        (self.duration / self.dt).round() as u32
    }

    /// The projection of the mission's area to and from WGS84 (from
    /// [`GeoOrigin::DEFAULT`] when it gives no origin).
    pub fn frame(&self) -> geo::Frame {
        geo::Frame::new(
            self.area.origin.unwrap_or(GeoOrigin::DEFAULT),
            self.area.width,
            self.area.height,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lon_lat_by_hand() {
        // 1 km north at 60 N is 1000 m over the meridian's radius of
        // curvature there, M = a (1 - e^2) / (1 - e^2 sin^2 60)^1.5 =
        // 6,383,453.9 m: 0.008 975 8 degrees (the mean-radius sphere would
        // say 0.008 993 2).
        let mut m = scenarios::scenario("paper-homogeneous").unwrap();
        m.area.origin = Some(GeoOrigin {
            lat: 60.0,
            lon: 10.0,
        });
        let f = m.frame();
        let [lon, lat] = f.lon_lat(0.0, 1000.0);
        assert!((lat - 60.008_975_8).abs() < 2e-7, "{lat}");
        assert!((lon - 10.0).abs() < 1e-4, "{lon}");
        // 1 km east at 60 N: over the prime vertical's radius N cos 60,
        // N = a / (1 - e^2 sin^2 60)^0.5 = 6,394,209.2 m: 1000 / 3,197,104.6
        // rad = 0.017 921 1 degrees (twice as many as north, nearly).
        let [lon, lat] = f.lon_lat(1000.0, 0.0);
        assert!((lon - 10.017_921_1).abs() < 2e-6, "{lon}");
        assert!((lat - 60.0).abs() < 1e-4, "{lat}");
    }
}
