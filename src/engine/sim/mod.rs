//! The stepper: one [`Simulation`] is one run of a mission from a seed.
//!
//! A step advances time by `dt` and, in this order (model spec 1):
//! scheduled losses; every active UAV flies the first action of its plan
//! (a vehicle with an endurance burns its battery, lands or takes off
//! again: `endurance`); violations and near misses are checked against the truth; UAVs perceive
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

use super::area::{self, AreaMask, Clearance};
use super::baseline::{self, Planner, Point, Route};
use super::belief::{
    Belief, BeliefTemplate, Confirmation, P_CEILING, Pos, Prior, SensorModel, added_map, log_odds,
    prior_probability,
};
use super::comms::{
    Knowledge, KnownArea, KnownTarget, Package, Plan, StateRecord, package, receive,
};
use super::config::{Config, ConfigError, Objective, Role, Solver};
use super::expert::{ExpertOutput, ExpertTable};
use super::geodesic::Fields;
use super::grid::Grid;
use super::metrics::{DecisionTimes, Event, EventKind, StepRecord, Summary, Tally, UavStep};
use super::motion::{MAX_JUMP, Pose};
use super::objective::{
    Coverage, Guide, Node, Orbit, OrbitPath, Problem, RelayPeer, Repulsion, Reward,
};
use super::potential::{Field, Potential};
use super::rng::{Purpose, stream};
use super::sensor::{Footprint, JumpTable, slot};
use super::solver::{Solution, exact, ga};
use super::spatial::Buckets;
use super::threat::{MovingArea, Obstacle};
use super::world::{TrueTarget, World};

mod command;
mod drifting;
mod endurance;
mod external;
mod fleet;
mod flight;
mod phases;
mod plan;
#[cfg(test)]
mod tests;

pub use command::{Command, CommandError};
use drifting::Drifting;
pub use drifting::aged_world;
pub use external::{NotExternal, Observation, StepInput};
pub use fleet::Uav;
use fleet::{Track, VehicleRuntime, build_routes};
use phases::{empty_record, note_target};
pub use plan::{DecisionContext, StudyDecision};

/// Peers whose latest information is older than this do not repel, s.
const STALE_PEER_S: f64 = 5.0;
/// HEDAC's horizon: the steps over which the best feasible sequence by
/// the potential at its states stands for the gradient's direction under
/// the turn limits.
const HEDAC_HORIZON: usize = 4;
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

/// A searcher's potential: the step it was solved at, the field and the
/// block means of the map it was solved from (kept up to date from the
/// map's changed cells, [`Potential::recoarsen`]).
#[derive(Clone, Debug)]
pub(super) struct Solved {
    pub(super) at: u32,
    pub(super) field: Arc<Field>,
    pub(super) source: Vec<f64>,
}

/// One run of a mission.
#[derive(Clone)]
pub struct Simulation {
    config: Config,
    seed: u64,
    grid: Grid,
    model: SensorModel,
    /// The priors in force: the mission's and the operators'.
    priors: Vec<Prior>,
    types: Vec<VehicleRuntime>,
    world: World,
    uavs: Vec<Uav>,
    step: u32,
    /// Baseline routes by UAV (`None`: the MPC decides).
    routes: Vec<Option<Route>>,
    /// The waypoint and `j` each route follower flies to this decision.
    track: Vec<Option<Track>>,
    observer: Observer,
    /// Where observations come from, fixed at construction.
    source: Source,
    /// The solver's scratch buffers.
    cov: Coverage,
    /// The potential's solver, for the planners that read one.
    potential: Option<Potential>,
    /// Each searcher's latest potential.
    fields: Vec<Option<Solved>>,
    /// The drift, when targets drift.
    drifting: Option<Box<Drifting>>,
    /// Events of the decisions before the first step (a vehicle that must
    /// turn home at once), reported with the first step.
    early: Vec<Event>,
    /// The searched cells of an outlined area (`None`: the rectangle).
    area: Option<Arc<AreaMask>>,
    /// The `p` search segments and a raster add per cell (`None`: none).
    segments: Option<Arc<Vec<f64>>>,
}

