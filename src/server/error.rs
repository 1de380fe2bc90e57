//! The HTTP error type: `{"error": "...", "field": "..."}` with a 4xx code
//! for what the client sent wrong; a 500 shows no internals (they are
//! logged).

use axum::Json;
use axum::extract::rejection::{JsonRejection, QueryRejection};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::session::Refused;
use crate::mission::MissionError;
use crate::protocol::Reason;
use crate::store::StoreError;

#[derive(Debug, Serialize)]
struct ErrorBody<'a> {
    error: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    field: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<Reason>,
}

/// An error answer.
#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub message: String,
    pub field: Option<String>,
    /// Seconds, for 429.
    pub retry_after: Option<u32>,
    /// Machine-readable cause, where clients need one (refused telemetry).
    pub reason: Option<Reason>,
}

impl ApiError {
    pub fn new(status: StatusCode, message: impl Into<String>) -> Self {
        ApiError {
            status,
            message: message.into(),
            field: None,
            retry_after: None,
            reason: None,
        }
    }

    pub fn field(mut self, field: impl Into<String>) -> Self {
        let f = field.into();
        self.field = (!f.is_empty()).then_some(f);
        self
    }

    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, message)
    }

    pub fn not_found(what: impl std::fmt::Display) -> Self {
        Self::new(StatusCode::NOT_FOUND, format!("{what} not found"))
    }
}

impl From<MissionError> for ApiError {
    fn from(e: MissionError) -> Self {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.message).field(e.field)
    }
}

/// The status a refused telemetry report is answered with.
pub fn refusal_status(reason: Reason) -> StatusCode {
    match reason {
        Reason::Late
        | Reason::Ahead
        | Reason::Duplicate
        | Reason::OutOfOrder
        | Reason::LostUav
        | Reason::NotRunning => StatusCode::CONFLICT,
        Reason::OutsideArea | Reason::UnknownUav | Reason::Invalid => {
            StatusCode::UNPROCESSABLE_ENTITY
        }
        Reason::Malformed => StatusCode::BAD_REQUEST,
    }
}

impl From<Refused> for ApiError {
    fn from(r: Refused) -> Self {
        let mut e = ApiError::new(refusal_status(r.reason), r.message);
        e.field = r.field;
        e.reason = Some(r.reason);
        e
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        tracing::error!(error = %e, "storage failed");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal error")
    }
}

impl From<JsonRejection> for ApiError {
    fn from(e: JsonRejection) -> Self {
        let status = match &e {
            JsonRejection::JsonDataError(_) => StatusCode::UNPROCESSABLE_ENTITY,
            JsonRejection::MissingJsonContentType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            JsonRejection::BytesRejection(_) => StatusCode::PAYLOAD_TOO_LARGE,
            _ => StatusCode::BAD_REQUEST,
        };
        ApiError::new(status, e.body_text())
    }
}

impl From<QueryRejection> for ApiError {
    fn from(e: QueryRejection) -> Self {
        ApiError::bad_request(e.body_text())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = ErrorBody {
            error: &self.message,
            field: self.field.as_deref(),
            reason: self.reason,
        };
        let mut r = (self.status, Json(&body)).into_response();
        if let Some(s) = self.retry_after {
            r.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        r
    }
}

/// A request body as UTF-8 text, whose rejections (over the limit, not
/// UTF-8, unreadable) are JSON errors like every other.
pub struct Body(pub String);

/// A request body as bytes (a binary file), with the API's errors.
pub struct RawBody(pub axum::body::Bytes);

impl<S: Send + Sync> axum::extract::FromRequest<S> for RawBody {
    type Rejection = ApiError;

    async fn from_request(req: axum::extract::Request, state: &S) -> Result<Self, ApiError> {
        axum::body::Bytes::from_request(req, state)
            .await
            .map(RawBody)
            .map_err(|e| ApiError::new(e.status(), e.body_text()))
    }
}

impl<S: Send + Sync> axum::extract::FromRequest<S> for Body {
    type Rejection = ApiError;

    async fn from_request(req: axum::extract::Request, state: &S) -> Result<Self, ApiError> {
        let bytes = axum::body::Bytes::from_request(req, state)
            .await
            .map_err(|e| ApiError::new(e.status(), e.body_text()))?;
        String::from_utf8(bytes.to_vec())
            .map(Body)
            .map_err(|e| ApiError::bad_request(format!("the body is not UTF-8: {e}")))
    }
}
