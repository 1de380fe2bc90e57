//! The blocking body of a run: build (or replay) the simulation, then
//! step it, between steps taking orders and pacing a live run, publishing
//! every step's frame to the run's hub and handing its records to the
//! run's [writer](super::writer) in batches.

use std::sync::Arc;
use std::time::{Duration, Instant};

use super::control::{Inbox, Order, Pacing, RunControl, Stop};
use super::frame::{Maps, StepFrame};
use super::hub::{LiveFrame, Message};
use super::limits::{BATCH, LIVE_FLUSH};
use super::plan::plan_frame;
use super::replay::{Stored, replay};
use super::session::{DEFAULT_HEARTBEAT_INTERVALS, ExternalSpec, Session};
use super::writer::Sender;
use crate::engine::metrics::{Event, EventKind, StepRecord};
use crate::engine::sim::Simulation;
use crate::mission::Mission;
use crate::protocol::rest::RunRow;
use crate::protocol::{Mode, Outgoing, RunStatus, TimedSummary, World};
use crate::store::Batch;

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
    /// A run this worker claimed (PostgreSQL, `serve --role worker`): the
    /// claim's generation, which every write of the run carries.
    pub claim: Option<i64>,
}

impl Job {
    /// The job of stored run `row`, which runs `mission`: from its start,
    /// or resuming from its last stored step; `claim` for a worker's claim.
    pub fn of_row(row: &RunRow, mission: Mission, resume: bool, claim: Option<i64>) -> Job {
        let dt = mission.dt;
        Job {
            id: row.id,
            seed: row.seed as u64,
            live: row.mode == Mode::Live,
            speed: row.speed,
            resume,
            external: (row.world == World::External).then(|| ExternalSpec {
                heartbeat_timeout: row
                    .heartbeat_timeout
                    .unwrap_or(dt * DEFAULT_HEARTBEAT_INTERVALS),
            }),
            claim,
            mission,
        }
    }

    pub fn world(&self) -> World {
        match self.external {
            Some(_) => World::External,
            None => World::Simulated,
        }
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error("the simulation panicked: {0}")]
    Panic(String),
    #[error("the mission no longer builds: {0}")]
    Mission(String),
    #[error("replay diverged from the stored run at step {0}")]
    Diverged(u32),
    #[error("the run's writer stopped")]
    Writer,
}

impl From<super::writer::Stopped> for RunError {
    fn from(_: super::writer::Stopped) -> Self {
        RunError::Writer
    }
}

/// What a resumed run re-simulates.
pub struct Resume {
    /// Last stored step.
    pub last: u32,
    pub stored: Stored,
    /// The stored record of `last`, to check the replay against.
    pub check: Option<StepRecord>,
}

/// How a run ended: its status and, unless interrupted, its summary.
pub type End = (RunStatus, Option<String>);

/// The blocking body of a run.
pub fn simulate(
    job: &Job,
    resume: Option<Resume>,
    control: &RunControl,
    writer: &Sender,
) -> Result<End, RunError> {
    let mut run = Stepper::build(job, resume, control, writer)?;
    if run.session.is_some() {
        // The vehicles have a whole interval to report the first step.
        run.due += run.interval(control.pacing().1);
        // Its first plan stored at once: an API server of another process
        // reads it there.
        run.writer.send_blocking(&mut run.batch)?;
        run.flushed = Instant::now();
    }
    loop {
        // Orders, then whether to stop, then pacing.
        let mut inbox = control.inbox();
        run.take_orders(&mut inbox);
        if control.stopping() != Stop::Go || run.sim.is_finished() {
            break;
        }
        if job.live {
            match run.pace(inbox) {
                Some(i) => drop(i),
                None => continue,
            }
        } else {
            drop(inbox);
        }
        run.step()?;
    }
    run.close()
}

/// A run between its steps.
struct Stepper<'a> {
    job: &'a Job,
    control: &'a RunControl,
    session: Option<&'a Session>,
    writer: &'a Sender,
    sim: Simulation,
    maps: Maps,
    batch: Batch,
    /// When a live run takes its next step.
    due: Instant,
    /// When the step being taken was due (live runs).
    scheduled: Option<Instant>,
    flushed: Instant,
    /// Orders applied since the last step (its frame leads with them).
    applied: Vec<Event>,
}

