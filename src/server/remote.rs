//! An API server's side of a live run a worker simulates: orders and
//! vehicle reports travel to the worker as commands
//! ([`Store::submit_command`](crate::store::Store::submit_command)), the
//! worker answers each ([`cluster`](super::cluster)), and the answer is
//! given to the client as if this process ran the run; plans come back
//! through the store (`plans`, written with each step's batch).

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::control::{Refusal, RunControl};
use super::error::{ApiError, refusal_status};
use super::lookup::ApiResult;
use super::routes::unprocessable;
use super::session::Refused;
use super::state::AppState;
use crate::engine::metrics::Event;
use crate::protocol::frames::{Plan, TelemetryAck};
use crate::protocol::rest::SessionStatus;
use crate::protocol::{Reason, RunStatus};
use crate::store::{CommandKind, RunRow, StoreError};
use tokio::sync::broadcast::{self, error::RecvError};

/// How long an API server waits for a worker to answer.
pub const REPLY_WAIT: Duration = Duration::from_secs(10);

/// How often a wait looks again without a notification.
const POLL: Duration = Duration::from_millis(250);

/// Stores `body` for the worker of `row` and waits for its reply: 504
/// when none comes within [`REPLY_WAIT`].
async fn ask(s: &AppState, row: &RunRow, kind: CommandKind, body: &str) -> ApiResult<Value> {
    let mut replies = s.replies.as_ref().map(|r| r.subscribe());
    let id = s.store.submit_command(row.id, kind, body).await?;
    let until = Instant::now() + REPLY_WAIT;
    loop {
        if let Some(reply) = s.store.take_reply(id).await? {
            return Ok(serde_json::from_str(&reply).map_err(StoreError::from)?);
        }
        if Instant::now() >= until {
            return Err(ApiError::new(
                StatusCode::GATEWAY_TIMEOUT,
                format!(
                    "run {}: its worker did not answer within {} s",
                    row.id,
                    REPLY_WAIT.as_secs()
                ),
            ));
        }
        // The reply's notification, or a poll.
        hear(&mut replies, id, POLL).await;
    }
}

/// Waits up to `limit` for a notification naming `id` on `rx` (what this
/// process hears from the others), or sleeps `limit` without one. A
/// receiver whose sender is gone is dropped, so later waits sleep.
pub async fn hear(rx: &mut Option<broadcast::Receiver<i64>>, id: i64, limit: Duration) {
    let Some(r) = rx.as_mut() else {
        tokio::time::sleep(limit).await;
        return;
    };
    let named = async {
        loop {
            match r.recv().await {
                Ok(heard) if heard != id => {}
                Err(RecvError::Closed) => return false,
                _ => return true,
            }
        }
    };
    if let Ok(false) = tokio::time::timeout(limit, named).await {
        *rx = None;
    }
}

/// 409 for an order to a run that ended (`status`).
fn ended(run: i64, status: RunStatus) -> ApiError {
    ApiError::new(
        StatusCode::CONFLICT,
        format!("run {run} is {status}; commands need a queued or running live run"),
    )
}

/// An order for live run `row`, answered with the event that records it,
/// as the worker answers it.
pub async fn order(s: &AppState, row: &RunRow, body: &str) -> ApiResult<Response> {
    if !row.status.is_active() {
        return Err(ended(row.id, row.status));
    }
    let reply = ask(s, row, CommandKind::Order, body).await?;
    if let Some(event) = reply.get("ok") {
        return Ok((StatusCode::OK, Json(event.clone())).into_response());
    }
    if let Some(e) = reply.get("invalid") {
        let text = |k: &str| e[k].as_str().unwrap_or("").to_string();
        return Err(unprocessable(text("message"), &text("field")));
    }
    let status = s.store.run(row.id).await?.map_or(row.status, |r| r.status);
    Err(ended(row.id, status))
}