/// What an observer with every message holds: the global maps, POS, and
/// the run's totals (model spec 9).
#[derive(Clone)]
struct Observer {
    global: Belief,
    pos: Pos,
    tally: Tally,
    false_confirmations: u32,
    messages: u64,
    bytes_sent: u64,
    /// Pairs `(a, b)`, `a < b`, of UAVs closer than the near-miss distance
    /// at the last check, in increasing order.
    near: Vec<(usize, usize)>,
    /// Global-map cells changed since the last record (marks and list).
    changed_mark: Vec<bool>,
    changed: Vec<u32>,
    last: StepRecord,
}

impl Observer {
    /// Every global-map cell counts as changed since the last record.
    fn mark_all_changed(&mut self) {
        for (i, mark) in self.changed_mark.iter_mut().enumerate() {
            if !*mark {
                *mark = true;
                self.changed.push(i as u32);
            }
        }
    }
}

/// Where a run's observations come from.
#[derive(Clone)]
enum Source {
    /// A simulation: sensing draws from the true targets.
    Truth(Truth),
    /// A session whose world is outside the engine: the vehicles report.
    External(Box<external::External>),
}

/// The simulated truth's bookkeeping.
#[derive(Clone)]
struct Truth {
    /// By cell: a true target is there.
    target_cell: Vec<bool>,
    /// By true target: the step some UAV confirmed its cell.
    found: Vec<Option<u32>>,
}

/// The prior's log-odds per cell: the blobs (eq. 4) plus the segments'
/// and raster's `p` ([`added_map`]), clamped; `-inf` (`p = 0`) on the cells an
/// outlined area does not search.
fn prior_map(
    grid: &Grid,
    priors: &[Prior],
    floor: f64,
    area: Option<&AreaMask>,
    segments: Option<&[f64]>,
) -> Arc<Vec<f64>> {
    let mut v = Vec::with_capacity(grid.len());
    for cy in 0..grid.ny {
        for cx in 0..grid.nx {
            let (x, y) = grid.centre(cx, cy);
            let i = v.len();
            if area.is_some_and(|a| !a.searched(i)) {
                v.push(f64::NEG_INFINITY);
            } else if let Some(s) = segments {
                let p = prior_probability(priors, x, y, 0.0) + s[i];
                v.push(log_odds(p.clamp(floor, P_CEILING)));
            } else {
                v.push(log_odds(prior_probability(priors, x, y, floor)));
            }
        }
    }
    Arc::new(v)
}

/// The area's mask, the `p` segments and a raster add, and the prior's
/// log-odds by cell (at the priors' time) of `config`.
type InitialPrior = (Option<Arc<AreaMask>>, Option<Arc<Vec<f64>>>, Arc<Vec<f64>>);

pub(super) fn initial_prior(config: &Config, grid: &Grid) -> InitialPrior {
    let area = config
        .outline
        .as_ref()
        .map(|o| Arc::new(AreaMask::new(grid, o)));
    let added = added_map(grid, &config.segments, config.raster.as_ref(), |i| {
        area.as_ref().is_none_or(|a| a.searched(i))
    })
    .map(Arc::new);
    let prior = prior_map(
        grid,
        &config.priors,
        config.p_floor,
        area.as_deref(),
        added.as_deref().map(|s| s.as_slice()),
    );
    (area, added, prior)
}

/// The prior probability by cell (0 off the area) of an
/// [`InitialPrior`]'s log-odds: what `targets: drawn` draws from, when
/// the mission draws so (`None` otherwise).
pub(super) fn drawn_from(config: &Config, prior: &[f64]) -> Option<Vec<f64>> {
    matches!(config.targets, super::config::Targets::Drawn(_))
        .then(|| prior.iter().map(|&l| 1.0 / (1.0 + (-l).exp())).collect())
}

