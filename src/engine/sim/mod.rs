//! The stepper: one [`Simulation`] is one run of a mission from a seed.
//!
//! A step advances time by `dt` and, in this order (model spec 1):
//! scheduled losses; every active UAV flies the first action of its plan;
//! violations and near misses are checked against the truth; UAVs perceive
//! denied areas within range; every UAV with a sensor senses its footprint;
//! message packages are exchanged and replayed; the expert systems and the
//! solver decide every UAV's next plan; the step's record is written.
//!
//! The world state is plain data owned by the simulation; [`Simulation::step`]
//! returns what happened ([`StepReport`]); [`Simulation::apply`] injects an
//! operator's [`Command`] between steps. Nothing here does I/O, and every
//! random draw comes from a stream named by (seed, purpose, UAV, step), so
//! a run is a pure function of its mission, seed and commands. Decision
//! wall times are measured and reported, and are the only values that are
//! not.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::baseline::{self, Planner, Point, Route};
use super::belief::{Belief, Confirmation, Pos, Prior, SensorModel, log_odds, prior_probability};
use super::comms::{
    Knowledge, KnownArea, KnownTarget, Package, Plan, StateRecord, package, receive,
};
use super::expert::{ExpertOutput, ExpertTable};
use super::grid::Grid;
use super::metrics::{DecisionTimes, Event, EventKind, StepRecord, Summary, Tally, UavStep};
use super::motion::{MAX_JUMP, Pose};
use super::objective::{Coverage, Orbit, OrbitPath, Problem, RelayPeer, Repulsion, Reward};
use super::rng::{Purpose, stream};
use super::sensor::{Footprint, JumpTable, slot};
use super::solver::{Solution, exact, ga};
use super::threat::{MovingArea, Obstacle};
use super::world::{World, geometry};
use crate::mission::{
    CommsMode, DeniedAreaSpec, ExpertSpec, Forward, Mission, MissionError, Motion, Objective, Role,
    Solver, VehicleType,
};

mod command;
mod external;
mod fleet;
mod phases;
mod plan;

pub use command::{Command, CommandError};
pub use external::{Observation, StepInput};
pub use fleet::Uav;
use fleet::{Track, VehicleRuntime, build_routes, initial_output};
use phases::{empty_record, note_target};
pub use plan::{DecisionContext, StudyDecision};

/// Peers whose latest information is older than this do not repel, s.
const STALE_PEER_S: f64 = 5.0;
/// Age of information the relay objective counts at most, s.
const RELAY_AGE_CAP_S: f64 = 120.0;

const NO_FOOTPRINT: Footprint = Footprint {
    width: 0.0,
    length: 0.0,
    forward: 0.0,
};

/// What one step did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepReport {
    pub record: StepRecord,
    /// Each UAV's decision wall time at this step, milliseconds, in fleet
    /// order (a measurement, kept beside the deterministic record).
    pub decision_ms: Vec<f64>,
    pub events: Vec<Event>,
    /// Directed links `(sender, receiver)` that delivered a message.
    pub links: Vec<(u32, u32)>,
    /// Indices of true targets found this step.
    pub found: Vec<u32>,
    /// Global-map cells whose values changed this step.
    pub changed_cells: Vec<u32>,
}

/// A finished run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunOutput {
    pub summary: Summary,
    pub series: Vec<StepRecord>,
    pub events: Vec<Event>,
    /// The measurements beside them: each step's decision wall times by
    /// UAV, and the run's mean and largest.
    pub timing: RunTiming,
}

/// Decision wall times of a run: measurements, the only values of a run
/// that are not a function of its mission, seed and commands.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunTiming {
    /// By step (as `series`), by UAV in fleet order, milliseconds.
    pub decision_ms: Vec<Vec<f64>>,
    pub times: DecisionTimes,
}

/// One run of a mission.
#[derive(Clone)]
pub struct Simulation {
    mission: Mission,
    seed: u64,
    grid: Grid,
    model: SensorModel,
    priors: Vec<Prior>,
    types: Vec<VehicleRuntime>,
    world: World,
    target_cell: Vec<bool>,
    uavs: Vec<Uav>,
    global: Belief,
    step: u32,
    found: Vec<Option<u32>>,
    false_confirmations: u32,
    messages: u64,
    bytes_sent: u64,
    near: Vec<bool>,
    tally: Tally,
    cov: Coverage,
    changed_mark: Vec<bool>,
    changed: Vec<u32>,
    last: StepRecord,
    pos: Pos,
    /// Baseline routes by UAV (`None`: the MPC decides).
    routes: Vec<Option<Route>>,
    /// The waypoint and `j` each route follower flies to this decision.
    track: Vec<Option<Track>>,
    /// Set for a session whose world is outside the engine (no truth):
    /// what the vehicles reported for the step being taken.
    external: Option<Box<external::External>>,
}

