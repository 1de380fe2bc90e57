//! The WebSocket stream's frames (service spec "WebSocket"), server to
//! client and client to server, and the external session's telemetry and
//! plans, which also travel over REST.
//!
//! Every frame is a JSON text with a `type`: [`Hello`], [`StepFrame`],
//! [`Lagged`], [`Plan`], [`TelemetryAck`], [`TelemetryError`],
//! [`ErrorFrame`] and [`Done`] go out (each [`Outgoing`], written with its
//! tag by [`Outgoing::to_text`]; a client reads any of them as a
//! [`Frame`]); [`ClientFrame`] comes in, parsed once.

use serde::{Deserialize, Serialize};

use crate::engine::metrics::Event;
use crate::engine::threat::Geometry;
use crate::mission::Mission;
use crate::protocol::record::TimedRecord;
use crate::protocol::rest::UavStatus;
use crate::protocol::status::{Mode, RunStatus, World};

/// A server frame: its `type` tag, written before its fields.
pub trait Outgoing: Serialize + Sized {
    const TYPE: &'static str;

    /// The frame as sent: `{"type": TYPE, ...fields}`.
    fn to_text(&self) -> String {
        #[derive(Serialize)]
        struct Tagged<'a, T> {
            r#type: &'static str,
            #[serde(flatten)]
            frame: &'a T,
        }
        serde_json::to_string(&Tagged {
            r#type: Self::TYPE,
            frame: self,
        })
        .expect("frames serialise")
    }
}

/// Any server frame, as a client reads it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Frame {
    Hello(Box<Hello>),
    Step(Box<StepFrame>),
    Lagged(Lagged),
    Plan(Box<Plan>),
    TelemetryAck(TelemetryAck),
    TelemetryError(TelemetryError),
    Error(ErrorFrame),
    Done(Done),
}

/// The grid a run's maps are drawn on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridInfo {
    pub nx: i32,
    pub ny: i32,
    pub cell: f64,
    pub width: f64,
    pub height: f64,
}

/// WGS84 degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatLon {
    pub lat: f64,
    pub lon: f64,
}

/// A true target (local metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetPoint {
    pub x: f64,
    pub y: f64,
}

/// The first frame of every stream: the run, its grid and mission, and
/// the step it is at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    pub run: i64,
    pub status: RunStatus,
    pub mode: Mode,
    pub world: World,
    pub seed: i64,
    /// The last step stored when the client connected.
    pub step: i64,
    pub steps_total: i64,
    pub from_step: u32,
    pub grid: GridInfo,
    pub origin: LatLon,
    /// The simulated truth (none in an external session).
    pub targets: Vec<TargetPoint>,
    /// An outlined area's rings in local metres, by polygon (shell first,
    /// then its holes); empty for the whole rectangle.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outline: Vec<Vec<Vec<[f64; 2]>>>,
    /// On a geographic mission (an `origin`): `[lon, lat]` of the area's
    /// projection at a lattice of `(LONLAT_NODES + 1)^2` points over the
    /// rectangle, row by row from the south-west corner, for the
    /// dashboard to read positions under the cursor (bilinear between
    /// nodes: within a centimetre on a 5 km area).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lon_lat: Vec<[f64; 2]>,
    /// The server's base-map tile URL template (`serve --tiles`), on a
    /// geographic mission.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tiles: Option<String>,
    pub mission: Mission,
}

/// Intervals of the hello frame's lon/lat lattice along each side.
pub const LONLAT_NODES: usize = 16;

impl Outgoing for Hello {
    const TYPE: &'static str = "hello";
}

/// A denied area where it is at a step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AreaState {
    pub id: u32,
    pub shape: Geometry,
}

/// Global-map cells, as parallel arrays.
///
/// On the wire (a base64 string) and in storage (a blob) they are packed
/// as runs of consecutive indices: per run a little-endian `u32` first
/// index and `u16` length, then that many `p` bytes, then as many `chi`
/// bytes. A footprint's cells lie in a few row runs, so this takes about
/// two bytes a cell.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cells {
    /// Row-major cell indices (`cy * nx + cx`).
    pub index: Vec<u32>,
    /// Existence probability, `round(p * 255)`.
    pub p: Vec<u8>,
    /// Uncertainty `chi`, `round(chi * 255)`.
    pub u: Vec<u8>,
}