/// The worker's reply to an order: the event, a refusal, or the run's end.
pub fn order_reply(outcome: Result<Event, Refusal>) -> Value {
    match outcome {
        Ok(event) => json!({ "ok": event }),
        Err(Refusal::Invalid(e)) => {
            json!({ "invalid": { "message": e.message, "field": e.field } })
        }
        Err(Refusal::NotLive | Refusal::Ended) => json!({ "ended": true }),
    }
}

/// A vehicle's report (the body of `POST .../telemetry`, or a WebSocket
/// `telemetry` frame's fields) for external session `row`, taken or
/// refused by its worker; `Err` when the worker did not answer.
pub async fn report(
    s: &AppState,
    row: &RunRow,
    body: &str,
) -> ApiResult<Result<TelemetryAck, Refused>> {
    if row.status != RunStatus::Running {
        return Ok(Err(Refused {
            reason: Reason::NotRunning,
            message: format!("run {} is {}: no reports are taken", row.id, row.status),
            field: None,
        }));
    }
    let reply = ask(s, row, CommandKind::Telemetry, body).await?;
    let broken = || ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error");
    if let Some(ack) = reply.get("ack") {
        return Ok(Ok(
            serde_json::from_value(ack.clone()).map_err(|_| broken())?
        ));
    }
    let r = reply.get("refused").ok_or_else(broken)?;
    // The wire names a malformed report `invalid`; its status tells them
    // apart.
    let reason = if r["status"].as_u64() == Some(400) {
        Reason::Malformed
    } else {
        serde_json::from_value(r["reason"].clone()).map_err(|_| broken())?
    };
    Ok(Err(Refused {
        reason,
        message: r["message"].as_str().unwrap_or("").to_string(),
        field: r["field"].as_str().map(String::from),
    }))
}

/// The worker's reply to a report.
pub fn report_reply(outcome: &Result<TelemetryAck, Refused>) -> Value {
    match outcome {
        Ok(ack) => json!({ "ack": ack }),
        Err(r) => json!({ "refused": {
            "status": refusal_status(r.reason).as_u16(),
            "reason": r.reason,
            "message": r.message,
            "field": r.field,
        }}),
    }
}

/// The latest plan of external session `row` as its worker stored it,
/// once its step is past `after` (waiting up to `limit`, or less if the
/// run ends): `None` while there is none.
pub async fn plan(
    s: &AppState,
    row: &RunRow,
    after: Option<u32>,
    limit: Duration,
) -> ApiResult<Option<Arc<Plan>>> {
    let mut news = s.news.as_ref().map(|n| n.subscribe());
    let until = Instant::now() + limit;
    loop {
        let stored = s.store.plan(row.id).await?;
        let past = stored
            .as_ref()
            .is_some_and(|(step, _)| after.is_none_or(|k| *step > k));
        let over = Instant::now() >= until
            || !s
                .store
                .run(row.id)
                .await?
                .is_some_and(|r| r.status.is_active());
        if past || over {
            return Ok(stored
                .map(|(_, body)| serde_json::from_str::<Plan>(&body).map(Arc::new))
                .transpose()
                .map_err(StoreError::from)?);
        }
        let left = until.saturating_duration_since(Instant::now());
        hear(&mut news, row.id, left.min(POLL * 4)).await;
    }
}

/// What an API server shows of a live run a worker simulates, as the
/// worker last stored it (table `live_state`): after every order and
/// report it applies, and at every heartbeat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiveState {
    pub paused: bool,
    pub speed: f64,
    pub session: Option<SessionStatus>,
}

impl LiveState {
    pub fn of(control: &RunControl) -> LiveState {
        let (paused, speed) = control.pacing();
        LiveState {
            paused,
            speed,
            session: control.session.as_ref().map(|x| x.status()),
        }
    }
}

/// Stores live run `run`'s state for the API servers (a worker).
pub async fn store_live_state(s: &AppState, run: i64) {
    let Some(control) = s.runner.control(run).filter(|c| c.live) else {
        return;
    };
    let text = serde_json::to_string(&LiveState::of(&control)).expect("states serialise");
    if let Err(e) = s.store.set_live_state(run, &text).await {
        tracing::warn!(run, error = %e, "could not store the run's live state");
    }
}
