//! Several processes on one PostgreSQL database: API servers that hold no
//! state and workers that claim runs. PostgreSQL is the queue, the store
//! and the bus; there is no other coordination.
//!
//! - **Roles** ([`Role`]): `all` is today's single process (it accepts and
//!   simulates, one per database); `api` accepts runs, stores them
//!   `queued` and tells the workers (`NOTIFY`), and never simulates;
//!   `worker` only simulates.
//! - **Claims.** A worker takes the oldest run it has room for with
//!   `SELECT ... FOR UPDATE SKIP LOCKED` ([`Store::claim`]): a queued run
//!   nobody holds, or a running one whose lease ran out. The claim sets
//!   `claimed_by`, `lease_until` and a new `generation`.
//! - **Heartbeat.** Every `heartbeat` the worker renews the leases of the
//!   runs it holds ([`Store::beat`]); a run whose claim is gone is stopped
//!   at once, and a cancel an API server flagged is carried out.
//! - **Fencing.** Every write of a claimed run carries the claim's
//!   generation, checked under the run's row lock in the same transaction
//!   ([`Store::append`], [`Store::finish`]): a worker that lost its lease
//!   (paused, partitioned) has its later writes refused, so a run never
//!   has two writers.
//! - **Resume.** A run claimed after its lease ran out, or given back by a
//!   worker that stopped cleanly ([`Store::release`]), re-simulates to its
//!   last stored step from the seed and its stored commands and inputs
//!   (the resume every run already has) and carries on, so no run is lost
//!   and each ends once.

use std::sync::Arc;
use std::time::Duration;

use crate::engine::sim::RunOutput;
use crate::experiment::{ExperimentSpec, Plan};
use crate::protocol::ExperimentStatus;
use crate::protocol::rest::Order;
use crate::server::lanes::{self, Lane};
use crate::server::remote;
use crate::server::routes;
use crate::server::simulate::Job;
use crate::server::state::AppState;
use crate::store::{
    COMMANDS_CHANNEL, Claim, Command, CommandKind, JobClaim, QUEUE_CHANNEL, REPLIES_CHANNEL,
    STEPS_CHANNEL, Store, StoreError,
};

/// What a process of the service does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Role {
    /// Accept and simulate: the one process of its database.
    #[default]
    All,
    /// Accept runs over REST and stream them; never simulate.
    Api,
    /// Claim and simulate runs; no HTTP besides an optional health port.
    Worker,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::All => "all",
            Role::Api => "api",
            Role::Worker => "worker",
        }
    }

    /// Whether the process runs simulations itself.
    pub fn simulates(self) -> bool {
        self != Role::Api
    }
}

/// Leases and heartbeats.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    /// How long a claim holds without a heartbeat.
    pub lease: Duration,
    /// How often a worker renews its leases.
    pub heartbeat: Duration,
    /// How often a worker looks for work without a notification.
    pub poll: Duration,
}

/// Lease 10 s, heartbeat 2 s, poll 1 s.
pub const DEFAULT_TIMING: Timing = Timing {
    lease: Duration::from_secs(10),
    heartbeat: Duration::from_secs(2),
    poll: Duration::from_secs(1),
};

/// This process's name among the database's: host, process id and a
/// number of its start, unique across restarts.
pub fn member_id() -> String {
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".into());
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() % 1_000_000_000)
        .unwrap_or(0);
    format!("{host}:{}:{nanos:09}", std::process::id())
}

/// Refuses roles the database cannot carry: on SQLite only `all`; on
/// PostgreSQL an `all` process beside live API servers or workers (it
/// would interrupt their runs at start), or workers beside an `all`.
pub async fn check_role(store: &Store, role: Role, lease: Duration) -> Result<(), String> {
    if !store.is_shared() {
        return match role {
            Role::All => Ok(()),
            _ => Err(
                "needs a PostgreSQL database (--db postgres://...); SQLite serves one process, --role all"
                    .to_string(),
            ),
        };
    }
    let others = store
        .workers(lease.as_secs_f64())
        .await
        .map_err(|e| e.to_string())?;
    // An `all` process clashes with anyone; the others only with an `all`.
    let clash: Vec<String> = others
        .iter()
        .filter(|w| role == Role::All || w.role == Role::All.as_str())
        .map(|w| format!("{} ({})", w.id, w.role))
        .collect();
    if clash.is_empty() {
        Ok(())
    } else if role == Role::All {
        Err(format!(
            "other processes use this database ({}): run API servers with --role api and workers with --role worker",
            clash.join(", ")
        ))
    } else {
        Err(format!(
            "a --role all process uses this database ({}): stop it first, or run it as --role api",
            clash.join(", ")
        ))
    }
}