impl Cells {
    /// The packed runs.
    pub fn encode(&self) -> Vec<u8> {
        let n = self.index.len();
        let mut out = Vec::with_capacity(2 * n + 16);
        let mut k = 0;
        while k < n {
            let start = self.index[k];
            let mut len = 1;
            while k + len < n
                && len < usize::from(u16::MAX)
                && u64::from(self.index[k + len]) == u64::from(start) + len as u64
            {
                len += 1;
            }
            out.extend_from_slice(&start.to_le_bytes());
            out.extend_from_slice(&(len as u16).to_le_bytes());
            out.extend_from_slice(&self.p[k..k + len]);
            out.extend_from_slice(&self.u[k..k + len]);
            k += len;
        }
        out
    }

    /// The inverse of [`Cells::encode`]; `None` for a malformed blob.
    pub fn decode(blob: &[u8]) -> Option<Cells> {
        let mut c = Cells::default();
        let mut at = 0;
        while at < blob.len() {
            let head = blob.get(at..at + 6)?;
            let start = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
            let len = usize::from(u16::from_le_bytes([head[4], head[5]]));
            at += 6;
            let body = blob.get(at..at + 2 * len)?;
            for i in 0..len as u32 {
                c.index.push(start.checked_add(i)?);
            }
            c.p.extend_from_slice(&body[..len]);
            c.u.extend_from_slice(&body[len..]);
            at += 2 * len;
        }
        Some(c)
    }
}

impl Serialize for Cells {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use base64::Engine;
        s.serialize_str(&base64::engine::general_purpose::STANDARD.encode(self.encode()))
    }
}

impl<'de> Deserialize<'de> for Cells {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use base64::Engine;
        let text = String::deserialize(d)?;
        let blob = base64::engine::general_purpose::STANDARD
            .decode(text)
            .map_err(serde::de::Error::custom)?;
        Cells::decode(&blob).ok_or_else(|| serde::de::Error::custom("malformed cell runs"))
    }
}

/// One `step` frame (built by [`crate::server::frame`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepFrame {
    #[serde(flatten)]
    pub record: TimedRecord,
    /// Directed links `(sender, receiver)` that delivered a message.
    pub links: Vec<(u32, u32)>,
    /// True targets confirmed at this step.
    pub found: Vec<u32>,
    pub events: Vec<Event>,
    pub areas: Vec<AreaState>,
    pub cells: Cells,
    /// True when `cells` holds every cell (the first frame a client gets
    /// when it starts past step 0).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub full: bool,
}

impl Outgoing for StepFrame {
    const TYPE: &'static str = "step";
}

/// A client fell behind the live frames: it missed `missed` of them and
/// continues from `next_step` (from storage).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lagged {
    pub missed: u64,
    pub next_step: u32,
}

impl Outgoing for Lagged {
    const TYPE: &'static str = "lagged";
}

/// The run ended: its final status and summary (`null` when it has none).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Done {
    pub run: i64,
    pub status: RunStatus,
    pub summary: serde_json::Value,
}

impl Outgoing for Done {
    const TYPE: &'static str = "done";
}

/// A client frame the stream does not take.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorFrame {
    pub error: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl Outgoing for ErrorFrame {
    const TYPE: &'static str = "error";
}

/// A jump-grid pose on the wire (the engine's `Pose`, field for field).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWire {
    pub cx: i32,
    pub cy: i32,
    pub heading: f64,
    pub j: i32,
    pub n: i32,
}

impl From<crate::engine::motion::Pose> for PoseWire {
    fn from(p: crate::engine::motion::Pose) -> Self {
        PoseWire {
            cx: p.cx,
            cy: p.cy,
            heading: p.heading,
            j: p.j,
            n: p.n,
        }
    }
}

impl From<PoseWire> for crate::engine::motion::Pose {
    fn from(p: PoseWire) -> Self {
        crate::engine::motion::Pose {
            cx: p.cx,
            cy: p.cy,
            heading: p.heading,
            j: p.j,
            n: p.n,
        }
    }
}

/// A point of a plan: local metres, WGS84, the vehicle type's altitude
/// and the heading there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanPoint {
    pub x: f64,
    pub y: f64,
    pub lat: f64,
    pub lon: f64,
    pub alt: f64,
    pub heading: f64,
}

/// A vehicle's next search point: the step it is for and the exact pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NextPoint {
    #[serde(flatten)]
    pub point: PlanPoint,
    pub step: u32,
    pub pose: PoseWire,
}

