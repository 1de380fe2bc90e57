//! Runs missions off the async threads: a bounded number at once
//! (`--workers`), the rest waiting in a bounded queue. Each run steps a
//! [`Simulation`] on a blocking thread and hands its records to storage in
//! batches, so a crash loses at most the batch in flight.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use tokio::sync::Semaphore;

use crate::engine::sim::Simulation;
use crate::experiment::ExperimentSpec;
use crate::mission::Mission;
use crate::store::Store;

/// Steps written per transaction.
pub const BATCH: usize = 50;

/// The pool of simulation workers.
#[derive(Clone)]
pub struct Runner {
    store: Store,
    permits: Arc<Semaphore>,
    pending: Arc<AtomicUsize>,
    capacity: usize,
    /// Cancellation flags of the runs this process is running or queueing.
    active: Arc<Mutex<HashMap<i64, Arc<AtomicBool>>>>,
}

/// Why a run could not be accepted.
#[derive(Debug)]
pub struct Busy;

impl Runner {
    /// `workers` runs at once, and up to `queue` more waiting.
    pub fn new(store: Store, workers: usize, queue: usize) -> Self {
        let workers = workers.max(1);
        Runner {
            store,
            permits: Arc::new(Semaphore::new(workers)),
            pending: Arc::new(AtomicUsize::new(0)),
            capacity: workers + queue,
            active: Arc::default(),
        }
    }

    /// Asks run `id` to stop; false when this process is not running or
    /// queueing it.
    pub fn cancel(&self, id: i64) -> bool {
        let active = self
            .active
            .lock()
            .expect("no thread panics holding the lock");
        match active.get(&id) {
            Some(flag) => {
                flag.store(true, Ordering::SeqCst);
                true
            }
            None => false,
        }
    }

    /// Reserves a place for a run, or says the queue is full.
    pub fn reserve(&self) -> Result<(), Busy> {
        let mut now = self.pending.load(Ordering::SeqCst);
        loop {
            if now >= self.capacity {
                return Err(Busy);
            }
            match self
                .pending
                .compare_exchange(now, now + 1, Ordering::SeqCst, Ordering::SeqCst)
            {
                Ok(_) => return Ok(()),
                Err(v) => now = v,
            }
        }
    }

    async fn permit(&self) -> tokio::sync::OwnedSemaphorePermit {
        self.permits
            .clone()
            .acquire_owned()
            .await
            .expect("the semaphore is never closed")
    }

    /// Releases a reservation that was not used.
    pub fn release(&self) {
        self.pending.fetch_sub(1, Ordering::SeqCst);
    }

    /// Starts run `id` of `mission` (a reservation must be held).
    pub fn start(&self, id: i64, mission: Mission, seed: u64) {
        let this = self.clone();
        let cancel = Arc::new(AtomicBool::new(false));
        self.active
            .lock()
            .expect("no thread panics holding the lock")
            .insert(id, cancel.clone());
        tokio::spawn(async move {
            let permit = this.permit().await;
            let outcome = this.execute(id, mission, seed, cancel).await;
            if let Err(e) = outcome {
                tracing::error!(run = id, error = %e, "run failed");
                let _ = this
                    .store
                    .finish(id, "failed", None, Some("internal error"))
                    .await;
            }
            this.active
                .lock()
                .expect("no thread panics holding the lock")
                .remove(&id);
            drop(permit);
            this.release();
        });
    }

    async fn execute(
        &self,
        id: i64,
        mission: Mission,
        seed: u64,
        cancel: Arc<AtomicBool>,
    ) -> crate::store::Result<()> {
        if cancel.load(Ordering::SeqCst) {
            return self.store.finish(id, "cancelled", None, None).await;
        }
        self.store.mark_running(id).await?;
        let store = self.store.clone();
        let handle = tokio::runtime::Handle::current();
        let stop = cancel.clone();
        let result = tokio::task::spawn_blocking(move || -> crate::store::Result<String> {
            let mut sim =
                Simulation::new(&mission, seed).expect("missions are validated before they run");
            let mut steps = vec![sim.last_record().clone()];
            let mut events = Vec::new();
            while !sim.is_finished() && !stop.load(Ordering::SeqCst) {
                let r = sim.step();
                steps.push(r.record);
                events.extend(r.events);
                if steps.len() >= BATCH {
                    handle.block_on(store.append(id, &steps, &events))?;
                    steps.clear();
                    events.clear();
                }
            }
            handle.block_on(store.append(id, &steps, &events))?;
            Ok(serde_json::to_string(&sim.summary()).expect("summaries serialise"))
        })
        .await
        .expect("the simulation does not panic");
        let summary = result?;
        let status = if cancel.load(Ordering::SeqCst) {
            "cancelled"
        } else {
            "done"
        };
        self.store.finish(id, status, Some(&summary), None).await
    }

    /// Starts experiment `id` (a reservation must be held). It takes one
    /// worker place and runs its simulations on the rayon pool.
    pub fn start_experiment(&self, id: i64, spec: ExperimentSpec) {
        let this = self.clone();
        tokio::spawn(async move {
            let permit = this.permit().await;
            let store = this.store.clone();
            let outcome = async {
                store.set_experiment_status(id, "running").await?;
                let result =
                    tokio::task::spawn_blocking(move || crate::experiment::run(&spec, &|| {}))
                        .await
                        .expect("experiments do not panic");
                match result {
                    Ok(out) => {
                        let text = serde_json::to_string(&out).expect("results serialise");
                        store.finish_experiment(id, "done", Some(&text), None).await
                    }
                    Err(e) => {
                        store
                            .finish_experiment(id, "failed", None, Some(&e.to_string()))
                            .await
                    }
                }
            }
            .await;
            if let Err(e) = outcome {
                tracing::error!(experiment = id, error = %e, "experiment failed");
                let _ = this
                    .store
                    .finish_experiment(id, "failed", None, Some("internal error"))
                    .await;
            }
            drop(permit);
            this.release();
        });
    }
}