/// Joins the database as `role` (PostgreSQL): registers, then keeps the
/// heartbeat and, for a worker, claims runs, until `state.closing`.
/// Returns this process's id.
pub async fn join(state: &AppState, role: Role, timing: Timing) -> Result<Arc<str>, StoreError> {
    let id: Arc<str> = Arc::from(member_id());
    let host = id.split(':').next().unwrap_or("").to_string();
    state
        .store
        .register(&id, role.as_str(), &host, std::process::id() as i64)
        .await?;
    tokio::spawn(heartbeat(state.clone(), id.clone(), timing));
    if role == Role::Worker {
        tokio::spawn(claim_loop(state.clone(), id.clone(), timing));
    }
    Ok(id)
}

/// Completes once the server shuts down.
async fn closed(closing: &mut tokio::sync::watch::Receiver<bool>) {
    let _ = closing.wait_for(|c| *c).await;
}

/// The id a notification's payload starts with (`"RUN:STEP"`,
/// `"RUN:ID"`, `"ID"`).
fn first_id(n: &sqlx::postgres::PgNotification) -> Option<i64> {
    n.payload().split(':').next()?.parse().ok()
}

/// What an API server hears from the workers: runs with new steps or an
/// end, and orders answered.
pub struct Heard {
    pub news: tokio::sync::broadcast::Sender<i64>,
    pub replies: tokio::sync::broadcast::Sender<i64>,
}

/// Follows what other processes write (an API server): every new step or
/// end of a run they commit, as the run's id, and every order they answer,
/// as the command's id; until `state.closing`.
pub async fn follow(state: &AppState) -> Result<Heard, StoreError> {
    let mut listener = state
        .store
        .listen_all(&[STEPS_CHANNEL, REPLIES_CHANNEL])
        .await?;
    let (news, _) = tokio::sync::broadcast::channel(4096);
    let (replies, _) = tokio::sync::broadcast::channel(1024);
    let heard = Heard {
        news: news.clone(),
        replies: replies.clone(),
    };
    let mut closing = state.closing.subscribe();
    tokio::spawn(async move {
        loop {
            tokio::select! {
                n = listener.recv() => match n {
                    Ok(n) => {
                        let to = if n.channel() == REPLIES_CHANNEL { &replies } else { &news };
                        if let Some(id) = first_id(&n) {
                            let _ = to.send(id);
                        }
                    }
                    // The listener reconnects by itself on its next recv;
                    // the streams and orders poll meanwhile.
                    Err(e) => {
                        tracing::warn!(error = %e, "lost the notifications; reconnecting");
                        tokio::time::sleep(Duration::from_millis(200)).await;
                    }
                },
                _ = closed(&mut closing) => return,
            }
        }
    });
    Ok(heard)
}

/// Runs whose orders this process is applying now.
static APPLYING: std::sync::Mutex<Vec<i64>> = std::sync::Mutex::new(Vec::new());

/// Applies the pending orders of live run `run`, if this worker runs it,
/// in the order they came, and writes each reply.
async fn apply_commands(state: AppState, run: i64) {
    if state.runner.control(run).is_none() {
        return;
    }
    {
        let mut busy = APPLYING.lock().expect("no thread panics holding the lock");
        if busy.contains(&run) {
            return;
        }
        busy.push(run);
    }
    loop {
        let taken = match state.store.take_commands(run).await {
            Ok(t) if !t.is_empty() => t,
            Ok(_) => break,
            Err(e) => {
                tracing::warn!(run, error = %e, "could not take the run's orders");
                break;
            }
        };
        let mut replies = Vec::with_capacity(taken.len());
        for Command { id, kind, body } in taken {
            let reply = match kind {
                CommandKind::Order => match Order::parse(&body) {
                    Ok(order) => remote::order_reply(state.runner.order(run, order).await),
                    Err(_) => {
                        serde_json::json!({ "invalid": { "message": "not an order", "field": "" } })
                    }
                },
                CommandKind::Telemetry => remote::report_reply(
                    &state.runner.report(run, routes::telemetry::report(&body)),
                ),
            };
            replies.push((id, reply));
        }
        // What the orders and reports changed, stored once and before the
        // answers: a client that reads the run after its answer sees it.
        remote::store_live_state(&state, run).await;
        for (id, reply) in replies {
            if let Err(e) = state.store.answer_command(id, &reply.to_string()).await {
                tracing::warn!(run, command = id, error = %e, "could not answer an order");
            }
        }
    }
    APPLYING
        .lock()
        .expect("no thread panics holding the lock")
        .retain(|r| *r != run);
}

