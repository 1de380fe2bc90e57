//! The HTTP service (service spec "REST"): an axum router around the
//! engine, the store and the run manager. Thin by design: handlers
//! validate, store and hand runs to [`runner::Runner`]; no SQL here and no
//! simulation on the async threads.
//!
//! This version serves health, scenarios, missions, batch runs with their
//! metrics and events, and `openapi.yaml`; live runs, commands, the
//! WebSocket stream, exports and the dashboard are still to come.

pub mod api;
pub mod error;
pub mod runner;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::Response;
use tower_http::timeout::TimeoutLayer;

use crate::store::Store;
use error::ApiError;
use runner::Runner;

/// Largest request body, bytes.
pub const BODY_LIMIT: usize = 2 << 20;
/// Runs waiting beyond the workers before `POST /api/runs` answers 503.
pub const QUEUE: usize = 64;

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    pub runner: Runner,
    /// Bearer token every `/api` route needs, when set.
    pub token: Option<Arc<str>>,
}

impl AppState {
    pub fn new(store: Store, workers: usize, token: Option<String>) -> Self {
        AppState {
            runner: Runner::new(store.clone(), workers, QUEUE),
            store,
            token: token.map(Arc::from),
        }
    }
}

/// Constant-time comparison of two byte strings.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

async fn authorize(
    State(state): State<AppState>,
    req: Request,
    next: Next,
) -> Result<Response, ApiError> {
    if let Some(token) = &state.token {
        let given = req
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "));
        if !given.is_some_and(|g| same(g.as_bytes(), token.as_bytes())) {
            return Err(ApiError::new(
                StatusCode::UNAUTHORIZED,
                "missing or wrong bearer token",
            ));
        }
    }
    Ok(next.run(req).await)
}

/// The whole router.
pub fn app(state: AppState) -> Router {
    let api = api::routes().route_layer(middleware::from_fn_with_state(state.clone(), authorize));
    Router::new()
        .nest("/api", api)
        .route("/openapi.yaml", axum::routing::get(api::openapi))
        .fallback(api::not_found)
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            Duration::from_secs(30),
        ))
        .with_state(state)
}

/// Serves `app` on `listener` until `shutdown` completes.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown)
        .await
}

/// Completes on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
