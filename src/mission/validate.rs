//! Checks of a mission beyond its types: ranges, geometry, limits.

use super::limits::*;
use super::*;
use crate::engine::expert::ExpertTable;
use crate::engine::motion::{MAX_JUMP, usable_jumps};

pub(super) type Check = Result<(), MissionError>;

pub(super) fn finite(field: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(MissionError::new(field, "must be a finite number"))
    }
}

pub(super) fn positive(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(MissionError::new(field, format!("must be > 0, got {v}")))
    }
}

pub(super) fn non_negative(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(MissionError::new(field, format!("must be >= 0, got {v}")))
    }
}

pub(super) fn within(field: &str, v: f64, lo: f64, hi: f64) -> Check {
    finite(field, v)?;
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(MissionError::new(
            field,
            format!("must lie in [{lo}, {hi}], got {v}"),
        ))
    }
}

pub(super) fn at_most(field: &str, n: usize, max: usize) -> Check {
    if n <= max {
        Ok(())
    } else {
        Err(MissionError::new(
            field,
            format!("has {n} entries; the limit is {max}"),
        ))
    }
}

impl Mission {
    /// Validates everything a run relies on; the error names the field.
    pub fn validate(&self) -> Check {
        let a = &self.area;
        within("area.width", a.width, 1.0, 1e6)?;
        within("area.height", a.height, 1.0, 1e6)?;
        within("area.cell", a.cell, 0.1, 1_000.0)?;
        let nx = (a.width / a.cell).ceil();
        let ny = (a.height / a.cell).ceil();
        let cells = nx * ny;
        if cells > MAX_CELLS as f64 {
            return Err(MissionError::new(
                "area",
                format!(
                    "{nx} x {ny} = {cells} cells exceeds the limit of {MAX_CELLS}; use larger cells"
                ),
            ));
        }
        if let Some(o) = a.origin {
            within("area.origin.lat", o.lat, -85.0, 85.0)?;
            within("area.origin.lon", o.lon, -180.0, 180.0)?;
        }
        within("dt", self.dt, MIN_DT, MAX_DT)?;
        within("duration", self.duration, self.dt, MAX_DURATION)?;
        if self.steps() > MAX_STEPS {
            return Err(MissionError::new(
                "duration",
                format!("{} steps exceeds the limit of {MAX_STEPS}", self.steps()),
            ));
        }
        within("p_floor", self.p_floor, 1e-9, 0.5)?;
        self.check_sensing()?;
        at_most("priors", self.priors.len(), MAX_PRIORS)?;
        for (i, p) in self.priors.iter().enumerate() {
            self.check_prior(&format!("priors[{i}]"), p)?;
        }
        self.check_targets()?;
        self.check_denied_areas()?;
        self.check_vehicles(cells as usize)?;
        self.check_landing_sites()?;
        self.check_drift()?;
        let outline = self.check_boundary()?;
        self.check_segments(outline.as_ref())?;
        self.check_raster(outline.as_ref())?;
        self.check_comms_and_solver()?;
        // On an outlined area, the places vehicles on batteries land must
        // be in reach (in the part of the area they fly in, not at its
        // very edge): the engine's own check, on the grid.
        if outline.is_some() && self.vehicle_types.values().any(|t| t.endurance.is_some()) {
            crate::engine::sim::check_places(&self.compile_checked()?)
                .map_err(|e| MissionError::new(e.field, e.message))?;
        }
        at_most("variants", self.variants.len(), MAX_VARIANTS)?;
        for (name, v) in &self.variants {
            if !v.is_object() {
                return Err(MissionError::new(
                    format!("variants.{name}"),
                    "a variant must be a JSON object (a partial mission)",
                ));
            }
        }
        Ok(())
    }

