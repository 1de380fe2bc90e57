//! REST payloads that more than one part of the crate reads or writes:
//! stored rows as the API shows them, the external session's status and
//! refusals, and the small acknowledgements of the write routes.

use serde::{Deserialize, Serialize};

use crate::engine::sim::StepInput;
use crate::protocol::status::{ExperimentStatus, Mode, RunStatus, World};

/// A stored mission (`GET /api/missions/{id}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionRow {
    pub id: i64,
    pub name: String,
    pub created_at: String,
    pub mission: serde_json::Value,
}

/// A mission in a listing: without its document.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionBrief {
    pub id: i64,
    pub name: String,
    pub created_at: String,
}

/// A run as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub id: i64,
    pub mission_id: Option<i64>,
    pub scenario: Option<String>,
    pub variant: Option<String>,
    pub seed: i64,
    pub mode: Mode,
    pub speed: f64,
    pub status: RunStatus,
    pub steps_total: i64,
    pub steps_done: i64,
    pub summary: Option<serde_json::Value>,
    pub error: Option<String>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// `simulated`, or `external` (a live planning session for vehicles
    /// that report telemetry).
    pub world: World,
    /// External sessions: seconds of silence before a vehicle is lost.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heartbeat_timeout: Option<f64>,
}

impl RunRow {
    /// Share of the steps stored (1 for a run of no steps).
    pub fn progress(&self) -> f64 {
        if self.steps_total > 0 {
            self.steps_done as f64 / self.steps_total as f64
        } else {
            1.0
        }
    }
}

/// `GET /api/runs/{id}`: the stored row, its progress, and while this
/// process runs it, its watchers, its pacing (live runs: `speed` is the
/// pacing now) and its session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunView {
    #[serde(flatten)]
    pub row: RunRow,
    pub progress: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub watchers: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paused: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session: Option<SessionStatus>,
    /// Live runs with timed steps: how late their steps were published.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pacing: Option<PacingStatus>,
}

/// How a live run keeps its pace: of its stored steps, those published
/// more than `tolerance_ms` after they were due, and the latest.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PacingStatus {
    pub tolerance_ms: f64,
    pub steps: u64,
    pub late_steps: u64,
    pub late_ms_max: f64,
}

/// A vehicle of an external session as the session sees it (and as a
/// plan shows it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UavStatus {
    Active,
    /// Lost for silence; a report brings it back.
    Silent,
    /// Lost by an operator's command or the mission's schedule.
    Lost,
}

impl std::fmt::Display for UavStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            UavStatus::Active => "active",
            UavStatus::Silent => "silent",
            UavStatus::Lost => "lost",
        })
    }
}

/// Why a telemetry report was not taken (machine-readable, on the wire
/// as `reason`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// For a step already taken.
    Late,
    /// For a step after the pending one.
    Ahead,
    /// The vehicle already reported for the step.
    Duplicate,
    /// Not after the vehicle's previous report.
    OutOfOrder,
    /// A position outside the area or a cell outside the grid.
    OutsideArea,
    UnknownUav,
    /// Lost by a command or the schedule.
    LostUav,
    /// A value the report may not hold.
    Invalid,
    /// Not JSON at all (on the wire: `invalid`).
    #[serde(rename(serialize = "invalid", deserialize = "malformed"))]
    Malformed,
    /// The run takes no reports now.
    NotRunning,
}

/// Reports received, by what became of them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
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

impl Counts {
    /// Counts one refusal.
    pub fn refused(&mut self, r: Reason) {
        match r {
            Reason::Late => self.late += 1,
            Reason::Ahead => self.ahead += 1,
            Reason::Duplicate => self.duplicate += 1,
            Reason::OutOfOrder => self.out_of_order += 1,
            Reason::OutsideArea => self.outside_area += 1,
            Reason::UnknownUav => self.unknown_uav += 1,
            Reason::LostUav => self.lost_uav += 1,
            Reason::Invalid | Reason::Malformed | Reason::NotRunning => self.invalid += 1,
        }
    }
}

/// A vehicle in [`SessionStatus`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleStatus {
    pub uav: usize,
    pub status: UavStatus,
    /// Seconds since it was last heard.
    pub silent_for: f64,
    /// It has reported for the pending step.
    pub reported: bool,
}

/// What `GET /api/runs/{id}` shows of an external session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionStatus {
    pub pending_step: u32,
    pub heartbeat_timeout: f64,
    pub telemetry: Counts,
    pub vehicles: Vec<VehicleStatus>,
}

/// An experiment in a listing: without its result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentRow {
    pub id: i64,
    pub status: ExperimentStatus,
    /// The request as accepted.
    pub request: serde_json::Value,
    pub runs_total: i64,
    pub error: Option<String>,
    pub created_at: String,
    pub finished_at: Option<String>,
}

/// `GET /api/experiments/{id}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    #[serde(flatten)]
    pub row: ExperimentRow,
    /// The experiment's output once done (`null` before).
    pub result: serde_json::Value,
    /// Runs finished so far.
    #[serde(default)]
    pub runs_done: i64,
}

/// One step's stored input of an external session (`GET
/// /api/runs/{id}/inputs`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredInput {
    pub step: u32,
    pub input: StepInput,
}