/// Renews this process's heartbeat and its runs' leases; stops the runs it
/// lost and cancels those an API server flagged.
async fn heartbeat(state: AppState, id: Arc<str>, timing: Timing) {
    let mut closing = state.closing.subscribe();
    let lease = timing.lease.as_secs_f64();
    loop {
        let held = state.runner.held();
        let jobs = state.runner.held_jobs();
        match state.store.beat(&id, lease, &held, &jobs).await {
            Ok(beat) => {
                for (experiment, job) in beat.lost_jobs {
                    // Its output will be refused; the simulation has no
                    // stop, it ends on its own.
                    tracing::warn!(experiment, job, "lease lost: another worker runs the job");
                }
                for run in beat.lost {
                    tracing::warn!(run, "lease lost: another worker takes the run over");
                    state
                        .runner
                        .halt(run, crate::server::control::Stop::Interrupt);
                }
                for run in beat.cancel {
                    state.runner.halt(run, crate::server::control::Stop::Cancel);
                }
                // Orders that came before the claim, or whose notification
                // came while others were being applied.
                for c in &held {
                    if state.runner.control(c.run).is_some_and(|r| r.live) {
                        remote::store_live_state(&state, c.run).await;
                        tokio::spawn(apply_commands(state.clone(), c.run));
                    }
                }
            }
            Err(e) => tracing::warn!(error = %e, "heartbeat failed"),
        }
        tokio::select! {
            _ = tokio::time::sleep(timing.heartbeat) => {}
            _ = closed(&mut closing) => return,
        }
    }
}

/// Claims runs while there is room, and again when told of new work or
/// every `poll`.
async fn claim_loop(state: AppState, id: Arc<str>, timing: Timing) {
    let mut closing = state.closing.subscribe();
    let mut listener = match state
        .store
        .listen_all(&[QUEUE_CHANNEL, COMMANDS_CHANNEL])
        .await
    {
        Ok(l) => Some(l),
        Err(e) => {
            tracing::warn!(error = %e, "no notifications: polling only");
            None
        }
    };
    let lease = timing.lease.as_secs_f64();
    loop {
        if *closing.borrow() {
            return;
        }
        loop {
            let runner = &state.runner;
            let batch = runner.batch_pending() < runner.workers();
            let live = runner.live_sessions() < runner.live_capacity();
            if !(batch || live) {
                break;
            }
            match state.store.claim(&id, lease, batch, live).await {
                Ok(Some(claim)) => {
                    start(&state, claim).await;
                    continue;
                }
                Ok(None) => {}
                Err(e) => {
                    tracing::warn!(error = %e, "claiming failed");
                    break;
                }
            }
            // No run to take: an experiment's run, if a worker place is free.
            if !batch {
                break;
            }
            match state.store.claim_job(&id, lease).await {
                Ok(Some(job)) => match state.runner.reserve(false) {
                    Ok(()) => {
                        state.runner.hold_job(job, true);
                        tokio::spawn(run_job(state.clone(), job));
                    }
                    Err(_) => break,
                },
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(error = %e, "claiming failed");
                    break;
                }
            }
        }
        let notified = async {
            match listener.as_mut() {
                Some(l) => l.recv().await.ok(),
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            n = notified => {
                // An order for a run: apply it, then look for work too.
                if let Some(run) = n
                    .filter(|n| n.channel() == COMMANDS_CHANNEL)
                    .and_then(|n| first_id(&n))
                {
                    tokio::spawn(apply_commands(state.clone(), run));
                }
            }
            _ = state.runner.place_freed() => {}
            _ = tokio::time::sleep(timing.poll) => {}
            _ = closed(&mut closing) => return,
        }
    }
}

/// Starts claimed run `claim`: from its first step, or resuming from its
/// last stored one.
async fn start(state: &AppState, claim: Claim) {
    let run = claim.run;
    let job = async {
        let (row, mission) = crate::server::lookup::run_and_mission(state, &run.to_string())
            .await
            .map_err(|e| e.message)?;
        let resume = state
            .store
            .last_step(run)
            .await
            .map_err(|e| e.to_string())?
            .is_some();
        Ok::<Job, String>(Job::of_row(&row, mission, resume, Some(claim.generation)))
    }
    .await;
    match job {
        Ok(job) => {
            let live = job.live;
            if state.runner.reserve(live).is_err() {
                // Room was checked before the claim: give it back if not.
                let _ = state.store.release(run, claim.generation).await;
                return;
            }
            tracing::info!(
                run,
                generation = claim.generation,
                resume = job.resume,
                "claimed"
            );
            state.runner.start(job);
        }
        Err(e) => {
            tracing::error!(run, error = %e, "a claimed run cannot start");
            let _ = state
                .store
                .finish(
                    run,
                    crate::protocol::RunStatus::Failed,
                    None,
                    Some("internal error"),
                    Some(claim.generation),
                )
                .await;
        }
    }
}

