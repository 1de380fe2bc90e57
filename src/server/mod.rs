//! The HTTP service (service spec "REST"): an axum router around the
//! engine, the store and the run manager. Thin by design: handlers
//! validate, store and hand runs to [`runner::Runner`]; no SQL here and no
//! simulation on the async threads.
//!
//! [`serve`] runs its own accept loop on hyper so that it can bound how
//! long a client may take to send its headers (axum's `serve` installs no
//! such timer), and shuts down in order: stop accepting, close every
//! WebSocket with a close frame, interrupt running runs (each writes what
//! it has and ends `interrupted`), then checkpoint the database.

mod auth;
pub mod cluster;
pub mod control;
pub mod error;
pub mod export;
pub mod frame;
pub mod hub;
pub mod lanes;
pub mod limits;
pub mod lookup;
pub mod plan;
pub mod remote;
pub mod replay;
pub mod retention;
pub mod routes;
pub mod runner;
pub mod session;
pub mod simulate;
pub mod state;
pub mod stream;
pub mod web;
pub mod writer;

use std::future::Future;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{Method, StatusCode, header};
use axum::middleware;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::timeout::TimeoutLayer;

pub use limits::{BODY_LIMIT, HEADER_TIMEOUT, QUEUE, REQUEST_TIMEOUT};
pub use state::AppState;

/// The whole router.
pub fn app(state: AppState) -> Router {
    let api = routes::routes().route_layer(middleware::from_fn_with_state(
        state.clone(),
        auth::authorize,
    ));
    let mut router = Router::new()
        .nest("/api", api)
        .route("/openapi.yaml", axum::routing::get(routes::openapi))
        .merge(web::routes())
        .fallback(routes::not_found)
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            REQUEST_TIMEOUT,
        ));
    if !state.cors.is_empty() {
        router = router.layer(
            CorsLayer::new()
                .allow_origin(AllowOrigin::list(state.cors.iter().cloned()))
                .allow_methods([Method::GET, Method::POST, Method::DELETE])
                .allow_headers([header::AUTHORIZATION, header::CONTENT_TYPE, header::ACCEPT])
                .max_age(Duration::from_secs(600)),
        );
    }
    router.with_state(state)
}

/// Kernel send buffer of every connection, bytes. Bounding it keeps the
/// memory a slow client can pin small (the kernel would otherwise grow it
/// to megabytes), and lets the stream notice such a client within a few
/// hundred frames.
pub const SEND_BUFFER: u32 = 256 << 10;

/// A listener on `addr` whose connections inherit [`SEND_BUFFER`].
pub async fn bind(addr: &str) -> std::io::Result<tokio::net::TcpListener> {
    let mut last = None;
    for a in tokio::net::lookup_host(addr).await? {
        let socket = if a.is_ipv4() {
            tokio::net::TcpSocket::new_v4()?
        } else {
            tokio::net::TcpSocket::new_v6()?
        };
        socket.set_reuseaddr(true)?;
        socket.set_send_buffer_size(SEND_BUFFER)?;
        match socket.bind(a).and_then(|()| socket.listen(1024)) {
            Ok(l) => return Ok(l),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the address resolves to nothing",
        )
    }))
}

/// Serves `app` on `listener` until `shutdown` completes, then shuts down
/// in order (see the module documentation).
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let router = app(state.clone());
    serve_router(listener, state, router, shutdown).await
}

/// The router of a worker's health port: `GET /api/health` alone.
pub fn health_app(state: AppState) -> Router {
    Router::new()
        .route("/api/health", axum::routing::get(routes::health))
        .fallback(routes::not_found)
        .with_state(state)
}

/// A worker without a health port: simulates what it claims until
/// `shutdown`, then stops as [`serve`] does.
pub async fn work(state: AppState, shutdown: impl Future<Output = ()> + Send + 'static) {
    shutdown.await;
    tracing::info!("shutting down");
    state.closing.send_replace(true);
    state.runner.interrupt_all();
    wind_down(&state).await;
}

/// Serves `router` on `listener` until `shutdown`, then stops in order.
pub async fn serve_router(
    listener: tokio::net::TcpListener,
    state: AppState,
    router: Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    // Every connection task holds a sender: when all are gone, every
    // connection has ended.
    let (open_tx, mut open_rx) = tokio::sync::mpsc::channel::<()>(1);
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        tokio::select! {
            accepted = listener.accept() => {
                let stream = match accepted {
                    Ok((stream, _)) => stream,
                    Err(e) => {
                        // Out of file descriptors and the like: back off.
                        tracing::warn!(error = %e, "accept failed");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        continue;
                    }
                };
                let service = TowerToHyperService::new(router.clone());
                let conn = http1::Builder::new()
                    .timer(TokioTimer::new())
                    .header_read_timeout(HEADER_TIMEOUT)
                    .serve_connection(TokioIo::new(stream), service)
                    .with_upgrades();
                let mut closing = state.closing.subscribe();
                let open = open_tx.clone();
                tokio::spawn(async move {
                    let mut conn = std::pin::pin!(conn);
                    let ended = tokio::select! {
                        r = conn.as_mut() => Some(r),
                        _ = closing.wait_for(|c| *c) => None,
                    };
                    let result = match ended {
                        Some(r) => r,
                        None => {
                            // Finish the request in flight, then close.
                            conn.as_mut().graceful_shutdown();
                            conn.await
                        }
                    };
                    if let Err(e) = result {
                        tracing::debug!(error = %e, "connection ended with an error");
                    }
                    drop(open);
                });
            }
            _ = &mut shutdown => break,
        }
    }
    drop(listener);
    tracing::info!("shutting down");
    state.closing.send_replace(true);
    state.runner.interrupt_all();
    drop(open_tx);
    if tokio::time::timeout(Duration::from_secs(10), open_rx.recv())
        .await
        .is_err()
    {
        tracing::warn!("connections still open after 10 s; closing them");
    }
    wind_down(&state).await;
    Ok(())
}

/// The end of a shutdown: the runs write what they have (a worker's go
/// back to the queue), the process leaves the database's members, the
/// database is checkpointed and closed.
async fn wind_down(state: &AppState) {
    if !state.runner.idle(Duration::from_secs(30)).await {
        tracing::warn!("runs still active after 30 s");
    }
    if let Some(id) = &state.member
        && let Err(e) = state.store.deregister(id).await
    {
        tracing::warn!(error = %e, "could not leave the database's members");
    }
    if let Err(e) = state.store.close().await {
        tracing::error!(error = %e, "could not checkpoint the database");
    }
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