/// `GET /api/health`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Health {
    pub status: String,
    pub version: String,
    /// `"sqlite"` or `"postgres"`.
    pub backend: String,
    /// `"all"`, `"api"` or `"worker"` (`serve --role`).
    pub role: String,
    /// This process's id among the database's (PostgreSQL), else null.
    pub member: Option<String>,
    /// The runs this process holds by a claim (a worker's), in id order.
    pub runs_held: Vec<i64>,
    /// The base map's tile URL template (`serve --tiles`), for the
    /// dashboard's mission editor; null without one.
    pub tiles: Option<String>,
}

/// An entry of `GET /api/scenarios`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenarioEntry {
    pub name: String,
    pub description: String,
    pub variants: Vec<String>,
}

/// `POST /api/missions` answers 201 with this.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionCreated {
    pub id: i64,
    pub name: String,
}

/// `POST /api/runs` and `POST /api/runs/{id}/resume` answer 202 with
/// this (a resume says the step it carries on from).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunQueued {
    pub id: i64,
    pub status: RunStatus,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_step: Option<i64>,
}

/// `POST /api/experiments` answers 202 with this.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentQueued {
    pub id: i64,
    pub status: ExperimentStatus,
}

/// `POST /api/runs/{id}/cancel` answers 202 with this: the run stops at
/// its next step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cancelling {
    pub id: i64,
    pub status: CancellingWord,
}

/// The one status word of [`Cancelling`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CancellingWord {
    Cancelling,
}

impl Cancelling {
    pub fn new(id: i64) -> Cancelling {
        Cancelling {
            id,
            status: CancellingWord::Cancelling,
        }
    }
}

/// `POST /api/runs/{id}/telemetry` answers 202 with this.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TelemetryAccepted {
    pub accepted: bool,
    #[serde(flatten)]
    pub ack: crate::protocol::frames::TelemetryAck,
}

/// How a live run is paced: the orders of `POST /api/runs/{id}/commands`
/// that are not the engine's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Pacing {
    Pause,
    Resume,
    SetSpeed { speed: f64 },
}

/// An operator's order to a live run: the body of `POST
/// /api/runs/{id}/commands`, parsed once ([`Order::parse`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Order {
    Engine(crate::mission::Command),
    Pacing(Pacing),
}

/// Why a body is not an [`Order`].
#[derive(Clone, Debug, PartialEq)]
pub enum OrderError {
    /// Not JSON (the message).
    Malformed(String),
    /// No string `kind`.
    NoKind,
    /// Not a valid order of its kind: the message and the field path.
    Invalid { message: String, field: String },
}

impl Order {
    /// Parses a command body once: the JSON, its `kind`, then the order of
    /// that kind (unknown fields refused, as everywhere).
    pub fn parse(body: &str) -> Result<Order, OrderError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Bare {
            #[allow(dead_code)]
            kind: String,
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Speed {
            #[allow(dead_code)]
            kind: String,
            speed: f64,
        }
        fn typed<'a, T: Deserialize<'a>>(doc: &'a serde_json::Value) -> Result<T, OrderError> {
            serde_path_to_error::deserialize(doc).map_err(|e| {
                let field = e.path().to_string();
                OrderError::Invalid {
                    message: e.into_inner().to_string(),
                    field: if field == "." { String::new() } else { field },
                }
            })
        }
        let doc: serde_json::Value = serde_json::from_str(body)
            .map_err(|e| OrderError::Malformed(format!("malformed JSON: {e}")))?;
        let kind = doc
            .get("kind")
            .and_then(serde_json::Value::as_str)
            .ok_or(OrderError::NoKind)?;
        Ok(match kind {
            "pause" => typed::<Bare>(&doc).map(|_| Order::Pacing(Pacing::Pause))?,
            "resume" => typed::<Bare>(&doc).map(|_| Order::Pacing(Pacing::Resume))?,
            "set_speed" => {
                typed::<Speed>(&doc).map(|s| Order::Pacing(Pacing::SetSpeed { speed: s.speed }))?
            }
            _ => Order::Engine(typed(&doc)?),
        })
    }

    /// The order as a command document (what its event records).
    pub fn document(&self) -> serde_json::Value {
        match self {
            Order::Engine(c) => serde_json::to_value(c).expect("commands serialise"),
            Order::Pacing(p) => serde_json::to_value(p).expect("orders serialise"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_order_is_parsed_once_and_records_as_it_was_sent() {
        let speed = Order::parse(r#"{"kind": "set_speed", "speed": 40}"#).unwrap();
        assert_eq!(speed, Order::Pacing(Pacing::SetSpeed { speed: 40.0 }));
        assert_eq!(
            speed.document(),
            serde_json::json!({"kind": "set_speed", "speed": 40.0})
        );
        assert_eq!(
            Order::parse(r#"{"kind": "pause"}"#).unwrap().document(),
            serde_json::json!({"kind": "pause"})
        );
        assert!(matches!(
            Order::parse(r#"{"kind": "pause", "x": 1}"#),
            Err(OrderError::Invalid { .. })
        ));
        assert_eq!(Order::parse(r#"{"speed": 1}"#), Err(OrderError::NoKind));
        assert!(matches!(Order::parse("{"), Err(OrderError::Malformed(_))));
        let lose = Order::parse(r#"{"kind": "lose_uav", "uav": 2}"#).unwrap();
        assert!(matches!(lose, Order::Engine(_)));
        assert_eq!(lose.document()["uav"], 2);
    }
}
