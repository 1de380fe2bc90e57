//! What the service, its clients and its store say to each other: the
//! typed forms of the stream's frames and of the REST payloads that more
//! than one part of the crate reads or writes.
//!
//! The engine's records ([`crate::engine::metrics`]) are deterministic and
//! compare with `==`; what the service shows and stores puts the decision
//! wall times beside them ([`record`]).
//!
//! This module is plain data and serde; it never does I/O.

pub mod record;

pub use record::{RunDocument, TimedRecord, TimedSummary};
