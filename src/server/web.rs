//! The dashboard (service spec "Dashboard"): the files of `web/`, embedded
//! in the binary so that it serves them from any working directory. The
//! app routes in the browser; the server answers its page URLs
//! (`/`, `/runs/{id}`, `/experiments/{id}`) with the same page.

use axum::Router;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;

use super::AppState;

const INDEX: &str = include_str!("../../web/index.html");
const APP: &str = include_str!("../../web/app.js");
const STYLE: &str = include_str!("../../web/style.css");

/// One embedded file, always revalidated (the binary may change under it).
fn asset(content_type: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
}

async fn index() -> impl IntoResponse {
    asset("text/html; charset=utf-8", INDEX)
}

async fn app() -> impl IntoResponse {
    asset("text/javascript; charset=utf-8", APP)
}

async fn style() -> impl IntoResponse {
    asset("text/css; charset=utf-8", STYLE)
}

/// The dashboard's routes (outside `/api`, no token: the page asks for one
/// when the API wants it).
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(index))
        .route("/runs/{id}", get(index))
        .route("/experiments/{id}", get(index))
        .route("/app.js", get(app))
        .route("/style.css", get(style))
}
