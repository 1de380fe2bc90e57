//! Runs missions off the async threads, admitted by kind. Batch runs and
//! experiments share the CPU workers: a bounded number at once
//! (`--workers`), the rest waiting in a bounded queue. Live runs
//! (simulated or external) are admitted at once up to their own limit
//! (`--live-sessions`), never wait behind batch work, and take CPU only
//! while they compute a step: each run has a thread of its own in the
//! scheduling lane of its kind ([`lanes`](super::lanes)). Each run steps a
//! [`Simulation`](crate::engine::sim::Simulation) on a blocking thread
//! ([`simulate`](super::simulate)), publishes every step's frame to its
//! [`Hub`](super::hub::Hub), and hands its records to its
//! [writer](super::writer) in batches (one transaction each), so a crash
//! loses at most the batches in flight.
//!
//! A `live` run paces its steps at `dt / speed` of wall time and takes
//! orders between steps: the engine's [`Command`]s, pause, resume and a
//! new speed. Every order is recorded as a `command` event at the first
//! step it affects; replaying the engine commands from the seed gives the
//! same series ([`replay`](super::replay)), which is how [`Job::resume`]
//! continues an interrupted run.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::Semaphore;

use super::control::{Order, Refusal, RunControl, Stop};
use super::hub::Message;
use super::lanes::{self, Lane};
use super::replay::Stored;
use super::session::{Refused, Session};
use super::simulate::{End, Resume, RunError, simulate};
use super::writer;
use crate::engine::metrics::Event;
use crate::experiment::{ExperimentSpec, Plan};
use crate::protocol::frames::{Done, Telemetry, TelemetryAck};
use crate::protocol::{ExperimentStatus, Outgoing, Reason, RunStatus};
use crate::store::{Claim, JobClaim, Store, StoreError};

pub use super::simulate::Job;

/// The pool of simulation workers.
#[derive(Clone)]
pub struct Runner {
    store: Store,
    permits: Arc<Semaphore>,
    /// Batch runs and experiments admitted (running or queued).
    pending: Arc<AtomicUsize>,
    capacity: usize,
    /// Of `capacity`, the places that wait for a worker.
    queue: usize,
    /// Live runs admitted.
    live: Arc<AtomicUsize>,
    live_capacity: usize,
    /// The experiments' simulations: `workers` threads in the batch lane.
    pool: Arc<rayon::ThreadPool>,
    /// The runs this process is running or queueing.
    active: Arc<Mutex<HashMap<i64, Arc<RunControl>>>>,
    /// Runs finished so far by each experiment this process is running.
    experiments: Arc<Mutex<HashMap<i64, Arc<AtomicUsize>>>>,
    /// Experiment runs this worker simulates by a claim.
    jobs: Arc<Mutex<Vec<JobClaim>>>,
    /// Woken when a place is given back (a worker's claim loop looks for
    /// work at once, not at its next poll).
    freed: Arc<tokio::sync::Notify>,
}

/// Why a run could not be accepted.
#[derive(Debug)]
pub struct Busy;

impl Runner {
    /// `workers` batch runs at once and up to `queue` more waiting; up to
    /// `live` live runs at once.
    pub fn new(store: Store, workers: usize, queue: usize, live: usize) -> Self {
        let workers = workers.max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .thread_name(|i| format!("experiment-{i}"))
            .start_handler(|_| lanes::enter(Lane::Batch))
            .build()
            .expect("a thread pool of a few threads can be built");
        Runner {
            store,
            permits: Arc::new(Semaphore::new(workers)),
            pending: Arc::new(AtomicUsize::new(0)),
            capacity: workers + queue,
            queue,
            live: Arc::new(AtomicUsize::new(0)),
            live_capacity: live,
            pool: Arc::new(pool),
            active: Arc::default(),
            experiments: Arc::default(),
            jobs: Arc::default(),
            freed: Arc::default(),
        }
    }

    /// The same runner admitting up to `n` live runs at once.
    pub fn with_live_sessions(mut self, n: usize) -> Self {
        self.live_capacity = n;
        self
    }

