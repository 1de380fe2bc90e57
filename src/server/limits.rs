//! The service's stated limits and pacing constants, in one leaf module
//! that every other server module may read (so that none imports another
//! for a constant).

use std::time::Duration;

/// Largest request body, bytes.
pub const BODY_LIMIT: usize = 2 << 20;
/// Runs waiting beyond the workers before `POST /api/runs` answers 429.
pub const QUEUE: usize = 64;
/// Live runs (simulated or external) admitted at once by default
/// (`serve --live-sessions`); beyond it `POST /api/runs` answers 429.
pub const LIVE_SESSIONS: usize = 64;
/// A live step published later than this after it was due counts as late
/// (`pacing.late_steps` of `GET /api/runs/{id}`).
pub const LATE_TOLERANCE: Duration = Duration::from_millis(100);
/// A client must send a request's headers within this.
pub const HEADER_TIMEOUT: Duration = Duration::from_secs(10);
/// A request must be answered within this (WebSocket streams excepted,
/// once upgraded).
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(30);

/// Steps written per transaction (at most).
pub const BATCH: usize = 50;
/// Batches a run may hand its writer ahead of the one being written. A
/// crash loses the batch being written, these, and the steps not yet
/// batched; the stream's hub keeps enough recent frames to cover them all.
pub const WRITE_QUEUE: usize = 1;
/// A live run writes at least this often.
pub const LIVE_FLUSH: Duration = Duration::from_secs(1);

/// Slowest and fastest pacing a live run may ask for (times real time).
pub const MIN_SPEED: f64 = 0.01;
pub const MAX_SPEED: f64 = 1000.0;

// The limits of an experiment over the API are the experiment module's
// (`experiment::Limits::SERVICE`, numbers in `mission::limits`).

/// Longest wait of `GET .../next?after=`.
pub const NEXT_WAIT: Duration = Duration::from_secs(20);
