//! Runs missions off the async threads: a bounded number at once
//! (`--workers`), the rest waiting in a bounded queue. Each run steps a
//! [`Simulation`] on a blocking thread, publishes every step's frame to its
//! [`Hub`], and hands its records to storage in batches (one transaction
//! each), so a crash loses at most the batch in flight.
//!
//! A `live` run paces its steps at `dt / speed` of wall time and takes
//! orders between steps: the engine's [`Command`]s, pause, resume and a
//! new speed. Every order is recorded as a `command` event at the first
//! step it affects; replaying the engine commands from the seed gives the
//! same series, which is how [`Job::resume`] continues an interrupted run.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tokio::sync::{Semaphore, oneshot};

use super::frame::{Maps, StepFrame, done_json};
use super::hub::{Hub, LiveFrame, Message};
use super::session::{ExternalSpec, Session};
use crate::engine::metrics::{Event, EventKind};
use crate::engine::sim::{Simulation, StepInput};
use crate::experiment::ExperimentSpec;
use crate::mission::Mission;
use crate::mission::{Command, CommandError};
use crate::store::{Batch, Store};

/// Steps written per transaction (at most).
pub const BATCH: usize = 50;
/// A live run writes at least this often.
const LIVE_FLUSH: Duration = Duration::from_secs(1);

/// An operator's order to a live run.
#[derive(Clone, Debug, PartialEq)]
pub enum Order {
    Engine(Command),
    Pause,
    Resume,
    Speed(f64),
}

impl Order {
    /// The order as a command document (what its event records).
    fn document(&self) -> Value {
        match self {
            Order::Engine(c) => serde_json::to_value(c).expect("commands serialise"),
            Order::Pause => json!({"kind": "pause"}),
            Order::Resume => json!({"kind": "resume"}),
            Order::Speed(s) => json!({"kind": "set_speed", "speed": s}),
        }
    }
}

/// Why an order was not carried out.
#[derive(Debug)]
pub enum Refusal {
    /// The run is not live in this process (ended, batch, unknown).
    NotLive,
    /// The engine refused the command.
    Invalid(CommandError),
    /// The run ended before it took the order.
    Ended,
    /// The run is still queued.
    NotStarted,
}

type Reply = oneshot::Sender<Result<Event, CommandError>>;

struct Inbox {
    orders: VecDeque<(Order, Reply)>,
    paused: bool,
    speed: f64,
    /// The simulation is stepping: orders will be taken.
    open: bool,
}

const GO: u8 = 0;
const CANCEL: u8 = 1;
const INTERRUPT: u8 = 2;

/// What the API and the stream share with a run in progress.
pub struct RunControl {
    pub live: bool,
    stop: AtomicU8,
    inbox: Mutex<Inbox>,
    wake: Condvar,
    pub hub: Hub,
    /// External-world sessions: telemetry in, plans out.
    pub session: Option<Arc<Session>>,
}

impl RunControl {
    fn new(live: bool, speed: f64, session: Option<Arc<Session>>) -> Self {
        RunControl {
            session,
            live,
            stop: AtomicU8::new(GO),
            inbox: Mutex::new(Inbox {
                orders: VecDeque::new(),
                paused: false,
                speed,
                open: false,
            }),
            wake: Condvar::new(),
            hub: Hub::default(),
        }
    }

    fn inbox(&self) -> std::sync::MutexGuard<'_, Inbox> {
        self.inbox
            .lock()
            .expect("no thread panics holding the inbox")
    }

    fn halt(&self, why: u8) {
        // A cancel does not override an interrupt, nor the reverse.
        let _ = self
            .stop
            .compare_exchange(GO, why, Ordering::SeqCst, Ordering::SeqCst);
        let _guard = self.inbox();
        self.wake.notify_all();
    }

    /// Wakes the run's thread (a report arrived: the step may not need to
    /// wait for its interval).
    pub fn poke(&self) {
        let _guard = self.inbox();
        self.wake.notify_all();
    }

    fn stopping(&self) -> u8 {
        self.stop.load(Ordering::SeqCst)
    }

    /// `(paused, speed)` now.
    pub fn pacing(&self) -> (bool, f64) {
        let i = self.inbox();
        (i.paused, i.speed)
    }
}

