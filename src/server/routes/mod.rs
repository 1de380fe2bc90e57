//! The REST handlers, one module per resource, and the `/api` router.
//!
//! Handlers are thin: they read the request ([`super::lookup`]), check
//! what the service's limits say, and hand work to the store or the
//! [runner](super::runner). The WebSocket stream is [`super::stream`].

mod commands;
mod experiments;
mod exports;
mod missions;
mod runs;
pub(crate) mod telemetry;

use axum::Router;
use axum::http::{StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::{get, post};
use serde::Deserialize;

use super::error::ApiError;
use super::lookup::ApiResult;
use super::state::AppState;
use crate::store::Deletion;

pub(crate) use experiments::spec as experiment_spec;
pub use missions::health;
pub use runs::resume_interrupted;

pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/health", get(missions::health))
        .route("/cluster", get(missions::cluster))
        .route("/scenarios", get(missions::list_scenarios))
        .route("/scenarios/{name}", get(missions::get_scenario))
        .route(
            "/scenarios/{name}/features.geojson",
            get(missions::scenario_features),
        )
        .route("/missions", get(missions::list).post(missions::create))
        .route("/missions/import", post(missions::import))
        .route(
            "/missions/{id}",
            get(missions::get_one).delete(missions::delete),
        )
        .route(
            "/missions/{id}/features.geojson",
            get(missions::mission_features),
        )
        .route("/runs", get(runs::list).post(runs::create))
        .route("/runs/{id}", get(runs::get_one).delete(runs::delete))
        .route("/runs/{id}/cancel", post(runs::cancel))
        .route("/runs/{id}/resume", post(runs::resume))
        .route("/runs/{id}/commands", post(commands::run_command))
        .route("/runs/{id}/stream", get(super::stream::upgrade))
        .route("/runs/{id}/uavs/{uav}/plan", get(exports::uav_plan))
        .route("/runs/{id}/telemetry", post(telemetry::post))
        .route("/runs/{id}/next", get(telemetry::run_next))
        .route("/runs/{id}/mission", get(runs::mission))
        .route("/runs/{id}/inputs", get(telemetry::inputs))
        .route("/runs/{id}/uavs/{uav}/next", get(telemetry::uav_next))
        .route("/runs/{id}/metrics", get(exports::metrics))
        .route("/runs/{id}/events", get(exports::events))
        .route("/runs/{id}/tracks", get(exports::tracks))
        .route("/runs/{id}/area.geojson", get(exports::area))
        .route("/runs/{id}/maps/{file}", get(exports::map))
        .route(
            "/experiments",
            get(experiments::list).post(experiments::create),
        )
        .route(
            "/experiments/{id}",
            get(experiments::get_one).delete(experiments::delete),
        )
        .route("/experiments/{id}/plot.svg", get(experiments::plot))
}

/// The OpenAPI document, embedded at build time.
pub async fn openapi() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "application/yaml")],
        include_str!("../../../openapi.yaml"),
    )
}

pub async fn not_found() -> ApiError {
    ApiError::new(StatusCode::NOT_FOUND, "no such route")
}

/// `?limit=&offset=` of a listing.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Page {
    #[serde(default = "default_limit")]
    limit: i64,
    #[serde(default)]
    offset: i64,
}

/// A GeoJSON body (RFC 7946's media type).
fn geojson(body: String) -> axum::response::Response {
    ([(header::CONTENT_TYPE, "application/geo+json")], body).into_response()
}

fn default_limit() -> i64 {
    100
}

fn page(limit: i64, offset: i64) -> ApiResult<(i64, i64)> {
    if !(1..=1000).contains(&limit) {
        return Err(ApiError::bad_request("limit must lie in 1..=1000").field("limit"));
    }
    if offset < 0 {
        return Err(ApiError::bad_request("offset must be >= 0").field("offset"));
    }
    Ok((limit, offset))
}

/// An optional field that, when given, must hold a value: `null` is
/// refused (422) rather than read as absent, as the schema says.
fn present<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(d).map(Some)
}

/// A 422 naming `field`.
pub(crate) fn unprocessable(message: impl Into<String>, field: &str) -> ApiError {
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, message).field(field)
}

/// The answer to a deletion of `what` (`"run 3"`): 204 when it is done,
/// 404 when there was nothing, 409 saying what holds it otherwise.
fn deleted(d: Deletion, what: &str) -> ApiResult<StatusCode> {
    let conflict = |m: String| Err(ApiError::new(StatusCode::CONFLICT, m));
    match d {
        Deletion::Deleted { runs } => {
            tracing::info!(runs, "{what} deleted");
            Ok(StatusCode::NO_CONTENT)
        }
        Deletion::NotFound => Err(ApiError::not_found(what)),
        Deletion::Active(status) => conflict(format!(
            "{what} is {status}: only what has ended can be deleted"
        )),
        Deletion::ActiveRuns(ids) => {
            let ids: Vec<String> = ids.iter().map(|i| format!("run {i}")).collect();
            conflict(format!(
                "{what} has runs still queued or running ({}); cancel them or let them end \
                 first: a cascade never deletes those",
                ids.join(", ")
            ))
        }
        Deletion::InUse(n) => conflict(format!(
            "{what} is used by {n} stored run(s); delete them first, or add ?cascade=true to \
             delete them with it"
        )),
    }
}

/// Takes a place of its kind for a run (a live session, or a worker
/// place for batch work; or answers 429 with `Retry-After`) and does
/// `work`, which records what will use it; gives the place back when
/// `work` fails.
async fn reserved<T>(
    s: &AppState,
    live: bool,
    work: impl Future<Output = ApiResult<T>>,
) -> ApiResult<T> {
    s.runner.reserve(live).map_err(|_| {
        let message = if live {
            "too many live sessions; retry later"
        } else {
            "too much work queued; retry later"
        };
        let mut e = ApiError::new(StatusCode::TOO_MANY_REQUESTS, message);
        e.retry_after = Some(5);
        e
    })?;
    let done = work.await;
    if done.is_err() {
        s.runner.release(live);
    }
    done
}

/// The mission a request names (exactly one of the three sources).
async fn source(
    s: &AppState,
    mission_id: Option<i64>,
    mission: &Option<serde_json::Value>,
    scenario: &Option<String>,
) -> ApiResult<crate::mission::Mission> {
    use crate::mission::{Mission, scenarios};
    let given = [mission_id.is_some(), mission.is_some(), scenario.is_some()];
    if given.iter().filter(|g| **g).count() != 1 {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "give exactly one of mission_id, mission and scenario",
        ));
    }
    if let Some(mid) = mission_id {
        let row = s.store.mission(mid).await?.ok_or_else(|| {
            ApiError::new(StatusCode::NOT_FOUND, format!("mission {mid} not found"))
                .field("mission_id")
        })?;
        return Ok(crate::mission::from_value(row.mission)?);
    }
    if let Some(doc) = mission {
        return Mission::from_json(&doc.to_string()).map_err(|e| {
            let field = if e.field.is_empty() {
                "mission".to_string()
            } else {
                format!("mission.{}", e.field)
            };
            unprocessable(e.message, &field)
        });
    }
    let name = scenario.as_deref().expect("one source is given");
    scenarios::scenario(name).map_err(|e| unprocessable(e.message, "scenario"))
}