/// The next point as a one-item QGroundControl mission item
/// (`MAV_CMD_NAV_WAYPOINT` = 16, frame 3: global, altitude relative to
/// home).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionItem {
    pub r#type: SimpleItem,
    pub command: u16,
    pub frame: u8,
    #[serde(rename = "autoContinue")]
    pub auto_continue: bool,
    #[serde(rename = "doJumpId")]
    pub do_jump_id: u32,
    /// `[hold, accept radius, pass radius, yaw, lat, lon, alt]`.
    pub params: (u8, u8, u8, Option<f64>, f64, f64, f64),
}

/// The one item type a plan's mission item has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SimpleItem {
    SimpleItem,
}

impl MissionItem {
    /// The waypoint at `(lat, lon)`, `alt` metres above home.
    pub fn waypoint(lat: f64, lon: f64, alt: f64) -> MissionItem {
        MissionItem {
            r#type: SimpleItem::SimpleItem,
            command: 16,
            frame: 3,
            auto_continue: true,
            do_jump_id: 1,
            params: (0, 0, 0, None, lat, lon, alt),
        }
    }
}

/// Where an active vehicle goes next.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Route {
    pub next: NextPoint,
    /// Its planned points, the next one first.
    pub sequence: Vec<PlanPoint>,
    pub mission_item: MissionItem,
}

/// One vehicle of a plan: a route when it is active.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanUav {
    pub uav: u32,
    pub r#type: String,
    pub status: UavStatus,
    #[serde(flatten)]
    pub route: Option<Route>,
}

/// A confirmed cell of the global map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfirmedCell {
    pub cell: u32,
    pub x: f64,
    pub y: f64,
    pub lat: f64,
    pub lon: f64,
}

/// An external session's plans after a step: every vehicle's next
/// search point, its planned sequence and mission item, and the confirmed
/// cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub run: i64,
    pub step: u32,
    pub t: f64,
    pub uavs: Vec<PlanUav>,
    pub confirmed: Vec<ConfirmedCell>,
}

impl Outgoing for Plan {
    const TYPE: &'static str = "plan";
}

/// `GET /api/runs/{id}/uavs/{uav}/next`: one active vehicle's entry of
/// the latest plan, with the plan's run, step and time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UavNext {
    #[serde(flatten)]
    pub uav: PlanUav,
    pub run: i64,
    pub step: u32,
    pub t: f64,
}

/// A position on the wire: a cell, local metres, or WGS84 degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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

/// One telemetry report, as a vehicle sends it (the body of `POST
/// /api/runs/{id}/telemetry`, or a `telemetry` frame without its tag).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    /// Degrees counterclockwise from east (the mission's convention).
    pub heading: f64,
    /// Metres; recorded, not used (the vehicle type's altitude is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude: Option<f64>,
    /// Where the sensor detected something this step: cells, local
    /// positions or lat/lon. The rest of the footprint saw nothing.
    #[serde(default)]
    pub detections: Vec<Position>,
    /// Battery left, a share of a full one (0 to 1): for a vehicle type
    /// with an endurance it replaces the engine's own count, and the return
    /// is planned from it; ignored for other types.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery: Option<f64>,
}

/// A report that was taken (also the body of the REST answer, with
/// `accepted: true`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TelemetryAck {
    pub uav: u32,
    pub step: u32,
    /// True when the vehicle was lost for silence: it rejoins at this step.
    pub rejoins: bool,
}

impl Outgoing for TelemetryAck {
    const TYPE: &'static str = "telemetry_ack";
}

/// Why a report was not taken (the session's refusal with the HTTP
/// status the REST route answers it with).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TelemetryError {
    pub status: u16,
    pub reason: crate::protocol::rest::Reason,
    pub error: String,
    pub field: Option<String>,
}

impl Outgoing for TelemetryError {
    const TYPE: &'static str = "telemetry_error";
}

/// What a client may send on the stream.
#[derive(Clone, Debug, PartialEq)]
pub enum ClientFrame {
    Telemetry(Telemetry),
}

/// Why a client's text is not a [`ClientFrame`].
#[derive(Clone, Debug, PartialEq)]
pub enum ClientFrameError {
    /// Not JSON at all (the `error` frame's text).
    Malformed(String),
    /// JSON, but not a frame type clients may send.
    NotAllowed,
    /// A `telemetry` frame whose report does not parse: the message and
    /// the field path.
    Telemetry { message: String, field: String },
}