/// A run to execute.
#[derive(Clone, Debug)]
pub struct Job {
    pub id: i64,
    pub mission: Mission,
    pub seed: u64,
    pub live: bool,
    pub speed: f64,
    /// Continue an interrupted run: re-simulate to its last stored step
    /// (applying its stored commands) and carry on from there.
    pub resume: bool,
    /// Set for a live session whose world is outside the service.
    pub external: Option<ExternalSpec>,
}

/// The pool of simulation workers.
#[derive(Clone)]
pub struct Runner {
    store: Store,
    permits: Arc<Semaphore>,
    pending: Arc<AtomicUsize>,
    capacity: usize,
    /// The runs this process is running or queueing.
    active: Arc<Mutex<HashMap<i64, Arc<RunControl>>>>,
    /// Runs finished so far by each experiment this process is running.
    experiments: Arc<Mutex<HashMap<i64, Arc<AtomicUsize>>>>,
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
            experiments: Arc::default(),
        }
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
                c.halt(CANCEL);
                true
            }
            None => false,
        }
    }

    /// Stops every run at its next step; each writes what it has and ends
    /// `interrupted` (graceful shutdown).
    pub fn interrupt_all(&self) {
        for c in self.active().values() {
            c.halt(INTERRUPT);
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
        let (tx, rx) = oneshot::channel();
        {
            let mut inbox = control.inbox();
            if !inbox.open {
                return Err(if control.stopping() == GO {
                    Refusal::NotStarted
                } else {
                    Refusal::Ended
                });
            }
            inbox.orders.push_back((order, tx));
            control.wake.notify_all();
        }
        // Not holding the control while waiting: if the run ends first, its
        // inbox (with the reply) is dropped and the wait ends.
        drop(control);
        match rx.await {
            Ok(Ok(event)) => Ok(event),
            Ok(Err(e)) => Err(Refusal::Invalid(e)),
            Err(_) => Err(Refusal::Ended),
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

    /// Starts `job` (a reservation must be held).
    pub fn start(&self, job: Job) {
        let this = self.clone();
        let session = job
            .external
            .map(|x| Arc::new(Session::new(&job.mission, x)));
        let control = Arc::new(RunControl::new(job.live, job.speed, session));
        self.active().insert(job.id, control.clone());
        tokio::spawn(async move {
            let permit = this.permit().await;
            let id = job.id;
            let (status, summary) = match this.execute(job, &control).await {
                Ok(end) => end,
                Err(e) => {
                    tracing::error!(run = id, error = %e, "run failed");
                    ("failed", None)
                }
            };
            let error = (status == "failed").then_some("internal error");
            if let Err(e) = this
                .store
                .finish(id, status, summary.as_deref(), error)
                .await
            {
                tracing::error!(run = id, error = %e, "could not record the run's end");
            }
            let summary: Value = summary
                .as_deref()
                .and_then(|s| serde_json::from_str(s).ok())
                .unwrap_or(Value::Null);
            control
                .hub
                .publish(Message::Done(done_json(id, status, &summary).into()));
            this.active().remove(&id);
            drop(permit);
            this.release();
        });
    }

    /// Runs `job` to its end; returns its final status and summary.
    async fn execute(
        &self,
        job: Job,
        control: &Arc<RunControl>,
    ) -> Result<(&'static str, Option<String>), RunError> {
        if control.stopping() == CANCEL {
            return Ok(("cancelled", None));
        }
        if control.stopping() == INTERRUPT {
            return Ok(("interrupted", None));
        }
        let replay = if job.resume {
            match self.store.last_step(job.id).await? {
                Some(last) => {
                    let mut commands = Vec::new();
                    for e in self.store.commands(job.id).await? {
                        if let (EventKind::Command { command }, true) =
                            (&e.kind, e.step <= last + 1)
                        {
                            if let Ok(c) = serde_json::from_value::<Command>(command.clone()) {
                                commands.push((e.step, c));
                            }
                        }
                    }
                    let check = self.store.records(job.id, last, last + 1).await?;
                    let mut inputs = Vec::new();
                    for (step, doc) in self.store.inputs(job.id).await? {
                        let input = serde_json::from_value::<StepInput>(doc)
                            .map_err(|e| RunError::Mission(e.to_string()))?;
                        inputs.push((step, input));
                    }
                    Some(Replay {
                        last,
                        commands,
                        inputs,
                        check: check.into_iter().next().map(|c| c.record),
                    })
                }
                None => None,
            }
        } else {
            None
        };
        self.store.mark_running(job.id).await?;
        let store = self.store.clone();
        let handle = tokio::runtime::Handle::current();
        let control = control.clone();
        tokio::task::spawn_blocking(move || simulate(&job, replay, &control, &store, &handle))
            .await
            .map_err(|e| RunError::Panic(e.to_string()))?
    }

    /// Starts experiment `id` (a reservation must be held). It takes one
    /// worker place and runs its simulations on the rayon pool.
    pub fn start_experiment(&self, id: i64, spec: ExperimentSpec) {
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
                store.set_experiment_status(id, "running").await?;
                let result = tokio::task::spawn_blocking(move || {
                    crate::experiment::run(&spec, &|| {
                        done.fetch_add(1, Ordering::Relaxed);
                    })
                })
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
            this.experiments
                .lock()
                .expect("no thread panics holding the lock")
                .remove(&id);
            drop(permit);
            this.release();
        });
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
enum RunError {
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error("the simulation panicked: {0}")]
    Panic(String),
    #[error("the mission no longer builds: {0}")]
    Mission(String),
    #[error("replay diverged from the stored run at step {0}")]
    Diverged(u32),
}

/// What a resumed run re-simulates.
struct Replay {
    /// Last stored step.
    last: u32,
    /// Stored engine commands with the step each precedes.
    commands: Vec<(u32, Command)>,
    /// External sessions: the stored input of each step.
    inputs: Vec<(u32, StepInput)>,
    /// The stored record of `last`, to check the replay against.
    check: Option<crate::engine::metrics::StepRecord>,
}

/// The blocking body of a run.
fn simulate(
    job: &Job,
    replay: Option<Replay>,
    control: &RunControl,
    store: &Store,
    handle: &tokio::runtime::Handle,
) -> Result<(&'static str, Option<String>), RunError> {
    let session = control.session.as_deref();
    let mut sim = match session {
        Some(_) => job.mission.external_session(job.seed),
        None => job.mission.simulation(job.seed),
    }
    .map_err(|e| RunError::Mission(e.to_string()))?;
    let mut batch = Batch::default();
    let mut maps;
    match replay {
        Some(r) => {
            let (mut k, mut n) = (0, 0);
            loop {
                while k < r.commands.len() && r.commands[k].0 <= sim.step_index() + 1 {
                    if let Err(e) = job.mission.apply(&mut sim, &r.commands[k].1) {
                        tracing::warn!(run = job.id, error = %e, "a stored command no longer applies");
                    }
                    k += 1;
                }
                if sim.step_index() >= r.last || sim.is_finished() {
                    break;
                }
                if session.is_some() {
                    while n < r.inputs.len() && r.inputs[n].0 <= sim.step_index() {
                        n += 1;
                    }
                    let empty = StepInput::default();
                    let input = match r.inputs.get(n) {
                        Some((s, i)) if *s == sim.step_index() + 1 => i,
                        _ => &empty,
                    };
                    sim.step_external(input)
                        .map_err(|e| RunError::Mission(e.to_string()))?;
                } else {
                    sim.step();
                }
            }
            if let Some(check) = &r.check {
                if check != sim.last_record() {
                    return Err(RunError::Diverged(r.last));
                }
            }
            maps = Maps::of(&sim);
        }
        None => {
            maps = Maps::of(&sim);
            let first = StepFrame::initial(&sim, &maps);
            publish(control, &mut batch, first);
        }
    }
    if let Some(x) = session {
        x.sync(&sim);
        publish_plan(control, x, job.id, &job.mission, &sim);
    }
    let interval = |speed: f64| Duration::from_secs_f64(job.mission.dt / speed);
    control.inbox().open = true;
    let mut due = Instant::now();
    if session.is_some() {
        // The vehicles have a whole interval to report the first step.
        due += interval(control.pacing().1);
    }
    let mut flushed = Instant::now();
    let mut applied: Vec<Event> = Vec::new();
    loop {
        // Orders, then whether to stop, then pacing.
        let mut inbox = control.inbox();
        while let Some((order, reply)) = inbox.orders.pop_front() {
            let outcome = match &order {
                Order::Engine(c) => job.mission.apply(&mut sim, c),
                other => {
                    match other {
                        Order::Pause => inbox.paused = true,
                        Order::Resume => {
                            inbox.paused = false;
                            due = Instant::now();
                            if let Some(x) = session {
                                x.restart_clocks();
                                due += interval(inbox.speed);
                            }
                        }
                        Order::Speed(s) => inbox.speed = *s,
                        Order::Engine(_) => unreachable!(),
                    }
                    Ok(Event {
                        step: sim.step_index() + 1,
                        t: sim.time(),
                        kind: EventKind::Command {
                            command: order.document(),
                        },
                    })
                }
            };
            if let Ok(e) = &outcome {
                applied.push(e.clone());
            }
            if let Some(x) = session {
                // Commands re-plan: the vehicles get the new plans (and
                // the session the fleet's state) before the answer.
                x.sync(&sim);
                publish_plan(control, x, job.id, &job.mission, &sim);
            }
            let _ = reply.send(outcome);
        }
        if control.stopping() != GO || sim.is_finished() {
            break;
        }
        if job.live {
            if inbox.paused {
                drop(
                    control
                        .wake
                        .wait_timeout(inbox, Duration::from_secs(1))
                        .expect("no thread panics holding the inbox"),
                );
                continue;
            }
            let now = Instant::now();
            if now < due && !session.is_some_and(Session::ready) {
                drop(
                    control
                        .wake
                        .wait_timeout(inbox, due - now)
                        .expect("no thread panics holding the inbox"),
                );
                continue;
            }
            // Late by more than a second (a slow machine): do not race to
            // catch up.
            let step = interval(inbox.speed);
            due = if now > due + Duration::from_secs(1) {
                now + step
            } else {
                due + step
            };
        }
        drop(inbox);
        let report = match session {
            Some(x) => {
                x.sync(&sim);
                let input = x.take_input(Instant::now());
                batch.inputs.push((
                    sim.step_index() + 1,
                    serde_json::to_string(&input).expect("inputs serialise"),
                ));
                // The interval counts from this step, early or not.
                due = Instant::now() + interval(control.pacing().1);
                sim.step_external(&input)
                    .map_err(|e| RunError::Mission(e.to_string()))?
            }
            None => sim.step(),
        };
        let frame = StepFrame::live(&sim, report, std::mem::take(&mut applied), &mut maps);
        publish(control, &mut batch, frame);
        if let Some(x) = session {
            x.sync(&sim);
            publish_plan(control, x, job.id, &job.mission, &sim);
        }
        if batch.steps.len() >= BATCH || (job.live && flushed.elapsed() >= LIVE_FLUSH) {
            handle.block_on(store.append(job.id, &batch))?;
            batch.clear();
            flushed = Instant::now();
        }
    }
    if let Some(x) = session {
        x.close();
    }
    // Orders taken after the last step are kept for a resume; later ones
    // are refused.
    {
        let mut inbox = control.inbox();
        inbox.open = false;
        inbox.orders.clear();
    }
    batch.events.append(&mut applied);
    handle.block_on(store.append(job.id, &batch))?;
    Ok(match control.stopping() {
        CANCEL => ("cancelled", Some(summary(&sim))),
        INTERRUPT => ("interrupted", None),
        _ => ("done", Some(summary(&sim))),
    })
}

fn summary(sim: &Simulation) -> String {
    let timed = crate::protocol::TimedSummary {
        summary: sim.summary(),
        times: sim.decision_times(),
    };
    serde_json::to_string(&timed).expect("summaries serialise")
}

/// Sends the plans after a step of an external session to the run's
/// clients and to `GET .../next`.
fn publish_plan(
    control: &RunControl,
    session: &Session,
    run: i64,
    mission: &Mission,
    sim: &Simulation,
) {
    let plan = super::session::plan_frame(run, mission, sim);
    control
        .hub
        .publish_transient(Message::Plan(plan.to_string().into()));
    session.set_plan(plan);
}

/// Sends a frame to the run's clients and adds it to the batch.
fn publish(control: &RunControl, batch: &mut Batch, frame: StepFrame) {
    batch.steps.push(frame.record.clone());
    batch.events.extend(frame.events.iter().cloned());
    batch.frames.push(frame.row());
    let json = frame.to_json();
    control
        .hub
        .publish(Message::Step(Arc::new(LiveFrame { frame, json })));
}
