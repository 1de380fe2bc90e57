//! A stored run's exports: its metrics (JSON or CSV), events, GeoJSON
//! tracks and area, QGroundControl plans and GeoTIFF maps.

use axum::Json;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use crate::server::error::ApiError;
use crate::server::export;
use crate::server::lookup::{ApiResult, off_thread, run_and_mission, stored_run};
use crate::server::replay::{Stored as Replay, replay};
use crate::server::state::AppState;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsQuery {
    #[serde(default)]
    format: Option<String>,
    /// First step (default 0).
    #[serde(default)]
    from: Option<u32>,
    /// One past the last step (default: to the end).
    #[serde(default)]
    to: Option<u32>,
    /// With every UAV's rows (default true).
    #[serde(default)]
    uavs: Option<bool>,
}

/// `GET /api/runs/{id}/metrics`: JSON, or CSV with `?format=csv` or
/// `Accept: text/csv`; `from`/`to` choose steps `from..to`, `uavs=false`
/// leaves out the per-UAV rows (a large fleet's series is mostly them).
pub async fn metrics(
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
    // A window that ends before it starts holds no steps: an empty
    // series, as `from` past the run's end gives.
    let (from, to) = (q.from.unwrap_or(0), q.to.unwrap_or(u32::MAX));
    let series = if from < to {
        s.store
            .records_with(id, from, to, q.uavs.unwrap_or(true))
            .await?
    } else {
        Vec::new()
    };
    if csv {
        let body = off_thread(move || {
            let records: Vec<_> = series.into_iter().map(|t| t.record).collect();
            export::series_csv(&records)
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

/// `GET /api/runs/{id}/events`: as stored.
pub async fn events(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<Vec<serde_json::Value>>> {
    let id = stored_run(&s, &raw).await?.id;
    Ok(Json(s.store.events(id).await?))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TracksQuery {
    #[serde(default)]
    footprints: bool,
}

/// `GET /api/runs/{id}/tracks[?footprints=true]`: GeoJSON (RFC 7946).
pub async fn tracks(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<TracksQuery>, QueryRejection>,
) -> ApiResult<Response> {
    let Query(q) = q?;
    let (row, mission) = run_and_mission(&s, &raw).await?;
    let series = s.store.series(row.id).await?;
    let body =
        off_thread(move || export::tracks(&mission, &series, q.footprints).to_string()).await?;
    Ok(super::geojson(body))
}

/// `GET /api/runs/{id}/area.geojson`: the area as flown (GeoJSON).
pub async fn area(State(s): State<AppState>, Path(raw): Path<String>) -> ApiResult<Response> {
    let (_, mission) = run_and_mission(&s, &raw).await?;
    let body = off_thread(move || export::area(&mission).to_string()).await?;
    Ok(super::geojson(body))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapQuery {
    /// The step whose map (default: the last stored).
    #[serde(default)]
    step: Option<u32>,
}

/// One map at a time is replayed: a replay is a whole run's work up to
/// its step, and exports must not take the simulation threads' cores.
static MAP_REPLAYS: tokio::sync::Semaphore = tokio::sync::Semaphore::const_new(1);

/// `GET /api/runs/{id}/maps/{probability|uncertainty|pos}.tif?step=N`: the
/// global map of that step (replayed from the seed and the stored
/// commands and inputs) as a float32 GeoTIFF in the mission's transverse
/// Mercator frame; cells outside the area are nodata (-9999).
pub async fn map(
    State(s): State<AppState>,
    Path((raw, file)): Path<(String, String)>,
    q: Result<Query<MapQuery>, QueryRejection>,
) -> ApiResult<Response> {
    #[derive(Clone, Copy)]
    enum Kind {
        Probability,
        Uncertainty,
        Pos,
    }
    let Query(q) = q?;
    let kind = match file.as_str() {
        "probability.tif" => Kind::Probability,
        "uncertainty.tif" => Kind::Uncertainty,
        "pos.tif" => Kind::Pos,
        other => {
            return Err(ApiError::not_found(format!(
                "map {other:?} (probability.tif, uncertainty.tif or pos.tif)"
            )));
        }
    };
    let (row, mission) = run_and_mission(&s, &raw).await?;
    let last = s.store.last_step(row.id).await?.unwrap_or(0);
    let step = q.step.unwrap_or(last);
    if step > last {
        return Err(crate::mission::MissionError::new(
            "step",
            format!("run {} has stored steps 0 to {last}, not {step}", row.id),
        )
        .into());
    }
    let stored = Replay::load(&s.store, row.id, step).await?;
    let _turn = MAP_REPLAYS
        .acquire()
        .await
        .expect("the map replays' semaphore is never closed");
    let (seed, world) = (row.seed as u64, row.world);
    let id = row.id;
    let bytes = off_thread(move || -> ApiResult<Vec<u8>> {
        let r = replay(&mission, seed, world, &stored, step)?;
        let sim = r.sim;
        let g = sim.global();
        let model = sim.sensor_model();
        let values: Vec<f64> = match kind {
            Kind::Probability => (0..g.len()).map(|i| g.probability(model, i)).collect(),
            Kind::Uncertainty => (0..g.len()).map(|i| g.chi(i)).collect(),
            Kind::Pos => sim.pos_by_cell(),
        };
        let values: Vec<f64> = values
            .into_iter()
            .enumerate()
            .map(|(i, v)| if sim.searched(i) { v } else { f64::NAN })
            .collect();
        let grid = sim.grid();
        crate::mission::raster::geotiff(
            grid.nx as usize,
            grid.ny as usize,
            grid.cell,
            mission.frame().tm(),
            &values,
        )
        .map_err(|e| {
            tracing::error!(run = id, error = %e, "a GeoTIFF export failed");
            ApiError::new(
                axum::http::StatusCode::INTERNAL_SERVER_ERROR,
                "internal error",
            )
        })
    })
    .await??;
    Ok((
        [
            (header::CONTENT_TYPE, "image/tiff".to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"run-{id}-step-{step}-{file}\""),
            ),
        ],
        bytes,
    )
        .into_response())
}

/// `GET /api/runs/{id}/uavs/{uav}/plan`: a QGroundControl plan.
pub async fn uav_plan(
    State(s): State<AppState>,
    Path((raw, uav)): Path<(String, String)>,
) -> ApiResult<Response> {
    let (row, mission) = run_and_mission(&s, &raw).await?;
    let uav_id = uav
        .parse::<u32>()
        .map_err(|_| ApiError::not_found(format!("UAV {uav:?} of run {}", row.id)))?;
    let series = s.store.series(row.id).await?;
    let plan = export::plan(&mission, &series, uav_id)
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