/// The checks a run makes of where its vehicles start and land on an
/// outlined area ([`outline_clearances`]), without building the run: for
/// the mission's validation, so that a stored mission never fails them.
pub fn check_places(config: &Config) -> Result<(), ConfigError> {
    let Some(outline) = &config.outline else {
        return Ok(());
    };
    let grid = Grid::new(config.width, config.height, config.cell);
    let area = AreaMask::new(&grid, outline);
    let mut types = config
        .vehicle_types
        .iter()
        .map(|t| VehicleRuntime::new(t, grid.cell, config.dt))
        .collect::<Result<Vec<_>, _>>()?;
    outline_clearances(&area, &grid, config, &mut types)
}

/// The distance fields around the outline at type `k`'s altitude to
/// every place a vehicle on a battery there may land: the launch points
/// of those vehicles and the mission's landing sites, each once. A field
/// starts within the largest landing radius of those vehicles' types.
fn places_to_land(grid: &Grid, config: &Config, types: &[VehicleRuntime], k: usize) -> Fields {
    let alt = types[k].spec.altitude.to_bits();
    let at_altitude = |t: &VehicleRuntime| t.parts.is_some() && t.spec.altitude.to_bits() == alt;
    let mut places: Vec<(f64, f64)> = Vec::new();
    let mut reach: f64 = 0.0;
    for e in &config.fleet {
        let t = &types[e.kind];
        if at_altitude(t) {
            reach = reach.max(t.cruise(grid.cell, config.dt).landing_radius());
            places.push(e.launch);
        }
    }
    places.extend(config.landing_sites.iter().copied());
    let mut seen = Vec::new();
    places.retain(|p| {
        let key = (p.0.to_bits(), p.1.to_bits());
        let new = !seen.contains(&key);
        seen.push(key);
        new
    });
    let clearance = types[k].clearance.clone().expect("an outlined area's type");
    Fields::new(grid, clearance, config.safety.border_cells, places, reach)
}

