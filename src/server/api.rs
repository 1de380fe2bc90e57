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
use super::error::{ApiError, Body};
use super::runner::{Job, Order, Refusal};
use super::session::{Accepted, ExternalSpec, Refused, Telemetry};
use crate::mission::{Command, Mission, scenarios};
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
        .route("/runs/{id}/resume", post(resume_run))
        .route("/runs/{id}/commands", post(run_command))
        .route("/runs/{id}/stream", get(super::stream::upgrade))
        .route("/runs/{id}/uavs/{uav}/plan", get(uav_plan))
        .route("/runs/{id}/telemetry", post(post_telemetry))
        .route("/runs/{id}/next", get(run_next))
        .route("/runs/{id}/mission", get(run_mission))
        .route("/runs/{id}/inputs", get(run_inputs))
        .route("/runs/{id}/uavs/{uav}/next", get(uav_next))
        .route("/runs/{id}/metrics", get(run_metrics))
        .route("/runs/{id}/events", get(run_events))
        .route("/runs/{id}/tracks", get(run_tracks))
        .route(
            "/experiments",
            get(list_experiments).post(create_experiment),
        )
        .route("/experiments/{id}", get(get_experiment))
        .route("/experiments/{id}/plot.svg", get(experiment_plot))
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
pub(super) async fn stored_run(s: &AppState, raw: &str) -> ApiResult<crate::store::RunRow> {
    let id = id(raw, "run")?;
    s.store
        .run(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("run {id}")))
}

pub(super) fn parse<T: serde::de::DeserializeOwned>(body: &str) -> ApiResult<T> {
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

async fn create_mission(State(s): State<AppState>, Body(body): Body) -> ApiResult<Response> {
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

/// An optional field that, when given, must hold a value: `null` is
/// refused (422) rather than read as absent, as the schema says.
fn present<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(d).map(Some)
}

/// `POST /api/runs`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRequest {
    #[serde(default, deserialize_with = "present")]
    mission_id: Option<i64>,
    #[serde(default)]
    mission: Option<Value>,
    #[serde(default, deserialize_with = "present")]
    scenario: Option<String>,
    #[serde(default, deserialize_with = "present")]
    variant: Option<String>,
    #[serde(default)]
    seed: u64,
    #[serde(default = "default_mode")]
    mode: String,
    #[serde(default = "default_speed")]
    speed: f64,
    #[serde(default, deserialize_with = "present")]
    duration: Option<f64>,
    /// `simulated` (default) or `external`: a live planning session for
    /// vehicles that report telemetry.
    #[serde(default = "default_world")]
    world: String,
    /// External sessions: seconds of silence before a vehicle is lost.
    #[serde(default, deserialize_with = "present")]
    heartbeat_timeout: Option<f64>,
}

fn default_world() -> String {
    "simulated".into()
}

/// Slowest and fastest pacing a live run may ask for (times real time).
pub const MIN_SPEED: f64 = 0.01;
pub const MAX_SPEED: f64 = 1000.0;

fn check_speed(speed: f64) -> ApiResult<()> {
    if (MIN_SPEED..=MAX_SPEED).contains(&speed) {
        Ok(())
    } else {
        Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("speed must lie in [{MIN_SPEED}, {MAX_SPEED}]"),
        )
        .field("speed"))
    }
}

/// Takes a worker place (or answers 429 with `Retry-After`) and does
/// `work`, which records what will use it; gives the place back when
/// `work` fails.
async fn reserved<T>(s: &AppState, work: impl Future<Output = ApiResult<T>>) -> ApiResult<T> {
    s.runner.reserve().map_err(|_| {
        let mut e = ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too much work queued; retry later",
        );
        e.retry_after = Some(5);
        e
    })?;
    let done = work.await;
    if done.is_err() {
        s.runner.release();
    }
    done
}

fn default_mode() -> String {
    "batch".into()
}

fn default_speed() -> f64 {
    1.0
}

