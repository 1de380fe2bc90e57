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
//! go out as a `plan` frame ([`plan_frame`](super::plan::plan_frame)) and
//! from `GET /api/runs/{id}/next` and `GET /api/runs/{id}/uavs/{uav}/next`.
//!
//! Nothing here touches the engine's state: the run's thread owns the
//! [`Simulation`] and tells the session what it needs ([`Session::sync`]).
//! Nothing here speaks HTTP either: a refusal says why ([`Reason`]), and
//! the HTTP layer chooses the status ([`super::error`]).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::engine::grid::Grid;
use crate::engine::sim::{Observation, Simulation, StepInput};
use crate::mission::Mission;
use crate::mission::geo::Frame;
use crate::protocol::frames::{Plan, Position, Telemetry, TelemetryAck};
use crate::protocol::rest::{Counts, Reason, SessionStatus, UavStatus as Status, VehicleStatus};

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

/// Why a report was not taken.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    pub reason: Reason,
    pub message: String,
    pub field: Option<String>,
}

fn refused(reason: Reason, message: String) -> Refused {
    Refused {
        reason,
        message,
        field: None,
    }
}

impl Refused {
    pub fn field(mut self, f: impl Into<String>) -> Self {
        let f = f.into();
        self.field = (!f.is_empty()).then_some(f);
        self
    }
}

/// A report that was taken.
pub type Accepted = TelemetryAck;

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
    /// The mission's projection (plans are placed by it); lat/lon
    /// telemetry is taken only when `geographic` (the mission gives
    /// `area.origin`).
    frame: Frame,
    geographic: bool,
    timeout: Duration,
    state: Mutex<State>,
    plan: tokio::sync::watch::Sender<Option<Arc<Plan>>>,
    /// The run ended: no plan will follow.
    ended: std::sync::atomic::AtomicBool,
}

