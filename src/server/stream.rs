//! `GET /api/runs/{id}/stream`: a run's frames over a WebSocket.
//!
//! A client gets `hello`, then one `step` frame per step from `from_step`
//! (default 0), then `done`. Steps already past come from storage, the rest
//! from the run's [`Hub`](super::hub::Hub); a finished run streams wholly
//! from storage. The simulation never waits: a client that falls more than
//! [`CAPACITY`](super::hub::CAPACITY) frames behind gets a `lagged` frame
//! (how many it missed, and the step it continues from) and catches up from
//! storage, so it still receives every step once and in order.
//!
//! A run deleted while a client streams it (only an ended run can be)
//! ends the stream with a close frame of code [`DELETED`] once the frames
//! already read are sent, without `done`.
//!
//! Frames carry the quantised map cells that changed since the previous
//! step; a client starting past step 0 gets the whole map in its first
//! frame (`"full": true`), folded from the stored frames before it.
//!
//! An external-world session also sends a `plan` frame after each step to
//! the clients that follow it live, and takes `telemetry` frames from its
//! clients (answered with `telemetry_ack` or `telemetry_error`; see
//! [`session`](super::session)). Every frame is a type of
//! [`crate::protocol::frames`]; a client's frames are parsed once
//! ([`ClientFrame::parse`]).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use axum::extract::rejection::QueryRejection;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message as Ws, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::Response;
use tokio::sync::broadcast::error::RecvError;

use super::cluster::Role;
use super::error::{ApiError, refusal_status};
use super::frame::{Maps, StepFrame};
use super::hub::Message;
use super::lookup::run_and_mission;
use super::remote;
use super::session::Refused;
use super::state::AppState;
use crate::engine::grid::Grid;
use crate::mission::Mission;
use crate::protocol::frames::{
    ClientFrame, ClientFrameError, Done, ErrorFrame, GridInfo, Hello, Lagged, LatLon, TargetPoint,
    TelemetryError,
};
use crate::protocol::{Outgoing, Reason, World};
use crate::store::{RunRow, StoreError};

/// Ping interval.
pub const PING: Duration = Duration::from_secs(15);
/// A client that has not answered a ping for this long is dropped.
pub const PONG_DEADLINE: Duration = Duration::from_secs(45);
/// A client that has not taken one frame for this long is dropped.
pub const SEND_DEADLINE: Duration = Duration::from_secs(60);
/// Largest frame or message a client may send, bytes.
pub const MAX_INCOMING: usize = 64 << 10;
/// Read buffer of a stream connection, bytes.
const READ_BUFFER: usize = 4 << 10;
/// Close code of a stream whose run was deleted (private-use range,
/// after HTTP's 404): the client should not reconnect.
pub const DELETED: u16 = 4404;
/// Steps read from storage at a time.
const CHUNK: u32 = 100;

/// Where a client's frames come from next.
struct Feed {
    state: AppState,
    run: i64,
    /// The next step the client needs.
    next: u32,
    /// The step it asked to start from.
    start: u32,
    /// Maps folded from the frames before `start` (while `next <= start`).
    shadow: Option<Maps>,
    live: Option<tokio::sync::broadcast::Receiver<Message>>,
    out: VecDeque<String>,
    finished: bool,
    /// The run was deleted: the stream ends without `done`.
    deleted: bool,
    /// Runs other processes wrote steps of (an API server on PostgreSQL).
    news: Option<tokio::sync::broadcast::Receiver<i64>>,
    /// The step of the last stored plan sent (an API server streaming an
    /// external session a worker runs).
    plan_sent: Option<u32>,
    /// The run was seen ended (storage is read once more before `done`).
    ended_seen: bool,
}

