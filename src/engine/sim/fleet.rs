//! The fleet as the engine runs it: vehicle types with their jump range,
//! expert table and lazily built span tables, the UAVs' own state, and
//! the baseline planners' routes.

use std::sync::OnceLock;

use super::*;
use crate::engine::area::Clearance;
use crate::engine::config::{Expert, FleetEntry, VehicleType};
use crate::engine::geodesic::Fields;

/// A vehicle type as the engine runs it.
#[derive(Clone)]
pub(super) struct VehicleRuntime {
    pub(super) name: String,
    pub(super) spec: VehicleType,
    pub(super) jumps: (i32, i32),
    pub(super) expert: Option<ExpertTable>,
    pub(super) fixed: Option<(i32, usize)>,
    pub(super) objective: Objective,
    pub(super) sensor: Option<Footprint>,
    pub(super) scored: Option<Footprint>,
    pub(super) sensor_tables: Vec<OnceLock<JumpTable>>,
    pub(super) scored_tables: Vec<OnceLock<JumpTable>>,
    /// Full circles by `j` (the terminal constraint), built on first use.
    pub(super) orbits: Vec<OnceLock<Vec<[OrbitPath; 2]>>>,
    /// Where it may fly on an outlined area, at its altitude.
    pub(super) clearance: Option<Arc<Clearance>>,
    /// For a type with an endurance on an outlined area, the parts of
    /// that clearance ([`Clearance::parts`] at the border margin): a place
    /// to land in another part than the vehicle's is out of its reach.
    pub(super) parts: Option<Arc<Vec<u32>>>,
    /// For the same types, the distances to every place to land around
    /// the outline ([`Fields`]), shared by the types of one altitude.
    pub(super) fields: Option<Arc<Fields>>,
}

impl VehicleRuntime {
    pub(super) fn new(spec: &VehicleType, cell: f64, dt: f64) -> Result<Self, ConfigError> {
        let jumps = crate::engine::motion::usable_jumps(
            spec.speed_min,
            spec.speed_max,
            spec.accel_max,
            cell,
            dt,
        )
        .map_err(|e| ConfigError {
            field: format!("vehicle_types.{}", spec.name),
            message: e.to_string(),
        })?;
        let (expert, fixed) = match &spec.expert {
            Expert::Fixed { j, m } => (None, Some((*j, *m))),
            Expert::Table(t) => (Some(t.clone()), None),
        };
        let tables = || (0..=MAX_JUMP).map(|_| OnceLock::new()).collect();
        Ok(VehicleRuntime {
            name: spec.name.clone(),
            spec: spec.clone(),
            jumps,
            expert,
            fixed,
            objective: spec.objective,
            sensor: spec.sensor,
            scored: spec.scored,
            sensor_tables: tables(),
            scored_tables: tables(),
            orbits: (0..=MAX_JUMP).map(|_| OnceLock::new()).collect(),
            clearance: None,
            parts: None,
            fields: None,
        })
    }

    /// Its limits on the jump grid, for the time home.
    pub(super) fn cruise(&self, cell: f64, dt: f64) -> crate::engine::homing::Cruise {
        let (lo, hi) = self.jumps;
        crate::engine::homing::Cruise { lo, hi, cell, dt }
    }

    pub(super) fn sensor_table(&self, j: i32, cell: f64) -> &JumpTable {
        self.sensor_tables[j as usize]
            .get_or_init(|| JumpTable::build(&self.sensor.unwrap_or(NO_FOOTPRINT), cell, j))
    }

    /// The `j` of the terminal circle for plans at `j`: a vehicle that can
    /// hover (`speed_min = 0`) can always slow to its smallest `j`, so its
    /// circle is the smallest; one that cannot (the fixed-wing) must keep
    /// room for a circle at the plan's own `j`, which makes every plan
    /// recursively feasible (the shifted plan plus one more step of the
    /// circle is again a plan).
    pub(super) fn orbit_jump(&self, j: i32) -> i32 {
        if self.spec.speed_min > 0.0 {
            j
        } else {
            self.jumps.0
        }
    }

    pub(super) fn orbit(&self, j: i32, cell: f64) -> &[[OrbitPath; 2]] {
        self.orbits[j as usize].get_or_init(|| crate::engine::objective::orbits(j, cell))
    }

    pub(super) fn scored_table(&self, j: i32, cell: f64) -> &JumpTable {
        if self.scored == self.sensor {
            return self.sensor_table(j, cell);
        }
        self.scored_tables[j as usize]
            .get_or_init(|| JumpTable::build(&self.scored.unwrap_or(NO_FOOTPRINT), cell, j))
    }
}

/// What a route follower flies to at one decision: waypoint, start of the
/// leg (none for a contact), `j`, horizon.
pub(super) type Track = ((f64, f64), Option<(f64, f64)>, i32, usize);

/// One UAV of a run.
#[derive(Clone, Debug)]
pub struct Uav {
    /// 1-based, in fleet order.
    pub id: u32,
    pub(super) kind: usize,
    pub pose: Pose,
    /// Where its plan takes it next step.
    pub(super) next: Pose,
    pub active: bool,
    pub(super) lost_at: Option<f64>,
    pub belief: Belief,
    pub know: Knowledge,
    pub plan: Vec<i8>,
    pub plan_value: f64,
    pub expert: ExpertOutput,
    /// Step at which its package last reached each UAV.
    pub(super) last_contact: Vec<u32>,
    pub messages_sent: u64,
    pub messages_received: u64,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    pub decision_ms: f64,
    /// The `j` it flew this step: decisions repeated between steps (after
    /// an operator's command) rise from it by at most one.
    pub(super) j_flown: i32,
    /// Its battery, for a vehicle type with an endurance.
    pub(super) battery: Option<super::endurance::Battery>,
}

