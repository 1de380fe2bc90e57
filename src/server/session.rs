//! External-world sessions: live planning for vehicles that really fly.
//!
//! A run with `"world": "external"` has no simulated truth. Its vehicles
//! (or the ground station that talks to them) report telemetry, over REST
//! (`POST /api/runs/{id}/telemetry`) or as `telemetry` frames on the run's
//! WebSocket; [`Session::submit`] checks each report against the session's
//! state and keeps at most one per vehicle and step. The run's thread
//! (see [`runner`](super::runner)) takes a step when every active vehicle
//! has reported or when the decision interval has passed, whichever comes
//! first: [`Session::take_input`] turns the reports (and the vehicles
//! silent for longer than the heartbeat timeout) into the engine's
//! [`StepInput`], which is stored as the run's input, so that the session
//! replays offline to the same steps and plans. After each step the plans
//! go out as a `plan` frame ([`plan_frame`]) and from
//! `GET /api/runs/{id}/next` and `GET /api/runs/{id}/uavs/{uav}/next`.
//!
//! Nothing here touches the engine's state: the run's thread owns the
//! [`Simulation`] and tells the session what it needs ([`Session::sync`]).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::engine::grid::Grid;
use crate::engine::sim::{Observation, Simulation, StepInput};
use crate::mission::{EARTH_RADIUS, GeoOrigin, Mission};

/// Shortest and longest heartbeat timeout a session may ask for, s.
pub const MIN_HEARTBEAT: f64 = 0.05;
pub const MAX_HEARTBEAT: f64 = 3600.0;
/// Heartbeat timeout when the request gives none: three decision
/// intervals.
pub const DEFAULT_HEARTBEAT_INTERVALS: f64 = 3.0;

/// What an external-world run needs beyond a live run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalSpec {
    /// Seconds of silence after which a vehicle is marked lost.
    pub heartbeat_timeout: f64,
}

/// A position on the wire: local metres, or WGS84 degrees.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum Position {
    /// A grid cell, row-major (`cy * nx + cx`).
    Cell {
        cell: u32,
    },
    Local {
        x: f64,
        y: f64,
    },
    Geo {
        lat: f64,
        lon: f64,
    },
}

/// One telemetry report, as a vehicle sends it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Telemetry {
    /// 1-based UAV id (fleet order).
    pub uav: u32,
    /// The step this report is for: the `step` of the next search point it
    /// flew to.
    pub step: u32,
    /// The vehicle's time of the report, seconds; strictly increasing per
    /// vehicle.
    pub t: f64,
    #[serde(default)]
    pub x: Option<f64>,
    #[serde(default)]
    pub y: Option<f64>,
    #[serde(default)]
    pub lat: Option<f64>,
    #[serde(default)]
    pub lon: Option<f64>,
    /// Degrees counterclockwise from east (the mission's convention).
    pub heading: f64,
    /// Metres; recorded, not used (the vehicle type's altitude is).
    #[serde(default)]
    pub altitude: Option<f64>,
    /// Where the sensor detected something this step: cells, local
    /// positions or lat/lon. The rest of the footprint saw nothing.
    #[serde(default)]
    pub detections: Vec<Position>,
}

/// Why a report was not taken.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    pub status: StatusCode,
    /// Machine-readable: `late`, `ahead`, `duplicate`, `out_of_order`,
    /// `outside_area`, `unknown_uav`, `lost_uav`, `invalid`, `not_running`.
    pub reason: &'static str,
    pub message: String,
    pub field: Option<String>,
}

fn refused(status: StatusCode, reason: &'static str, message: String) -> Refused {
    Refused {
        status,
        reason,
        message,
        field: None,
    }
}

impl Refused {
    fn field(mut self, f: impl Into<String>) -> Self {
        self.field = Some(f.into());
        self
    }

    /// The `telemetry_error` frame of the WebSocket.
    pub fn frame(&self) -> String {
        json!({"type": "telemetry_error", "status": self.status.as_u16(), "reason": self.reason,
               "error": self.message, "field": self.field})
        .to_string()
    }
}

/// A report that was taken.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Accepted {
    pub uav: u32,
    pub step: u32,
    /// True when the vehicle was lost for silence: it rejoins at this step.
    pub rejoins: bool,
}

