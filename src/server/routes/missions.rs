//! Health, the built-in scenarios and stored missions.

use axum::Json;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

use super::{Page, deleted, geojson, page};
use crate::mission::{Mission, features, scenarios};
use crate::protocol::rest::{Health, MissionBrief, MissionCreated, MissionRow, ScenarioEntry};
use crate::server::error::{ApiError, Body, RawBody};
use crate::server::lookup::{ApiResult, id, off_thread, well_formed};
use crate::server::state::AppState;
use crate::store::WorkerRow;

pub async fn health(State(s): State<AppState>) -> Json<Health> {
    let mut runs_held: Vec<i64> = s.runner.held().iter().map(|c| c.run).collect();
    runs_held.sort_unstable();
    Json(Health {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        backend: s.store.backend().into(),
        role: s.role.as_str().into(),
        member: s.member.as_deref().map(str::to_string),
        runs_held,
        tiles: s.tiles.as_deref().map(str::to_string),
    })
}

/// `GET /api/cluster`: the processes attached to the database and heard
/// from within a minute, with their last heartbeat and the runs each
/// holds (PostgreSQL; a SQLite database has one process, which is not
/// listed).
pub async fn cluster(State(s): State<AppState>) -> ApiResult<Json<Vec<WorkerRow>>> {
    if !s.store.is_shared() {
        return Ok(Json(Vec::new()));
    }
    Ok(Json(s.store.workers(60.0).await?))
}

pub async fn list_scenarios() -> ApiResult<Json<Vec<ScenarioEntry>>> {
    let list = scenarios::NAMES
        .iter()
        .map(|n| {
            let m = scenarios::scenario(n)?;
            Ok(ScenarioEntry {
                name: n.to_string(),
                variants: m.variant_names(),
                description: m.description,
            })
        })
        .collect::<Result<Vec<_>, crate::mission::MissionError>>()?;
    Ok(Json(list))
}

pub async fn get_scenario(Path(name): Path<String>) -> ApiResult<Json<serde_json::Value>> {
    scenarios::document(&name)
        .map(Json)
        .ok_or_else(|| ApiError::not_found(format!("scenario {name:?}")))
}

/// `GET /api/scenarios/{name}/features.geojson`: the scenario as the
/// map's features (`mission::features`), which the import reads back.
pub async fn scenario_features(Path(name): Path<String>) -> ApiResult<Response> {
    let m = scenarios::scenario(&name)
        .map_err(|_| ApiError::not_found(format!("scenario {name:?}")))?;
    Ok(geojson(features::collection(&m).to_string()))
}

/// `GET /api/missions/{id}/features.geojson`: a stored mission as the
/// map's features.
pub async fn mission_features(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Response> {
    let doc = stored_row(&s, &raw).await?.mission.to_string();
    let body =
        off_thread(move || Mission::from_json(&doc).map(|m| features::collection(&m).to_string()))
            .await??;
    Ok(geojson(body))
}

/// `POST /api/missions`: malformed JSON is a 400; a well-formed document
/// that is not a valid mission is a 422 naming the field.
pub async fn create(State(s): State<AppState>, Body(body): Body) -> ApiResult<Response> {
    well_formed(&body)?;
    // Validation of a large mission (a raster to decode and resample, a
    // million-cell outline) takes tens of milliseconds: off the async
    // threads.
    let mission = off_thread(move || Mission::from_json(&body)).await??;
    stored(&s, mission).await
}

/// Stores a validated mission: `201 {"id", "name"}`.
async fn stored(s: &AppState, mission: Mission) -> ApiResult<Response> {
    let doc = serde_json::to_string(&mission).expect("missions serialise");
    let id = s.store.insert_mission(&mission.name, &doc).await?;
    Ok((
        StatusCode::CREATED,
        Json(MissionCreated {
            id,
            name: mission.name,
        }),
    )
        .into_response())
}

/// `?format=&base=` of an import.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportQuery {
    format: Option<String>,
    base: Option<String>,
}