impl Session {
    /// The projection the session's plans are placed by.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    pub fn new(mission: &Mission, spec: ExternalSpec) -> Session {
        let grid = Grid::new(mission.area.width, mission.area.height, mission.area.cell);
        let now = Instant::now();
        Session {
            grid,
            frame: mission.frame(),
            geographic: mission.area.origin.is_some(),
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
        let invalid = |m: &str, f: String| refused(Reason::Invalid, m.to_string()).field(f);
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
                if !self.geographic {
                    return Err(invalid(
                        "lat/lon need a mission with a geographic origin (area.origin); give x and y",
                        prefix("lat"),
                    ));
                }
                if !(lat.is_finite() && lon.is_finite()) {
                    return Err(invalid("lat and lon must be finite", prefix("lat")));
                }
                let p = self
                    .frame
                    .local(lat, lon)
                    .map_err(|e| invalid(&e.to_string(), prefix("lat")))?;
                (p, "lat")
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
                Reason::OutsideArea,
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
                        Reason::OutsideArea,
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
                return Err(refused(Reason::NotRunning,
                    "the session is not stepping (queued or ended)".into(),
                ));
            }
            let pending = st.pending;
            let v = &st.vehicles[(t.uav - 1) as usize];
            if v.status == Status::Lost {
                return Err(refused(Reason::LostUav,
                    format!(
                        "UAV {} was lost by a command or the mission's schedule; its reports are not used",
                        t.uav
                    ),
                )
                .field("uav"));
            }
            if t.step < pending {
                return Err(refused(Reason::Late,
                    format!(
                        "the report is for step {} but the session is at step {pending}: too late to apply",
                        t.step
                    ),
                )
                .field("step"));
            }
            if t.step > pending {
                return Err(refused(Reason::Ahead,
                    format!(
                        "the report is for step {} but the session takes reports for step {pending}",
                        t.step
                    ),
                )
                .field("step"));
            }
            if v.report.is_some() {
                return Err(refused(Reason::Duplicate,
                    format!("UAV {} already reported for step {pending}", t.uav),
                ));
            }
            if v.last_t.is_some_and(|l| t.t <= l) {
                return Err(refused(Reason::OutOfOrder,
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
        match &outcome {
            Ok(_) => st.counts.accepted += 1,
            Err(r) => st.counts.refused(r.reason),
        }
        outcome
    }

    /// The report in the engine's terms, or why it is malformed.
    fn check(&self, t: &Telemetry) -> Result<Observation, Refused> {
        let fleet = self.lock().vehicles.len() as u32;
        if t.uav == 0 || t.uav > fleet {
            return Err(refused(
                Reason::UnknownUav,
                format!("no UAV {} in the session's fleet of {fleet}", t.uav),
            )
            .field("uav"));
        }
        if !(t.t.is_finite() && t.t >= 0.0) {
            return Err(refused(
                Reason::Invalid,
                "t must be a finite number of seconds >= 0".into(),
            )
            .field("t"));
        }
        if !t.heading.is_finite() {
            return Err(refused(
                Reason::Invalid,
                "heading must be finite (degrees counterclockwise from east)".into(),
            )
            .field("heading"));
        }
        if t.altitude.is_some_and(|a| !a.is_finite()) {
            return Err(
                refused(Reason::Invalid, "altitude must be finite".into()).field("altitude")
            );
        }
        if t.battery.is_some_and(|b| !(0.0..=1.0).contains(&b)) {
            return Err(refused(
                Reason::Invalid,
                "battery must be a share of a full battery, from 0 to 1".into(),
            )
            .field("battery"));
        }
        if t.detections.len() > self.grid.len() {
            return Err(
                refused(Reason::Invalid, "more detections than cells".into()).field("detections"),
            );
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
            battery: t.battery,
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
    pub fn status(&self) -> SessionStatus {
        let st = self.lock();
        let now = Instant::now();
        SessionStatus {
            pending_step: st.pending,
            heartbeat_timeout: self.timeout.as_secs_f64(),
            telemetry: st.counts,
            vehicles: st
                .vehicles
                .iter()
                .enumerate()
                .map(|(i, v)| VehicleStatus {
                    uav: i + 1,
                    status: v.status,
                    silent_for: now.saturating_duration_since(v.last_heard).as_secs_f64(),
                    reported: v.report.is_some(),
                })
                .collect(),
        }
    }

    /// Publishes the latest plan frame.
    pub fn set_plan(&self, plan: Arc<Plan>) {
        self.plan.send_replace(Some(plan));
    }

    /// The latest plan frame.
    pub fn plan(&self) -> Option<Arc<Plan>> {
        self.plan.borrow().clone()
    }

    /// The latest plan frame once its step is past `after` (or `None`
    /// when `limit` passes first).
    pub async fn plan_after(&self, after: u32, limit: Duration) -> Option<Arc<Plan>> {
        let mut rx = self.plan.subscribe();
        let past = |p: &Option<Arc<Plan>>| {
            self.ended.load(std::sync::atomic::Ordering::SeqCst)
                || p.as_ref().is_some_and(|p| p.step > after)
        };
        match tokio::time::timeout(limit, rx.wait_for(past)).await {
            Ok(Ok(p)) => p.clone(),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::GeoOrigin;
    use serde_json::json;

    #[test]
    fn local_positions_invert_the_exports_lat_lon() {
        let mut m = crate::mission::scenarios::scenario("paper-homogeneous").unwrap();
        m.area.origin = Some(GeoOrigin {
            lat: 47.3,
            lon: 8.5,
        });
        let f = m.frame();
        for (x, y) in [(0.0, 0.0), (1234.5, 678.9), (1600.0, 800.0)] {
            let [lon, lat] = f.lon_lat(x, y);
            let (bx, by) = f.local(lat, lon).unwrap();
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
        let t = |v: serde_json::Value| -> Telemetry { serde_json::from_value(v).unwrap() };
        let [lon, lat] = m.frame().lon_lat(302.0, 402.0);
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
        // A battery is a share of a full one.
        for level in [-0.1, 1.5] {
            let bad = json!({"uav": 1, "step": 1, "t": 1.0, "x": 1.0, "y": 1.0, "heading": 0.0, "battery": level});
            let e = s.check(&t(bad)).unwrap_err();
            assert_eq!(e.field.as_deref(), Some("battery"), "{level}");
        }
        let full = json!({"uav": 1, "step": 1, "t": 1.0, "x": 1.0, "y": 1.0, "heading": 0.0, "battery": 1.0});
        assert_eq!(s.check(&t(full)).unwrap().battery, Some(1.0));
        // Not taken before the session opens.
        let ok = t(json!({"uav": 1, "step": 1, "t": 1.0, "x": 1.0, "y": 1.0, "heading": 0.0}));
        assert_eq!(s.submit(&ok).unwrap_err().reason, Reason::NotRunning);
    }
}
