//! External-world sessions over REST: telemetry in, plans out, and the
//! stored inputs that re-plan a session offline.

use std::sync::Arc;

use axum::Json;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use crate::protocol::frames::{Plan, Telemetry, UavNext};
use crate::protocol::rest::{Reason, StoredInput, TelemetryAccepted};
use crate::protocol::{UavStatus, World};
use crate::server::cluster::Role;
use crate::server::error::{ApiError, Body};
use crate::server::limits::NEXT_WAIT;
use crate::server::lookup::{ApiResult, parse, stored_run};
use crate::server::remote;
use crate::server::session::Refused;
use crate::server::state::AppState;

/// The report in `body`, or why it does not parse (a refusal the session
/// counts as invalid).
pub fn report(body: &str) -> Result<Telemetry, Refused> {
    parse::<Telemetry>(body).map_err(|e| Refused {
        reason: if e.status == StatusCode::BAD_REQUEST {
            Reason::Malformed
        } else {
            Reason::Invalid
        },
        message: e.message,
        field: e.field,
    })
}

/// 409 unless the stored run is an external session.
fn external(row: &crate::store::RunRow, what: &str) -> ApiResult<()> {
    if row.world == World::External {
        return Ok(());
    }
    Err(ApiError::new(
        StatusCode::CONFLICT,
        format!("run {} is not an external-world session: it {what}", row.id),
    ))
}

/// `POST /api/runs/{id}/telemetry`: one vehicle's report for a step.
pub async fn post(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    Body(body): Body,
) -> ApiResult<Response> {
    let row = stored_run(&s, &raw).await?;
    external(&row, "takes no telemetry")?;
    let ack = if s.role == Role::Api {
        remote::report(&s, &row, &body).await??
    } else {
        s.runner.report(row.id, report(&body))?
    };
    Ok((
        StatusCode::ACCEPTED,
        Json(TelemetryAccepted {
            accepted: true,
            ack,
        }),
    )
        .into_response())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NextQuery {
    /// Wait (up to 20 s) for a plan of a step after this one.
    #[serde(default)]
    after: Option<u32>,
}

/// The latest plan frame of external session `raw`, or why there is none.
async fn latest_plan(s: &AppState, raw: &str, after: Option<u32>) -> ApiResult<Arc<Plan>> {
    let row = stored_run(s, raw).await?;
    external(&row, "has no plans to follow")?;
    let none = |what: &str| {
        ApiError::new(
            StatusCode::CONFLICT,
            format!("run {} is {}: {what}", row.id, row.status),
        )
    };
    if s.role == Role::Api {
        // A worker runs it: the plan it stored with its latest step.
        if !row.status.is_active() {
            return Err(none("no plans to follow"));
        }
        let wait = if after.is_some() {
            NEXT_WAIT
        } else {
            std::time::Duration::ZERO
        };
        return remote::plan(s, &row, after, wait)
            .await?
            .ok_or_else(|| none("no plans yet"));
    }
    let session = s.runner.control(row.id).and_then(|c| c.session.clone());
    let Some(session) = session else {
        return Err(none("no plans to follow"));
    };
    let plan = match after {
        Some(k) => match session.plan_after(k, NEXT_WAIT).await {
            Some(p) => Some(p),
            None => session.plan(),
        },
        None => session.plan(),
    };
    plan.ok_or_else(|| none("no plans yet"))
}

/// `GET /api/runs/{id}/next[?after=K]`: the latest `plan` frame.
pub async fn run_next(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<NextQuery>, QueryRejection>,
) -> ApiResult<Response> {
    use crate::protocol::Outgoing;
    let Query(q) = q?;
    let plan = latest_plan(&s, &raw, q.after).await?;
    Ok((
        [(axum::http::header::CONTENT_TYPE, "application/json")],
        plan.to_text(),
    )
        .into_response())
}

/// `GET /api/runs/{id}/uavs/{uav}/next`: one vehicle's next search point,
/// planned sequence and mission item.
pub async fn uav_next(
    State(s): State<AppState>,
    Path((raw, uav)): Path<(String, String)>,
) -> ApiResult<Json<UavNext>> {
    let plan = latest_plan(&s, &raw, None).await?;
    let id = uav.parse::<u32>().ok();
    let entry = plan
        .uavs
        .iter()
        .find(|u| Some(u.uav) == id)
        .cloned()
        .ok_or_else(|| ApiError::not_found(format!("UAV {uav:?} of run {raw}")))?;
    if entry.status != UavStatus::Active {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "UAV {uav} is {}: it has no next point{}",
                entry.status,
                if entry.status == UavStatus::Silent {
                    " until it reports again"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(Json(UavNext {
        uav: entry,
        run: plan.run,
        step: plan.step,
        t: plan.t,
    }))
}

/// `GET /api/runs/{id}/inputs`: an external session's stored input of
/// every step (what re-plans it offline, with the mission, the seed and
/// the command events); empty for other runs.
pub async fn inputs(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<Vec<StoredInput>>> {
    let row = stored_run(&s, &raw).await?;
    Ok(Json(s.store.inputs(row.id).await?))
}
