//! A run's writer: an async task that appends the batches its simulation
//! thread hands it, in order, one transaction each, so that the thread
//! never waits on SQLite (only, through the bounded channel, on a writer
//! [`WRITE_QUEUE`] batches behind).
//!
//! A failed write stops the writer: the thread's next hand-over fails, and
//! [`Finish::finish`] returns the error, so the run fails as it did when it
//! wrote itself. The runner finishes the writer before it records a run's
//! end, so whatever reads the run next (a resume, a late stream) sees
//! every step written.

use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::limits::WRITE_QUEUE;
use crate::store::{Batch, Store, StoreError};

/// The writer stopped (a write failed; [`Finish::finish`] says why).
#[derive(Debug)]
pub struct Stopped;

/// Starts the writer of run `run` on the current runtime (with its
/// claim's `fence`, for a run a worker claimed): the thread's half, and
/// the task to finish.
pub fn start(store: Store, run: i64, fence: Option<i64>) -> (Sender, Finish) {
    let (tx, mut rx) = mpsc::channel::<Batch>(WRITE_QUEUE);
    let task = tokio::spawn(async move {
        while let Some(batch) = rx.recv().await {
            store.append(run, &batch, fence).await?;
        }
        Ok(())
    });
    (Sender(tx), Finish(task))
}

/// The simulation thread's half.
#[derive(Clone)]
pub struct Sender(mpsc::Sender<Batch>);

impl Sender {
    /// Hands `batch` over from a blocking thread; empties it.
    pub fn send_blocking(&self, batch: &mut Batch) -> Result<(), Stopped> {
        if batch.is_empty() {
            return Ok(());
        }
        self.0
            .blocking_send(std::mem::take(batch))
            .map_err(|_| Stopped)
    }
}

/// The writer's task, to await once every sender is gone.
pub struct Finish(JoinHandle<Result<(), StoreError>>);

impl Finish {
    /// Waits until every batch handed over is written (every [`Sender`]
    /// must be dropped first), or returns the write that failed.
    pub async fn finish(self) -> Result<(), StoreError> {
        match self.0.await {
            Ok(r) => r,
            Err(e) if e.is_panic() => std::panic::resume_unwind(e.into_panic()),
            // The runtime is going away.
            Err(_) => Err(StoreError::Sqlx(sqlx::Error::WorkerCrashed)),
        }
    }
}