/// Each vehicle type's clearance on an outlined area (one map per
/// altitude), and a check that every vehicle starts and lands where it
/// may fly.
fn outline_clearances(
    area: &AreaMask,
    grid: &Grid,
    config: &Config,
    types: &mut [VehicleRuntime],
) -> Result<(), ConfigError> {
    let mut by_altitude: Vec<(u64, Arc<Clearance>)> = Vec::new();
    let mut parts_by_altitude: Vec<(u64, Arc<Vec<u32>>)> = Vec::new();
    let border = config.safety.border_cells;
    for t in types.iter_mut() {
        let alt = t.spec.altitude;
        let c = match by_altitude.iter().find(|(a, _)| *a == alt.to_bits()) {
            Some((_, c)) => c.clone(),
            None => {
                let c = Arc::new(area.clearance(grid, alt));
                by_altitude.push((alt.to_bits(), c.clone()));
                c
            }
        };
        if t.spec.endurance.is_some() {
            let parts = match parts_by_altitude.iter().find(|(a, _)| *a == alt.to_bits()) {
                Some((_, p)) => p.clone(),
                None => {
                    let p = Arc::new(c.parts(grid, border));
                    parts_by_altitude.push((alt.to_bits(), p.clone()));
                    p
                }
            };
            t.parts = Some(parts);
        }
        t.clearance = Some(c);
    }
    let mut fields_by_altitude: Vec<(u64, Arc<Fields>)> = Vec::new();
    for k in 0..types.len() {
        if types[k].parts.is_none() {
            continue;
        }
        let alt = types[k].spec.altitude;
        let fields = match fields_by_altitude.iter().find(|(a, _)| *a == alt.to_bits()) {
            Some((_, f)) => f.clone(),
            None => {
                let f = Arc::new(places_to_land(grid, config, types, k));
                fields_by_altitude.push((alt.to_bits(), f.clone()));
                f
            }
        };
        types[k].fields = Some(fields);
    }
    for (i, e) in config.fleet.iter().enumerate() {
        let c = types[e.kind].clearance.as_ref().expect("set above");
        for (what, (x, y)) in [("start", (e.x, e.y)), ("launch", e.launch)] {
            let (cx, cy) = grid.cell_of(x, y);
            if c.at(grid, cx, cy) == 0 {
                return Err(ConfigError {
                    field: format!("fleet[{i}]"),
                    message: format!(
                        "its {what} ({x}, {y}) is outside the area or in a hole it may not fly over"
                    ),
                });
            }
        }
    }
    for (k, &(x, y)) in config.landing_sites.iter().enumerate() {
        let (cx, cy) = grid.cell_of(x, y);
        let barred = types.iter().find(|t| {
            t.spec.endurance.is_some()
                && t.clearance.as_ref().expect("set above").at(grid, cx, cy) == 0
        });
        if let Some(t) = barred {
            return Err(ConfigError {
                field: format!("landing_sites[{k}]"),
                message: format!(
                    "({x}, {y}) is outside the area or in a hole that vehicle type {:?} may not fly over",
                    t.spec.name
                ),
            });
        }
    }
    // Where vehicles on batteries land must be in reach: a launch point
    // in its vehicle's part of the area, a landing site in the part of
    // some vehicle that may land there.
    let part_of = |t: &VehicleRuntime, x: f64, y: f64, within: f64| {
        t.parts
            .as_ref()
            .and_then(|p| area::part_near(p, grid, x, y, within))
    };
    // A vehicle lands within its landing radius of the place; it starts
    // anywhere it may fly, the border margin included.
    let landing = |t: &VehicleRuntime| t.cruise(grid.cell, config.dt).landing_radius();
    let start_reach = (border as f64 + 3.0) * grid.cell * std::f64::consts::SQRT_2;
    for (i, e) in config.fleet.iter().enumerate() {
        let t = &types[e.kind];
        if t.parts.is_none() {
            continue;
        }
        let start = part_of(t, e.x, e.y, start_reach);
        let launch = part_of(t, e.launch.0, e.launch.1, landing(t));
        if start.is_some() && launch != start {
            return Err(ConfigError {
                field: format!("fleet[{i}].launch"),
                message: format!(
                    "({}, {}) is out of the vehicle's reach from its start: {}",
                    e.launch.0,
                    e.launch.1,
                    match launch {
                        None => "too near the area's edge or a hole to land at",
                        Some(_) => "in another part of the area than its start",
                    }
                ),
            });
        }
    }
    let any_battery = config.fleet.iter().any(|e| types[e.kind].parts.is_some());
    for (k, &(x, y)) in config.landing_sites.iter().enumerate() {
        let reached = config.fleet.iter().any(|e| {
            let t = &types[e.kind];
            t.parts.is_some() && {
                let site = part_of(t, x, y, landing(t));
                site.is_some() && site == part_of(t, e.x, e.y, start_reach)
            }
        });
        if any_battery && !reached {
            return Err(ConfigError {
                field: format!("landing_sites[{k}]"),
                message: format!(
                    "({x}, {y}) is out of reach of every vehicle on a battery: too near the \
                     area's edge or a hole to land at, or in a part of the area where none starts"
                ),
            });
        }
    }
    Ok(())
}

impl Simulation {
    /// A run of `config` from `seed`, at step 0, sensing from the
    /// simulated truth.
    pub fn new(config: &Config, seed: u64) -> Result<Simulation, ConfigError> {
        let grid = Grid::new(config.width, config.height, config.cell);
        let init = initial_prior(config, &grid);
        let world = drifting::aged_world_from(config, &grid, seed, drawn_from(config, &init.2));
        let mut target_cell = vec![false; grid.len()];
        for t in &world.targets {
            target_cell[t.cell] = true;
        }
        let truth = Truth {
            target_cell,
            found: vec![None; world.targets.len()],
        };
        Simulation::with_source(config, seed, grid, world, Source::Truth(truth), init)
    }