/// Reports received, by what became of them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Counts {
    pub accepted: u64,
    pub late: u64,
    pub ahead: u64,
    pub duplicate: u64,
    pub out_of_order: u64,
    pub outside_area: u64,
    pub unknown_uav: u64,
    pub lost_uav: u64,
    pub invalid: u64,
    /// Detections outside the vehicle's footprint (ignored; the report
    /// itself is taken). Counted when the step is taken.
    pub outside_footprint: u64,
}

/// A vehicle as the session sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Active,
    /// Lost for silence; a report brings it back.
    Silent,
    /// Lost by an operator's command or the mission's schedule.
    Lost,
}

#[derive(Clone, Debug)]
struct Vehicle {
    status: Status,
    last_heard: Instant,
    last_t: Option<f64>,
    report: Option<Observation>,
}

#[derive(Debug)]
struct State {
    /// The run's thread is stepping.
    open: bool,
    /// The step reports are for now.
    pending: u32,
    vehicles: Vec<Vehicle>,
    counts: Counts,
}

/// One external-world session, shared by the run's thread, the REST
/// handlers and the WebSocket sessions.
#[derive(Debug)]
pub struct Session {
    grid: Grid,
    origin: Option<GeoOrigin>,
    timeout: Duration,
    state: Mutex<State>,
    plan: tokio::sync::watch::Sender<Option<Arc<Value>>>,
    /// The run ended: no plan will follow.
    ended: std::sync::atomic::AtomicBool,
}

/// Local metres of a WGS84 position: the inverse of
/// [`GeoOrigin::lon_lat`].
pub fn local_of(o: &GeoOrigin, lat: f64, lon: f64) -> (f64, f64) {
    let y = (lat - o.lat).to_radians() * EARTH_RADIUS;
    let x = (lon - o.lon).to_radians() * EARTH_RADIUS * o.lat.to_radians().cos();
    (x, y)
}

impl Session {
    pub fn new(mission: &Mission, spec: ExternalSpec) -> Session {
        let grid = Grid::new(mission.area.width, mission.area.height, mission.area.cell);
        let now = Instant::now();
        Session {
            grid,
            origin: mission.area.origin,
            timeout: Duration::from_secs_f64(spec.heartbeat_timeout),
            state: Mutex::new(State {
                open: false,
                pending: 1,
                vehicles: vec![
                    Vehicle {
                        status: Status::Active,
                        last_heard: now,
                        last_t: None,
                        report: None,
                    };
                    mission.fleet.len()
                ],
                counts: Counts::default(),
            }),
            plan: tokio::sync::watch::channel(None).0,
            ended: std::sync::atomic::AtomicBool::new(false),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state
            .lock()
            .expect("no thread panics holding the session")
    }

    /// A local position inside the area from a report's fields.
    fn position(
        &self,
        x: Option<f64>,
        y: Option<f64>,
        lat: Option<f64>,
        lon: Option<f64>,
        field: &str,
    ) -> Result<(f64, f64), Refused> {
        let invalid = |m: &str, f: String| {
            refused(StatusCode::UNPROCESSABLE_ENTITY, "invalid", m.to_string()).field(f)
        };
        let prefix = |f: &str| {
            if field.is_empty() {
                f.to_string()
            } else {
                format!("{field}.{f}")
            }
        };
        let (p, name) = match (x, y, lat, lon) {
            (Some(x), Some(y), None, None) => ((x, y), "x"),
            (None, None, Some(lat), Some(lon)) => {
                let Some(o) = &self.origin else {
                    return Err(invalid(
                        "lat/lon need a mission with a geographic origin (area.origin); give x and y",
                        prefix("lat"),
                    ));
                };
                if !(lat.is_finite() && lon.is_finite()) {
                    return Err(invalid("lat and lon must be finite", prefix("lat")));
                }
                (local_of(o, lat, lon), "lat")
            }
            _ => {
                return Err(invalid(
                    "give the position as x and y (metres) or as lat and lon, not both",
                    prefix("x"),
                ));
            }
        };
        if !(p.0.is_finite() && p.1.is_finite()) {
            return Err(invalid("the position must be finite", prefix(name)));
        }
        if !self.grid.inside(p.0, p.1) {
            return Err(refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "outside_area",
                format!(
                    "({:.1}, {:.1}) m lies outside the area (0..{} x 0..{} m)",
                    p.0, p.1, self.grid.width, self.grid.height
                ),
            )
            .field(prefix(name)));
        }
        // The area's far edges belong to its last cells.
        let edge = 1e-6 * self.grid.cell;
        Ok((
            p.0.min(self.grid.width - edge),
            p.1.min(self.grid.height - edge),
        ))
    }