async fn create_run(State(s): State<AppState>, Body(body): Body) -> ApiResult<Response> {
    let req: RunRequest = parse(&body)?;
    match req.mode.as_str() {
        "batch" | "live" => {}
        _ => {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "mode must be batch or live",
            )
            .field("mode"));
        }
    }
    check_speed(req.speed)?;
    let external = match req.world.as_str() {
        "simulated" => {
            if req.heartbeat_timeout.is_some() {
                return Err(ApiError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "heartbeat_timeout is for external-world sessions",
                )
                .field("heartbeat_timeout"));
            }
            false
        }
        "external" if req.mode == "live" => true,
        "external" => {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "an external world needs mode live",
            )
            .field("world"));
        }
        _ => {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "world must be simulated or external",
            )
            .field("world"));
        }
    };
    let base = source(&s, req.mission_id, &req.mission, &req.scenario).await?;
    let resolved = crate::experiment::resolve(&base, req.variant.as_deref(), req.duration)
        .map_err(ApiError::from)?;
    let heartbeat = match req.heartbeat_timeout {
        Some(h) if (MIN_HEARTBEAT..=MAX_HEARTBEAT).contains(&h) => Some(h),
        Some(_) => {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                format!("heartbeat_timeout must lie in [{MIN_HEARTBEAT}, {MAX_HEARTBEAT}] s"),
            )
            .field("heartbeat_timeout"));
        }
        None => external.then(|| {
            (resolved.dt * super::session::DEFAULT_HEARTBEAT_INTERVALS).min(MAX_HEARTBEAT)
        }),
    };
    let new = NewRun {
        mission_id: req.mission_id,
        scenario: req.scenario.clone(),
        variant: req.variant.clone(),
        seed: req.seed,
        mode: req.mode.clone(),
        speed: req.speed,
        steps_total: resolved.steps(),
        mission: serde_json::to_string(&resolved).expect("missions serialise"),
        world: req.world.clone(),
        heartbeat_timeout: heartbeat,
    };
    let id = reserved(&s, async { Ok(s.store.insert_run(&new).await?) }).await?;
    s.runner.start(Job {
        id,
        mission: resolved,
        seed: req.seed,
        live: req.mode == "live",
        speed: req.speed,
        resume: false,
        external: heartbeat.map(|h| ExternalSpec {
            heartbeat_timeout: h,
        }),
    });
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
    if q.mission_id.is_some_and(|m| m < 1) {
        return Err(ApiError::bad_request("mission_id must be >= 1").field("mission_id"));
    }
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
    let row = stored_run(&s, &raw).await?;
    let control = s.runner.control(row.id);
    let mut v = with_progress(row);
    if let Some(c) = control {
        let (paused, speed) = c.pacing();
        v["watchers"] = json!(c.hub.clients());
        if c.live {
            v["paused"] = json!(paused);
            v["speed"] = json!(speed);
        }
        if let Some(x) = &c.session {
            v["session"] = x.status();
        }
    }
    Ok(Json(v))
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
        let body = off_thread(move || {
            let records: Vec<_> = series.into_iter().map(|t| t.record).collect();
            crate::cli::series_csv(&records)
        })
        .await?;
        return Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], body).into_response());
    }
    #[derive(serde::Serialize)]
    struct Metrics<'a> {
        run: i64,
        series: &'a [crate::protocol::TimedRecord],
    }
    // Straight to text: a 900-step run is megabytes, and a `Value` tree
    // of it would cost more than the query.
    Ok(Json(Metrics {
        run: id,
        series: &series,
    })
    .into_response())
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TracksQuery {
    #[serde(default)]
    footprints: bool,
}

/// The stored run a path names with its mission, or 404.
pub(super) async fn run_and_mission(
    s: &AppState,
    raw: &str,
) -> ApiResult<(crate::store::RunRow, Mission)> {
    let row = stored_run(s, raw).await?;
    let doc = s
        .store
        .run_mission(row.id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("run {}", row.id)))?;
    let mission: Mission = serde_json::from_str(&doc).map_err(|e| {
        tracing::error!(run = row.id, error = %e, "stored mission does not parse");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error")
    })?;
    Ok((row, mission))
}

/// `GET /api/runs/{id}/tracks[?footprints=true]`: GeoJSON (RFC 7946).
async fn run_tracks(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<TracksQuery>, QueryRejection>,
) -> ApiResult<Response> {
    let Query(q) = q?;
    let (row, mission) = run_and_mission(&s, &raw).await?;
    let series = s.store.series(row.id).await?;
    let body =
        off_thread(move || super::export::tracks(&mission, &series, q.footprints).to_string())
            .await?;
    Ok(([(header::CONTENT_TYPE, "application/geo+json")], body).into_response())
}

/// Runs `f` on the blocking pool: exports of long runs are megabytes of
/// JSON, which must not hold up the async threads.
async fn off_thread<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> ApiResult<T> {
    tokio::task::spawn_blocking(f).await.map_err(|e| {
        tracing::error!(error = %e, "an export failed");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error")
    })
}