fn prior_map(grid: &Grid, priors: &[Prior], floor: f64) -> Arc<Vec<f64>> {
    let mut v = Vec::with_capacity(grid.len());
    for cy in 0..grid.ny {
        for cx in 0..grid.nx {
            let (x, y) = grid.centre(cx, cy);
            v.push(log_odds(prior_probability(priors, x, y, floor)));
        }
    }
    Arc::new(v)
}

impl Simulation {
    /// A run of a validated `mission` from `seed`, at step 0.
    pub fn new(mission: &Mission, seed: u64) -> Result<Simulation, MissionError> {
        mission.validate()?;
        let grid = Grid::new(mission.area.width, mission.area.height, mission.area.cell);
        let s = &mission.sensing;
        let model = SensorModel::new(s.p_d, s.p_f, s.delta_p, s.confirm_detections)
            .with_tentative_weight(s.tentative_weight);
        let prior = prior_map(&grid, &mission.priors, mission.p_floor);
        let pos = Pos::new(&prior, s.p_d);
        let names: Vec<&String> = mission.vehicle_types.keys().collect();
        let types = names
            .iter()
            .map(|n| VehicleRuntime::new(n, &mission.vehicle_types[*n], grid.cell, mission.dt))
            .collect::<Result<Vec<_>, _>>()?;
        let world = World::new(mission, &grid, seed);
        let mut target_cell = vec![false; grid.len()];
        for t in &world.targets {
            target_cell[t.cell] = true;
        }
        let fleet = mission.fleet.len();
        let uavs: Vec<Uav> = mission
            .fleet
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let kind = names
                    .iter()
                    .position(|n| **n == e.vehicle_type)
                    .expect("validated type");
                let t = &types[kind];
                let (cx, cy) = grid.cell_of(e.x, e.y);
                let expert = initial_output(t);
                let pose = Pose::new(cx, cy, e.heading, expert.j.clamp(t.jumps.0, t.jumps.1));
                Uav {
                    id: i as u32 + 1,
                    kind,
                    pose,
                    next: pose,
                    active: true,
                    lost_at: e.lost_at,
                    belief: Belief::new(prior.clone()),
                    know: Knowledge::new(fleet, world.areas.len()),
                    plan: Vec::new(),
                    plan_value: 0.0,
                    expert,
                    last_contact: vec![0; fleet],
                    messages_sent: 0,
                    messages_received: 0,
                    bytes_sent: 0,
                    bytes_received: 0,
                    decision_ms: 0.0,
                    j_flown: pose.j,
                }
            })
            .collect();
        let n_targets = world.targets.len();
        let routes = build_routes(mission, &types, &uavs, &grid);
        let mut sim = Simulation {
            mission: mission.clone(),
            seed,
            changed_mark: vec![false; grid.len()],
            global: Belief::new(prior),
            grid,
            model,
            priors: mission.priors.clone(),
            types,
            world,
            target_cell,
            uavs,
            step: 0,
            found: vec![None; n_targets],
            false_confirmations: 0,
            messages: 0,
            bytes_sent: 0,
            near: vec![false; fleet * fleet],
            tally: Tally::default(),
            cov: Coverage::default(),
            changed: Vec::new(),
            last: empty_record(),
            pos,
            track: vec![None; fleet],
            routes,
            external: None,
        };
        sim.perceive();
        for i in 0..fleet {
            sim.decide(i);
        }
        sim.last = sim.record();
        sim.tally.curve(0.0, sim.last.uncertainty);
        sim.tally.pos_curve(0.0, sim.last.pos);
        Ok(sim)
    }

    /// The mission being run.
    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Steps taken so far.
    pub fn step_index(&self) -> u32 {
        self.step
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.mission.dt
    }

    /// True once the mission's duration is simulated.
    pub fn is_finished(&self) -> bool {
        self.step >= self.mission.steps()
    }

    /// The UAVs.
    pub fn uavs(&self) -> &[Uav] {
        &self.uavs
    }

    /// The world (truth).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The global observer's maps.
    pub fn global(&self) -> &Belief {
        &self.global
    }

    /// The sensor model.
    pub fn sensor_model(&self) -> &SensorModel {
        &self.model
    }

    /// The latest record (step 0 before any step).
    pub fn last_record(&self) -> &StepRecord {
        &self.last
    }

    /// The summary so far.
    pub fn summary(&self) -> Summary {
        self.tally
            .summary(&self.last, self.world.targets.len() as u32, self.time())
    }

    /// Each UAV's latest decision wall time, milliseconds, in fleet order.
    pub fn decision_ms(&self) -> Vec<f64> {
        self.uavs.iter().map(|u| u.decision_ms).collect()
    }

    /// The decision wall times so far.
    pub fn decision_times(&self) -> DecisionTimes {
        self.tally.decision_times()
    }

    /// Runs to the end and returns everything recorded.
    pub fn run(mut self) -> RunOutput {
        let mut series = vec![self.last.clone()];
        let mut decision_ms = vec![self.decision_ms()];
        let mut events = Vec::new();
        while !self.is_finished() {
            let r = self.step();
            series.push(r.record);
            decision_ms.push(r.decision_ms);
            events.extend(r.events);
        }
        RunOutput {
            summary: self.summary(),
            series,
            events,
            timing: RunTiming {
                decision_ms,
                times: self.decision_times(),
            },
        }
    }

    fn event(&mut self, events: &mut Vec<Event>, kind: EventKind) {
        self.tally.event(&kind);
        events.push(Event {
            step: self.step,
            t: self.time(),
            kind,
        });
    }

    /// Advances one decision interval.
    pub fn step(&mut self) -> StepReport {
        self.step += 1;
        let t = self.time();
        let mut events = Vec::new();

        // Scheduled losses.
        for i in 0..self.uavs.len() {
            let u = &self.uavs[i];
            if u.active && u.lost_at.is_some_and(|at| at <= t + 1e-9) {
                self.uavs[i].active = false;
                let id = self.uavs[i].id;
                self.event(
                    &mut events,
                    EventKind::UavLost {
                        uav: id,
                        reason: "scheduled".into(),
                    },
                );
            }
        }

        // Move, and check the truth.
        for i in 0..self.uavs.len() {
            if !self.uavs[i].active {
                continue;
            }
            let from = self.uavs[i].pose;
            let to = self.flown(i);
            self.uavs[i].pose = to;
            self.uavs[i].j_flown = to.j;
            let altitude = self.types[self.uavs[i].kind].spec.altitude;
            let id = self.uavs[i].id;
            let a = self.grid.centre(from.cx, from.cy);
            let b = self.grid.centre(to.cx, to.cy);
            if !self.grid.contains(to.cx, to.cy) {
                self.event(
                    &mut events,
                    EventKind::ConstraintViolation {
                        uav: id,
                        what: "left the area".into(),
                    },
                );
            }
            let entered: Vec<u32> = self
                .world
                .areas
                .iter()
                .filter(|area| {
                    area.affects(altitude) && area.geometry_at(t).segment_distance(a, b) <= 0.0
                })
                .map(|area| area.id)
                .collect();
            for k in entered {
                self.event(
                    &mut events,
                    EventKind::ConstraintViolation {
                        uav: id,
                        what: format!("entered denied area {k}"),
                    },
                );
            }
        }
        self.near_misses(&mut events);
        self.perceive();

        // Sense (a UAV without a sensor still records where it is).
        for i in 0..self.uavs.len() {
            if !self.uavs[i].active || self.silent(i) {
                continue;
            }
            if self.types[self.uavs[i].kind].sensor.is_some() {
                self.sense(i);
            } else {
                let record = StateRecord {
                    step: self.step,
                    pose: self.uavs[i].pose,
                    detections: Box::new([]),
                };
                self.uavs[i].know.peers[i].records.push(Arc::new(record));
            }
        }

        // Talk.
        let links = self.exchange();

        // Which true targets are now found.
        let mut found_now = Vec::new();
        for k in 0..self.found.len() {
            if self.found[k].is_some() {
                continue;
            }
            let cell = self.world.targets[k].cell;
            if let Some(u) = self
                .uavs
                .iter()
                .find(|u| u.active && u.belief.is_confirmed(cell))
            {
                let id = u.id;
                self.found[k] = Some(self.step);
                found_now.push(k as u32);
                let tg = self.world.targets[k];
                self.event(
                    &mut events,
                    EventKind::TargetFound {
                        target: k as u32,
                        uav: id,
                        x: tg.x,
                        y: tg.y,
                    },
                );
                if self.tally.time_first_found.is_none() {
                    self.tally.time_first_found = Some(t);
                }
            }
        }
        if !self.found.is_empty()
            && self.tally.time_all_found.is_none()
            && self.found.iter().all(|f| f.is_some())
        {
            self.tally.time_all_found = Some(t);
        }

        // Decide.
        self.hand_over();
        for i in 0..self.uavs.len() {
            if self.uavs[i].active {
                let infeasible = self.decide(i);
                if infeasible {
                    let id = self.uavs[i].id;
                    self.event(&mut events, EventKind::NoFeasiblePlan { uav: id });
                }
            }
        }
        let history = self.mission.comms.history;
        for u in &mut self.uavs {
            u.know.trim(history);
        }
        self.last = self.record();
        self.tally.curve(t, self.last.uncertainty);
        self.tally.pos_curve(t, self.last.pos);
        // Cells a command changed since the last step count as this step's.
        let changed_cells = std::mem::take(&mut self.changed);
        for &c in &changed_cells {
            self.changed_mark[c as usize] = false;
        }
        StepReport {
            record: self.last.clone(),
            decision_ms: self.decision_ms(),
            events,
            links,
            found: found_now,
            changed_cells,
        }
    }
}