    fn cell_of(&self, d: &Position, k: usize) -> Result<u32, Refused> {
        let field = format!("detections[{k}]");
        match *d {
            Position::Cell { cell } => {
                if (cell as usize) < self.grid.len() {
                    Ok(cell)
                } else {
                    Err(refused(
                        StatusCode::UNPROCESSABLE_ENTITY,
                        "outside_area",
                        format!(
                            "cell {cell} is outside the grid's {} cells",
                            self.grid.len()
                        ),
                    )
                    .field(format!("{field}.cell")))
                }
            }
            Position::Local { x, y } => {
                let (x, y) = self.position(Some(x), Some(y), None, None, &field)?;
                let (cx, cy) = self.grid.cell_of(x, y);
                Ok(self.grid.index(cx, cy) as u32)
            }
            Position::Geo { lat, lon } => {
                let (x, y) = self.position(None, None, Some(lat), Some(lon), &field)?;
                let (cx, cy) = self.grid.cell_of(x, y);
                Ok(self.grid.index(cx, cy) as u32)
            }
        }
    }

    /// Checks `t` and keeps it for its step, or says why not (and counts
    /// it). Never applies a report twice: one per vehicle and step.
    pub fn submit(&self, t: &Telemetry) -> Result<Accepted, Refused> {
        let checked = self.check(t);
        let mut st = self.lock();
        let outcome = checked.and_then(|obs| {
            if !st.open {
                return Err(refused(
                    StatusCode::CONFLICT,
                    "not_running",
                    "the session is not stepping (queued or ended)".into(),
                ));
            }
            let pending = st.pending;
            let v = &st.vehicles[(t.uav - 1) as usize];
            if v.status == Status::Lost {
                return Err(refused(
                    StatusCode::CONFLICT,
                    "lost_uav",
                    format!(
                        "UAV {} was lost by a command or the mission's schedule; its reports are not used",
                        t.uav
                    ),
                )
                .field("uav"));
            }
            if t.step < pending {
                return Err(refused(
                    StatusCode::CONFLICT,
                    "late",
                    format!(
                        "the report is for step {} but the session is at step {pending}: too late to apply",
                        t.step
                    ),
                )
                .field("step"));
            }
            if t.step > pending {
                return Err(refused(
                    StatusCode::CONFLICT,
                    "ahead",
                    format!(
                        "the report is for step {} but the session takes reports for step {pending}",
                        t.step
                    ),
                )
                .field("step"));
            }
            if v.report.is_some() {
                return Err(refused(
                    StatusCode::CONFLICT,
                    "duplicate",
                    format!("UAV {} already reported for step {pending}", t.uav),
                ));
            }
            if v.last_t.is_some_and(|l| t.t <= l) {
                return Err(refused(
                    StatusCode::CONFLICT,
                    "out_of_order",
                    format!(
                        "t = {} is not after UAV {}'s previous report (t = {})",
                        t.t,
                        t.uav,
                        v.last_t.unwrap_or_default()
                    ),
                )
                .field("t"));
            }
            let rejoins = v.status == Status::Silent;
            let v = &mut st.vehicles[(t.uav - 1) as usize];
            v.report = Some(obs);
            v.last_t = Some(t.t);
            v.last_heard = Instant::now();
            Ok(Accepted {
                uav: t.uav,
                step: pending,
                rejoins,
            })
        });
        let c = &mut st.counts;
        match &outcome {
            Ok(_) => c.accepted += 1,
            Err(r) => match r.reason {
                "late" => c.late += 1,
                "ahead" => c.ahead += 1,
                "duplicate" => c.duplicate += 1,
                "out_of_order" => c.out_of_order += 1,
                "outside_area" => c.outside_area += 1,
                "unknown_uav" => c.unknown_uav += 1,
                "lost_uav" => c.lost_uav += 1,
                _ => c.invalid += 1,
            },
        }
        outcome
    }