/// `GET /api/runs/{id}/uavs/{uav}/plan`: a QGroundControl plan.
async fn uav_plan(
    State(s): State<AppState>,
    Path((raw, uav)): Path<(String, String)>,
) -> ApiResult<Response> {
    let (row, mission) = run_and_mission(&s, &raw).await?;
    let uav_id = uav
        .parse::<u32>()
        .map_err(|_| ApiError::not_found(format!("UAV {uav:?} of run {}", row.id)))?;
    let series = s.store.series(row.id).await?;
    let plan = super::export::plan(&mission, &series, uav_id)
        .ok_or_else(|| ApiError::not_found(format!("UAV {uav_id} in run {}", row.id)))?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/json".to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"run-{}-uav-{uav_id}.plan\"", row.id),
            ),
        ],
        plan.to_string(),
    )
        .into_response())
}

/// `POST /api/runs/{id}/resume`: an interrupted run re-simulates to its
/// last stored step and carries on.
async fn resume_run(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Response> {
    let (row, mission) = run_and_mission(&s, &raw).await?;
    if row.status != "interrupted" {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "run {} is {}; only interrupted runs can be resumed",
                row.id, row.status
            ),
        ));
    }
    reserved(&s, async {
        match s.store.requeue(row.id).await? {
            true => Ok(()),
            false => Err(ApiError::new(
                StatusCode::CONFLICT,
                format!("run {} is no longer interrupted", row.id),
            )),
        }
    })
    .await?;
    let dt = mission.dt;
    s.runner.start(Job {
        id: row.id,
        mission,
        seed: row.seed as u64,
        live: row.mode == "live",
        speed: row.speed,
        resume: true,
        external: (row.world == "external").then(|| ExternalSpec {
            heartbeat_timeout: row
                .heartbeat_timeout
                .unwrap_or(dt * super::session::DEFAULT_HEARTBEAT_INTERVALS),
        }),
    });
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": row.id, "status": "queued", "from_step": row.steps_done})),
    )
        .into_response())
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpeedOrder {
    #[allow(dead_code)]
    kind: String,
    speed: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BareOrder {
    #[allow(dead_code)]
    kind: String,
}

/// `POST /api/runs/{id}/commands`: one order to a live run; answers with
/// the event that records it.
async fn run_command(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    Body(body): Body,
) -> ApiResult<Response> {
    let row = stored_run(&s, &raw).await?;
    well_formed(&body)?;
    let doc: Value =
        serde_json::from_str(&body).map_err(|e| ApiError::bad_request(e.to_string()))?;
    let kind = doc.get("kind").and_then(Value::as_str).ok_or_else(|| {
        ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "a command needs a string kind",
        )
        .field("kind")
    })?;
    let order = match kind {
        "pause" => {
            parse::<BareOrder>(&body)?;
            Order::Pause
        }
        "resume" => {
            parse::<BareOrder>(&body)?;
            Order::Resume
        }
        "set_speed" => {
            let o: SpeedOrder = parse(&body)?;
            check_speed(o.speed)?;
            Order::Speed(o.speed)
        }
        _ => Order::Engine(parse::<Command>(&body)?),
    };
    if row.mode != "live" {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!("run {} is a batch run; commands are for live runs", row.id),
        ));
    }
    match s.runner.order(row.id, order).await {
        Ok(event) => Ok((StatusCode::OK, Json(json!(event))).into_response()),
        Err(Refusal::Invalid(e)) => {
            Err(ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.message).field(e.field))
        }
        Err(Refusal::NotStarted) => Err(ApiError::new(
            StatusCode::CONFLICT,
            format!("run {} is queued; commands apply once it runs", row.id),
        )),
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

use super::session::{MAX_HEARTBEAT, MIN_HEARTBEAT};

/// Takes one telemetry report (JSON text) for external session `run`:
/// what the REST route and the stream's `telemetry` frames share.
pub(super) fn telemetry(s: &AppState, run: i64, body: &str) -> Result<Accepted, Refused> {
    let not_running = |m: String| Refused {
        status: StatusCode::CONFLICT,
        reason: "not_running",
        message: m,
        field: None,
    };
    let control = s
        .runner
        .control(run)
        .ok_or_else(|| not_running(format!("run {run} is not running: no reports are taken")))?;
    let session = control.session.clone().ok_or_else(|| {
        not_running(format!(
            "run {run} is not an external-world session: it takes no telemetry"
        ))
    })?;
    let t: Telemetry = parse(body).map_err(|e| {
        session.count_invalid();
        Refused {
            status: e.status,
            reason: "invalid",
            message: e.message,
            field: e.field,
        }
    })?;
    let accepted = session.submit(&t)?;
    control.poke();
    Ok(accepted)
}