impl Feed {
    /// The next text frame, or `None` after `done`.
    ///
    /// Cancel-safe: state changes only after each await completes, so the
    /// session may drop this future to answer a ping and call it again.
    async fn next(&mut self) -> Result<Option<String>, StoreError> {
        loop {
            if let Some(t) = self.out.pop_front() {
                return Ok(Some(t));
            }
            if self.finished {
                return Ok(None);
            }
            if let Some(rx) = &mut self.live {
                match rx.recv().await {
                    Ok(m) => self.deliver(m),
                    Err(RecvError::Lagged(missed)) => {
                        self.live = None;
                        let lagged = Lagged {
                            missed,
                            next_step: self.next,
                        };
                        self.out.push_back(lagged.to_text());
                    }
                    Err(RecvError::Closed) => self.live = None,
                }
                continue;
            }
            // Storage first, up to what the hub still holds.
            let sub = self
                .state
                .runner
                .control(self.run)
                .map(|c| c.hub.subscribe());
            let held_from = sub.as_ref().and_then(|s| s.first_step());
            let to = held_from
                .unwrap_or(u32::MAX)
                .min(self.next.saturating_add(CHUNK));
            if self.next < to {
                let frames = stored(&self.state, self.run, self.next, to).await?;
                if !frames.is_empty() {
                    for f in frames {
                        self.deliver_frame(&f, None);
                    }
                    continue;
                }
            }
            match sub {
                Some(sub) => {
                    if held_from.is_some_and(|h| h > self.next) {
                        // Not yet in storage: cannot happen while the runner
                        // writes every BATCH steps; wait for the write.
                        tokio::time::sleep(Duration::from_millis(20)).await;
                        continue;
                    }
                    for m in sub.recent {
                        self.deliver(m);
                    }
                    self.live = Some(sub.rx);
                    // An external session's latest plan, if it is of the
                    // step just delivered.
                    let plan = self
                        .state
                        .runner
                        .control(self.run)
                        .and_then(|c| c.session.as_ref().and_then(|x| x.plan()));
                    if let Some(p) = plan
                        && p.step == self.next.saturating_sub(1)
                    {
                        self.out.push_back(p.to_text());
                    }
                }
                None => {
                    let Some(row) = self.state.store.run(self.run).await? else {
                        // Deleted while the client streamed it: no `done`,
                        // a close frame saying so.
                        self.deleted = true;
                        self.finished = true;
                        continue;
                    };
                    if row.status.is_active() && self.state.role == Role::Api {
                        // An external session's plan of the step just
                        // delivered, as its worker stored it.
                        if row.world == World::External
                            && self.shadow.is_none()
                            && let Some(last) = self.next.checked_sub(1)
                            && self.plan_sent != Some(last)
                            && let Some((step, text)) = self.state.store.plan(self.run).await?
                            && step == last
                        {
                            self.plan_sent = Some(step);
                            self.out.push_back(text);
                            continue;
                        }
                        // A worker runs it: its next commit says so (poll
                        // meanwhile, and without the notifications).
                        let limit = if self.news.is_some() {
                            Duration::from_secs(1)
                        } else {
                            Duration::from_millis(200)
                        };
                        remote::hear(&mut self.news, self.run, limit).await;
                        continue;
                    }
                    if !self.ended_seen {
                        // Its last steps may have been stored after
                        // storage was read above: a run ends after its
                        // last batch, so one more read finds them all.
                        self.ended_seen = true;
                        continue;
                    }
                    let (status, summary) = (row.status, row.summary.unwrap_or_default());
                    let done = Done {
                        run: self.run,
                        status,
                        summary,
                    };
                    self.out.push_back(done.to_text());
                    self.finished = true;
                }
            }
        }
    }

    fn deliver(&mut self, m: Message) {
        match m {
            Message::Step(f) => self.deliver_frame(&f.frame, Some(&f.json)),
            Message::Done(text) => {
                self.out.push_back(text.to_string());
                self.finished = true;
            }
            Message::Plan(text) => {
                // Only to clients that follow the run live.
                if self.shadow.is_none() && !self.finished && self.next > 0 {
                    self.out.push_back(text.to_string());
                }
            }
        }
    }

    fn deliver_frame(&mut self, frame: &StepFrame, json: Option<&str>) {
        let step = frame.record.record.step;
        if step != self.next || self.finished {
            if step > self.next {
                // A hole (the hub moved on while we read storage): fetch it.
                self.live = None;
            }
            return;
        }
        self.next += 1;
        if let Some(shadow) = &mut self.shadow {
            shadow.apply(&frame.cells);
            if step < self.start {
                return;
            }
            let mut full = frame.clone();
            full.cells = shadow.all();
            full.full = true;
            self.out.push_back(full.to_text());
            self.shadow = None;
            return;
        }
        self.out
            .push_back(json.map_or_else(|| frame.to_text(), str::to_string));
    }
}

/// Stored frames of steps `from..to`.
async fn stored(
    state: &AppState,
    run: i64,
    from: u32,
    to: u32,
) -> Result<Vec<StepFrame>, StoreError> {
    let records = state.store.records(run, from, to).await?;
    let rows = state.store.frames(run, from, to).await?;
    let mut events = state
        .store
        .events_between(run, from, to)
        .await?
        .into_iter()
        .peekable();
    let mut out = Vec::with_capacity(rows.len());
    for (record, row) in records.into_iter().zip(rows) {
        let step = record.record.step;
        if step != row.step {
            break;
        }
        while events.peek().is_some_and(|e| e.step < step) {
            events.next();
        }
        let mut mine = Vec::new();
        while let Some(e) = events.next_if(|e| e.step == step) {
            mine.push(e);
        }
        out.push(StepFrame::from_stored(record, &row, mine)?);
    }
    Ok(out)
}

