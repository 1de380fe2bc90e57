//! `POST /api/runs/{id}/commands`: one order to a live run.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use super::runs::check_speed;
use super::unprocessable;
use std::time::{Duration, Instant};

use crate::protocol::rest::{Order, OrderError, Pacing};
use crate::protocol::{Mode, RunStatus};
use crate::server::cluster::Role;
use crate::server::control::Refusal;
use crate::server::error::{ApiError, Body};
use crate::server::lookup::{ApiResult, stored_run};
use crate::server::state::AppState;
use crate::store::RunRow;

/// The body as an order, parsed once.
fn order(body: &str) -> ApiResult<Order> {
    let order = Order::parse(body).map_err(|e| match e {
        OrderError::Malformed(m) => ApiError::bad_request(m),
        OrderError::NoKind => unprocessable("a command needs a string kind", "kind"),
        OrderError::Invalid { message, field } => unprocessable(message, &field),
    })?;
    if let Order::Pacing(Pacing::SetSpeed { speed }) = order {
        check_speed(speed)?;
    }
    Ok(order)
}

/// Answers with the event that records the order.
pub async fn run_command(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    Body(body): Body,
) -> ApiResult<Response> {
    let row = stored_run(&s, &raw).await?;
    let order = order(&body)?;
    if row.mode != Mode::Live {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!("run {} is a batch run; commands are for live runs", row.id),
        ));
    }
    if s.role == Role::Api {
        return remote(&s, &row, &body).await;
    }
    match s.runner.order(row.id, order).await {
        Ok(event) => Ok((StatusCode::OK, Json(event)).into_response()),
        Err(Refusal::Invalid(e)) => Err(unprocessable(e.message, &e.field)),
        Err(Refusal::NotLive | Refusal::Ended) => {
            let status = s.store.run(row.id).await?.map_or(row.status, |r| r.status);
            Err(ApiError::new(
                StatusCode::CONFLICT,
                format!(
                    "run {} is {status}; commands need a queued or running live run",
                    row.id
                ),
            ))
        }
    }
}

/// How long an API server waits for a worker to answer an order.
const REPLY_WAIT: Duration = Duration::from_secs(10);

/// An order for a live run a worker simulates (an API server): stored for
/// the worker, answered as the worker answers it.
async fn remote(s: &AppState, row: &RunRow, body: &str) -> ApiResult<Response> {
    let ended = |status: RunStatus| {
        ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "run {} is {status}; commands need a queued or running live run",
                row.id
            ),
        )
    };
    if !row.status.is_active() {
        return Err(ended(row.status));
    }
    let mut replies = s.replies.as_ref().map(|r| r.subscribe());
    let id = s.store.submit_command(row.id, body).await?;
    let until = Instant::now() + REPLY_WAIT;
    let reply = loop {
        if let Some(reply) = s.store.command_reply(id).await? {
            break reply;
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
        let wait = async {
            match replies.as_mut() {
                Some(rx) => loop {
                    match rx.recv().await {
                        Ok(answered) if answered != id => {}
                        _ => return,
                    }
                },
                None => std::future::pending().await,
            }
        };
        let _ = tokio::time::timeout(Duration::from_millis(250), wait).await;
    };
    let reply: serde_json::Value = serde_json::from_str(&reply)
        .map_err(|_| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error"))?;
    if let Some(event) = reply.get("ok") {
        return Ok((StatusCode::OK, Json(event.clone())).into_response());
    }
    if let Some(e) = reply.get("invalid") {
        let text = |k: &str| e[k].as_str().unwrap_or("").to_string();
        return Err(unprocessable(text("message"), &text("field")));
    }
    let status = s.store.run(row.id).await?.map_or(row.status, |r| r.status);
    Err(ended(status))
}