fn refusal(r: Refused) -> ApiError {
    let mut e = ApiError::new(r.status, r.message);
    e.field = r.field;
    e.reason = Some(r.reason);
    e
}

/// `POST /api/runs/{id}/telemetry`: one vehicle's report for a step.
async fn post_telemetry(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    Body(body): Body,
) -> ApiResult<Response> {
    let row = stored_run(&s, &raw).await?;
    if row.world != "external" {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "run {} is not an external-world session: it takes no telemetry",
                row.id
            ),
        ));
    }
    let a = telemetry(&s, row.id, &body).map_err(refusal)?;
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"accepted": true, "uav": a.uav, "step": a.step, "rejoins": a.rejoins})),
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

/// Longest wait of `GET .../next?after=`.
const NEXT_WAIT: std::time::Duration = std::time::Duration::from_secs(20);

/// The latest plan frame of external session `raw`, or why there is none.
async fn latest_plan(s: &AppState, raw: &str, after: Option<u32>) -> ApiResult<Value> {
    let row = stored_run(s, raw).await?;
    if row.world != "external" {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "run {} is not an external-world session: it has no plans to follow",
                row.id
            ),
        ));
    }
    let session = s.runner.control(row.id).and_then(|c| c.session.clone());
    let Some(session) = session else {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!("run {} is {}: no plans to follow", row.id, row.status),
        ));
    };
    let plan = match after {
        Some(k) => match session.plan_after(k, NEXT_WAIT).await {
            Some(p) => Some(p),
            None => session.plan(),
        },
        None => session.plan(),
    };
    plan.map(|p| (*p).clone()).ok_or_else(|| {
        ApiError::new(
            StatusCode::CONFLICT,
            format!("run {} is queued: no plans yet", row.id),
        )
    })
}

/// `GET /api/runs/{id}/mission`: the resolved mission the run runs.
async fn run_mission(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Json<Value>> {
    let (_, mission) = run_and_mission(&s, &raw).await?;
    Ok(Json(
        serde_json::to_value(mission).expect("missions serialise"),
    ))
}

/// `GET /api/runs/{id}/inputs`: an external session's stored input of
/// every step (what re-plans it offline, with the mission, the seed and
/// the command events); empty for other runs.
async fn run_inputs(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Json<Value>> {
    let row = stored_run(&s, &raw).await?;
    let inputs = s.store.inputs(row.id).await?;
    Ok(Json(Value::Array(
        inputs
            .into_iter()
            .map(|(step, input)| json!({"step": step, "input": input}))
            .collect(),
    )))
}

/// `GET /api/runs/{id}/next[?after=K]`: the latest `plan` frame.
async fn run_next(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<NextQuery>, QueryRejection>,
) -> ApiResult<Json<Value>> {
    let Query(q) = q?;
    Ok(Json(latest_plan(&s, &raw, q.after).await?))
}

/// `GET /api/runs/{id}/uavs/{uav}/next`: one vehicle's next search point,
/// planned sequence and mission item.
async fn uav_next(
    State(s): State<AppState>,
    Path((raw, uav)): Path<(String, String)>,
) -> ApiResult<Json<Value>> {
    let plan = latest_plan(&s, &raw, None).await?;
    let id = uav.parse::<u64>().ok();
    let entry = plan["uavs"]
        .as_array()
        .and_then(|a| a.iter().find(|u| u["uav"].as_u64() == id && id.is_some()))
        .cloned()
        .ok_or_else(|| ApiError::not_found(format!("UAV {uav:?} of run {raw}")))?;
    if entry["status"] != "active" {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "UAV {uav} is {}: it has no next point{}",
                entry["status"].as_str().unwrap_or("lost"),
                if entry["status"] == "silent" {
                    " until it reports again"
                } else {
                    ""
                }
            ),
        ));
    }
    let mut out = entry;
    out["run"] = plan["run"].clone();
    out["step"] = plan["step"].clone();
    out["t"] = plan["t"].clone();
    Ok(Json(out))
}

/// Most runs per variant an experiment over the API may ask for.
pub const MAX_EXPERIMENT_RUNS: usize = 100;
/// Most simulated steps (runs x variants x steps) of one experiment: about
/// 300 paper-dynamic runs, minutes on two cores, so that one request cannot
/// hold a worker for hours.
pub const MAX_EXPERIMENT_STEPS: u64 = 270_000;

