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

use std::sync::{Arc, OnceLock};
use std::time::Instant;

use rand::Rng;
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

mod external;
pub use external::{Observation, StepInput};

/// Peers whose latest information is older than this do not repel, s.
const STALE_PEER_S: f64 = 5.0;
/// Age of information the relay objective counts at most, s.
const RELAY_AGE_CAP_S: f64 = 120.0;

const NO_FOOTPRINT: Footprint = Footprint {
    width: 0.0,
    length: 0.0,
    forward: 0.0,
};

/// A vehicle type as the engine runs it.
#[derive(Clone)]
struct VehicleRuntime {
    name: String,
    spec: VehicleType,
    jumps: (i32, i32),
    expert: Option<ExpertTable>,
    fixed: Option<(i32, usize)>,
    objective: Objective,
    sensor: Option<Footprint>,
    scored: Option<Footprint>,
    sensor_tables: Vec<OnceLock<JumpTable>>,
    scored_tables: Vec<OnceLock<JumpTable>>,
    /// Full circles by `j` (the terminal constraint), built on first use.
    orbits: Vec<OnceLock<Vec<[OrbitPath; 2]>>>,
}

impl VehicleRuntime {
    fn new(name: &str, spec: &VehicleType, cell: f64, dt: f64) -> Result<Self, MissionError> {
        let jumps =
            super::motion::usable_jumps(spec.speed_min, spec.speed_max, spec.accel_max, cell, dt)
                .map_err(|e| MissionError::new(format!("vehicle_types.{name}"), e.to_string()))?;
        let (expert, fixed) = match spec.expert_spec() {
            ExpertSpec::Fixed { j, m } => (None, Some((j, m))),
            other => (ExpertTable::preset(&other), None),
        };
        let tables = || (0..=MAX_JUMP).map(|_| OnceLock::new()).collect();
        Ok(VehicleRuntime {
            name: name.to_string(),
            spec: spec.clone(),
            jumps,
            expert,
            fixed,
            objective: spec.objective(),
            sensor: spec.sensor,
            scored: spec.scored_footprint(),
            sensor_tables: tables(),
            scored_tables: tables(),
            orbits: (0..=MAX_JUMP).map(|_| OnceLock::new()).collect(),
        })
    }

    fn sensor_table(&self, j: i32, cell: f64) -> &JumpTable {
        self.sensor_tables[j as usize]
            .get_or_init(|| JumpTable::build(&self.sensor.unwrap_or(NO_FOOTPRINT), cell, j))
    }

    /// The `j` of the terminal circle for plans at `j`: a vehicle that can
    /// hover (`speed_min = 0`) can always slow to its smallest `j`, so its
    /// circle is the smallest; one that cannot (the fixed-wing) must keep
    /// room for a circle at the plan's own `j`, which makes every plan
    /// recursively feasible (the shifted plan plus one more step of the
    /// circle is again a plan).
    fn orbit_jump(&self, j: i32) -> i32 {
        if self.spec.speed_min > 0.0 {
            j
        } else {
            self.jumps.0
        }
    }

    fn orbit(&self, j: i32, cell: f64) -> &[[OrbitPath; 2]] {
        self.orbits[j as usize].get_or_init(|| super::objective::orbits(j, cell))
    }

    fn scored_table(&self, j: i32, cell: f64) -> &JumpTable {
        if self.scored == self.sensor {
            return self.sensor_table(j, cell);
        }
        self.scored_tables[j as usize]
            .get_or_init(|| JumpTable::build(&self.scored.unwrap_or(NO_FOOTPRINT), cell, j))
    }
}

/// What a route follower flies to at one decision: waypoint, start of the
/// leg (none for a contact), `j`, horizon.
type Track = ((f64, f64), Option<(f64, f64)>, i32, usize);

/// One UAV of a run.
#[derive(Clone, Debug)]
pub struct Uav {
    /// 1-based, in fleet order.
    pub id: u32,
    kind: usize,
    pub pose: Pose,
    /// Where its plan takes it next step.
    next: Pose,
    pub active: bool,
    lost_at: Option<f64>,
    pub belief: Belief,
    pub know: Knowledge,
    pub plan: Vec<i8>,
    pub plan_value: f64,
    pub expert: ExpertOutput,
    /// Step at which its package last reached each UAV.
    last_contact: Vec<u32>,
    pub messages_sent: u64,
    pub messages_received: u64,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    pub decision_ms: f64,
    /// The `j` it flew this step: decisions repeated between steps (after
    /// an operator's command) rise from it by at most one.
    j_flown: i32,
}

/// An operator's command, applied between steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// The UAV stops deciding, sensing and sending.
    LoseUav { uav: u32 },
    /// A new denied area appears (UAVs learn of it by perception).
    AddDeniedArea { area: DeniedAreaSpec },
    /// Denied area `id` jumps so that its anchor (circle centre, polygon
    /// bounding-box centre) is at `(x, y)`, optionally with a new motion.
    MoveDeniedArea {
        id: u32,
        x: f64,
        y: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<Motion>,
    },
    /// New prior knowledge, shared with every UAV.
    AddPrior { prior: Prior },
}

/// Why a command was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct CommandError {
    pub field: String,
    pub message: String,
}

