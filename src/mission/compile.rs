//! From a validated document to the engine's configuration: every default
//! filled in, every choice resolved (objectives, expert tables, shapes),
//! vehicle types in the document's (name) order. The one place where the
//! mission document meets the engine.

use super::{
    CommsMode, DEFAULT_TURNAROUND, DeniedAreaSpec, ExpertSpec, Forward, Mission, MissionError,
    Motion, Objective, Role, Shape, Solver, Targets, VehicleType,
};
use crate::engine::config;
use crate::engine::expert::ExpertTable;
use crate::engine::threat::Geometry;

impl Mission {
    /// The engine's configuration of this mission (validated first).
    pub fn compile(&self) -> Result<config::Config, MissionError> {
        self.validate()?;
        self.compile_checked()
    }

    /// [`Mission::compile`] of a mission whose own checks have passed
    /// (the validation's last check compiles it this way).
    pub(super) fn compile_checked(&self) -> Result<config::Config, MissionError> {
        let names: Vec<&String> = self.vehicle_types.keys().collect();
        Ok(config::Config {
            width: self.area.width,
            height: self.area.height,
            cell: self.area.cell,
            outline: self.outline(),
            dt: self.dt,
            steps: self.steps(),
            priors: self.priors.clone(),
            segments: config::Segments {
                segments: self.segment_rings(),
                peak: self.segment_peak,
            },
            survey_angle: self.survey_angle,
            raster: self.raster_mass().map(|mass| config::RasterPrior {
                mass: std::sync::Arc::new(mass),
                peak: self.raster.as_ref().map_or(0.3, |r| r.peak),
            }),
            p_floor: self.p_floor,
            sensing: config::Sensing {
                p_d: self.sensing.p_d,
                p_f: self.sensing.p_f,
                delta_p: self.sensing.delta_p,
                confirm_detections: self.sensing.confirm_detections,
                tentative_weight: self.sensing.tentative_weight,
            },
            targets: match &self.targets {
                Targets::Explicit { positions } => {
                    config::Targets::Explicit(positions.iter().map(|p| (p.x, p.y)).collect())
                }
                Targets::FromPriors => config::Targets::FromPriors,
                Targets::Drawn { count } => config::Targets::Drawn(*count),
            },
            denied_areas: self
                .denied_areas
                .iter()
                .map(DeniedAreaSpec::compile)
                .collect(),
            drift: self.drift.as_ref().map(|d| d.compile()),
            vehicle_types: self
                .vehicle_types
                .iter()
                .map(|(name, t)| t.compile(name))
                .collect(),
            fleet: self
                .fleet
                .iter()
                .map(|e| config::FleetEntry {
                    kind: names
                        .iter()
                        .position(|n| **n == e.vehicle_type)
                        .expect("validated: every fleet entry names a vehicle type"),
                    x: e.x,
                    y: e.y,
                    heading: e.heading,
                    lost_at: e.lost_at,
                    launch: e.launch.map_or((e.x, e.y), |p| (p.x, p.y)),
                    relaunch: e.relaunch.unwrap_or(false),
                    turnaround: e.turnaround.unwrap_or(DEFAULT_TURNAROUND),
                })
                .collect(),
            landing_sites: self.landing_sites.iter().map(|p| (p.x, p.y)).collect(),
            comms: config::Comms {
                ideal: self.comms.mode == CommsMode::Ideal,
                history: self.comms.history,
                packet_loss: self.comms.packet_loss,
                forward_all: self.comms.forward == Forward::All,
            },
            solver: match self.solver {
                Solver::Exact => config::Solver::Exact,
                Solver::Ga(p) => config::Solver::Ga(p),
            },
            planner: self.planner,
            weights: [self.weights.w1, self.weights.w2, self.weights.w3],
            guidance: config::Guidance {
                hedac: self.hedac.params(),
                guided: self.guided.params(),
                weight: self.guided.weight,
                environment: self.guided.environment,
            },
            collision: config::Collision {
                k: self.collision.k,
                mu: self.collision.mu,
                d_max: self.collision.d_max,
                altitude_band: self.collision.altitude_band,
            },
            safety: config::Safety {
                border_cells: self.safety.border_cells,
                denied_margin: self.safety.denied_margin,
                near_miss: self.safety.near_miss,
            },
        })
    }
}

impl Shape {
    /// The engine's geometry of this shape.
    pub fn geometry(&self) -> Geometry {
        match self {
            Shape::Circle { x, y, radius } => Geometry::Circle {
                x: *x,
                y: *y,
                radius: *radius,
            },
            Shape::Polygon { points } => Geometry::Polygon {
                points: points.clone(),
            },
        }
    }
}

impl Motion {
    pub fn compile(&self) -> config::Motion {
        config::Motion {
            speed: self.speed,
            heading: self.heading,
        }
    }
}

impl DeniedAreaSpec {
    pub fn compile(&self) -> config::DeniedArea {
        config::DeniedArea {
            geometry: self.shape.geometry(),
            motion: self.motion.map(|m| m.compile()),
            ceiling: self.ceiling,
        }
    }
}

impl ExpertSpec {
    /// The expert table of a preset or a table of one's own; `None` for
    /// fixed `j` and `m`.
    pub fn table(&self) -> Option<ExpertTable> {
        match self {
            ExpertSpec::Paper => Some(ExpertTable::paper()),
            ExpertSpec::Published => Some(ExpertTable::published()),
            ExpertSpec::FixedWing => Some(ExpertTable::fixed_wing()),
            ExpertSpec::Table(t) => Some(t.clone()),
            ExpertSpec::Fixed { .. } => None,
        }
    }
}

impl VehicleType {
    fn compile(&self, name: &str) -> config::VehicleType {
        let expert = match self.expert_spec() {
            ExpertSpec::Fixed { j, m } => config::Expert::Fixed { j, m },
            other => config::Expert::Table(other.table().expect("not fixed: a table")),
        };
        config::VehicleType {
            name: name.to_string(),
            role: match self.role {
                Role::Rotor => config::Role::Rotor,
                Role::FixedWing => config::Role::FixedWing,
            },
            altitude: self.altitude,
            speed_min: self.speed_min,
            speed_max: self.speed_max,
            accel_max: self.accel_max,
            sensor: self.sensor,
            scored: self.scored_footprint(),
            comm_range: self.comm_range,
            perception_range: self.perception_range,
            objective: match self.objective() {
                Objective::Search => config::Objective::Search,
                Objective::Loiter => config::Objective::Loiter,
                Objective::Relay => config::Objective::Relay,
            },
            expert,
            endurance: self.endurance.map(|seconds| config::Endurance {
                seconds,
                reserve: self.reserve().expect("an endurance has a reserve"),
            }),
        }
    }
}
