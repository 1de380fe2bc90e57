//! The REST handlers.

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use serde_json::{Value, json};

use super::AppState;
use super::error::ApiError;
use crate::mission::{Mission, scenarios};
use crate::store::{NewRun, RunFilter};

type ApiResult<T> = Result<T, ApiError>;

pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/health", get(health))
        .route("/scenarios", get(list_scenarios))
        .route("/scenarios/{name}", get(get_scenario))
        .route("/missions", get(list_missions).post(create_mission))
        .route("/missions/{id}", get(get_mission))
        .route("/runs", get(list_runs).post(create_run))
        .route("/runs/{id}", get(get_run))
        .route("/runs/{id}/cancel", post(cancel_run))
        .route("/runs/{id}/metrics", get(run_metrics))
        .route("/runs/{id}/events", get(run_events))
        .route("/runs/{id}/tracks", get(run_tracks))
        .route("/experiments", post(create_experiment))
        .route("/experiments/{id}", get(get_experiment))
}

/// The OpenAPI document, embedded at build time.
pub async fn openapi() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "application/yaml")],
        include_str!("../../openapi.yaml"),
    )
}

pub async fn not_found() -> ApiError {
    ApiError::new(StatusCode::NOT_FOUND, "no such route")
}

fn id(raw: &str, what: &str) -> ApiResult<i64> {
    raw.parse::<i64>()
        .ok()
        .filter(|v| *v > 0)
        .ok_or_else(|| ApiError::not_found(format!("{what} {raw:?}")))
}

/// The stored run a path names, or 404.
async fn stored_run(s: &AppState, raw: &str) -> ApiResult<crate::store::RunRow> {
    let id = id(raw, "run")?;
    s.store
        .run(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("run {id}")))
}

fn parse<T: serde::de::DeserializeOwned>(body: &str) -> ApiResult<T> {
    let mut de = serde_json::Deserializer::from_str(body);
    let v: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let status = if inner.is_syntax() || inner.is_eof() {
            StatusCode::BAD_REQUEST
        } else {
            StatusCode::UNPROCESSABLE_ENTITY
        };
        ApiError::new(status, inner.to_string()).field(if field == "." {
            String::new()
        } else {
            field
        })
    })?;
    de.end()
        .map_err(|e| ApiError::bad_request(format!("trailing characters: {e}")))?;
    Ok(v)
}

async fn health() -> Json<Value> {
    Json(json!({"status": "ok", "version": env!("CARGO_PKG_VERSION")}))
}

async fn list_scenarios() -> ApiResult<Json<Value>> {
    let list = scenarios::NAMES
        .iter()
        .map(|n| {
            let m = scenarios::scenario(n)?;
            Ok(json!({"name": n, "description": m.description, "variants": m.variant_names()}))
        })
        .collect::<Result<Vec<_>, crate::mission::MissionError>>()?;
    Ok(Json(Value::Array(list)))
}

