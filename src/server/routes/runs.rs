//! Runs: create, list, show, cancel, resume, and the mission a run runs.

use axum::Json;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use super::{default_limit, deleted, page, present, reserved, source, unprocessable};
use crate::mission::Mission;
use crate::protocol::rest::{PacingStatus, RunQueued, RunView};
use crate::protocol::{Mode, RunStatus, World};
use crate::server::cluster::{self, Role};
use crate::server::error::{ApiError, Body};
use crate::server::limits::LATE_TOLERANCE;
use crate::server::limits::{MAX_SPEED, MIN_SPEED};
use crate::server::lookup::{ApiResult, id, parse, run_and_mission, stored_run};
use crate::server::remote::LiveState;
use crate::server::runner::Job;
use crate::server::session::{
    DEFAULT_HEARTBEAT_INTERVALS, ExternalSpec, MAX_HEARTBEAT, MIN_HEARTBEAT,
};
use crate::server::state::AppState;
use crate::store::{NewRun, RunFilter, RunRow};

/// `POST /api/runs`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRequest {
    #[serde(default, deserialize_with = "present")]
    mission_id: Option<i64>,
    #[serde(default)]
    mission: Option<serde_json::Value>,
    #[serde(default, deserialize_with = "present")]
    scenario: Option<String>,
    #[serde(default, deserialize_with = "present")]
    variant: Option<String>,
    #[serde(default)]
    seed: u64,
    /// `batch` (default) or `live` (read as a word, so that a wrong one is
    /// refused in the service's own words).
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

fn default_mode() -> String {
    Mode::default().to_string()
}

fn default_world() -> String {
    World::default().to_string()
}

fn default_speed() -> f64 {
    1.0
}

/// A live run's pacing must lie within the service's limits.
pub(super) fn check_speed(speed: f64) -> ApiResult<()> {
    if (MIN_SPEED..=MAX_SPEED).contains(&speed) {
        Ok(())
    } else {
        Err(unprocessable(
            format!("speed must lie in [{MIN_SPEED}, {MAX_SPEED}]"),
            "speed",
        ))
    }
}

/// The run's world; an external one must be live, a simulated one has no
/// heartbeat.
fn world(req: &RunRequest, mode: Mode) -> ApiResult<World> {
    let world: World = req
        .world
        .parse()
        .map_err(|()| unprocessable("world must be simulated or external", "world"))?;
    match (world, mode) {
        (World::Simulated, _) if req.heartbeat_timeout.is_some() => Err(unprocessable(
            "heartbeat_timeout is for external-world sessions",
            "heartbeat_timeout",
        )),
        (World::External, Mode::Batch) => {
            Err(unprocessable("an external world needs mode live", "world"))
        }
        _ => Ok(world),
    }
}

/// The heartbeat timeout of an external session (`None` for a simulated
/// run): the request's, within the limits, or three decision intervals.
fn heartbeat(req: &RunRequest, world: World, dt: f64) -> ApiResult<Option<f64>> {
    match req.heartbeat_timeout {
        Some(h) if (MIN_HEARTBEAT..=MAX_HEARTBEAT).contains(&h) => Ok(Some(h)),
        Some(_) => Err(unprocessable(
            format!("heartbeat_timeout must lie in [{MIN_HEARTBEAT}, {MAX_HEARTBEAT}] s"),
            "heartbeat_timeout",
        )),
        None => Ok((world == World::External)
            .then(|| (dt * DEFAULT_HEARTBEAT_INTERVALS).min(MAX_HEARTBEAT))),
    }
}

