//! What every handler and stream session shares.

use std::sync::Arc;

use axum::http::HeaderValue;

use super::cluster::Role;
use super::limits::{LIVE_SESSIONS, QUEUE};
use super::runner::Runner;
use crate::store::Store;

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    pub runner: Runner,
    /// Bearer token every `/api` route needs, when set.
    pub token: Option<Arc<str>>,
    /// Origins allowed by CORS (none: CORS off).
    pub cors: Arc<[HeaderValue]>,
    /// Becomes true when the server shuts down.
    pub closing: Arc<tokio::sync::watch::Sender<bool>>,
    /// A base map's tile URL template (`{z}`, `{x}`, `{y}`) the dashboard
    /// draws under the map (`serve --tiles`; none: no base map).
    pub tiles: Option<Arc<str>>,
    /// What this process does (`serve --role`).
    pub role: Role,
    /// This process's id among the database's members (PostgreSQL).
    pub member: Option<Arc<str>>,
    /// Runs other processes wrote new steps of, or ended (an API server on
    /// PostgreSQL: the streams of runs a worker simulates follow them).
    pub news: Option<tokio::sync::broadcast::Sender<i64>>,
    /// Orders a worker answered, by command id (an API server on
    /// PostgreSQL).
    pub replies: Option<tokio::sync::broadcast::Sender<i64>>,
}

impl AppState {
    pub fn new(store: Store, workers: usize, token: Option<String>) -> Self {
        AppState {
            runner: Runner::new(store.clone(), workers, QUEUE, LIVE_SESSIONS),
            store,
            token: token.map(Arc::from),
            cors: Arc::from(Vec::new()),
            closing: Arc::new(tokio::sync::watch::channel(false).0),
            tiles: None,
            role: Role::All,
            member: None,
            news: None,
            replies: None,
        }
    }

    /// The same state for a process of `role`.
    pub fn with_role(mut self, role: Role) -> Self {
        self.role = role;
        self
    }

    /// A base map from tiles at `template` (`https://.../{z}/{x}/{y}.png`).
    pub fn with_tiles(mut self, template: Option<String>) -> Self {
        self.tiles = template.map(Arc::from);
        self
    }

    /// Admits up to `n` live runs at once (default [`LIVE_SESSIONS`]).
    pub fn with_live_sessions(mut self, n: usize) -> Self {
        self.runner = self.runner.with_live_sessions(n);
        self
    }

    /// Allows cross-origin requests from `origins` (each like
    /// `https://ops.example.org`).
    pub fn with_cors(mut self, origins: Vec<HeaderValue>) -> Self {
        self.cors = Arc::from(origins);
        self
    }
}