impl Uav {
    /// UAV `i` (0-based) of the fleet at its start, before its first
    /// decision.
    pub(super) fn new(
        i: usize,
        e: &FleetEntry,
        t: &VehicleRuntime,
        grid: &Grid,
        maps: &BeliefTemplate,
        fleet: usize,
        areas: usize,
    ) -> Uav {
        let (cx, cy) = grid.cell_of(e.x, e.y);
        let expert = initial_output(t);
        let pose = Pose::new(cx, cy, e.heading, expert.j.clamp(t.jumps.0, t.jumps.1));
        Uav {
            id: i as u32 + 1,
            kind: e.kind,
            pose,
            next: pose,
            active: true,
            lost_at: e.lost_at,
            belief: maps.belief(),
            know: Knowledge::new(fleet, areas),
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
            battery: t
                .spec
                .endurance
                .map(|spec| super::endurance::Battery::new(spec, e, i as u32 + 1)),
        }
    }
}

/// The baseline planner's routes (`engine::baseline`): one per searching
/// rotor, ranked by start position along the lawnmower's split axis, or
/// by fleet order for the expanding square's arms.
pub(super) fn build_routes(
    config: &Config,
    types: &[VehicleRuntime],
    uavs: &[Uav],
    grid: &Grid,
) -> Vec<Option<Route>> {
    let mut routes = vec![None; uavs.len()];
    // HEDAC's searchers fly no pattern, but look again at tentative
    // detections first as the surveys do: an empty route holds the
    // contacts.
    if !config.planner.is_survey() && config.planner != Planner::Hedac {
        return routes;
    }
    let searchers: Vec<usize> = (0..uavs.len())
        .filter(|&i| {
            let t = &types[uavs[i].kind];
            t.objective == Objective::Search && t.sensor.is_some()
        })
        .collect();
    let (w, h) = (config.width, config.height);
    let n = searchers.len();
    let start = |i: usize| grid.centre(uavs[i].pose.cx, uavs[i].pose.cy);
    let mut order = searchers.clone();
    if config.planner == Planner::Lawnmower {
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
    let centre = config
        .priors
        .iter()
        .fold(None::<&Prior>, |best, p| match best {
            Some(b) if b.c >= p.c => Some(b),
            _ => Some(p),
        })
        .map_or((w / 2.0, h / 2.0), |p| (p.x, p.y));
    // On an area of any shape (or with a given track angle) the survey
    // is laid out on the area: tracks and spiral cut where the searchers
    // may fly, one cell inside their border margin.
    let shaped = config.outline.is_some() || config.survey_angle.is_some();
    let border = config.safety.border_cells;
    let allowed = |x: f64, y: f64| -> bool {
        let (cx, cy) = grid.cell_of(x, y);
        grid.contains(cx, cy)
            && searchers
                .iter()
                .all(|&i| match &types[uavs[i].kind].clearance {
                    Some(c) => c.allows(grid, cx, cy, border + 1),
                    None => {
                        let b = border + 1;
                        cx >= b && cx < grid.nx - b && cy >= b && cy < grid.ny - b
                    }
                })
    };
    let step = grid.cell / 2.0;
    let spacing_of = |i: usize| {
        let sensor = types[uavs[i].kind].sensor.expect("searchers have sensors");
        baseline::track_spacing(sensor.width, grid.cell)
    };
    if shaped && config.planner == Planner::Lawnmower {
        let corners: Vec<baseline::Point> = match &config.outline {
            Some(o) => o
                .parts
                .iter()
                .flat_map(|p| p.shell.iter().map(|v| (v[0], v[1])))
                .collect(),
            None => vec![(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)],
        };
        let angle = config
            .survey_angle
            .map_or_else(|| baseline::min_width_angle(&corners), f64::to_radians);
        let spacing = searchers
            .iter()
            .map(|&i| spacing_of(i))
            .fold(f64::INFINITY, f64::min);
        let (pieces, frame) = baseline::sweep(&corners, angle, spacing, step, &allowed);
        let runs = baseline::share(&pieces, n);
        let mut order = searchers.clone();
        order.sort_by(|&a, &b| {
            frame
                .across(start(a))
                .total_cmp(&frame.across(start(b)))
                .then(a.cmp(&b))
        });
        for (rank, &i) in order.iter().enumerate() {
            let own = baseline::run_route(&runs[rank], &frame, start(i));
            routes[i] = Some(Route::new(rank, own));
        }
        return routes;
    }
    for (rank, &i) in order.iter().enumerate() {
        let spacing = spacing_of(i);
        // Tracks end as near the edge as the border margin lets a rotor
        // fly, so that the footprint reaches over it.
        let inset = (config.safety.border_cells as f64 + 1.5) * grid.cell;
        let own = match config.planner {
            Planner::Lawnmower => baseline::oriented(
                &baseline::lawnmower(w, h, n, rank, spacing, inset),
                w,
                h,
                start(i),
            ),
            Planner::ExpandingSquare => {
                let spiral = baseline::expanding_square(w, h, centre, n, rank, spacing, inset);
                if shaped {
                    baseline::clip(&spiral, step, &allowed)
                } else {
                    spiral
                }
            }
            Planner::Hedac => Vec::new(),
            Planner::Mpc | Planner::GuidedMpc => unreachable!("returned above"),
        };
        routes[i] = Some(Route::new(rank, own));
    }
    routes
}

pub(super) fn initial_output(t: &VehicleRuntime) -> ExpertOutput {
    match (t.fixed, &t.expert) {
        (Some((j, m)), _) => ExpertOutput { j, m, kw: [1.0; 3] },
        (None, Some(table)) => table.evaluate(f64::INFINITY, 0.0, false),
        (None, None) => unreachable!("a type has a table or fixed values"),
    }
}