    /// A prior (of the document or an operator's): its peak within one
    /// area size of the area, `c` in [0, 1], `v > 0`.
    pub(super) fn check_prior(&self, f: &str, p: &Prior) -> Check {
        let a = &self.area;
        within(&format!("{f}.x"), p.x, -a.width, 2.0 * a.width)?;
        within(&format!("{f}.y"), p.y, -a.height, 2.0 * a.height)?;
        within(&format!("{f}.c"), p.c, 0.0, 1.0)?;
        positive(&format!("{f}.v"), p.v)
    }

    /// A point of the area (`x`, `y` finite, inside).
    pub(super) fn inside(&self, field: &str, x: f64, y: f64) -> Check {
        finite(&format!("{field}.x"), x)?;
        finite(&format!("{field}.y"), y)?;
        if x < 0.0 || y < 0.0 || x >= self.area.width || y >= self.area.height {
            return Err(MissionError::new(
                field,
                format!(
                    "({x}, {y}) lies outside the {} x {} m area",
                    self.area.width, self.area.height
                ),
            ));
        }
        Ok(())
    }

    fn check_sensing(&self) -> Check {
        let s = &self.sensing;
        within("sensing.p_d", s.p_d, 1e-6, 1.0 - 1e-6)?;
        within("sensing.p_f", s.p_f, 0.0, 0.5)?;
        if s.p_f >= s.p_d {
            return Err(MissionError::new(
                "sensing.p_f",
                "must be below sensing.p_d (a detection must be evidence for a target)",
            ));
        }
        within("sensing.delta_p", s.delta_p, 0.5, 1.0 - 1e-6)?;
        within("sensing.tentative_weight", s.tentative_weight, 0.0, 1e4)?;
        if s.confirm_detections == 0 || s.confirm_detections > 100 {
            return Err(MissionError::new(
                "sensing.confirm_detections",
                "must lie in 1..=100",
            ));
        }
        Ok(())
    }

    fn check_targets(&self) -> Check {
        match &self.targets {
            Targets::Explicit { positions } => {
                at_most("targets.positions", positions.len(), MAX_TARGETS)?;
                for (i, p) in positions.iter().enumerate() {
                    self.inside(&format!("targets.positions[{i}]"), p.x, p.y)?;
                }
            }
            Targets::Drawn { count } => {
                if !(1..=MAX_TARGETS).contains(count) {
                    return Err(MissionError::new(
                        "targets.count",
                        format!("must lie in 1..={MAX_TARGETS}"),
                    ));
                }
            }
            Targets::FromPriors => {
                if self.priors.is_empty() {
                    return Err(MissionError::new(
                        "targets",
                        "from_priors needs at least one prior",
                    ));
                }
            }
        }
        Ok(())
    }

    fn check_denied_areas(&self) -> Check {
        at_most("denied_areas", self.denied_areas.len(), MAX_DENIED_AREAS)?;
        for (i, d) in self.denied_areas.iter().enumerate() {
            self.check_denied_area(&format!("denied_areas[{i}]"), d)?;
        }
        Ok(())
    }

    /// A denied area (of the document or an operator's).
    pub(super) fn check_denied_area(&self, f: &str, d: &DeniedAreaSpec) -> Check {
        let diag = self.area.width.hypot(self.area.height);
        match &d.shape {
            Shape::Circle { x, y, radius } => {
                self.inside(&format!("{f}.shape"), *x, *y)?;
                within(&format!("{f}.shape.radius"), *radius, 0.1, diag)?;
            }
            Shape::Polygon { points } => {
                if points.len() < 3 {
                    return Err(MissionError::new(
                        format!("{f}.shape.points"),
                        "a polygon needs at least 3 points",
                    ));
                }
                at_most(
                    &format!("{f}.shape.points"),
                    points.len(),
                    MAX_POLYGON_POINTS,
                )?;
                for (k, p) in points.iter().enumerate() {
                    self.inside(&format!("{f}.shape.points[{k}]"), p[0], p[1])?;
                }
                if crate::engine::threat::polygon_area(points).abs() < 1e-6 {
                    return Err(MissionError::new(
                        format!("{f}.shape.points"),
                        "the polygon has no area",
                    ));
                }
            }
        }
        if let Some(c) = d.ceiling {
            within(&format!("{f}.ceiling"), c, 0.0, 1e5)?;
        }
        if let Some(m) = &d.motion {
            self.check_motion(&format!("{f}.motion"), m)?;
        }
        Ok(())
    }