impl<'a> Stepper<'a> {
    /// The run's simulation: new (its step-0 frame published) or replayed
    /// to the last stored step and checked against it.
    fn build(
        job: &'a Job,
        resume: Option<Resume>,
        control: &'a RunControl,
        writer: &'a Sender,
    ) -> Result<Stepper<'a>, RunError> {
        let mission = |e: crate::mission::MissionError| RunError::Mission(e.to_string());
        let mut batch = Batch::default();
        let (sim, maps) = match resume {
            Some(r) => {
                let replayed = replay(&job.mission, job.seed, job.world(), &r.stored, r.last)
                    .map_err(mission)?;
                for (step, e) in &replayed.refused {
                    tracing::warn!(run = job.id, step, error = %e, "a stored command no longer applies");
                }
                let sim = replayed.sim;
                if r.check.as_ref().is_some_and(|c| c != sim.last_record()) {
                    return Err(RunError::Diverged(r.last));
                }
                let maps = Maps::of(&sim);
                (sim, maps)
            }
            None => {
                let sim = match job.world() {
                    World::External => job.mission.external_session(job.seed),
                    World::Simulated => job.mission.simulation(job.seed),
                }
                .map_err(mission)?;
                let maps = Maps::of(&sim);
                publish(control, &mut batch, StepFrame::initial(&sim, &maps));
                (sim, maps)
            }
        };
        let mut run = Stepper {
            job,
            control,
            session: control.session.as_deref(),
            writer,
            sim,
            maps,
            batch,
            due: Instant::now(),
            scheduled: None,
            flushed: Instant::now(),
            applied: Vec::new(),
        };
        run.sync_session();
        Ok(run)
    }

    fn interval(&self, speed: f64) -> Duration {
        Duration::from_secs_f64(self.job.mission.dt / speed)
    }

    /// An external session learns the fleet's state and sends the plans.
    fn sync_session(&mut self) {
        if let Some(x) = self.session {
            x.sync(&self.sim);
            let plan = Arc::new(plan_frame(
                self.job.id,
                &self.job.mission,
                x.frame(),
                &self.sim,
            ));
            let text = plan.to_text();
            // Stored with the step: an API server of another process
            // reads it there.
            self.batch.plan = Some((plan.step, text.clone()));
            self.control
                .hub
                .publish_transient(Message::Plan(text.into()));
            x.set_plan(plan);
        }
    }

    /// Applies the orders waiting in `inbox`, answering each.
    fn take_orders(&mut self, inbox: &mut Inbox) {
        while let Some((order, reply)) = inbox.orders.pop_front() {
            let outcome = match &order {
                Order::Engine(c) => self.job.mission.apply(&mut self.sim, c),
                Order::Pacing(p) => {
                    match *p {
                        Pacing::Pause => inbox.paused = true,
                        Pacing::Resume => {
                            inbox.paused = false;
                            self.due = Instant::now();
                            if let Some(x) = self.session {
                                x.restart_clocks();
                                self.due += self.interval(inbox.speed);
                            }
                        }
                        Pacing::SetSpeed { speed } => inbox.speed = speed,
                    }
                    Ok(Event {
                        step: self.sim.step_index() + 1,
                        t: self.sim.time(),
                        kind: EventKind::Command {
                            command: order.document(),
                        },
                    })
                }
            };
            if let Ok(e) = &outcome {
                self.applied.push(e.clone());
            }
            // Commands re-plan: the vehicles get the new plans (and the
            // session the fleet's state) before the answer.
            self.sync_session();
            let _ = reply.send(outcome);
        }
    }

    /// Paces a live run: the inbox back when the step is due, `None` after
    /// waiting (paused, or early) so that the caller looks again.
    fn pace<'g>(
        &mut self,
        inbox: std::sync::MutexGuard<'g, Inbox>,
    ) -> Option<std::sync::MutexGuard<'g, Inbox>> {
        if inbox.paused {
            drop(self.control.wait(inbox, Duration::from_secs(1)));
            return None;
        }
        let now = Instant::now();
        if now < self.due && !self.session.is_some_and(Session::ready) {
            drop(self.control.wait(inbox, self.due - now));
            return None;
        }
        // An external session that every vehicle has reported for steps
        // early: on time.
        self.scheduled = Some(self.due.min(now));
        // Late by more than a second (a slow machine): do not race to
        // catch up.
        let step = self.interval(inbox.speed);
        self.due = if now > self.due + Duration::from_secs(1) {
            now + step
        } else {
            self.due + step
        };
        Some(inbox)
    }

    /// Takes one step, publishes its frame and, when a batch is full (or a
    /// live run's is a second old), hands the batch to the writer.
    fn step(&mut self) -> Result<(), RunError> {
        let report = match self.session {
            Some(x) => {
                x.sync(&self.sim);
                let input = x.take_input(Instant::now());
                self.batch.inputs.push((
                    self.sim.step_index() + 1,
                    serde_json::to_string(&input).expect("inputs serialise"),
                ));
                // The interval counts from this step, early or not.
                self.due = Instant::now() + self.interval(self.control.pacing().1);
                self.sim
                    .step_external(&input)
                    .map_err(|e| RunError::Mission(e.to_string()))?
            }
            None => self.sim.step(),
        };
        let applied = std::mem::take(&mut self.applied);
        let mut frame = StepFrame::live(&self.sim, report, applied, &mut self.maps);
        // A live step's lateness: from when it was due to its frame.
        frame.record.late_ms = self
            .scheduled
            .take()
            .map(|due| Instant::now().saturating_duration_since(due).as_secs_f64() * 1e3);
        publish(self.control, &mut self.batch, frame);
        self.sync_session();
        let full = self.batch.steps.len() >= BATCH;
        // An external session's every step at once: its vehicles wait
        // for the plan, which other processes read from the store.
        let due = self.session.is_some() || self.flushed.elapsed() >= LIVE_FLUSH;
        if full || (self.job.live && due) {
            self.writer.send_blocking(&mut self.batch)?;
            self.flushed = Instant::now();
        }
        Ok(())
    }

    /// Ends the run: no more reports or orders, the last batch handed over.
    fn close(mut self) -> Result<End, RunError> {
        if let Some(x) = self.session {
            x.close();
        }
        // Orders taken after the last step are kept for a resume; later
        // ones are refused.
        self.control.close_inbox();
        self.batch.events.append(&mut self.applied);
        self.writer.send_blocking(&mut self.batch)?;
        let stop = self.control.stopping();
        let summary = (stop != Stop::Interrupt).then(|| summary(&self.sim));
        Ok((stop.status(), summary))
    }
}

fn summary(sim: &Simulation) -> String {
    let timed = TimedSummary {
        summary: sim.summary(),
        times: sim.decision_times(),
    };
    serde_json::to_string(&timed).expect("summaries serialise")
}

/// Sends a frame to the run's clients and adds it to the batch.
fn publish(control: &RunControl, batch: &mut Batch, frame: StepFrame) {
    batch.steps.push(frame.record.clone());
    batch.events.extend(frame.events.iter().cloned());
    batch.frames.push(frame.row());
    let json = frame.to_text();
    control
        .hub
        .publish(Message::Step(Arc::new(LiveFrame { frame, json })));
}
