//! What the service, its clients and its store say to each other: the
//! typed forms of the stream's frames and of the REST payloads that more
//! than one part of the crate reads or writes.
//!
//! - [`status`]: run status, mode and world, experiment status (serde and
//!   `sqlx::Type`, stored as the same words).
//! - [`frames`]: every WebSocket frame, both ways, and the telemetry and
//!   plans of external sessions.
//! - [`rest`]: stored rows as the API shows them and the small answers of
//!   the write routes.
//! - [`record`]: the engine's records with the decision wall times beside
//!   them. The engine's records ([`crate::engine::metrics`]) are
//!   deterministic and compare with `==`.
//! - [`client`]: the one small HTTP/1.1 client of the emulator and the
//!   tests.
//!
//! Apart from [`client`], this module is plain data and serde; it never
//! does I/O.

pub mod client;
pub mod frames;
pub mod record;
pub mod rest;
pub mod status;

pub use frames::{
    ClientFrame, ClientFrameError, Done, ErrorFrame, Frame, Hello, Lagged, Outgoing, Plan,
    StepFrame, Telemetry, TelemetryAck, TelemetryError,
};
pub use record::{RunDocument, TimedRecord, TimedSummary};
pub use rest::{Reason, RunRow, UavStatus};
pub use status::{ExperimentStatus, Mode, RunStatus, World};