    /// A denied area's motion: speed in [0, 100] m/s, a finite heading.
    pub(super) fn check_motion(&self, f: &str, m: &Motion) -> Check {
        within(&format!("{f}.speed"), m.speed, 0.0, 100.0)?;
        if let Some(h) = m.heading {
            finite(&format!("{f}.heading"), h)?;
        }
        Ok(())
    }

    fn check_vehicles(&self, cells: usize) -> Check {
        at_most("vehicle_types", self.vehicle_types.len(), MAX_VEHICLE_TYPES)?;
        if self.fleet.is_empty() {
            return Err(MissionError::new("fleet", "needs at least one UAV"));
        }
        at_most("fleet", self.fleet.len(), MAX_FLEET)?;
        let per_cell = match &self.drift {
            Some(d) if d.believed => PREDICTING_MAP_BYTES_PER_CELL,
            _ => MAP_BYTES_PER_CELL,
        };
        let bytes = cells as f64 * (self.fleet.len() + 1) as f64 * per_cell;
        if bytes > MAX_MAP_BYTES {
            return Err(MissionError::new(
                "fleet",
                format!(
                    "{} UAVs on {cells} cells need {:.2} GB of maps ({per_cell} bytes a cell each); the limit is {:.2} GB: use larger cells or fewer UAVs",
                    self.fleet.len(),
                    bytes / 1e9,
                    MAX_MAP_BYTES / 1e9
                ),
            ));
        }
        let mut largest_m = 1usize;
        for (name, t) in &self.vehicle_types {
            largest_m = largest_m.max(self.check_vehicle_type(name, t)?);
        }
        for (i, e) in self.fleet.iter().enumerate() {
            self.check_fleet_entry(i, e)?;
        }
        let nodes =
            self.steps() as f64 * self.fleet.len() as f64 * 1.5 * 3f64.powi(largest_m as i32);
        if nodes > MAX_SEARCH_NODES {
            return Err(MissionError::new(
                "duration",
                format!(
                    "{} steps x {} UAVs at horizon {largest_m} would search about {nodes:.1e} nodes; the limit is {MAX_SEARCH_NODES:.0e}: shorten the mission or the horizon",
                    self.steps(),
                    self.fleet.len()
                ),
            ));
        }
        Ok(())
    }

