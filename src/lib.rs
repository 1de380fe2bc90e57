//! uavsearch: cooperative search by heterogeneous UAV fleets.
//!
//! It implements the method of Liu and Hao, "Research on Cooperative Search
//! Technology of Heterogeneous UAVs in Complex Environments": target
//! existence probability and uncertainty maps, distributed model predictive
//! control on a jump grid, expert systems that tune the search online,
//! threat avoidance, and low-bandwidth message packages relayed by a
//! fixed-wing UAV.
//!
//! # Layout
//!
//! - [`engine`]: the search model; pure and deterministic, no I/O.
//! - [`mission`]: the mission document, its validation and limits, and the
//!   built-in scenarios.
//! - [`experiment`]: Monte Carlo over seeds and variants, statistics, and
//!   the decision-time study.
//! - [`server`]: the HTTP and WebSocket service (axum on hyper) around the
//!   engine: REST handlers, the run manager for batch and live runs, the
//!   per-run frame hub and stream sessions, exports, and the dashboard
//!   embedded from `web/`.
//! - [`protocol`]: the typed frames and payloads the server, its clients
//!   and the store share.
//! - [`store`]: SQLite or PostgreSQL storage (sqlx); the only place that
//!   writes SQL.
//! - [`cli`]: the `uavsearch` commands.
//! - [`emulator`]: `uavsearch emulate`, simulated vehicles for an
//!   external-world session (a client of the service).
//!
//! Data flows one way: mission -> engine steps -> frames -> (stream, store).

pub mod cli;
pub mod emulator;
pub mod engine;
pub mod experiment;
pub mod mission;
pub mod protocol;
pub mod report;
pub mod server;
pub mod store;