/// Simulates claimed experiment run `job` (a worker place is reserved),
/// stores what assembling reads of it, and assembles the experiment when
/// it was the last.
async fn run_job(state: AppState, job: JobClaim) {
    let permit = state.runner.permit().await;
    let experiment = job.experiment;
    let outcome = async {
        let (spec, plan) = experiment_of(&state, experiment).await?;
        let plan = Arc::new(plan);
        let of = plan.clone();
        let name = format!("experiment-{experiment}-{}", job.job);
        let out = lanes::run_on(Lane::Batch, name, move || {
            crate::experiment::run_job(&of, (job.variant, job.seed)).map(crate::experiment::trimmed)
        })
        .await
        .map_err(Failure::Internal)?
        .map_err(|e| Failure::Mission(e.to_string()))?;
        let text = serde_json::to_string(&out).map_err(|e| Failure::Internal(e.to_string()))?;
        let remaining = state.store.finish_job(&job, &text).await?;
        if remaining == 0 {
            assemble(&state, experiment, &spec, &plan).await?;
        }
        Ok::<(), Failure>(())
    }
    .await;
    match outcome {
        Ok(()) => {}
        Err(Failure::Store(StoreError::Fenced { what })) => {
            tracing::warn!(%what, "another worker ran the job; its output is dropped");
        }
        Err(e) => {
            let message = match &e {
                Failure::Mission(m) => m.clone(),
                _ => "internal error".to_string(),
            };
            tracing::error!(experiment, job = job.job, error = %e, "experiment run failed");
            let _ = state
                .store
                .finish_experiment(experiment, ExperimentStatus::Failed, None, Some(&message))
                .await;
        }
    }
    state.runner.hold_job(job, false);
    drop(permit);
    state.runner.release(false);
}

/// Why an experiment's job failed.
#[derive(Debug)]
enum Failure {
    Store(StoreError),
    /// The mission or a variant no longer builds (the experiment's error).
    Mission(String),
    Internal(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Store(e) => write!(f, "{e}"),
            Failure::Mission(m) | Failure::Internal(m) => f.write_str(m),
        }
    }
}

impl From<StoreError> for Failure {
    fn from(e: StoreError) -> Self {
        Failure::Store(e)
    }
}

/// Experiment `id`'s spec and plan, rebuilt from its stored request as the
/// API server that accepted it built them.
async fn experiment_of(state: &AppState, id: i64) -> Result<(ExperimentSpec, Plan), Failure> {
    let stored = state
        .store
        .experiment(id)
        .await?
        .ok_or_else(|| Failure::Internal(format!("experiment {id} is gone")))?;
    let request = serde_json::from_value(stored.row.request)
        .map_err(|e| Failure::Internal(format!("stored request: {e}")))?;
    routes::experiment_spec(state, &request)
        .await
        .map_err(|e| Failure::Mission(e.message))
}

/// Assembles experiment `id` from its jobs' stored outputs (once all are
/// done), as a single process would have: the same figures, bit for bit.
async fn assemble(
    state: &AppState,
    id: i64,
    spec: &ExperimentSpec,
    plan: &Plan,
) -> Result<(), Failure> {
    let Some(texts) = state.store.job_outputs(id).await? else {
        return Ok(());
    };
    let outputs = texts
        .iter()
        .map(|t| serde_json::from_str::<RunOutput>(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure::Internal(format!("stored output: {e}")))?;
    let result = crate::experiment::assemble(spec, plan, &outputs);
    let text = serde_json::to_string(&result).map_err(|e| Failure::Internal(e.to_string()))?;
    if state
        .store
        .finish_experiment(id, ExperimentStatus::Done, Some(&text), None)
        .await?
    {
        tracing::info!(experiment = id, "assembled");
    }
    Ok(())
}

/// Queues a run for the workers (an API server on PostgreSQL): they are
/// told at once.
pub async fn queued(state: &AppState) {
    if let Err(e) = state.store.notify_queue().await {
        tracing::warn!(error = %e, "could not notify the workers; they find the run by polling");
    }
}