    /// One vehicle type; returns the largest horizon it can ask for.
    fn check_vehicle_type(&self, name: &str, t: &VehicleType) -> Result<usize, MissionError> {
        let f = format!("vehicle_types.{name}");
        within(&format!("{f}.altitude"), t.altitude, 0.0, 20_000.0)?;
        within(&format!("{f}.speed_min"), t.speed_min, 0.0, 1_000.0)?;
        within(&format!("{f}.speed_max"), t.speed_max, 0.0, 1_000.0)?;
        positive(&format!("{f}.accel_max"), t.accel_max)?;
        non_negative(&format!("{f}.comm_range"), t.comm_range)?;
        non_negative(&format!("{f}.perception_range"), t.perception_range)?;
        if t.speed_max < t.speed_min {
            return Err(MissionError::new(
                format!("{f}.speed_max"),
                "must be >= speed_min",
            ));
        }
        match (t.endurance, t.reserve) {
            (None, Some(_)) => {
                return Err(MissionError::new(
                    format!("{f}.reserve"),
                    "a reserve needs an endurance",
                ));
            }
            (Some(e), reserve) => {
                within(&format!("{f}.endurance"), e, self.dt, MAX_DURATION * 10.0)?;
                if let Some(r) = reserve {
                    within(&format!("{f}.reserve"), r, 0.0, e)?;
                    if r >= e {
                        return Err(MissionError::new(
                            format!("{f}.reserve"),
                            format!("must be below the endurance ({e} s)"),
                        ));
                    }
                }
            }
            (None, None) => {}
        }
        let (lo, hi) = usable_jumps(
            t.speed_min,
            t.speed_max,
            t.accel_max,
            self.area.cell,
            self.dt,
        )
        .map_err(|e| MissionError::new(f.clone(), format!("vehicle type {name:?}: {e}")))?;
        for (label, fp) in [
            ("sensor", t.sensor),
            ("planning_footprint", t.planning_footprint),
        ] {
            if let Some(fp) = fp {
                self.check_footprint(&format!("{f}.{label}"), &fp)?;
            }
        }
        match t.expert_spec() {
            ExpertSpec::Fixed { j, m } => {
                if !(1..=MAX_HORIZON).contains(&m) {
                    return Err(MissionError::new(
                        format!("{f}.expert.m"),
                        format!("horizon must lie in 1..={MAX_HORIZON}"),
                    ));
                }
                if j < lo || j > hi {
                    return Err(MissionError::new(
                        format!("{f}.expert.j"),
                        format!("vehicle type {name:?} can use j in {lo}..={hi} (eqs. 17, 20)"),
                    ));
                }
                Ok(m)
            }
            ExpertSpec::Table(table) => {
                check_expert_table(&table).map_err(|(field, msg)| {
                    MissionError::new(format!("{f}.expert.{field}"), msg)
                })?;
                Ok(table.largest_horizon())
            }
            other => Ok(other
                .table()
                .expect("every non-fixed, non-table spec is a preset")
                .largest_horizon()),
        }
    }

    fn check_footprint(&self, ff: &str, fp: &Footprint) -> Check {
        within(&format!("{ff}.width"), fp.width, 0.0, 1e5)?;
        within(&format!("{ff}.length"), fp.length, 0.0, 1e5)?;
        within(&format!("{ff}.forward"), fp.forward, -1e5, 1e5)?;
        let n = (fp.width / self.area.cell + 1.0) * (fp.length / self.area.cell + 1.0);
        if n > MAX_FOOTPRINT_CELLS as f64 {
            return Err(MissionError::new(
                ff,
                format!("covers about {n:.0} cells; the limit is {MAX_FOOTPRINT_CELLS}"),
            ));
        }
        let reach = fp.forward.abs() + 0.5 * fp.width.hypot(fp.length);
        if reach > 4.0 * self.area.width.max(self.area.height) {
            return Err(MissionError::new(ff, "reaches far beyond the area"));
        }
        Ok(())
    }

    fn check_fleet_entry(&self, i: usize, e: &FleetEntry) -> Check {
        let f = format!("fleet[{i}]");
        if !self.vehicle_types.contains_key(&e.vehicle_type) {
            return Err(MissionError::new(
                format!("{f}.type"),
                format!(
                    "unknown vehicle type {:?}; known: {:?}",
                    e.vehicle_type,
                    self.vehicle_types.keys().collect::<Vec<_>>()
                ),
            ));
        }
        self.inside(&f, e.x, e.y)?;
        finite(&format!("{f}.heading"), e.heading)?;
        if let Some(t) = e.lost_at {
            non_negative(&format!("{f}.lost_at"), t)?;
        }
        self.check_battery(&f, e)
    }

    /// The landing sites: in the area, at most [`MAX_LANDING_SITES`], and
    /// only when a vehicle type has an endurance (nothing else lands).
    fn check_landing_sites(&self) -> Check {
        if self.landing_sites.is_empty() {
            return Ok(());
        }
        at_most("landing_sites", self.landing_sites.len(), MAX_LANDING_SITES)?;
        if !self.vehicle_types.values().any(|t| t.endurance.is_some()) {
            return Err(MissionError::new(
                "landing_sites",
                "no vehicle type has an endurance: nothing lands",
            ));
        }
        for (k, p) in self.landing_sites.iter().enumerate() {
            self.inside(&format!("landing_sites[{k}]"), p.x, p.y)?;
        }
        Ok(())
    }