async fn get_scenario(Path(name): Path<String>) -> ApiResult<Json<Value>> {
    scenarios::document(&name)
        .map(Json)
        .ok_or_else(|| ApiError::not_found(format!("scenario {name:?}")))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Page {
    #[serde(default = "default_limit")]
    limit: i64,
    #[serde(default)]
    offset: i64,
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

/// Malformed JSON is a 400; a well-formed document that is not a valid
/// mission is a 422 naming the field.
fn well_formed(body: &str) -> ApiResult<()> {
    serde_json::from_str::<serde::de::IgnoredAny>(body)
        .map(|_| ())
        .map_err(|e| ApiError::bad_request(format!("malformed JSON: {e}")))
}

async fn create_mission(State(s): State<AppState>, body: String) -> ApiResult<Response> {
    well_formed(&body)?;
    let mission = Mission::from_json(&body)?;
    let doc = serde_json::to_string(&mission).expect("missions serialise");
    let id = s.store.insert_mission(&mission.name, &doc).await?;
    Ok((
        StatusCode::CREATED,
        Json(json!({"id": id, "name": mission.name})),
    )
        .into_response())
}

async fn list_missions(
    State(s): State<AppState>,
    q: Result<Query<Page>, QueryRejection>,
) -> ApiResult<Json<Value>> {
    let Query(p) = q?;
    let (limit, offset) = page(p.limit, p.offset)?;
    let rows = s.store.missions(limit, offset).await?;
    Ok(Json(Value::Array(
        rows.into_iter()
            .map(|m| json!({"id": m.id, "name": m.name, "created_at": m.created_at}))
            .collect(),
    )))
}

async fn get_mission(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Json<Value>> {
    let id = id(&raw, "mission")?;
    let m = s
        .store
        .mission(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("mission {id}")))?;
    Ok(Json(serde_json::to_value(m).expect("rows serialise")))
}

/// `POST /api/runs`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRequest {
    #[serde(default)]
    mission_id: Option<i64>,
    #[serde(default)]
    mission: Option<Value>,
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    variant: Option<String>,
    #[serde(default)]
    seed: u64,
    #[serde(default = "default_mode")]
    mode: String,
    #[serde(default = "default_speed")]
    speed: f64,
    #[serde(default)]
    duration: Option<f64>,
}

fn default_mode() -> String {
    "batch".into()
}

fn default_speed() -> f64 {
    1.0
}

async fn create_run(State(s): State<AppState>, body: String) -> ApiResult<Response> {
    let req: RunRequest = parse(&body)?;
    match req.mode.as_str() {
        "batch" => {}
        "live" => {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "live runs are not available in this version",
            )
            .field("mode"));
        }
        _ => {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "mode must be batch or live",
            )
            .field("mode"));
        }
    }
    if !(req.speed.is_finite() && req.speed > 0.0 && req.speed <= 1000.0) {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "speed must lie in (0, 1000]",
        )
        .field("speed"));
    }
    let base = source(&s, req.mission_id, &req.mission, &req.scenario).await?;
    let resolved = crate::experiment::resolve(&base, req.variant.as_deref(), req.duration)
        .map_err(ApiError::from)?;
    if s.runner.reserve().is_err() {
        let mut e = ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "too many runs queued; retry later",
        );
        e.retry_after = Some(5);
        return Err(e);
    }
    let new = NewRun {
        mission_id: req.mission_id,
        scenario: req.scenario.clone(),
        variant: req.variant.clone(),
        seed: req.seed,
        mode: req.mode.clone(),
        speed: req.speed,
        steps_total: resolved.steps(),
        mission: serde_json::to_string(&resolved).expect("missions serialise"),
    };
    let id = match s.store.insert_run(&new).await {
        Ok(id) => id,
        Err(e) => {
            s.runner.release();
            return Err(e.into());
        }
    };
    s.runner.start(id, resolved, req.seed);
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "status": "queued"})),
    )
        .into_response())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunQuery {
    #[serde(default)]
    mission_id: Option<i64>,
    #[serde(default)]
    status: Option<String>,
    #[serde(default = "default_limit")]
    limit: i64,
    #[serde(default)]
    offset: i64,
}

const STATUSES: [&str; 6] = [
    "queued",
    "running",
    "done",
    "failed",
    "cancelled",
    "interrupted",
];

async fn list_runs(
    State(s): State<AppState>,
    q: Result<Query<RunQuery>, QueryRejection>,
) -> ApiResult<Json<Value>> {
    let Query(q) = q?;
    let (limit, offset) = page(q.limit, q.offset)?;
    if let Some(st) = &q.status {
        if !STATUSES.contains(&st.as_str()) {
            return Err(
                ApiError::bad_request(format!("status must be one of {STATUSES:?}"))
                    .field("status"),
            );
        }
    }
    let rows = s
        .store
        .runs(&RunFilter {
            mission_id: q.mission_id,
            status: q.status,
            limit,
            offset,
        })
        .await?;
    Ok(Json(serde_json::to_value(rows).expect("rows serialise")))
}

fn with_progress(row: crate::store::RunRow) -> Value {
    let progress = if row.steps_total > 0 {
        row.steps_done as f64 / row.steps_total as f64
    } else {
        1.0
    };
    let mut v = serde_json::to_value(row).expect("rows serialise");
    v["progress"] = json!(progress);
    v
}

async fn get_run(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Json<Value>> {
    Ok(Json(with_progress(stored_run(&s, &raw).await?)))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsQuery {
    #[serde(default)]
    format: Option<String>,
}

async fn run_metrics(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    headers: HeaderMap,
    q: Result<Query<MetricsQuery>, QueryRejection>,
) -> ApiResult<Response> {
    let Query(q) = q?;
    let id = stored_run(&s, &raw).await?.id;
    let csv = match q.format.as_deref() {
        Some("csv") => true,
        Some("json") => false,
        Some(other) => {
            return Err(ApiError::bad_request(format!(
                "format must be json or csv, not {other:?}"
            ))
            .field("format"));
        }
        None => headers
            .get(header::ACCEPT)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|a| a.contains("text/csv")),
    };
    let series = s.store.metrics(id).await?;
    if csv {
        let body = crate::cli::series_csv(&series);
        return Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], body).into_response());
    }
    Ok(Json(json!({"run": id, "series": series})).into_response())
}

async fn cancel_run(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Response> {
    let row = stored_run(&s, &raw).await?;
    let id = row.id;
    if !matches!(row.status.as_str(), "queued" | "running") || !s.runner.cancel(id) {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "run {id} is {}; only queued and running runs can be cancelled",
                row.status
            ),
        ));
    }
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "status": "cancelling"})),
    )
        .into_response())
}