    fn with_source(
        config: &Config,
        seed: u64,
        grid: Grid,
        world: World,
        source: Source,
        (area, segments, mut prior): InitialPrior,
    ) -> Result<Simulation, ConfigError> {
        let s = &config.sensing;
        let model = SensorModel::new(s.p_d, s.p_f, s.delta_p, s.confirm_detections)
            .with_tentative_weight(s.tentative_weight);
        let mut drifting = config.drift.as_ref().map(|d| {
            Box::new(Drifting::new(
                d,
                &grid,
                config.dt,
                config.p_floor,
                area.as_deref(),
            ))
        });
        let pos = match &mut drifting {
            None => Pos::new(&prior, s.p_d),
            Some(d) => {
                // The priors describe the last known time: carried to the
                // start, for the maps and for POS alike.
                let p: Vec<f64> = prior.iter().map(|&l| 1.0 / (1.0 + (-l).exp())).collect();
                let (map, truth) = d.aged(&p, config.dt);
                prior = Arc::new(
                    map.iter()
                        .map(|&v| log_odds(v.clamp(f64::MIN_POSITIVE, P_CEILING)))
                        .collect(),
                );
                Pos::moving(truth, s.p_d)
            }
        };
        let mut types = config
            .vehicle_types
            .iter()
            .map(|t| VehicleRuntime::new(t, grid.cell, config.dt))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(a) = &area {
            outline_clearances(a, &grid, config, &mut types)?;
        }
        let fleet = config.fleet.len();
        // Every map starts from the prior's p, computed once.
        let maps = BeliefTemplate::new(prior, &model);
        let mut uavs: Vec<Uav> = config
            .fleet
            .iter()
            .enumerate()
            .map(|(i, e)| Uav::new(i, e, &types[e.kind], &grid, &maps, fleet, world.areas.len()))
            .collect();
        // Drifting targets are confirmed over a detection's neighbourhood.
        let near = if config.drift.is_some() {
            grid.nx as usize
        } else {
            0
        };
        for u in &mut uavs {
            u.belief.confirm_near(near);
        }
        let mut global = maps.belief();
        global.confirm_near(near);
        let routes = build_routes(config, &types, &uavs, &grid);
        let g = &config.guidance;
        let potential = match config.planner {
            Planner::Hedac => Some(Potential::new(&grid, g.hedac)),
            Planner::GuidedMpc if g.weight > 0.0 => Some(Potential::new(&grid, g.guided)),
            _ => None,
        }
        // On an outlined area, zero flux at its edges and holes.
        .map(|p| match &area {
            Some(a) => p.with_area(|i| a.searched(i)),
            None => p,
        });
        let mut sim = Simulation {
            early: Vec::new(),
            drifting,
            potential,
            fields: vec![None; fleet],
            config: config.clone(),
            seed,
            observer: Observer {
                global,
                pos,
                tally: Tally::default(),
                false_confirmations: 0,
                messages: 0,
                bytes_sent: 0,
                near: Vec::new(),
                changed_mark: vec![false; grid.len()],
                changed: Vec::new(),
                last: empty_record(),
            },
            grid,
            model,
            priors: config.priors.clone(),
            types,
            world,
            uavs,
            step: 0,
            cov: Coverage::default(),
            track: vec![None; fleet],
            routes,
            source,
            area,
            segments,
        };
        sim.perceive();
        let mut early = Vec::new();
        for i in 0..fleet {
            sim.check_return(i, &mut early);
            sim.decide(i);
        }
        sim.early = early;
        sim.observer.last = sim.record();
        sim.observer.tally.curve(0.0, sim.observer.last.uncertainty);
        sim.observer.tally.pos_curve(0.0, sim.observer.last.pos);
        Ok(sim)
    }