    /// The report in the engine's terms, or why it is malformed.
    fn check(&self, t: &Telemetry) -> Result<Observation, Refused> {
        let fleet = self.lock().vehicles.len() as u32;
        if t.uav == 0 || t.uav > fleet {
            return Err(refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "unknown_uav",
                format!("no UAV {} in the session's fleet of {fleet}", t.uav),
            )
            .field("uav"));
        }
        if !(t.t.is_finite() && t.t >= 0.0) {
            return Err(refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid",
                "t must be a finite number of seconds >= 0".into(),
            )
            .field("t"));
        }
        if !t.heading.is_finite() {
            return Err(refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid",
                "heading must be finite (degrees counterclockwise from east)".into(),
            )
            .field("heading"));
        }
        if t.altitude.is_some_and(|a| !a.is_finite()) {
            return Err(refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid",
                "altitude must be finite".into(),
            )
            .field("altitude"));
        }
        if t.detections.len() > self.grid.len() {
            return Err(refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid",
                "more detections than cells".into(),
            )
            .field("detections"));
        }
        let (x, y) = self.position(t.x, t.y, t.lat, t.lon, "")?;
        let detections = t
            .detections
            .iter()
            .enumerate()
            .map(|(k, d)| self.cell_of(d, k))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Observation {
            uav: t.uav,
            x,
            y,
            heading: t.heading,
            detections,
        })
    }

    /// True when every active vehicle has reported for the pending step
    /// (and at least one vehicle has): the step need not wait.
    pub fn ready(&self) -> bool {
        let st = self.lock();
        let mut any = false;
        for v in &st.vehicles {
            if v.report.is_some() {
                any = true;
            } else if v.status == Status::Active {
                return false;
            }
        }
        any
    }

    /// The input of the pending step: the reports, and the active
    /// vehicles silent for longer than the timeout. Reports that arrive
    /// from now on are for the step after.
    pub fn take_input(&self, now: Instant) -> StepInput {
        let mut st = self.lock();
        let mut input = StepInput::default();
        for (i, v) in st.vehicles.iter_mut().enumerate() {
            if let Some(r) = v.report.take() {
                input.reports.push(r);
            } else if v.status == Status::Active
                && now.saturating_duration_since(v.last_heard) > self.timeout
            {
                input.lost.push(i as u32 + 1);
            }
        }
        st.pending += 1;
        input
    }

    /// Takes the engine's view of the fleet after a step or a command, and
    /// opens the session to reports for the step after `sim`'s.
    pub fn sync(&self, sim: &Simulation) {
        let mut st = self.lock();
        if !st.open {
            // Opening (or resuming): silence counts from now.
            let now = Instant::now();
            for v in &mut st.vehicles {
                v.last_heard = now;
            }
            st.open = true;
        }
        st.pending = sim.step_index() + 1;
        st.counts.outside_footprint = sim.ignored_detections();
        for (v, u) in st.vehicles.iter_mut().zip(sim.uavs()) {
            v.status = if u.active {
                Status::Active
            } else if sim.is_silent(u.id) {
                Status::Silent
            } else {
                Status::Lost
            };
        }
    }

    /// Silence counts from now (the session resumes after a pause: no
    /// plan came while it was paused, so no report was due).
    pub fn restart_clocks(&self) {
        let now = Instant::now();
        for v in &mut self.lock().vehicles {
            v.last_heard = now;
        }
    }

    /// No more reports (the run ended).
    pub fn close(&self) {
        {
            let mut st = self.lock();
            st.open = false;
            for v in &mut st.vehicles {
                v.report = None;
            }
        }
        self.ended.store(true, std::sync::atomic::Ordering::SeqCst);
        // Wakes the long polls.
        self.plan.send_modify(|_| ());
    }

    /// Counts a report that did not parse.
    pub fn count_invalid(&self) {
        self.lock().counts.invalid += 1;
    }

    /// What `GET /api/runs/{id}` shows of the session.
    pub fn status(&self) -> Value {
        let st = self.lock();
        let now = Instant::now();
        json!({
            "pending_step": st.pending,
            "heartbeat_timeout": self.timeout.as_secs_f64(),
            "telemetry": st.counts,
            "vehicles": st.vehicles.iter().enumerate().map(|(i, v)| json!({
                "uav": i + 1,
                "status": v.status,
                "silent_for": now.saturating_duration_since(v.last_heard).as_secs_f64(),
                "reported": v.report.is_some(),
            })).collect::<Vec<_>>(),
        })
    }

    /// Publishes the latest plan frame.
    pub fn set_plan(&self, plan: Value) {
        self.plan.send_replace(Some(Arc::new(plan)));
    }

    /// The latest plan frame.
    pub fn plan(&self) -> Option<Arc<Value>> {
        self.plan.borrow().clone()
    }

    /// The latest plan frame once its step is past `after` (or `None`
    /// when `limit` passes first).
    pub async fn plan_after(&self, after: u32, limit: Duration) -> Option<Arc<Value>> {
        let mut rx = self.plan.subscribe();
        let past = |p: &Option<Arc<Value>>| {
            self.ended.load(std::sync::atomic::Ordering::SeqCst)
                || p.as_ref()
                    .is_some_and(|p| p["step"].as_u64().is_some_and(|s| s > u64::from(after)))
        };
        match tokio::time::timeout(limit, rx.wait_for(past)).await {
            Ok(Ok(p)) => p.clone(),
            _ => None,
        }
    }
}