fn command_error(field: &str, message: impl Into<String>) -> CommandError {
    CommandError {
        field: field.into(),
        message: message.into(),
    }
}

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

    fn near_misses(&mut self, events: &mut Vec<Event>) {
        let n = self.uavs.len();
        let band = self.mission.collision.altitude_band;
        let limit = self.mission.safety.near_miss;
        for a in 0..n {
            for b in (a + 1)..n {
                let (ua, ub) = (&self.uavs[a], &self.uavs[b]);
                let alt = |u: &Uav| self.types[u.kind].spec.altitude;
                let close = ua.active && ub.active && (alt(ua) - alt(ub)).abs() <= band && {
                    let (pa, pb) = (
                        self.grid.centre(ua.pose.cx, ua.pose.cy),
                        self.grid.centre(ub.pose.cx, ub.pose.cy),
                    );
                    (pa.0 - pb.0).hypot(pa.1 - pb.1) < limit
                };
                let was = std::mem::replace(&mut self.near[a * n + b], close);
                if close && !was {
                    let (pa, pb) = (
                        self.grid.centre(ua.pose.cx, ua.pose.cy),
                        self.grid.centre(ub.pose.cx, ub.pose.cy),
                    );
                    let (ia, ib) = (ua.id, ub.id);
                    self.event(
                        events,
                        EventKind::NearMiss {
                            a: ia,
                            b: ib,
                            distance: (pa.0 - pb.0).hypot(pa.1 - pb.1),
                        },
                    );
                }
            }
        }
    }

    /// Every active UAV sees the denied areas within its perception range.
    fn perceive(&mut self) {
        let t = self.time();
        for u in &mut self.uavs {
            if !u.active {
                continue;
            }
            let range = self.types[u.kind].spec.perception_range;
            let p = self.grid.centre(u.pose.cx, u.pose.cy);
            for area in &self.world.areas {
                if area.geometry_at(t).distance(p) <= range {
                    u.know.learn_area(KnownArea {
                        area: area.snapshot(t),
                        seen_step: self.step,
                    });
                }
            }
        }
    }

    fn note_global(&mut self, index: usize, c: Confirmation) {
        if !self.changed_mark[index] {
            self.changed_mark[index] = true;
            self.changed.push(index as u32);
        }
        if c == Confirmation::Confirmed && self.external.is_none() && !self.near_true_target(index)
        {
            self.false_confirmations += 1;
        }
    }

    fn near_true_target(&self, index: usize) -> bool {
        let (cx, cy) = self.grid.cell_at(index);
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (x, y) = (cx + dx, cy + dy);
                self.grid.contains(x, y) && self.target_cell[self.grid.index(x, y)]
            })
        })
    }

    /// UAV `i` senses its footprint: `z = 1` with `P_D` on a target's cell,
    /// `P_F` elsewhere (spec 3), drawn from the truth, or as the vehicle
    /// reported it when the world is external.
    fn sense(&mut self, i: usize) {
        let pose = self.uavs[i].pose;
        let cells = self.footprint(i, pose);
        let detections = match self.reported_detections(i) {
            Some(d) => d,
            None => self.draw(i, pose, self.step, &cells),
        };
        for (dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.grid.contains(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let z = detections.binary_search(&(idx as u32)).is_ok();
            let c = self.uavs[i].belief.observe(&self.model, idx, z);
            note_target(&mut self.uavs[i].know, &self.grid, idx, c, self.step);
            if z {
                self.note_contact(i, idx);
            }
            self.pos.look(idx, self.global.looks()[idx]);
            let g = self.global.observe(&self.model, idx, z);
            self.note_global(idx, g);
        }
        let record = StateRecord {
            step: self.step,
            pose,
            detections: detections.into_boxed_slice(),
        };
        self.uavs[i].know.peers[i].records.push(Arc::new(record));
    }

    /// The footprint cells of UAV `i` at `pose`, as offsets, in the order
    /// sensing draws them.
    fn footprint(&self, i: usize, pose: Pose) -> Vec<(i32, i32)> {
        let t = &self.types[self.uavs[i].kind];
        let Some(sensor) = t.sensor else {
            return Vec::new();
        };
        t.sensor_table(pose.j, self.grid.cell)
            .cells_for(&sensor, self.grid.cell, pose.n, pose.heading)
            .into_owned()
    }

    /// The truth's detections of UAV `i` at `pose` at `step` (sorted cell
    /// indices): one draw per footprint cell inside the grid, in footprint
    /// order, from the stream (seed, sensing, UAV, step).
    fn draw(&self, i: usize, pose: Pose, step: u32, cells: &[(i32, i32)]) -> Vec<u32> {
        let mut rng = stream(self.seed, Purpose::Sensing, i as u64, step as u64);
        let mut detections = Vec::new();
        for &(dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.grid.contains(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let draw: f64 = rng.random();
            let p = if self.target_cell[idx] {
                self.model.p_d
            } else {
                self.model.p_f
            };
            if draw < p {
                detections.push(idx as u32);
            }
        }
        detections.sort_unstable();
        detections
    }

    /// Replays another UAV's record on UAV `r`'s maps (spec 7).
    fn replay(&mut self, r: usize, c: usize, rec: &StateRecord) {
        let t = &self.types[self.uavs[c].kind];
        let Some(sensor) = t.sensor else { return };
        let pose = rec.pose;
        let cells = t
            .sensor_table(pose.j, self.grid.cell)
            .cells_for(&sensor, self.grid.cell, pose.n, pose.heading)
            .into_owned();
        for (dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.grid.contains(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let z = rec.detections.binary_search(&(idx as u32)).is_ok();
            let conf = self.uavs[r].belief.observe(&self.model, idx, z);
            note_target(&mut self.uavs[r].know, &self.grid, idx, conf, self.step);
            if z {
                self.note_contact(r, idx);
            }
        }
    }

    /// Builds every package, delivers it over the links that are up, and
    /// replays what is new. Returns the links that delivered.
    fn exchange(&mut self) -> Vec<(u32, u32)> {
        let n = self.uavs.len();
        let comms = self.mission.comms;
        let ideal = comms.mode == CommsMode::Ideal;
        let pos: Vec<(f64, f64)> = self
            .uavs
            .iter()
            .map(|u| self.grid.centre(u.pose.cx, u.pose.cy))
            .collect();
        let mut rng = stream(self.seed, Purpose::Comms, 0, self.step as u64);
        let mut links = Vec::new();
        for r in 0..n {
            for s in 0..n {
                if r == s || !self.uavs[r].active || !self.uavs[s].active {
                    continue;
                }
                let range = self.types[self.uavs[s].kind].spec.comm_range;
                let up = ideal || (pos[r].0 - pos[s].0).hypot(pos[r].1 - pos[s].1) <= range;
                if !up {
                    continue;
                }
                if !ideal && comms.packet_loss > 0.0 && rng.random::<f64>() < comms.packet_loss {
                    continue;
                }
                links.push((s, r));
            }
        }
        let packages: Vec<Option<Package>> = (0..n)
            .map(|s| {
                if !self.uavs[s].active {
                    return None;
                }
                let all = comms.forward == Forward::All
                    || self.types[self.uavs[s].kind].spec.role == Role::FixedWing;
                Some(package(s, &self.uavs[s].know, comms.history, |c| {
                    all || c == s
                }))
            })
            .collect();
        for (s, p) in packages.iter().enumerate() {
            if let Some(p) = p {
                self.uavs[s].messages_sent += 1;
                self.uavs[s].bytes_sent += p.bytes;
                self.bytes_sent += p.bytes;
            }
        }
        for &(s, r) in &links {
            let pkg = packages[s].as_ref().expect("links join active UAVs");
            let fresh = receive(&mut self.uavs[r].know, r, pkg);
            for (c, rec) in fresh {
                self.replay(r, c, &rec);
            }
            // Targets the sender reports, unless the receiver's own map says
            // otherwise: it has looked at the cell and does not confirm it
            // (a retracted false alarm must not come back by gossip).
            let me = &mut self.uavs[r];
            for t in &pkg.targets {
                let cell = t.cell as usize;
                let contradicted = me.belief.looks()[cell] > 0 && !me.belief.is_confirmed(cell);
                if !contradicted {
                    note_target(
                        &mut me.know,
                        &self.grid,
                        cell,
                        Confirmation::Confirmed,
                        t.step,
                    );
                }
            }
            self.uavs[r].messages_received += 1;
            self.uavs[r].bytes_received += pkg.bytes;
            self.uavs[s].last_contact[r] = self.step;
            self.messages += 1;
        }
        links
            .into_iter()
            .map(|(s, r)| (self.uavs[s].id, self.uavs[r].id))
            .collect()
    }

    /// Expert systems and solver for UAV `i`; returns true when no sequence
    /// was feasible even at the smallest `j`.
    fn decide(&mut self, i: usize) -> bool {
        let started = Instant::now();
        self.track[i] = self.route_goal(i);
        let mut cov = std::mem::take(&mut self.cov);
        let d = self.plan_for(i, &mut cov);
        self.cov = cov;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        self.tally.decision(ms);
        if let Some(gap) = d.gap {
            self.tally.gap_sum += gap;
            self.tally.gap_count += 1;
        }
        let step = self.step;
        let u = &mut self.uavs[i];
        u.decision_ms = ms;
        u.expert = d.expert;
        u.pose = d.pose;
        u.next = d.pose.step(d.actions[0]);
        u.plan_value = d.value;
        u.know.peers[i].plan = Some(Arc::new(Plan {
            step,
            pose: d.pose,
            actions: d.actions.clone(),
        }));
        u.plan = d.actions;
        d.infeasible
    }

    /// Gives the unflown waypoints of lost rotors to their neighbours.
    fn hand_over(&mut self) {
        if self.routes.iter().all(Option::is_none) {
            return;
        }
        let active: Vec<bool> = self.uavs.iter().map(|u| u.active).collect();
        baseline::hand_over(&mut self.routes, &active);
    }

    /// A route follower notes a detection its map holds tentative.
    fn note_contact(&mut self, i: usize, idx: usize) {
        if let Some(route) = self.routes[i].as_mut() {
            let b = &self.uavs[i].belief;
            if !b.is_confirmed(idx) && b.probability(&self.model, idx) >= self.model.delta_p {
                route.contact(idx as u32);
            }
        }
    }

    /// A route follower's next waypoint and `j` (`engine::baseline`):
    /// a tentative detection to look at again first, else its route.
    fn route_goal(&mut self, i: usize) -> Option<Track> {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let sensor = t.sensor?;
        let now = self.time();
        let at = self.grid.centre(u.pose.cx, u.pose.cy);
        let r = self.grid.cell;
        let spacing = baseline::track_spacing(sensor.width, r);
        // Before the first step nothing is sensed yet: a waypoint counts
        // as reached only once flown to.
        let accept = if self.step == 0 {
            0.0
        } else {
            (spacing / 4.0).max(2.0 * r)
        };
        let margin = self.mission.safety.denied_margin + r;
        let altitude = t.spec.altitude;
        let areas: Vec<_> = u
            .know
            .areas
            .iter()
            .flatten()
            .filter(|k| k.area.affects(altitude))
            .map(|k| k.area.geometry_at(now))
            .collect();
        let blocked = |p: (f64, f64)| areas.iter().any(|g| g.distance(p) <= margin);
        let heading = u.pose.heading;
        let (belief, model, grid) = (&u.belief, &self.model, &self.grid);
        let tentative = |c: u32| {
            let c = c as usize;
            !belief.is_confirmed(c) && belief.probability(model, c) >= model.delta_p
        };
        let centre = |c: u32| grid.centre_of_index(c as usize);
        let route = self.routes[i].as_mut()?;
        let (goal, from) = match route.investigate(at, &tentative, &centre) {
            // Aim so that the footprint's centre, `forward` ahead along
            // the heading, comes onto it.
            Some(c) => {
                let (s, co) = heading.to_radians().sin_cos();
                ((c.0 - sensor.forward * co, c.1 - sensor.forward * s), None)
            }
            None => (route.goal(at, heading, accept, &blocked)?, route.last),
        };
        let detour = areas
            .iter()
            .any(|g| g.distance(at) <= margin + 2.0 * spacing);
        let (lo, hi) = t.jumps;
        let cruise = ((sensor.length / r).floor() as i32).clamp(lo, hi);
        let turn = baseline::turning_jump(lo, hi, r, spacing).min(cruise);
        let bearing = (goal.1 - at.1).atan2(goal.0 - at.0).to_degrees();
        let off = super::motion::normalize_heading(bearing - heading);
        let d = baseline::dist(at, goal);
        let j = baseline::cruise_jump(d, off, r, turn, cruise, detour);
        Some((goal, from, j, baseline::horizon(d, j, r)))
    }

    fn expert_output(&self, i: usize) -> ExpertOutput {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        if let Some((j, m)) = t.fixed {
            return ExpertOutput { j, m, kw: [1.0; 3] };
        }
        let table = t
            .expert
            .as_ref()
            .expect("a type has a table or fixed values");
        let p = self.grid.centre(u.pose.cx, u.pose.cy);
        // Prior peaks claimed by known targets (each the nearest within 2 v).
        let mut claimed = vec![false; self.priors.len()];
        for k in &u.know.targets {
            let (x, y) = self.grid.centre_of_index(k.cell as usize);
            let best = self
                .priors
                .iter()
                .enumerate()
                .filter(|(n, pr)| !claimed[*n] && (pr.x - x).hypot(pr.y - y) <= 2.0 * pr.v)
                .min_by(|a, b| {
                    let da = (a.1.x - x).hypot(a.1.y - y);
                    let db = (b.1.x - x).hypot(b.1.y - y);
                    da.total_cmp(&db)
                });
            if let Some((n, _)) = best {
                claimed[n] = true;
            }
        }
        // Eq. 27: distance to the nearest target estimate not yet confirmed.
        let b = self
            .priors
            .iter()
            .enumerate()
            .filter(|(n, _)| !claimed[*n])
            .map(|(_, pr)| (pr.x - p.0).hypot(pr.y - p.1))
            .fold(f64::INFINITY, f64::min);
        let e1 = b / table.b_star;
        let e2 = if self.priors.is_empty() {
            0.0
        } else {
            u.know.targets.len() as f64 / self.priors.len() as f64
        };
        let near_border = table.border.is_some_and(|r| {
            let (w, h) = (self.mission.area.width, self.mission.area.height);
            p.0 < r.x_share * w
                || p.0 > (1.0 - r.x_share) * w
                || p.1 < r.y_share * h
                || p.1 > (1.0 - r.y_share) * h
        });
        table.evaluate(e1, e2, near_border)
    }

    /// Predicted positions of peer `c` as UAV `i` knows it, for steps
    /// `step + 1 ..= step + m`.
    fn predict_peer(&self, i: usize, c: usize, m: usize) -> Option<Vec<(f64, f64)>> {
        let log = &self.uavs[i].know.peers[c];
        let last = log.records.last()?;
        let mut out = Vec::with_capacity(m);
        match &log.plan {
            // A plan is announced after the step's record (sense, talk,
            // decide), so the newest plan is one step older than the
            // newest record.
            Some(plan) if plan.step + 1 >= last.step => {
                let mut p = plan.pose;
                let mut done = 0u32;
                for q in 1..=m as u32 {
                    let want = (self.step + q).saturating_sub(plan.step);
                    while done < want && (done as usize) < plan.actions.len() {
                        p = p.step(plan.actions[done as usize]);
                        done += 1;
                    }
                    out.push(self.grid.centre(p.cx, p.cy));
                }
            }
            _ => out.resize(m, self.grid.centre(last.pose.cx, last.pose.cy)),
        }
        Some(out)
    }

    fn plan_for(&self, i: usize, cov: &mut Coverage) -> Decision {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let expert = match self.track[i] {
            Some((_, _, j, m)) => ExpertOutput { j, m, kw: [1.0; 3] },
            None => self.expert_output(i),
        };
        let (lo, hi) = t.jumps;
        let want = expert.j.clamp(lo, hi);
        // Speed recovers gradually: j rises by at most one per step.
        let j_top = want.min(u.j_flown + 1).max(lo);
        let m = expert.m;
        // Fig. 8: lower j until a feasible plan exists, with the terminal
        // constraint (room for a safe circle at the end); failing that, the
        // slowest j without it; failing that, the largest clearance.
        for terminal in [true, false] {
            // Without the terminal constraint, a vehicle that cannot hover
            // tries only its slowest j (faster, it would fly into the trap
            // the constraint is there to avoid).
            let top = if terminal || t.spec.speed_min == 0.0 {
                j_top
            } else {
                lo
            };
            for j in (lo..=top).rev() {
                let pose = u.pose.at_jump(j);
                let mut ctx = self.context(i, pose, m, expert);
                ctx.terminal = terminal;
                let problem = ctx.problem(t, &self.grid, pose, u);
                let warm = warm_starts(&u.plan, m);
                if let Some((sol, gap)) = self.solve(&problem, cov, &warm, i) {
                    return Decision {
                        pose,
                        actions: sol.actions,
                        value: sol.value,
                        expert: ExpertOutput { j, ..expert },
                        infeasible: false,
                        gap,
                    };
                }
            }
        }
        // Nothing feasible at any j: of the steady turns and straight
        // flight at every j it may use now, the one whose smallest
        // clearance over the horizon is largest (a moving denied area can
        // only be outrun, not waited out).
        let mut best: Option<(f64, Pose, i8)> = None;
        for j in lo..=(u.pose.j + 1).clamp(lo, hi) {
            let pose = u.pose.at_jump(j);
            let ctx = self.context(i, pose, m, expert);
            let problem = ctx.problem(t, &self.grid, pose, u);
            for a in [0i8, -1, 1] {
                let (mut node, mut worst) = (problem.root(), f64::INFINITY);
                for q in 1..=m {
                    let next = problem.child(node, a);
                    worst = worst.min(problem.clearance(q, node, next));
                    node = next;
                }
                if best.is_none_or(|b| worst > b.0) {
                    best = Some((worst, pose, a));
                }
            }
        }
        let (_, pose, a) = best.expect("the j range is never empty");
        Decision {
            pose,
            actions: vec![a; m],
            value: f64::NEG_INFINITY,
            expert: ExpertOutput {
                j: pose.j,
                ..expert
            },
            infeasible: true,
            gap: None,
        }
    }

    /// The decision-time study (paper Fig. 23): UAV `i`'s decision with the
    /// expert systems off at fixed `j` and `m` (weight corrections 1), with
    /// the `j`-reduction loop down to 1, solved by `solver`. `j` may exceed
    /// what the vehicle type flies: the study covers the paper's grid.
    pub fn study_decision(&self, i: usize, j: i32, m: usize, solver: &Solver) -> StudyDecision {
        let started = Instant::now();
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let expert = ExpertOutput { j, m, kw: [1.0; 3] };
        let mut cov = Coverage::default();
        for jj in (1..=j.clamp(1, MAX_JUMP)).rev() {
            let pose = u.pose.at_jump(jj);
            let ctx = self.context(i, pose, m, expert);
            let problem = ctx.problem(t, &self.grid, pose, u);
            let sol = match solver {
                Solver::Exact => exact::solve(&problem, &mut cov, &warm_starts(&u.plan, m)),
                Solver::Ga(p) => {
                    let mut rng = stream(
                        self.seed,
                        Purpose::Solver,
                        i as u64,
                        1_000_000 + self.step as u64,
                    );
                    ga::solve(&problem, &mut cov, p, &mut rng)
                }
            };
            if let Some(sol) = sol {
                return StudyDecision {
                    ms: started.elapsed().as_secs_f64() * 1e3,
                    value: Some(sol.value),
                    j: jj,
                    work: sol.work,
                };
            }
        }
        StudyDecision {
            ms: started.elapsed().as_secs_f64() * 1e3,
            value: None,
            j: 1,
            work: 0,
        }
    }

    fn solve(
        &self,
        problem: &Problem,
        cov: &mut Coverage,
        warm: &[Vec<i8>],
        i: usize,
    ) -> Option<(Solution, Option<f64>)> {
        match &self.mission.solver {
            Solver::Exact => exact::solve(problem, cov, warm).map(|s| (s, None)),
            Solver::Ga(params) => {
                let mut rng = stream(self.seed, Purpose::Solver, i as u64, self.step as u64);
                let sol = ga::solve(problem, cov, params, &mut rng)?;
                let gap = params.measure_gap.then(|| {
                    let best = exact::solve(problem, cov, warm).map_or(sol.value, |e| e.value);
                    if best.abs() > 1e-12 {
                        (best - sol.value) / best.abs()
                    } else {
                        0.0
                    }
                });
                Some((sol, gap))
            }
        }
    }

    fn context(&self, i: usize, pose: Pose, m: usize, expert: ExpertOutput) -> DecisionContext {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let w = self.mission.weights;
        let weights = [
            w.w1 * expert.kw[0],
            w.w2 * expert.kw[1],
            w.w3 * expert.kw[2],
        ];
        let r = self.grid.cell;
        let me = self.grid.centre(pose.cx, pose.cy);
        let reach = (m as f64 * pose.j as f64 * r) * std::f64::consts::SQRT_2 + r;
        let margin = self.mission.safety.denied_margin;
        // Known denied areas that the horizon could reach, at each step.
        let near_areas: Vec<&MovingArea> = u
            .know
            .areas
            .iter()
            .flatten()
            .filter(|k| k.area.affects(t.spec.altitude))
            .filter(|k| {
                let g = k.area.geometry_at(self.time());
                // The terminal circle reaches beyond the horizon, and the
                // area keeps moving while it is flown.
                let jo = t.orbit_jump(pose.j);
                let circle = 2.0 * super::motion::grid_turn_radius_cells(jo) * r + 2.0 * r;
                let speed = crate::engine::threat::hypot(k.area.velocity.0, k.area.velocity.1);
                let drift = speed * (m as f64 + 8.0 * jo as f64) * self.mission.dt;
                g.distance(me) <= reach + circle + margin + drift
            })
            .map(|k| &k.area)
            .collect();
        let threats = (1..=m)
            .map(|q| {
                let at = (self.step + q as u32) as f64 * self.mission.dt;
                near_areas
                    .iter()
                    .map(|a| {
                        Obstacle::moving(
                            a.geometry_at(at),
                            crate::engine::threat::hypot(a.velocity.0, a.velocity.1),
                        )
                    })
                    .collect()
            })
            .collect();
        // Other UAVs in the same altitude band with recent information.
        let band = self.mission.collision.altitude_band;
        let alt = t.spec.altitude;
        let stale = (STALE_PEER_S / self.mission.dt) as u32;
        let mut others = vec![Vec::new(); m];
        let mut relay = Vec::new();
        for c in 0..self.uavs.len() {
            if c == i {
                continue;
            }
            let ct = &self.types[self.uavs[c].kind];
            let Some(latest) = u.know.peers[c].latest_step() else {
                continue;
            };
            let Some(path) = self.predict_peer(i, c, m) else {
                continue;
            };
            if t.objective == Objective::Relay && ct.spec.role == Role::Rotor {
                let age = |s: u32| {
                    ((self.step.saturating_sub(s)) as f64 * self.mission.dt).min(RELAY_AGE_CAP_S)
                };
                relay.push(RelayPeer {
                    path: path.clone(),
                    staleness: age(latest),
                    range: ct.spec.comm_range,
                });
                relay.push(RelayPeer {
                    path: path.clone(),
                    staleness: age(u.last_contact[c]),
                    range: t.spec.comm_range,
                });
            }
            let near = path
                .iter()
                .any(|p| (p.0 - me.0).hypot(p.1 - me.1) <= self.mission.collision.d_max + reach);
            if (ct.spec.altitude - alt).abs() <= band
                && self.step.saturating_sub(latest) <= stale
                && near
            {
                for (q, p) in path.into_iter().enumerate() {
                    others[q].push(p);
                }
            }
        }
        let current = match t.scored {
            Some(fp) => t
                .scored_table(pose.j, r)
                .cells_for(&fp, r, pose.n, pose.heading)
                .into_owned(),
            None => Vec::new(),
        };
        DecisionContext {
            goal: self.track[i].map(|(g, from, _, _)| (g, from)),
            dt: self.mission.dt,
            terminal: true,
            current,
            m,
            weights,
            others,
            threats,
            relay,
            margin,
            border: self.mission.safety.border_cells,
            repulsion: Repulsion {
                k: self.mission.collision.k,
                mu: self.mission.collision.mu,
                d_max: self.mission.collision.d_max,
            },
        }
    }

    fn record(&self) -> StepRecord {
        let uavs = self
            .uavs
            .iter()
            .map(|u| {
                let (x, y) = self.grid.centre(u.pose.cx, u.pose.cy);
                UavStep {
                    id: u.id,
                    vehicle_type: self.types[u.kind].name.clone(),
                    x,
                    y,
                    heading: u.pose.heading,
                    j: u.pose.j,
                    m: u.expert.m,
                    kw: u.expert.kw,
                    active: u.active,
                    uncertainty: u.belief.uncertainty(),
                    residual_probability: u.belief.residual_probability(),
                    messages_sent: u.messages_sent,
                    messages_received: u.messages_received,
                    bytes_sent: u.bytes_sent,
                    bytes_received: u.bytes_received,
                    plan_value: u.plan_value.is_finite().then_some(u.plan_value),
                }
            })
            .collect();
        StepRecord {
            step: self.step,
            t: self.time(),
            uncertainty: self.global.uncertainty(),
            residual_probability: self.global.residual_probability(),
            pos: self.pos.value(),
            targets_found: self.found.iter().filter(|f| f.is_some()).count() as u32,
            false_confirmations: self.false_confirmations,
            coverage: self.global.coverage(),
            repeated_looks: self.global.repeated_looks(),
            messages: self.messages,
            bytes_sent: self.bytes_sent,
            uavs,
        }
    }

    /// Applies an operator's command between steps; returns the event that
    /// records it, whose `step` is the next step (the first it affects) and
    /// whose `t` is now.
    pub fn apply(&mut self, command: &Command) -> Result<Event, CommandError> {
        match command {
            Command::LoseUav { uav } => {
                let u = self
                    .uavs
                    .iter_mut()
                    .find(|u| u.id == *uav)
                    .ok_or_else(|| command_error("uav", format!("no UAV {uav}")))?;
                if !u.active {
                    return Err(command_error("uav", format!("UAV {uav} is already lost")));
                }
                u.active = false;
            }
            Command::AddDeniedArea { area } => {
                if self.world.areas.len() >= crate::mission::limits::MAX_DENIED_AREAS {
                    return Err(command_error("area", "too many denied areas"));
                }
                let mut probe = self.mission.clone();
                probe.denied_areas = vec![area.clone()];
                probe.validate().map_err(|e| {
                    command_error(&e.field.replace("denied_areas[0]", "area"), e.message)
                })?;
                let id = self.world.areas.len() as u32;
                let velocity = self.velocity(area.motion, id);
                let (w, h) = (self.mission.area.width, self.mission.area.height);
                self.world.areas.push(
                    MovingArea::new(id, geometry(&area.shape), self.time(), velocity, w, h)
                        .with_ceiling(area.ceiling),
                );
            }
            Command::MoveDeniedArea { id, x, y, motion } => {
                let t = self.time();
                let area = self
                    .world
                    .areas
                    .get(*id as usize)
                    .ok_or_else(|| command_error("id", format!("no denied area {id}")))?;
                if !(x.is_finite() && y.is_finite() && self.grid.inside(*x, *y)) {
                    return Err(command_error(
                        "x",
                        "the new position must lie inside the area",
                    ));
                }
                let now = area.geometry_at(t);
                let (c, _) = now.anchor();
                let moved = now.translated(x - c.0, y - c.1);
                let velocity = match motion {
                    Some(m) => {
                        if !(m.speed.is_finite() && (0.0..=100.0).contains(&m.speed)) {
                            return Err(command_error("motion.speed", "must lie in [0, 100]"));
                        }
                        self.velocity(Some(*m), *id)
                    }
                    None => area.state_at(t).1,
                };
                let (w, h) = (self.mission.area.width, self.mission.area.height);
                self.world.areas[*id as usize] =
                    MovingArea::new(*id, moved, t, velocity, w, h).with_ceiling(Some(area.ceiling));
            }
            Command::AddPrior { prior } => {
                if self.priors.len() >= crate::mission::limits::MAX_PRIORS {
                    return Err(command_error("prior", "too many priors"));
                }
                let ok = prior.x.is_finite()
                    && prior.y.is_finite()
                    && self.grid.inside(prior.x, prior.y)
                    && (0.0..=1.0).contains(&prior.c)
                    && prior.v.is_finite()
                    && prior.v > 0.0;
                if !ok {
                    return Err(command_error(
                        "prior",
                        "needs x, y inside the area, c in [0, 1] and v > 0",
                    ));
                }
                self.priors.push(*prior);
                let map = prior_map(&self.grid, &self.priors, self.mission.p_floor);
                let step = self.step;
                for u in &mut self.uavs {
                    for (idx, c) in u.belief.set_prior(&self.model, map.clone()) {
                        note_target(&mut u.know, &self.grid, idx, c, step);
                    }
                }
                self.pos.reset(&map, self.global.looks());
                for (idx, c) in self.global.set_prior(&self.model, map) {
                    self.note_global(idx, c);
                }
                for i in 0..self.grid.len() {
                    if !self.changed_mark[i] {
                        self.changed_mark[i] = true;
                        self.changed.push(i as u32);
                    }
                }
            }
        }
        self.hand_over();
        for i in 0..self.uavs.len() {
            if self.uavs[i].active {
                self.decide(i);
            }
        }
        // Recorded at the first step it affects: a replay applies it just
        // before stepping to `event.step`.
        let event = Event {
            step: self.step + 1,
            t: self.time(),
            kind: EventKind::Command {
                command: serde_json::to_value(command).expect("commands serialise"),
            },
        };
        Ok(event)
    }

    fn velocity(&self, motion: Option<Motion>, id: u32) -> (f64, f64) {
        motion.map_or((0.0, 0.0), |m| {
            let heading = m.heading.unwrap_or_else(|| {
                stream(
                    self.seed,
                    Purpose::DeniedAreas,
                    id as u64 + 1,
                    self.step as u64,
                )
                .random_range(-180.0..180.0)
            });
            let (s, c) = heading.to_radians().sin_cos();
            (m.speed * c, m.speed * s)
        })
    }
}

/// The baseline planner's routes (`engine::baseline`): one per searching
/// rotor, ranked by start position along the lawnmower's split axis, or
/// by fleet order for the expanding square's arms.
fn build_routes(
    mission: &Mission,
    types: &[VehicleRuntime],
    uavs: &[Uav],
    grid: &Grid,
) -> Vec<Option<Route>> {
    let mut routes = vec![None; uavs.len()];
    if mission.planner == Planner::Mpc {
        return routes;
    }
    let searchers: Vec<usize> = (0..uavs.len())
        .filter(|&i| {
            let t = &types[uavs[i].kind];
            t.objective == Objective::Search && t.sensor.is_some()
        })
        .collect();
    let (w, h) = (mission.area.width, mission.area.height);
    let n = searchers.len();
    let start = |i: usize| grid.centre(uavs[i].pose.cx, uavs[i].pose.cy);
    let mut order = searchers.clone();
    if mission.planner == Planner::Lawnmower {
        let key = |i: usize| {
            let p = start(i);
            if w >= h { (p.0, p.1) } else { (p.1, p.0) }
        };
        order.sort_by(|&a, &b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(a.cmp(&b))
        });
    }
    let centre = mission
        .priors
        .iter()
        .fold(None::<&Prior>, |best, p| match best {
            Some(b) if b.c >= p.c => Some(b),
            _ => Some(p),
        })
        .map_or((w / 2.0, h / 2.0), |p| (p.x, p.y));
    for (rank, &i) in order.iter().enumerate() {
        let sensor = types[uavs[i].kind].sensor.expect("searchers have sensors");
        let spacing = baseline::track_spacing(sensor.width, grid.cell);
        // Tracks end as near the edge as the border margin lets a rotor
        // fly, so that the footprint reaches over it.
        let inset = (mission.safety.border_cells as f64 + 1.5) * grid.cell;
        let own = match mission.planner {
            Planner::Lawnmower => baseline::oriented(
                &baseline::lawnmower(w, h, n, rank, spacing, inset),
                w,
                h,
                start(i),
            ),
            Planner::ExpandingSquare => {
                baseline::expanding_square(w, h, centre, n, rank, spacing, inset)
            }
            Planner::Mpc => unreachable!("returned above"),
        };
        routes[i] = Some(Route::new(rank, own));
    }
    routes
}

/// Records a confirmation change of a UAV's own map in its target list.
fn note_target(know: &mut Knowledge, grid: &Grid, index: usize, c: Confirmation, step: u32) {
    match c {
        Confirmation::Confirmed => {
            let (x, y) = grid.cell_at(index);
            let adjacent = know.targets.iter().any(|k| {
                let (kx, ky) = grid.cell_at(k.cell as usize);
                (kx - x).abs() <= 1 && (ky - y).abs() <= 1
            });
            if !adjacent {
                know.targets.push(KnownTarget {
                    cell: index as u32,
                    step,
                });
            }
        }
        Confirmation::Unconfirmed => know.targets.retain(|k| k.cell as usize != index),
        Confirmation::Unchanged => {}
    }
}

fn initial_output(t: &VehicleRuntime) -> ExpertOutput {
    match (t.fixed, &t.expert) {
        (Some((j, m)), _) => ExpertOutput { j, m, kw: [1.0; 3] },
        (None, Some(table)) => table.evaluate(f64::INFINITY, 0.0, false),
        (None, None) => unreachable!("a type has a table or fixed values"),
    }
}

fn empty_record() -> StepRecord {
    StepRecord {
        step: 0,
        t: 0.0,
        uncertainty: 1.0,
        residual_probability: 1.0,
        pos: 0.0,
        targets_found: 0,
        false_confirmations: 0,
        coverage: 0.0,
        repeated_looks: 0,
        messages: 0,
        bytes_sent: 0,
        uavs: Vec::new(),
    }
}

/// Incumbents for the exact search: the previous plan shifted by a step,
/// and straight flight.
fn warm_starts(plan: &[i8], m: usize) -> Vec<Vec<i8>> {
    let mut shifted: Vec<i8> = plan.iter().skip(1).copied().take(m).collect();
    shifted.resize(m, 0);
    vec![shifted, vec![0; m]]
}

/// One decision of the timing study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StudyDecision {
    pub ms: f64,
    /// Value of the chosen sequence; `None` when nothing was feasible.
    pub value: Option<f64>,
    /// The `j` the reduction loop ended at.
    pub j: i32,
    pub work: u64,
}