/// `POST /api/missions/import`: the body is the file as it is; its format
/// from `format`, else from the content type (`application/geo+json`,
/// `application/json`, `application/vnd.google-earth.kml+xml`,
/// `image/tiff`); `base` a built-in scenario (default
/// `paper-homogeneous`) or a stored mission's id. A file that is not a
/// valid mission is a 422 naming the feature; nothing is stored then.
pub async fn import(
    State(s): State<AppState>,
    q: Result<Query<ImportQuery>, QueryRejection>,
    headers: axum::http::HeaderMap,
    RawBody(body): RawBody,
) -> ApiResult<Response> {
    use crate::mission::import::{self, Format};
    let Query(q) = q?;
    let format: Format = match &q.format {
        Some(f) => f.parse()?,
        None => {
            let ct = headers
                .get(axum::http::header::CONTENT_TYPE)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("")
                .split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase();
            Format::of_content_type(&ct).ok_or_else(|| {
                crate::mission::MissionError::new(
                    "format",
                    format!(
                        "no format given and content type {ct:?} is not one imported; \
                         give ?format=geojson, plan, kml, geotiff or ascii"
                    ),
                )
            })?
        }
    };
    let base = match q.base.as_deref().unwrap_or("paper-homogeneous") {
        name if scenarios::NAMES.contains(&name) => scenarios::scenario(name)?,
        raw => {
            let mid: i64 = raw.parse().map_err(|_| {
                crate::mission::MissionError::new(
                    "base",
                    format!(
                        "{raw:?} is neither a built-in scenario ({}) nor a stored mission's id",
                        scenarios::NAMES.join(", ")
                    ),
                )
            })?;
            let row = s.store.mission(mid).await?.ok_or_else(|| {
                ApiError::from(crate::mission::MissionError::new(
                    "base",
                    format!("no scenario or stored mission {raw:?}"),
                ))
            })?;
            Mission::from_json(&row.mission.to_string())?
        }
    };
    let mission = off_thread(move || import::import(&body, format, &base)).await??;
    stored(&s, mission).await
}

pub async fn list(
    State(s): State<AppState>,
    q: Result<Query<Page>, QueryRejection>,
) -> ApiResult<Json<Vec<MissionBrief>>> {
    let Query(p) = q?;
    let (limit, offset) = page(p.limit, p.offset)?;
    Ok(Json(s.store.missions(limit, offset).await?))
}

pub async fn get_one(
    State(s): State<AppState>,
    Path(raw): Path<String>,
) -> ApiResult<Json<MissionRow>> {
    Ok(Json(stored_row(&s, &raw).await?))
}

/// The stored mission of a path's `{id}` (400 when it is not an id, 404
/// when there is none).
async fn stored_row(s: &AppState, raw: &str) -> ApiResult<MissionRow> {
    let id = id(raw, "mission")?;
    s.store
        .mission(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("mission {id}")))
}

/// `?cascade=` of `DELETE /api/missions/{id}`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeleteQuery {
    #[serde(default)]
    cascade: bool,
}

/// `DELETE /api/missions/{id}[?cascade=true]`: 409 while stored runs use
/// the mission, unless `cascade`, which deletes them (with all their rows)
/// in the same transaction; queued or running runs refuse it either way
/// (409 naming them: cancel them first).
pub async fn delete(
    State(s): State<AppState>,
    Path(raw): Path<String>,
    q: Result<Query<DeleteQuery>, QueryRejection>,
) -> ApiResult<StatusCode> {
    let Query(q) = q.map_err(|e| {
        let cascade = e.body_text().contains("cascade");
        ApiError::from(e).field(if cascade { "cascade" } else { "" })
    })?;
    let id = id(&raw, "mission")?;
    deleted(
        s.store.delete_mission(id, q.cascade).await?,
        &format!("mission {id}"),
    )
}