pub async fn create(State(s): State<AppState>, Body(body): Body) -> ApiResult<Response> {
    let req: RunRequest = parse(&body)?;
    let mode: Mode = req
        .mode
        .parse()
        .map_err(|()| unprocessable("mode must be batch or live", "mode"))?;
    check_speed(req.speed)?;
    let world = world(&req, mode)?;
    let base = source(&s, req.mission_id, &req.mission, &req.scenario).await?;
    let resolved = crate::experiment::resolve(&base, req.variant.as_deref(), req.duration)
        .map_err(ApiError::from)?;
    let heartbeat = heartbeat(&req, world, resolved.dt)?;
    let new = NewRun {
        mission_id: req.mission_id,
        scenario: req.scenario.clone(),
        variant: req.variant.clone(),
        seed: req.seed,
        mode,
        speed: req.speed,
        steps_total: resolved.steps(),
        mission: serde_json::to_string(&resolved).expect("missions serialise"),
        world,
        heartbeat_timeout: heartbeat,
    };
    let live = mode == Mode::Live;
    if !s.role.simulates() {
        // An API server: the run waits in the table for a worker.
        let id = s.store.insert_run(&new).await?;
        cluster::queued(&s).await;
        return Ok(queued(id, None));
    }
    let id = reserved(&s, live, async { Ok(s.store.insert_run(&new).await?) }).await?;
    s.runner.start(Job {
        id,
        mission: resolved,
        seed: req.seed,
        live: mode == Mode::Live,
        speed: req.speed,
        resume: false,
        external: heartbeat.map(|h| ExternalSpec {
            heartbeat_timeout: h,
        }),
        claim: None,
    });
    Ok(queued(id, None))
}

/// The 202 of a run accepted (resuming from `from_step`).
fn queued(id: i64, from_step: Option<i64>) -> Response {
    let body = RunQueued {
        id,
        status: RunStatus::Queued,
        from_step,
    };
    (StatusCode::ACCEPTED, Json(body)).into_response()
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

pub async fn list(
    State(s): State<AppState>,
    q: Result<Query<RunQuery>, QueryRejection>,
) -> ApiResult<Json<Vec<RunRow>>> {
    let Query(q) = q?;
    let (limit, offset) = page(q.limit, q.offset)?;
    if q.mission_id.is_some_and(|m| m < 1) {
        return Err(ApiError::bad_request("mission_id must be >= 1").field("mission_id"));
    }
    let status = match q.status.as_deref() {
        None => None,
        Some(st) => Some(st.parse::<RunStatus>().map_err(|()| {
            let words = RunStatus::ALL.map(RunStatus::as_str);
            ApiError::bad_request(format!("status must be one of {words:?}")).field("status")
        })?),
    };
    let rows = s
        .store
        .runs(&RunFilter {
            mission_id: q.mission_id,
            status,
            limit,
            offset,
        })
        .await?;
    Ok(Json(rows))
}

pub async fn get_one(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<RunView>> {
    let mut row = stored_run(&s, &raw).await?;
    let progress = row.progress();
    let tolerance = LATE_TOLERANCE.as_secs_f64() * 1e3;
    let late = if row.mode == Mode::Live {
        s.store.lateness(row.id, tolerance).await?
    } else {
        Default::default()
    };
    let mut view = RunView {
        watchers: None,
        paused: None,
        session: None,
        // Runs stored before steps were timed have none: nothing to say.
        pacing: (late.steps > 0).then(|| PacingStatus {
            tolerance_ms: tolerance,
            steps: late.steps,
            late_steps: late.late,
            late_ms_max: late.max_ms.unwrap_or(0.0),
        }),
        progress,
        row: row.clone(),
    };
    if let Some(c) = s.runner.control(row.id) {
        let (paused, speed) = c.pacing();
        view.watchers = Some(c.hub.clients());
        if c.live {
            view.paused = Some(paused);
            row.speed = speed;
            view.row = row;
        }
        view.session = c.session.as_ref().map(|x| x.status());
    } else if s.role == Role::Api && row.mode == Mode::Live && row.status.is_active() {
        // A worker runs it: its state as the worker last stored it.
        let stored = s.store.live_state(row.id).await?;
        if let Some(state) = stored.and_then(|t| serde_json::from_str::<LiveState>(&t).ok()) {
            view.paused = Some(state.paused);
            row.speed = state.speed;
            view.row = row;
            view.session = state.session;
        }
    }
    Ok(Json(view))
}

pub async fn cancel(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Response> {
    let row = stored_run(&s, &raw).await?;
    let id = row.id;
    // A run of another process (a worker's) is cancelled through the
    // database: at once while queued, at its worker's next heartbeat.
    let cancelling = row.status.is_active()
        && (s.runner.cancel(id) || (s.store.is_shared() && s.store.request_cancel(id).await?));
    if !cancelling {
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
        Json(crate::protocol::rest::Cancelling::new(id)),
    )
        .into_response())
}

/// `POST /api/runs/{id}/resume`: an interrupted run re-simulates to its
/// last stored step and carries on.
pub async fn resume(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Response> {
    let (row, mission) = run_and_mission(&s, &raw).await?;
    let queued = resume_row(&s, row, mission).await?;
    Ok((StatusCode::ACCEPTED, Json(queued)).into_response())
}

/// Puts interrupted run `row` back in the queue of its kind and starts it
/// resuming (what `POST .../resume` and the automatic resume at start
/// share).
pub async fn resume_row(s: &AppState, row: RunRow, mission: Mission) -> ApiResult<RunQueued> {
    if row.status != RunStatus::Interrupted {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "run {} is {}; only interrupted runs can be resumed",
                row.id, row.status
            ),
        ));
    }
    let requeue = async {
        match s.store.requeue(row.id).await? {
            true => Ok(()),
            false => Err(ApiError::new(
                StatusCode::CONFLICT,
                format!("run {} is no longer interrupted", row.id),
            )),
        }
    };
    let from_step = Some(row.steps_done);
    if s.role.simulates() {
        reserved(s, row.mode == Mode::Live, requeue).await?;
        s.runner.start(Job::of_row(&row, mission, true, None));
    } else {
        // An API server: a worker claims it and resumes it.
        requeue.await?;
        cluster::queued(s).await;
    }
    Ok(RunQueued {
        id: row.id,
        status: RunStatus::Queued,
        from_step,
    })
}