impl ClientFrame {
    /// Parses a client's text frame once: the JSON, its `type`, then the
    /// report it carries.
    pub fn parse(text: &str) -> Result<ClientFrame, ClientFrameError> {
        let mut doc: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| ClientFrameError::Malformed(format!("malformed JSON: {e}")))?;
        if doc.get("type").and_then(serde_json::Value::as_str) != Some("telemetry") {
            return Err(ClientFrameError::NotAllowed);
        }
        if let Some(o) = doc.as_object_mut() {
            o.remove("type");
        }
        serde_path_to_error::deserialize(&doc)
            .map(ClientFrame::Telemetry)
            .map_err(|e| {
                let field = e.path().to_string();
                ClientFrameError::Telemetry {
                    message: e.into_inner().to_string(),
                    field: if field == "." { String::new() } else { field },
                }
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_pack_into_runs_of_consecutive_indices() {
        let c = Cells {
            index: vec![7, 8, 9, 300, u32::MAX],
            p: vec![1, 2, 3, 128, 255],
            u: vec![4, 5, 6, 9, 0],
        };
        let blob = c.encode();
        #[rustfmt::skip]
        assert_eq!(blob, [
            7, 0, 0, 0, 3, 0, 1, 2, 3, 4, 5, 6,     // run at 7: three cells
            44, 1, 0, 0, 1, 0, 128, 9,              // run at 300: one
            255, 255, 255, 255, 1, 0, 255, 0,       // run at u32::MAX: one
        ]);
        assert_eq!(Cells::decode(&blob), Some(c.clone()));
        assert_eq!(Cells::decode(&blob[..5]), None);
        assert_eq!(Cells::decode(&blob[..11]), None);
        // A run past u32::MAX is malformed.
        assert_eq!(Cells::decode(&[255, 255, 255, 255, 2, 0, 0, 0, 0, 0]), None);
        // On the wire: base64 of the runs.
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(text, "\"BwAAAAMAAQIDBAUGLAEAAAEAgAn/////AQD/AA==\"");
        assert_eq!(serde_json::from_str::<Cells>(&text).unwrap(), c);
    }

    #[test]
    fn frames_carry_their_type_first_and_read_back() {
        let lagged = Lagged {
            missed: 3,
            next_step: 9,
        };
        let text = lagged.to_text();
        assert_eq!(text, r#"{"type":"lagged","missed":3,"next_step":9}"#);
        assert_eq!(
            serde_json::from_str::<Frame>(&text).unwrap(),
            Frame::Lagged(lagged)
        );
        let item = MissionItem::waypoint(1.5, 2.5, 40.0);
        assert_eq!(
            serde_json::to_value(item).unwrap(),
            serde_json::json!({"type": "SimpleItem", "command": 16, "frame": 3,
                "autoContinue": true, "doJumpId": 1, "params": [0, 0, 0, null, 1.5, 2.5, 40.0]})
        );
        let error = ErrorFrame {
            error: "no".into(),
            field: None,
        };
        assert_eq!(error.to_text(), r#"{"type":"error","error":"no"}"#);
    }

    #[test]
    fn a_client_frame_is_parsed_once_and_says_what_is_wrong() {
        let ok = ClientFrame::parse(
            r#"{"type": "telemetry", "uav": 1, "step": 1, "t": 1.0, "x": 1.0, "y": 2.0, "heading": 0.0}"#,
        )
        .unwrap();
        let ClientFrame::Telemetry(t) = ok;
        assert_eq!((t.uav, t.x, t.detections.len()), (1, Some(1.0), 0));
        assert!(matches!(
            ClientFrame::parse("{"),
            Err(ClientFrameError::Malformed(m)) if m.starts_with("malformed JSON")
        ));
        assert_eq!(
            ClientFrame::parse(r#"{"type": "step"}"#),
            Err(ClientFrameError::NotAllowed)
        );
        match ClientFrame::parse(
            r#"{"type": "telemetry", "uav": 1, "step": 1, "t": 1.0, "heading": "north"}"#,
        ) {
            Err(ClientFrameError::Telemetry { field, .. }) => assert_eq!(field, "heading"),
            other => panic!("{other:?}"),
        }
    }
}