    /// A copy that decides as the paper's MPC from this state on: the
    /// decision-time study's paired comparison of planners on the same
    /// maps, plans and positions.
    pub fn as_paper_mpc(&self) -> Simulation {
        let mut sim = self.clone();
        sim.config.planner = Planner::Mpc;
        sim.potential = None;
        sim.fields.iter_mut().for_each(|f| *f = None);
        sim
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
        self.step as f64 * self.config.dt
    }

    /// Steps the run takes in all.
    pub fn steps_total(&self) -> u32 {
        self.config.steps
    }

    /// True once the mission's duration is simulated.
    pub fn is_finished(&self) -> bool {
        self.step >= self.config.steps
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
        &self.observer.global
    }

    /// UAV `i`'s survey route (`None`: it flies none).
    pub fn route(&self, i: usize) -> Option<&crate::engine::baseline::Route> {
        self.routes.get(i)?.as_ref()
    }

    /// Whether cell `index` is part of the search (in the area, not in a
    /// hole).
    pub fn searched(&self, index: usize) -> bool {
        self.area.as_ref().is_none_or(|a| a.searched(index))
    }

    /// Each cell's share of POS ([`Pos::by_cell`]).
    pub fn pos_by_cell(&self) -> Vec<f64> {
        self.observer.pos.by_cell(self.observer.global.looks())
    }

    /// The sensor model.
    pub fn sensor_model(&self) -> &SensorModel {
        &self.model
    }

    /// The latest record (step 0 before any step).
    pub fn last_record(&self) -> &StepRecord {
        &self.observer.last
    }

    /// The summary so far.
    pub fn summary(&self) -> Summary {
        let mut s = self.observer.tally.summary(
            &self.observer.last,
            self.world.targets.len() as u32,
            self.time(),
        );
        s.flights = self.flights();
        s
    }

    /// Each UAV's latest decision wall time, milliseconds, in fleet order.
    pub fn decision_ms(&self) -> Vec<f64> {
        self.uavs.iter().map(|u| u.decision_ms).collect()
    }

    /// The decision wall times so far.
    pub fn decision_times(&self) -> DecisionTimes {
        self.observer.tally.decision_times()
    }

    /// Runs to the end and returns everything recorded.
    pub fn run(self) -> RunOutput {
        self.run_observed(|_| {})
    }

    /// [`Simulation::run`], calling `each` after every step (a progress
    /// bar's hook).
    pub fn run_observed(mut self, mut each: impl FnMut(&Simulation)) -> RunOutput {
        let mut series = vec![self.observer.last.clone()];
        let mut decision_ms = vec![self.decision_ms()];
        let mut events = Vec::new();
        while !self.is_finished() {
            let r = self.step();
            series.push(r.record);
            decision_ms.push(r.decision_ms);
            events.extend(r.events);
            each(&self);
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
        self.observer.tally.event(&kind);
        events.push(Event {
            step: self.step,
            t: self.time(),
            kind,
        });
    }

    /// Advances one decision interval (model spec 1): scheduled losses,
    /// flight and the constraint checks, perception, sensing, the exchange
    /// of message packages, the targets found, the decisions, the record.
    /// In an external-world session this is a step in which no vehicle
    /// reported: each flies its plan and senses nothing.
    pub fn step(&mut self) -> StepReport {
        self.step += 1;
        let t = self.time();
        let mut events = std::mem::take(&mut self.early);
        self.drift_step();
        self.scheduled_losses(t, &mut events);
        self.fly(t, &mut events);
        self.burn(t, &mut events);
        self.near_misses(&mut events);
        self.perceive();
        self.sense_all();
        let links = self.exchange();
        let found = self.found_targets(t, &mut events);
        self.decide_all(&mut events);
        self.finish_step(t, events, links, found)
    }
}