/// `GET /api/runs/{id}/mission`: the resolved mission the run runs.
pub async fn mission(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<Mission>> {
    let (_, mission) = run_and_mission(&s, &raw).await?;
    Ok(Json(mission))
}

/// `DELETE /api/runs/{id}`: the run and every row that belongs to it, in
/// one transaction; 409 while it is queued or running. A client streaming
/// it gets a close frame (4404) once the frames it already has are sent.
pub async fn delete(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<StatusCode> {
    let id = id(&raw, "run")?;
    deleted(s.store.delete_run(id).await?, &format!("run {id}"))
}

/// At start: every interrupted live session carries on by itself,
/// external-world sessions first (vehicles in the air wait for plans),
/// then simulated live runs, each in id order. Returns the runs resumed;
/// a run that cannot resume (its place taken, its mission no longer
/// valid) stays interrupted and is logged.
pub async fn resume_interrupted(s: &AppState) -> Vec<i64> {
    let mut rows = Vec::new();
    let mut offset = 0;
    loop {
        let filter = RunFilter {
            mission_id: None,
            status: Some(RunStatus::Interrupted),
            limit: 500,
            offset,
        };
        let page = match s.store.runs(&filter).await {
            Ok(p) => p,
            Err(e) => {
                tracing::error!(error = %e, "could not list interrupted runs");
                break;
            }
        };
        let n = page.len() as i64;
        rows.extend(page.into_iter().filter(|r| r.mode == Mode::Live));
        if n < 500 {
            break;
        }
        offset += n;
    }
    rows.sort_by_key(|r| (r.world != World::External, r.id));
    let mut resumed = Vec::new();
    for row in rows {
        let id = row.id;
        let outcome = async {
            let (row, mission) = run_and_mission(s, &id.to_string()).await?;
            resume_row(s, row, mission).await
        }
        .await;
        match outcome {
            Ok(_) => {
                tracing::info!(run = id, "resumed an interrupted live session");
                resumed.push(id);
            }
            Err(e) => tracing::warn!(run = id, error = %e.message, "could not resume"),
        }
    }
    resumed
}