/// A point of a plan: local, WGS84, and the vehicle type's altitude.
fn point(grid: &Grid, o: &GeoOrigin, pose: crate::engine::motion::Pose, alt: f64) -> Value {
    let (x, y) = grid.centre(pose.cx, pose.cy);
    let [lon, lat] = o.lon_lat(x, y);
    json!({"x": x, "y": y, "lat": lat, "lon": lon, "alt": alt, "heading": pose.heading})
}

/// The `plan` frame after `sim`'s latest step: every vehicle's next search
/// point (local and lat/lon, with the exact jump-grid pose), its planned
/// sequence, and the next point as a one-item QGroundControl mission item
/// (`MAV_CMD_NAV_WAYPOINT` = 16, frame 3: global, altitude relative to
/// home), for bridges that forward it over MAVLink.
pub fn plan_frame(run: i64, m: &Mission, sim: &Simulation) -> Value {
    let grid = sim.grid();
    let o = m.area.origin.unwrap_or(GeoOrigin::DEFAULT);
    let step = sim.step_index();
    let uavs: Vec<Value> = sim
        .uavs()
        .iter()
        .enumerate()
        .map(|(i, u)| {
            let ty = &m.fleet[i].vehicle_type;
            let alt = m.vehicle_types[ty].altitude;
            let status = if u.active {
                "active"
            } else if sim.is_silent(u.id) {
                "silent"
            } else {
                "lost"
            };
            if !u.active {
                return json!({"uav": u.id, "type": ty, "status": status});
            }
            let next = sim.next_pose(i);
            let mut n = point(grid, &o, next, alt);
            n["step"] = json!(step + 1);
            n["pose"] = json!(next);
            let sequence: Vec<Value> = sim
                .planned_poses(i)
                .into_iter()
                .map(|p| point(grid, &o, p, alt))
                .collect();
            let item = json!({
                "type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": true,
                "doJumpId": 1,
                "params": [0, 0, 0, null, n["lat"], n["lon"], alt],
            });
            json!({"uav": u.id, "type": ty, "status": status, "next": n,
                   "sequence": sequence, "mission_item": item})
        })
        .collect();
    let confirmed: Vec<Value> = sim
        .confirmed_cells()
        .into_iter()
        .map(|c| {
            let (x, y) = grid.centre_of_index(c as usize);
            let [lon, lat] = o.lon_lat(x, y);
            json!({"cell": c, "x": x, "y": y, "lat": lat, "lon": lon})
        })
        .collect();
    json!({
        "type": "plan",
        "run": run,
        "step": step,
        "t": sim.time(),
        "uavs": uavs,
        "confirmed": confirmed,
    })
}

