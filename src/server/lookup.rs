//! What the REST handlers and the stream share to read a request: path
//! ids, the stored run a path names (with its mission), and JSON bodies
//! parsed with the field that is wrong.

use axum::http::StatusCode;

use super::error::ApiError;
use super::state::AppState;
use crate::mission::Mission;
use crate::store::RunRow;

pub type ApiResult<T> = Result<T, ApiError>;

/// A positive id from a path segment, or 404 naming `what`.
pub fn id(raw: &str, what: &str) -> ApiResult<i64> {
    raw.parse::<i64>()
        .ok()
        .filter(|v| *v > 0)
        .ok_or_else(|| ApiError::not_found(format!("{what} {raw:?}")))
}

/// The stored run a path names, or 404.
pub async fn stored_run(s: &AppState, raw: &str) -> ApiResult<RunRow> {
    let id = id(raw, "run")?;
    s.store
        .run(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("run {id}")))
}

/// The stored run a path names with its mission, or 404.
pub async fn run_and_mission(s: &AppState, raw: &str) -> ApiResult<(RunRow, Mission)> {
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

/// `body` as `T`: malformed JSON is a 400, a well-formed document of the
/// wrong shape a 422 naming the field.
pub fn parse<T: serde::de::DeserializeOwned>(body: &str) -> ApiResult<T> {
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

/// Malformed JSON is a 400 (before a document is read as a mission or a
/// command, whose errors are 422s naming the field).
pub fn well_formed(body: &str) -> ApiResult<()> {
    serde_json::from_str::<serde::de::IgnoredAny>(body)
        .map(|_| ())
        .map_err(|e| ApiError::bad_request(format!("malformed JSON: {e}")))
}

/// Runs `f` on the blocking pool: exports of long runs are megabytes of
/// JSON, which must not hold up the async threads.
pub async fn off_thread<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> ApiResult<T> {
    tokio::task::spawn_blocking(f).await.map_err(|e| {
        tracing::error!(error = %e, "an export failed");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error")
    })
}
