//! Monte Carlo experiments: create, list, show, and their plots.

use axum::Json;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::{Page, deleted, page, present, reserved, source, unprocessable};
use crate::experiment::{ExperimentSpec, Limits, Plan, plan};
use crate::protocol::ExperimentStatus;
use crate::protocol::rest::{Experiment, ExperimentQueued, ExperimentRow};
use crate::server::error::{ApiError, Body};
use crate::server::lookup::{ApiResult, id, off_thread, parse};
use crate::server::state::AppState;

/// `POST /api/experiments`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentRequest {
    // Absent, not null, when not given: the stored request reads back
    // (a worker rebuilds the experiment from it), and null is refused.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    mission_id: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mission: Option<serde_json::Value>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    scenario: Option<String>,
    /// Default: every variant of the mission (or the mission itself).
    #[serde(default)]
    variants: Vec<String>,
    #[serde(default = "default_runs")]
    runs: usize,
    #[serde(default)]
    seed_base: u64,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    duration: Option<f64>,
    /// Variant pairs to compare seed by seed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    paired: Vec<PairRequest>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PairRequest {
    a: String,
    b: String,
}

fn default_runs() -> usize {
    10
}

/// The experiment a request asks for, checked by the experiment module
/// against the service's limits ([`Limits::SERVICE`]).
pub(crate) async fn spec(
    s: &AppState,
    req: &ExperimentRequest,
) -> ApiResult<(ExperimentSpec, Plan)> {
    let mission = source(s, req.mission_id, &req.mission, &req.scenario).await?;
    let variants = if req.variants.is_empty() {
        mission.variant_names()
    } else {
        req.variants.clone()
    };
    let spec = ExperimentSpec {
        mission,
        variants,
        runs: req.runs,
        seed_base: req.seed_base,
        duration: req.duration,
        paired: req
            .paired
            .iter()
            .map(|p| (p.a.clone(), p.b.clone()))
            .collect(),
    };
    let plan = plan(&spec, &Limits::SERVICE).map_err(|e| {
        // The service has always said which number is out of range.
        if e.field == "runs" && e.message.starts_with("must lie") {
            unprocessable(format!("runs {}", e.message), "runs")
        } else {
            ApiError::from(e)
        }
    })?;
    Ok((spec, plan))
}

pub async fn create(State(s): State<AppState>, Body(body): Body) -> ApiResult<Response> {
    let req: ExperimentRequest = parse(&body)?;
    let (spec, plan) = spec(&s, &req).await?;
    let total = plan.runs_total(&spec) as i64;
    let request = serde_json::to_string(&req).expect("requests serialise");
    let id = if s.role.simulates() {
        let id = reserved(&s, false, async {
            Ok(s.store.insert_experiment(&request, total, &[]).await?)
        })
        .await?;
        s.runner.start_experiment(id, spec, plan);
        id
    } else {
        // An API server: each run is a job for the workers.
        let jobs = crate::experiment::jobs(&spec, &plan);
        let id = s.store.insert_experiment(&request, total, &jobs).await?;
        crate::server::cluster::queued(&s).await;
        id
    };
    Ok((
        StatusCode::ACCEPTED,
        Json(ExperimentQueued {
            id,
            status: ExperimentStatus::Queued,
        }),
    )
        .into_response())
}

pub async fn list(
    State(s): State<AppState>,
    q: Result<Query<Page>, QueryRejection>,
) -> ApiResult<Json<Vec<ExperimentRow>>> {
    let Query(p) = q?;
    let (limit, offset) = page(p.limit, p.offset)?;
    Ok(Json(s.store.experiments(limit, offset).await?))
}

/// The stored experiment a path names, or 404.
async fn stored(s: &AppState, raw: &str) -> ApiResult<Experiment> {
    let id = id(raw, "experiment")?;
    s.store
        .experiment(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("experiment {id}")))
}

pub async fn get_one(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<Experiment>> {
    let mut x = stored(&s, &raw).await?;
    x.runs_done = match (s.runner.experiment_progress(x.row.id), x.row.status) {
        (Some(n), _) => n as i64,
        (None, ExperimentStatus::Done) => x.row.runs_total,
        // Run by workers, one job per run.
        (None, _) if s.store.is_shared() => s.store.jobs_done(x.row.id).await?,
        _ => 0,
    };
    Ok(Json(x))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotQuery {
    #[serde(default)]
    metric: Option<String>,
}

/// `GET /api/experiments/{id}/plot.svg?metric=...`: one of a finished
/// experiment's plots (`report::experiment_svg`).
pub async fn plot(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<PlotQuery>, QueryRejection>,
) -> ApiResult<Response> {
    let Query(q) = q?;
    let metric = q.metric.unwrap_or_else(|| "uncertainty".to_string());
    let metrics = || {
        crate::report::CURVES
            .iter()
            .chain(crate::report::BARS.iter())
    };
    if !metrics().any(|m| *m == metric) {
        return Err(ApiError::bad_request(format!(
            "metric must be one of {}, not {metric:?}",
            metrics().copied().collect::<Vec<_>>().join(", ")
        ))
        .field("metric"));
    }
    let x = stored(&s, &raw).await?;
    let id = x.row.id;
    if x.row.status != ExperimentStatus::Done {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "experiment {id} is {}: its plots exist once it is done",
                x.row.status
            ),
        ));
    }
    let out: crate::experiment::ExperimentOutput =
        serde_json::from_value(x.result).map_err(|_| {
            ApiError::new(
                StatusCode::CONFLICT,
                format!("experiment {id} was stored by an older version without these figures"),
            )
        })?;
    let svg = off_thread(move || crate::report::experiment_svg(&out, &metric))
        .await?
        .map_err(|e| {
            tracing::error!(error = %e, "a plot failed");
            ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error")
        })?;
    Ok((
        [(header::CONTENT_TYPE, "image/svg+xml; charset=utf-8")],
        svg,
    )
        .into_response())
}

/// `DELETE /api/experiments/{id}`: 409 while it is queued or running.
pub async fn delete(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<StatusCode> {
    let id = id(&raw, "experiment")?;
    deleted(
        s.store.delete_experiment(id).await?,
        &format!("experiment {id}"),
    )
}