/// Replays an external session offline: the mission, the seed, the
/// stored inputs by step and the engine commands by the step they precede
/// give the same steps (and plans) as the session did.
pub fn replay(
    mission: &Mission,
    seed: u64,
    inputs: &[(u32, StepInput)],
    commands: &[(u32, crate::mission::Command)],
    until: u32,
) -> Result<Simulation, crate::mission::MissionError> {
    let mut sim = mission.external_session(seed)?;
    let (mut k, mut c) = (0, 0);
    loop {
        while c < commands.len() && commands[c].0 <= sim.step_index() + 1 {
            let _ = mission.apply(&mut sim, &commands[c].1);
            c += 1;
        }
        if sim.step_index() >= until || sim.is_finished() {
            break;
        }
        while k < inputs.len() && inputs[k].0 <= sim.step_index() {
            k += 1;
        }
        let empty = StepInput::default();
        let input = match inputs.get(k) {
            Some((s, i)) if *s == sim.step_index() + 1 => i,
            _ => &empty,
        };
        sim.step_external(input)
            .map_err(|e| crate::mission::MissionError::new("world", e.to_string()))?;
    }
    Ok(sim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_positions_invert_the_exports_lat_lon() {
        let o = GeoOrigin {
            lat: 47.3,
            lon: 8.5,
        };
        for (x, y) in [(0.0, 0.0), (1234.5, 678.9), (1600.0, 800.0)] {
            let [lon, lat] = o.lon_lat(x, y);
            let (bx, by) = local_of(&o, lat, lon);
            assert!((bx - x).abs() < 1e-6 && (by - y).abs() < 1e-6, "{x} {y}");
        }
    }

    #[test]
    fn a_report_names_one_position_inside_the_area() {
        let mut m = crate::mission::scenarios::scenario("paper-homogeneous").unwrap();
        m.area.origin = Some(GeoOrigin {
            lat: 47.3,
            lon: 8.5,
        });
        let s = Session::new(
            &m,
            ExternalSpec {
                heartbeat_timeout: 1.0,
            },
        );
        let t = |v: Value| -> Telemetry { serde_json::from_value(v).unwrap() };
        let [lon, lat] = m.area.origin.unwrap().lon_lat(302.0, 402.0);
        let geo = s
            .check(&t(json!({"uav": 1, "step": 1, "t": 1.0, "lat": lat, "lon": lon, "heading": 0.0,
                             "detections": [{"lat": lat, "lon": lon}, {"cell": 7}, {"x": 2.0, "y": 2.0}]})))
            .unwrap();
        assert!((geo.x - 302.0).abs() < 1e-6 && (geo.y - 402.0).abs() < 1e-6);
        let idx = s.grid.index(75, 100) as u32;
        assert_eq!(geo.detections, vec![idx, 7, 0]);
        // The far corner is the last cell.
        let corner = s
            .check(&t(
                json!({"uav": 1, "step": 1, "t": 1.0, "x": 1600.0, "y": 800.0, "heading": 0.0,
                             "detections": [{"x": 1600.0, "y": 800.0}]}),
            ))
            .unwrap();
        assert_eq!(corner.detections, vec![s.grid.len() as u32 - 1]);
        assert_eq!(s.grid.cell_of(corner.x, corner.y), (399, 199));
        // Not both forms, not neither, not outside.
        for bad in [
            json!({"uav": 1, "step": 1, "t": 1.0, "x": 1.0, "y": 1.0, "lat": lat, "lon": lon, "heading": 0.0}),
            json!({"uav": 1, "step": 1, "t": 1.0, "heading": 0.0}),
            json!({"uav": 1, "step": 1, "t": 1.0, "x": 1.0, "heading": 0.0}),
            json!({"uav": 1, "step": 1, "t": 1.0, "x": 1600.5, "y": 1.0, "heading": 0.0}),
        ] {
            assert!(s.check(&t(bad.clone())).is_err(), "{bad}");
        }
        // Not taken before the session opens.
        let ok = t(json!({"uav": 1, "step": 1, "t": 1.0, "x": 1.0, "y": 1.0, "heading": 0.0}));
        assert_eq!(s.submit(&ok).unwrap_err().reason, "not_running");
    }
}
