//! `POST /api/runs/{id}/commands`: one order to a live run.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use super::runs::check_speed;
use super::unprocessable;

use crate::protocol::Mode;
use crate::protocol::rest::{Order, OrderError, Pacing};
use crate::server::cluster::Role;
use crate::server::control::Refusal;
use crate::server::error::{ApiError, Body};
use crate::server::lookup::{ApiResult, stored_run};
use crate::server::state::AppState;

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
        return crate::server::remote::order(&s, &row, &body).await;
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