    /// A fleet entry's landing, relaunch and turnaround: only for a type
    /// with an endurance, a launch point in the area that the vehicle can
    /// reach from its start on one battery.
    fn check_battery(&self, f: &str, e: &FleetEntry) -> Check {
        let t = &self.vehicle_types[&e.vehicle_type];
        let Some(endurance) = t.endurance else {
            for (name, given) in [
                ("launch", e.launch.is_some()),
                ("relaunch", e.relaunch.is_some()),
                ("turnaround", e.turnaround.is_some()),
            ] {
                if given {
                    return Err(MissionError::new(
                        format!("{f}.{name}"),
                        format!(
                            "vehicle type {:?} has no endurance: it never lands",
                            e.vehicle_type
                        ),
                    ));
                }
            }
            return Ok(());
        };
        if let Some(s) = e.turnaround {
            within(&format!("{f}.turnaround"), s, 0.0, MAX_DURATION)?;
        }
        let Some(p) = e.launch else { return Ok(()) };
        self.inside(&format!("{f}.launch"), p.x, p.y)?;
        let d = (p.x - e.x).hypot(p.y - e.y);
        let usable = endurance - t.reserve().unwrap_or(0.0);
        if t.speed_max <= 0.0 || d / t.speed_max > usable {
            return Err(MissionError::new(
                format!("{f}.launch"),
                format!(
                    "{d:.0} m from its start: at speed_max that takes {:.0} s, more than the {usable:.0} s its endurance leaves above the reserve",
                    d / t.speed_max.max(1e-9)
                ),
            ));
        }
        Ok(())
    }

    /// A potential's parameters, and its block grid small enough to solve
    /// every few seconds per searcher (`engine::potential`).
    fn check_potential(&self, name: &str, p: PotentialParams) -> Check {
        within(&format!("{name}.alpha"), p.alpha, 1e-3, 1e10)?;
        within(&format!("{name}.beta"), p.beta, 1e-6, 1e6)?;
        within(&format!("{name}.cell"), p.cell, self.area.cell, 1e4)?;
        within(&format!("{name}.every"), p.every, self.dt, MAX_DURATION)?;
        let cell = p.cell;
        let blocks =
            |len: f64| (len / self.area.cell).ceil() / (cell / self.area.cell).round().max(1.0);
        let (bx, by) = (
            blocks(self.area.width).ceil(),
            blocks(self.area.height).ceil(),
        );
        if bx.max(by) > MAX_POTENTIAL_BLOCKS as f64 {
            return Err(MissionError::new(
                format!("{name}.cell"),
                format!(
                    "{bx} x {by} blocks: at most {MAX_POTENTIAL_BLOCKS} a side; use larger blocks"
                ),
            ));
        }
        Ok(())
    }