/// `POST /api/experiments`.
#[derive(Debug, serde::Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentRequest {
    #[serde(default, deserialize_with = "present")]
    mission_id: Option<i64>,
    #[serde(default)]
    mission: Option<Value>,
    #[serde(default, deserialize_with = "present")]
    scenario: Option<String>,
    /// Default: every variant of the mission (or the mission itself).
    #[serde(default)]
    variants: Vec<String>,
    #[serde(default = "default_runs")]
    runs: usize,
    #[serde(default)]
    seed_base: u64,
    #[serde(default, deserialize_with = "present")]
    duration: Option<f64>,
    /// Variant pairs to compare seed by seed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    paired: Vec<PairRequest>,
}

#[derive(Debug, serde::Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PairRequest {
    a: String,
    b: String,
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
            ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.message).field(field)
        });
    }
    let name = scenario.as_deref().expect("one source is given");
    scenarios::scenario(name)
        .map_err(|e| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.message).field("scenario"))
}

async fn create_experiment(State(s): State<AppState>, Body(body): Body) -> ApiResult<Response> {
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
    if req.paired.len() > 16 {
        return Err(
            ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "at most 16 pairs").field("paired"),
        );
    }
    for (k, p) in req.paired.iter().enumerate() {
        for (side, name) in [("a", &p.a), ("b", &p.b)] {
            if !variants.contains(name) {
                return Err(ApiError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    format!("{name:?} is not one of the experiment's variants"),
                )
                .field(format!("paired[{k}].{side}")));
            }
        }
    }
    let mut steps = 0u64;
    for v in &variants {
        let m =
            crate::experiment::resolve(&mission, Some(v), req.duration).map_err(ApiError::from)?;
        steps += u64::from(m.steps()) * req.runs as u64;
    }
    if steps > MAX_EXPERIMENT_STEPS {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "the experiment would simulate {steps} steps (runs x variants x steps); at most {MAX_EXPERIMENT_STEPS}"
            ),
        )
        .field("runs"));
    }
    let spec = crate::experiment::ExperimentSpec {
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
    let total = (req.runs * spec.variants.len().max(1)) as i64;
    let request = serde_json::to_string(&req).expect("requests serialise");
    let id = reserved(&s, async {
        Ok(s.store.insert_experiment(&request, total).await?)
    })
    .await?;
    s.runner.start_experiment(id, spec);
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "status": "queued"})),
    )
        .into_response())
}

async fn list_experiments(
    State(s): State<AppState>,
    q: Result<Query<Page>, QueryRejection>,
) -> ApiResult<Json<Value>> {
    let Query(p) = q?;
    let (limit, offset) = page(p.limit, p.offset)?;
    Ok(Json(Value::Array(
        s.store.experiments(limit, offset).await?,
    )))
}

/// The stored experiment a path names, or 404.
async fn stored_experiment(s: &AppState, raw: &str) -> ApiResult<(i64, Value)> {
    let id = id(raw, "experiment")?;
    let x = s
        .store
        .experiment(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("experiment {id}")))?;
    Ok((id, x))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotQuery {
    #[serde(default)]
    metric: Option<String>,
}

/// `GET /api/experiments/{id}/plot.svg?metric=...`: one of a finished
/// experiment's plots (`report::experiment_svg`).
async fn experiment_plot(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<PlotQuery>, QueryRejection>,
) -> ApiResult<Response> {
    let Query(q) = q?;
    let metric = q.metric.unwrap_or_else(|| "uncertainty".to_string());
    let known = crate::report::CURVES
        .iter()
        .chain(crate::report::BARS.iter())
        .any(|m| *m == metric);
    if !known {
        return Err(ApiError::bad_request(format!(
            "metric must be one of {}, not {metric:?}",
            crate::report::CURVES
                .iter()
                .chain(crate::report::BARS.iter())
                .copied()
                .collect::<Vec<_>>()
                .join(", ")
        ))
        .field("metric"));
    }
    let (id, mut x) = stored_experiment(&s, &raw).await?;
    if x["status"] != "done" {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "experiment {id} is {}: its plots exist once it is done",
                x["status"].as_str().unwrap_or("unknown")
            ),
        ));
    }
    let out: crate::experiment::ExperimentOutput = serde_json::from_value(x["result"].take())
        .map_err(|_| {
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

async fn get_experiment(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<Value>> {
    let (id, mut x) = stored_experiment(&s, &raw).await?;
    x["runs_done"] = match (s.runner.experiment_progress(id), x["status"].as_str()) {
        (Some(n), _) => json!(n),
        (None, Some("done")) => x["runs_total"].clone(),
        _ => json!(0),
    };
    Ok(Json(x))
}