/// The simulated truth's targets of `mission` from `seed`.
fn true_targets(mission: &Mission, seed: u64) -> Vec<TargetPoint> {
    mission
        .true_targets(seed)
        .unwrap_or_default()
        .iter()
        .map(|t| TargetPoint { x: t.x, y: t.y })
        .collect()
}

/// The `hello` frame.
fn hello(row: &RunRow, mission: &Mission, from_step: u32, tiles: Option<&str>) -> String {
    let grid = Grid::new(mission.area.width, mission.area.height, mission.area.cell);
    // An external session has no simulated truth: no true targets.
    let targets = match row.world {
        World::External => Vec::new(),
        World::Simulated => true_targets(mission, row.seed as u64),
    };
    let origin = mission
        .area
        .origin
        .unwrap_or(crate::mission::GeoOrigin::DEFAULT);
    Hello {
        run: row.id,
        status: row.status,
        mode: row.mode,
        world: row.world,
        seed: row.seed,
        step: row.steps_done,
        steps_total: row.steps_total,
        from_step,
        grid: GridInfo {
            nx: grid.nx,
            ny: grid.ny,
            cell: grid.cell,
            width: grid.width,
            height: grid.height,
        },
        origin: LatLon {
            lat: origin.lat,
            lon: origin.lon,
        },
        targets,
        outline: mission.outline().map_or_else(Vec::new, |o| {
            o.parts
                .into_iter()
                .map(|p| {
                    std::iter::once(p.shell)
                        .chain(p.holes.into_iter().map(|h| h.ring))
                        .collect()
                })
                .collect()
        }),
        lon_lat: match mission.area.origin {
            Some(_) => {
                let f = mission.frame();
                let n = crate::protocol::frames::LONLAT_NODES;
                (0..=n)
                    .flat_map(|j| (0..=n).map(move |i| (i, j)))
                    .map(|(i, j)| {
                        let x = grid.width * i as f64 / n as f64;
                        let y = grid.height * j as f64 / n as f64;
                        f.lon_lat(x, y)
                    })
                    .collect()
            }
            None => Vec::new(),
        },
        tiles: tiles
            .filter(|_| mission.area.origin.is_some())
            .map(String::from),
        mission: mission.clone(),
    }
    .to_text()
}

/// Serves one client until the run's `done`, the client leaves or stops
/// answering, or the server shuts down.
pub async fn session(
    mut socket: WebSocket,
    state: AppState,
    row: RunRow,
    mission: Mission,
    from_step: u32,
) {
    let run = row.id;
    let mut closing = state.closing.subscribe();
    let cells = Grid::new(mission.area.width, mission.area.height, mission.area.cell).len();
    let first = hello(&row, &mission, from_step, state.tiles.as_deref());
    let state_news = state.news.as_ref().map(|n| n.subscribe());
    let mut feed = Feed {
        state,
        run,
        next: 0,
        start: from_step,
        shadow: (from_step > 0).then(|| Maps::zero(cells)),
        live: None,
        out: VecDeque::from([first]),
        finished: false,
        deleted: false,
        news: state_news,
        plan_sent: None,
        ended_seen: false,
    };
    let mut ping = tokio::time::interval(PING);
    ping.tick().await;
    let mut waiting: Option<Instant> = None;
    let close = |code: u16, reason: &'static str| {
        Ws::Close(Some(CloseFrame {
            code,
            reason: reason.into(),
        }))
    };
    loop {
        tokio::select! {
            biased;
            _ = closing.changed() => {
                let _ = socket.send(close(1001, "server shutting down")).await;
                break;
            }
            incoming = socket.recv() => match incoming {
                Some(Ok(Ws::Pong(_))) => waiting = None,
                Some(Ok(Ws::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(Ws::Text(text))) => {
                    let reply = incoming_text(&feed.state, &row, &text).await;
                    feed.out.push_back(reply);
                }
                Some(Ok(_)) => {}
            },
            _ = ping.tick() => {
                if waiting.is_some_and(|t| t.elapsed() >= PONG_DEADLINE) {
                    tracing::debug!(run, "stream client stopped answering");
                    break;
                }
                waiting.get_or_insert_with(Instant::now);
                if socket.send(Ws::Ping(Default::default())).await.is_err() {
                    break;
                }
            }
            next = feed.next() => match next {
                Ok(Some(text)) => {
                    match tokio::time::timeout(SEND_DEADLINE, socket.send(Ws::Text(text.into()))).await {
                        Ok(Ok(())) => {}
                        _ => break,
                    }
                }
                Ok(None) if feed.deleted => {
                    let _ = socket.send(close(DELETED, "run deleted")).await;
                    break;
                }
                Ok(None) => {
                    let _ = socket.send(close(1000, "run ended")).await;
                    break;
                }
                Err(e) => {
                    tracing::error!(run, error = %e, "stream could not read storage");
                    let _ = socket.send(close(1011, "internal error")).await;
                    break;
                }
            },
        }
    }
}