    fn active(&self) -> std::sync::MutexGuard<'_, HashMap<i64, Arc<RunControl>>> {
        self.active
            .lock()
            .expect("no thread panics holding the lock")
    }

    /// The control of run `id`, while this process runs or queues it.
    pub fn control(&self, id: i64) -> Option<Arc<RunControl>> {
        self.active().get(&id).cloned()
    }

    /// Asks run `id` to stop; false when this process is not running or
    /// queueing it.
    pub fn cancel(&self, id: i64) -> bool {
        match self.control(id) {
            Some(c) => {
                c.halt(Stop::Cancel);
                true
            }
            None => false,
        }
    }

    /// Stops every run at its next step; each writes what it has and ends
    /// `interrupted` (graceful shutdown).
    pub fn interrupt_all(&self) {
        for c in self.active().values() {
            c.halt(Stop::Interrupt);
        }
    }

    /// Waits until no run is active, or `limit` has passed; true when idle.
    pub async fn idle(&self, limit: Duration) -> bool {
        let until = Instant::now() + limit;
        while !self.active().is_empty() {
            if Instant::now() >= until {
                return false;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        true
    }

    /// Runs finished so far by experiment `id`, while this process runs it.
    pub fn experiment_progress(&self, id: i64) -> Option<usize> {
        self.experiments
            .lock()
            .expect("no thread panics holding the lock")
            .get(&id)
            .map(|d| d.load(Ordering::Relaxed))
    }

    /// Hands `order` to live run `id` and waits until it is applied.
    pub async fn order(&self, id: i64, order: Order) -> Result<Event, Refusal> {
        let control = self
            .control(id)
            .filter(|c| c.live)
            .ok_or(Refusal::NotLive)?;
        let rx = control.submit(order)?;
        // Not holding the control while waiting: if the run ends first, its
        // inbox (with the reply) is dropped and the wait ends.
        drop(control);
        match rx.await {
            Ok(Ok(event)) => Ok(event),
            Ok(Err(e)) => Err(Refusal::Invalid(e)),
            Err(_) => Err(Refusal::Ended),
        }
    }

    /// Takes one telemetry report for external session `run` (what the
    /// REST route and the stream's `telemetry` frames share): `report` is
    /// the parsed report, or why it did not parse (counted as invalid
    /// once the session is known to run).
    pub fn report(
        &self,
        run: i64,
        report: Result<Telemetry, Refused>,
    ) -> Result<TelemetryAck, Refused> {
        let not_running = |m: String| Refused {
            reason: Reason::NotRunning,
            message: m,
            field: None,
        };
        let control = self.control(run).ok_or_else(|| {
            not_running(format!("run {run} is not running: no reports are taken"))
        })?;
        let session = control.session.clone().ok_or_else(|| {
            not_running(format!(
                "run {run} is not an external-world session: it takes no telemetry"
            ))
        })?;
        let t = report.inspect_err(|_| session.count_invalid())?;
        let accepted = session.submit(&t)?;
        control.poke();
        Ok(accepted)
    }

    /// Reserves a place for a run of kind `live` (a live run, or a batch
    /// run or experiment), or says that kind is full.
    pub fn reserve(&self, live: bool) -> Result<(), Busy> {
        let (count, capacity) = self.places(live);
        let mut now = count.load(Ordering::SeqCst);
        loop {
            if now >= capacity {
                return Err(Busy);
            }
            match count.compare_exchange(now, now + 1, Ordering::SeqCst, Ordering::SeqCst) {
                Ok(_) => return Ok(()),
                Err(v) => now = v,
            }
        }
    }

    fn places(&self, live: bool) -> (&AtomicUsize, usize) {
        if live {
            (&self.live, self.live_capacity)
        } else {
            (&self.pending, self.capacity)
        }
    }

    /// Live runs admitted now.
    pub fn live_sessions(&self) -> usize {
        self.live.load(Ordering::SeqCst)
    }

    pub(crate) async fn permit(&self) -> tokio::sync::OwnedSemaphorePermit {
        self.permits
            .clone()
            .acquire_owned()
            .await
            .expect("the semaphore is never closed")
    }

    /// Releases a reservation of kind `live`.
    pub fn release(&self, live: bool) {
        self.places(live).0.fetch_sub(1, Ordering::SeqCst);
        self.freed.notify_one();
    }

    /// Completes when a place is given back (or was since the last call).
    pub async fn place_freed(&self) {
        self.freed.notified().await;
    }

    /// Starts `job` (a reservation must be held).
    pub fn start(&self, job: Job) {
        let this = self.clone();
        let session = job
            .external
            .map(|x| Arc::new(Session::new(&job.mission, x)));
        let control = Arc::new(RunControl::new(job.live, job.speed, session).claimed(job.claim));
        self.active().insert(job.id, control.clone());
        tokio::spawn(async move {
            // Live runs never wait for a worker: they take CPU only while
            // they compute a step.
            let live = job.live;
            let permit = if live {
                None
            } else {
                Some(this.permit().await)
            };
            let id = job.id;
            let fence = job.claim;
            let end = this.execute(job, &control).await;
            // However it ended (stopped before it started, failed to build,
            // panicked, done), it takes no more orders.
            control.close_inbox();
            if let Some(done) = this.record_end(id, fence, end).await {
                control.hub.publish(Message::Done(done.to_text().into()));
            }
            this.active().remove(&id);
            drop(permit);
            this.release(live);
        });
    }

    /// Records how run `id` ended; the stream's `done` frame, unless the
    /// run is not over: a claimed run that was interrupted goes back to
    /// the queue for another worker to resume, and one whose claim was
    /// taken over writes nothing more.
    async fn record_end(
        &self,
        id: i64,
        fence: Option<i64>,
        end: Result<End, RunError>,
    ) -> Option<Done> {
        let (status, summary) = match (end, fence) {
            (Err(RunError::Store(StoreError::Fenced { .. })), Some(_)) => {
                tracing::warn!(
                    run = id,
                    "another worker took the run over; this one stopped"
                );
                return None;
            }
            (Ok((RunStatus::Interrupted, _)), Some(generation)) => {
                match self.store.release(id, generation).await {
                    Ok(true) => tracing::info!(run = id, "given back to the queue"),
                    Ok(false) => tracing::warn!(run = id, "the claim had already gone"),
                    Err(e) => tracing::error!(run = id, error = %e, "could not give the run back"),
                }
                return None;
            }
            (Ok(end), _) => end,
            (Err(e), _) => {
                tracing::error!(run = id, error = %e, "run failed");
                (RunStatus::Failed, None)
            }
        };
        let error = (status == RunStatus::Failed).then_some("internal error");
        match self
            .store
            .finish(id, status, summary.as_deref(), error, fence)
            .await
        {
            Ok(()) => {}
            Err(StoreError::Fenced { .. }) => {
                tracing::warn!(run = id, "another worker took the run over before its end");
                return None;
            }
            Err(e) => tracing::error!(run = id, error = %e, "could not record the run's end"),
        }
        let summary = summary
            .as_deref()
            .and_then(|s| serde_json::from_str(s).ok())
            .unwrap_or(serde_json::Value::Null);
        Some(Done {
            run: id,
            status,
            summary,
        })
    }

    /// The runs this process holds by a claim, with their generations.
    pub fn held(&self) -> Vec<Claim> {
        self.active()
            .iter()
            .filter_map(|(&run, c)| c.claim.map(|generation| Claim { run, generation }))
            .collect()
    }

    /// The experiment runs this process holds by a claim.
    pub fn held_jobs(&self) -> Vec<JobClaim> {
        self.jobs
            .lock()
            .expect("no thread panics holding the lock")
            .clone()
    }

    /// Records that this process holds `job` (`true`) or no longer does.
    pub fn hold_job(&self, job: JobClaim, held: bool) {
        let mut jobs = self.jobs.lock().expect("no thread panics holding the lock");
        jobs.retain(|j| j != &job);
        if held {
            jobs.push(job);
        }
    }

    /// Stops run `id` as `why` says, if this process runs it.
    pub fn halt(&self, id: i64, why: Stop) {
        if let Some(c) = self.control(id) {
            c.halt(why);
        }
    }

    /// Batch runs and experiments admitted now (running or waiting for a
    /// worker).
    pub fn batch_pending(&self) -> usize {
        self.pending.load(Ordering::SeqCst)
    }

    /// Batch runs that simulate at once.
    pub fn workers(&self) -> usize {
        self.capacity - self.queue
    }

    /// Live runs admitted at most.
    pub fn live_capacity(&self) -> usize {
        self.live_capacity
    }

    /// What a resumed run replays, from storage.
    async fn stored(&self, id: i64) -> Result<Option<Resume>, RunError> {
        let Some(last) = self.store.last_step(id).await? else {
            return Ok(None);
        };
        let stored = Stored::load(&self.store, id, last).await?;
        let check = self.store.records(id, last, last + 1).await?;
        Ok(Some(Resume {
            last,
            stored,
            check: check.into_iter().next().map(|c| c.record),
        }))
    }

    /// Runs `job` to its end; returns its final status and summary once
    /// every step it took is written.
    async fn execute(&self, job: Job, control: &Arc<RunControl>) -> Result<End, RunError> {
        match control.stopping() {
            Stop::Go => {}
            stop => return Ok((stop.status(), None)),
        }
        let resume = if job.resume {
            self.stored(job.id).await?
        } else {
            None
        };
        // The thread applies the orders that came before its first step.
        // (A claim marked the run running.)
        if job.claim.is_none() {
            self.store.mark_running(job.id).await?;
        }
        let (sender, written) = writer::start(self.store.clone(), job.id, job.claim);
        let thread = control.clone();
        let lane = match (job.live, job.external.is_some()) {
            (true, true) => Lane::External,
            (true, false) => Lane::Live,
            (false, _) => Lane::Batch,
        };
        let name = format!("run-{}", job.id);
        let end = lanes::run_on(lane, name, move || simulate(&job, resume, &thread, &sender))
            .await
            .map_err(RunError::Panic);
        // The thread's sender is gone with it: every batch is handed over.
        // A failed write is the run's error, whatever the thread said.
        written.finish().await?;
        end?
    }

    /// Starts experiment `id` (a reservation must be held). It takes one
    /// worker place and runs its simulations on the rayon pool.
    pub fn start_experiment(&self, id: i64, spec: ExperimentSpec, plan: Plan) {
        let this = self.clone();
        let done = Arc::new(AtomicUsize::new(0));
        self.experiments
            .lock()
            .expect("no thread panics holding the lock")
            .insert(id, done.clone());
        tokio::spawn(async move {
            let permit = this.permit().await;
            let store = this.store.clone();
            let outcome = async {
                store
                    .set_experiment_status(id, ExperimentStatus::Running)
                    .await?;
                let pool = this.pool.clone();
                let result = lanes::run_on(Lane::Batch, format!("experiment-{id}"), move || {
                    pool.install(|| {
                        crate::experiment::run_plan(&spec, &plan, &|| {
                            done.fetch_add(1, Ordering::Relaxed);
                        })
                    })
                })
                .await
                .unwrap_or_else(|p| Err(crate::mission::MissionError::new("", p)));
                match result {
                    Ok(out) => {
                        let text = serde_json::to_string(&out).expect("results serialise");
                        store
                            .finish_experiment(id, ExperimentStatus::Done, Some(&text), None)
                            .await
                            .map(drop)
                    }
                    Err(e) => store
                        .finish_experiment(id, ExperimentStatus::Failed, None, Some(&e.to_string()))
                        .await
                        .map(drop),
                }
            }
            .await;
            if let Err(e) = outcome {
                tracing::error!(experiment = id, error = %e, "experiment failed");
                let _ = this
                    .store
                    .finish_experiment(id, ExperimentStatus::Failed, None, Some("internal error"))
                    .await;
            }
            this.experiments
                .lock()
                .expect("no thread panics holding the lock")
                .remove(&id);
            drop(permit);
            this.release(false);
        });
    }
}