async fn run_events(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Json<Value>> {
    let id = stored_run(&s, &raw).await?.id;
    Ok(Json(Value::Array(s.store.events(id).await?)))
}

/// `GET /api/runs/{id}/tracks`: each UAV's flown track as a GeoJSON
/// (RFC 7946) LineString in lon/lat from the mission's origin (or
/// [`GeoOrigin::DEFAULT`](crate::mission::GeoOrigin::DEFAULT)), while it
/// was active.
async fn run_tracks(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Response> {
    let id = id(&raw, "run")?;
    let doc = s
        .store
        .run_mission(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("run {id}")))?;
    let mission: Mission = serde_json::from_str(&doc).map_err(|e| {
        tracing::error!(run = id, error = %e, "stored mission does not parse");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error")
    })?;
    let origin = mission
        .area
        .origin
        .unwrap_or(crate::mission::GeoOrigin::DEFAULT);
    let series = s.store.metrics(id).await?;
    let mut tracks: std::collections::BTreeMap<u32, (String, Vec<[f64; 2]>)> = Default::default();
    for step in &series {
        for u in step.uavs.iter().filter(|u| u.active) {
            let e = tracks
                .entry(u.id)
                .or_insert_with(|| (u.vehicle_type.clone(), Vec::new()));
            e.1.push(origin.lon_lat(u.x, u.y));
        }
    }
    let features: Vec<Value> = tracks
        .into_iter()
        .map(|(uav, (kind, coords))| {
            json!({
                "type": "Feature",
                "properties": {"uav": uav, "type": kind, "points": coords.len()},
                "geometry": {"type": "LineString", "coordinates": coords},
            })
        })
        .collect();
    let body = json!({"type": "FeatureCollection", "features": features});
    Ok((
        [(header::CONTENT_TYPE, "application/geo+json")],
        body.to_string(),
    )
        .into_response())
}

/// Most runs per variant an experiment over the API may ask for.
pub const MAX_EXPERIMENT_RUNS: usize = 100;

/// `POST /api/experiments`.
#[derive(Debug, serde::Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentRequest {
    #[serde(default)]
    mission_id: Option<i64>,
    #[serde(default)]
    mission: Option<Value>,
    #[serde(default)]
    scenario: Option<String>,
    /// Default: every variant of the mission (or the mission itself).
    #[serde(default)]
    variants: Vec<String>,
    #[serde(default = "default_runs")]
    runs: usize,
    #[serde(default)]
    seed_base: u64,
    #[serde(default)]
    duration: Option<f64>,
}

fn default_runs() -> usize {
    10
}

/// The mission a request names (exactly one of the three sources).
async fn source(
    s: &AppState,
    mission_id: Option<i64>,
    mission: &Option<Value>,
    scenario: &Option<String>,
) -> ApiResult<Mission> {
    let given = [mission_id.is_some(), mission.is_some(), scenario.is_some()];
    if given.iter().filter(|g| **g).count() != 1 {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "give exactly one of mission_id, mission and scenario",
        ));
    }
    if let Some(mid) = mission_id {
        let row = s.store.mission(mid).await?.ok_or_else(|| {
            ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                format!("mission {mid} not found"),
            )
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
            ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.message).field(field)
        });
    }
    let name = scenario.as_deref().expect("one source is given");
    scenarios::scenario(name)
        .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.message).field("scenario"))
}

async fn create_experiment(State(s): State<AppState>, body: String) -> ApiResult<Response> {
    let req: ExperimentRequest = parse(&body)?;
    let mission = source(&s, req.mission_id, &req.mission, &req.scenario).await?;
    if !(1..=MAX_EXPERIMENT_RUNS).contains(&req.runs) {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("runs must lie in 1..={MAX_EXPERIMENT_RUNS}"),
        )
        .field("runs"));
    }
    let variants = if req.variants.is_empty() {
        mission.variant_names()
    } else {
        req.variants.clone()
    };
    if variants.len() > 16 {
        return Err(
            ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "at most 16 variants")
                .field("variants"),
        );
    }
    for v in &variants {
        crate::experiment::resolve(&mission, Some(v), req.duration).map_err(ApiError::from)?;
    }
    let spec = crate::experiment::ExperimentSpec {
        mission,
        variants,
        runs: req.runs,
        seed_base: req.seed_base,
        duration: req.duration,
    };
    if s.runner.reserve().is_err() {
        let mut e = ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "too much work queued; retry later",
        );
        e.retry_after = Some(5);
        return Err(e);
    }
    let total = (req.runs * spec.variants.len().max(1)) as i64;
    let request = serde_json::to_string(&req).expect("requests serialise");
    let id = match s.store.insert_experiment(&request, total).await {
        Ok(id) => id,
        Err(e) => {
            s.runner.release();
            return Err(e.into());
        }
    };
    s.runner.start_experiment(id, spec);
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "status": "queued"})),
    )
        .into_response())
}

async fn get_experiment(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<Value>> {
    let id = id(&raw, "experiment")?;
    s.store
        .experiment(id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found(format!("experiment {id}")))
}