    fn check_comms_and_solver(&self) -> Check {
        if let Some(a) = self.survey_angle {
            within("survey_angle", a, -360.0, 360.0)?;
        }
        let c = &self.comms;
        if c.history == 0 || c.history > MAX_HISTORY {
            return Err(MissionError::new(
                "comms.history",
                format!("must lie in 1..={MAX_HISTORY}"),
            ));
        }
        within("comms.packet_loss", c.packet_loss, 0.0, 1.0)?;
        let w = &self.weights;
        within("weights.w1", w.w1, 0.0, 1e6)?;
        within("weights.w2", w.w2, 0.0, 1e6)?;
        within("weights.w3", w.w3, 0.0, 1e6)?;
        // A potential's blocks and interval are checked against the grid
        // only where a planner reads it: the defaults (16 m blocks, every
        // 5 s) need not fit a mission of 20 m cells that never uses them.
        if self.planner == Planner::Hedac || self.hedac != Hedac::default() {
            self.check_potential("hedac", self.hedac.params())?;
        }
        if self.planner == Planner::GuidedMpc || self.guided != Guided::default() {
            self.check_potential("guided", self.guided.params())?;
        }
        within("guided.weight", self.guided.weight, 0.0, 1e3)?;
        within("guided.environment", self.guided.environment, 0.0, 1.0)?;
        let k = &self.collision;
        within("collision.k", k.k, 0.0, 1e6)?;
        within("collision.mu", k.mu, 0.0, 10.0)?;
        within("collision.d_max", k.d_max, 0.0, 1e5)?;
        within("collision.altitude_band", k.altitude_band, 0.0, 1e5)?;
        let s = &self.safety;
        if !(0..=1_000).contains(&s.border_cells) {
            return Err(MissionError::new(
                "safety.border_cells",
                "must lie in 0..=1000",
            ));
        }
        within("safety.denied_margin", s.denied_margin, 0.0, 1e4)?;
        within("safety.near_miss", s.near_miss, 0.0, 1e4)?;
        if let Solver::Ga(g) = &self.solver {
            if g.population < 2 || g.population > MAX_POPULATION {
                return Err(MissionError::new(
                    "solver.population",
                    format!("must lie in 2..={MAX_POPULATION}"),
                ));
            }
            if g.generations == 0 || g.generations > MAX_GENERATIONS {
                return Err(MissionError::new(
                    "solver.generations",
                    format!("must lie in 1..={MAX_GENERATIONS}"),
                ));
            }
            within("solver.crossover", g.crossover, 0.0, 1.0)?;
            within("solver.mutation", g.mutation, 0.0, 1.0)?;
            within("solver.eps", g.eps, 0.0, 1e9)?;
            if g.elite > g.population {
                return Err(MissionError::new(
                    "solver.elite",
                    "must not exceed the population",
                ));
            }
        }
        Ok(())
    }
}

/// An expert table's structure: `(field, message)` on failure.
fn check_expert_table(table: &ExpertTable) -> Result<(), (String, String)> {
    let bad = |f: String, m: &str| Err((f, m.to_string()));
    if !(table.b_star.is_finite() && table.b_star > 0.0) {
        return bad("b_star".into(), "must be > 0");
    }
    if table.e1.is_empty() || table.e2.is_empty() || table.e1.len() > 32 || table.e2.len() > 32 {
        return bad("e1".into(), "e1 and e2 need 1 to 32 rows each");
    }
    for (i, r) in table.e1.iter().enumerate() {
        if !(1..=MAX_JUMP).contains(&r.j) {
            return bad(format!("e1[{i}].j"), "must lie in 1..=32");
        }
        if !(r.kw3.is_finite() && r.kw3 >= 0.0 && r.from.is_finite()) {
            return bad(format!("e1[{i}]"), "kw3 must be >= 0 and from finite");
        }
        if i > 0 && r.from <= table.e1[i - 1].from {
            return bad(format!("e1[{i}].from"), "rows must be in increasing order");
        }
    }
    for (i, r) in table.e2.iter().enumerate() {
        if !(1..=MAX_HORIZON).contains(&r.m) {
            return bad(format!("e2[{i}].m"), "must lie in 1..=12");
        }
        if !(r.kw1.is_finite() && r.kw1 >= 0.0 && r.kw2.is_finite() && r.kw2 >= 0.0) {
            return bad(format!("e2[{i}]"), "kw1 and kw2 must be >= 0");
        }
        if r.j.is_some_and(|j| !(1..=MAX_JUMP).contains(&j)) {
            return bad(format!("e2[{i}].j"), "must lie in 1..=32");
        }
        if !r.from.is_finite() || (i > 0 && r.from <= table.e2[i - 1].from) {
            return bad(format!("e2[{i}].from"), "rows must be in increasing order");
        }
    }
    if let Some(b) = table.border
        && !(1..=MAX_HORIZON).contains(&b.m)
    {
        return bad("border.m".into(), "must lie in 1..=12");
    }
    Ok(())
}