/// A client's text frame: `telemetry` frames of an external session get a
/// `telemetry_ack` or `telemetry_error`; anything else an `error` frame.
/// An API server hands the report to the run's worker and answers as it
/// does.
async fn incoming_text(state: &AppState, row: &RunRow, text: &str) -> String {
    let report = match ClientFrame::parse(text) {
        Ok(ClientFrame::Telemetry(t)) => Ok(t),
        Err(ClientFrameError::Malformed(error)) => {
            return ErrorFrame { error, field: None }.to_text();
        }
        Err(ClientFrameError::NotAllowed) => {
            return ErrorFrame {
                error: "clients may send only telemetry frames".into(),
                field: Some("type".into()),
            }
            .to_text();
        }
        Err(ClientFrameError::Telemetry { message, field }) => Err(Refused {
            reason: Reason::Invalid,
            message,
            field: None,
        }
        .field(field)),
    };
    let outcome = if state.role == Role::Api {
        // The worker takes it (an invalid one too: its session counts
        // those), parsing it again as a REST report's body.
        let body = serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|mut v| {
                v.as_object_mut()?.remove("type");
                Some(v.to_string())
            })
            .unwrap_or_default();
        let current = state.store.run(row.id).await.ok().flatten();
        match remote::report(state, current.as_ref().unwrap_or(row), &body).await {
            Ok(outcome) => outcome,
            Err(e) => Err(Refused {
                reason: Reason::NotRunning,
                message: e.message,
                field: None,
            }),
        }
    } else {
        state.runner.report(row.id, report)
    };
    match outcome {
        Ok(ack) => ack.to_text(),
        Err(r) => TelemetryError {
            status: refusal_status(r.reason).as_u16(),
            reason: r.reason,
            error: r.message,
            field: r.field,
        }
        .to_text(),
    }
}

/// Query of the stream route.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamQuery {
    #[serde(default)]
    from_step: u32,
    /// The bearer token, for browsers (which cannot set headers on a
    /// WebSocket); checked by the auth layer.
    #[serde(default)]
    #[allow(dead_code)]
    token: Option<String>,
}

/// With a token set, a browser page may open the stream only from this
/// server's own origin or an origin allowed by `--cors-origin`.
fn origin_allowed(state: &AppState, headers: &HeaderMap) -> bool {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return true; // not a browser
    };
    if state.cors.iter().any(|o| o == origin) {
        return true;
    }
    let (Ok(origin), Some(host)) = (
        origin.to_str(),
        headers.get(header::HOST).and_then(|h| h.to_str().ok()),
    ) else {
        return false;
    };
    origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
        .is_some_and(|o| o == host)
}

/// `GET /api/runs/{id}/stream[?from_step=N]`.
pub async fn upgrade(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    headers: HeaderMap,
    q: Result<Query<StreamQuery>, QueryRejection>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q?;
    let (row, mission) = run_and_mission(&s, &raw).await?;
    if i64::from(q.from_step) > row.steps_total {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "from_step must be at most the run's {} steps",
                row.steps_total
            ),
        )
        .field("from_step"));
    }
    if s.token.is_some() && !origin_allowed(&s, &headers) {
        return Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "this Origin may not open the stream",
        ));
    }
    let ws = ws.map_err(|r| {
        ApiError::new(
            r.status(),
            "expected a WebSocket upgrade (GET with Connection: Upgrade, Upgrade: websocket)",
        )
    })?;
    Ok(ws
        .max_message_size(MAX_INCOMING)
        .max_frame_size(MAX_INCOMING)
        // Clients send pongs, close frames and (external sessions) small
        // telemetry frames. The read buffer is
        // zero-filled at every poll, and the session polls once per frame
        // it sends: the default 128 KiB cost more than the sending.
        .read_buffer_size(READ_BUFFER)
        .on_upgrade(move |socket| session(socket, s, row, mission, q.from_step)))
}