struct Decision {
    pose: Pose,
    actions: Vec<i8>,
    value: f64,
    expert: ExpertOutput,
    infeasible: bool,
    gap: Option<f64>,
}

/// The parts of a decision problem that come from the UAV's knowledge.
pub struct DecisionContext {
    /// A baseline route's waypoint and leg start: the reward is closeness
    /// to them.
    goal: Option<(Point, Option<Point>)>,
    pub m: usize,
    pub weights: [f64; 3],
    pub others: Vec<Vec<(f64, f64)>>,
    pub threats: Vec<Vec<Obstacle>>,
    relay: Vec<RelayPeer>,
    /// The scored footprint at the current pose (already sensed).
    current: Vec<(i32, i32)>,
    pub margin: f64,
    pub border: i32,
    /// Whether the terminal constraint applies.
    pub terminal: bool,
    /// Decision interval, s.
    dt: f64,
    pub repulsion: Repulsion,
}

impl DecisionContext {
    fn problem<'a>(
        &'a self,
        t: &'a VehicleRuntime,
        grid: &'a Grid,
        pose: Pose,
        u: &'a Uav,
    ) -> Problem<'a> {
        let reward = match (self.goal, t.objective, t.scored) {
            (Some((goal, from)), _, _) => Reward::Track { goal, from },
            (None, Objective::Relay, _) => Reward::Relay {
                rotors: &self.relay,
            },
            (None, _, Some(_)) => Reward::Search {
                revenue: u.belief.revenue(),
                table: t.scored_table(pose.j, grid.cell),
                current: &self.current,
            },
            (None, _, None) => Reward::Nothing,
        };
        Problem {
            grid,
            start: pose,
            m: self.m,
            weights: self.weights,
            reward,
            offsets: &t.sensor_table(pose.j, grid.cell).offsets,
            directions: &t.sensor_table(pose.j, grid.cell).directions,
            repulsion: self.repulsion,
            others: &self.others,
            threats: &self.threats,
            margin: self.margin,
            border: self.border,
            orbit: self.terminal.then(|| {
                let jo = t.orbit_jump(pose.j);
                Orbit {
                    start: t
                        .sensor_table(pose.j, grid.cell)
                        .headings
                        .iter()
                        .map(|&h| slot(jo, super::motion::ring_from_heading(jo, h)))
                        .collect(),
                    paths: t.orbit(jo, grid.cell),
                    seconds: 8.0 * jo as f64 * self.dt,
                }
            }),
        }
    }
}
