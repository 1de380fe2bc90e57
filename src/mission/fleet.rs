//! The fleet in the mission document: vehicle types (role, limits,
//! sensor, expert table, objective) and the UAVs that fly them.

use serde::{Deserialize, Serialize};

use super::Footprint;

/// A vehicle's role decides its defaults and its objective.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Rotor,
    FixedWing,
}

/// What a vehicle optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Eq. 13 over its sensor footprint (rotors).
    Search,
    /// Eq. 13's search terms over a wide planning footprint (spec 8).
    Loiter,
    /// Age-of-information relay reward (spec 8).
    Relay,
}

/// A vehicle type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleType {
    pub role: Role,
    /// Flight altitude, metres.
    pub altitude: f64,
    pub speed_min: f64,
    pub speed_max: f64,
    /// Maximum lateral acceleration `a_max` (eq. 16), m/s^2.
    pub accel_max: f64,
    /// Search sensor; absent for none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<Footprint>,
    pub comm_range: f64,
    pub perception_range: f64,
    /// Expert-system table; default by role.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert: Option<ExpertSpec>,
    /// Objective; default `search` for rotors, `relay` for fixed-wings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<Objective>,
    /// Footprint the `loiter` objective scores (default 200 x 200 m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planning_footprint: Option<Footprint>,
    /// Seconds of flight on a full battery; absent for a vehicle that
    /// flies as long as the mission lasts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub endurance: Option<f64>,
    /// Seconds of flight the return keeps in hand for landing (default
    /// [`DEFAULT_RESERVE_SHARE`] of the endurance); only with `endurance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reserve: Option<f64>,
}

/// The default reserve, as a share of the endurance.
pub const DEFAULT_RESERVE_SHARE: f64 = 0.1;
/// The default time on the ground to swap batteries, s.
pub const DEFAULT_TURNAROUND: f64 = 60.0;

impl VehicleType {
    /// The objective this type optimises.
    pub fn objective(&self) -> Objective {
        self.objective.unwrap_or(match self.role {
            Role::Rotor => Objective::Search,
            Role::FixedWing => Objective::Relay,
        })
    }

    /// The footprint the planner scores: the loiter footprint for `loiter`,
    /// the sensor otherwise (`None` for a sensorless searcher).
    pub fn scored_footprint(&self) -> Option<Footprint> {
        match self.objective() {
            Objective::Loiter => Some(self.planning_footprint.unwrap_or(Footprint {
                width: 200.0,
                length: 200.0,
                forward: 0.0,
            })),
            Objective::Search => self.sensor,
            Objective::Relay => None,
        }
    }

    /// The reserve in force (none without an endurance).
    pub fn reserve(&self) -> Option<f64> {
        self.endurance
            .map(|e| self.reserve.unwrap_or(DEFAULT_RESERVE_SHARE * e))
    }

    /// The expert-system table in force.
    pub fn expert_spec(&self) -> ExpertSpec {
        self.expert.clone().unwrap_or(match self.role {
            Role::Rotor => ExpertSpec::Paper,
            Role::FixedWing => ExpertSpec::FixedWing,
        })
    }
}

/// Which expert-system table a vehicle uses (paper Table 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ExpertSpec {
    /// Table 2 of the paper.
    Paper,
    /// The authors' published values (spec 11).
    Published,
    /// `j = 12` always, search terms by E2 (the fixed-wing default).
    FixedWing,
    /// Expert systems off: fixed `j` and `m` (the paper's timing study).
    Fixed { j: i32, m: usize },
    /// A table of one's own.
    Table(crate::engine::expert::ExpertTable),
}

/// One UAV of the fleet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetEntry {
    /// Name of a vehicle type.
    #[serde(rename = "type")]
    pub vehicle_type: String,
    pub x: f64,
    pub y: f64,
    /// Degrees, 0 = east, counter-clockwise.
    #[serde(default)]
    pub heading: f64,
    /// Scheduled loss, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lost_at: Option<f64>,
    /// Where it lands to swap batteries (default: its start); only for a
    /// vehicle type with an `endurance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub launch: Option<super::Point>,
    /// Whether it flies again after a landing, `turnaround` seconds later
    /// (default false: a landing ends its search).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relaunch: Option<bool>,
    /// Seconds on the ground to swap batteries (default
    /// [`DEFAULT_TURNAROUND`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turnaround: Option<f64>,
}
