//! What the API and the stream share with a run in progress: its stop
//! flag, its inbox of operators' orders and its pacing, its hub, and for
//! an external session the session.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

use tokio::sync::oneshot;

use super::hub::Hub;
use super::session::Session;
use crate::engine::metrics::Event;
use crate::mission::CommandError;
use crate::protocol::RunStatus;
pub use crate::protocol::rest::{Order, Pacing};

/// Why a run stops before its end, if it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Carry on.
    Go,
    /// An operator cancelled it: it ends `cancelled`, with a summary.
    Cancel,
    /// The server shuts down: it ends `interrupted`, to be resumed.
    Interrupt,
}

impl Stop {
    /// The status a run stopped this way ends with (`done` when it ran to
    /// its end).
    pub fn status(self) -> RunStatus {
        match self {
            Stop::Go => RunStatus::Done,
            Stop::Cancel => RunStatus::Cancelled,
            Stop::Interrupt => RunStatus::Interrupted,
        }
    }

    fn from_u8(v: u8) -> Stop {
        match v {
            1 => Stop::Cancel,
            2 => Stop::Interrupt,
            _ => Stop::Go,
        }
    }
}

/// A [`Stop`] shared between threads; once set, it stays.
#[derive(Debug, Default)]
pub struct StopFlag(AtomicU8);

impl StopFlag {
    pub fn get(&self) -> Stop {
        Stop::from_u8(self.0.load(Ordering::SeqCst))
    }

    /// Sets `why` unless a stop is already set (a cancel does not override
    /// an interrupt, nor the reverse).
    fn set(&self, why: Stop) {
        let _ = self
            .0
            .compare_exchange(0, why as u8, Ordering::SeqCst, Ordering::SeqCst);
    }
}

/// Why an order was not carried out.
#[derive(Debug)]
pub enum Refusal {
    /// The run is not live in this process (ended, batch, unknown).
    NotLive,
    /// The engine refused the command.
    Invalid(CommandError),
    /// The run takes no orders: a batch run, or one that has ended.
    Ended,
}

pub type Reply = oneshot::Sender<Result<Event, CommandError>>;

/// Orders waiting for the run's thread, and its pacing.
pub struct Inbox {
    pub orders: VecDeque<(Order, Reply)>,
    pub paused: bool,
    pub speed: f64,
    /// Orders will be taken: a live run's from its creation (they wait for
    /// its first step), until it ends.
    pub open: bool,
}

/// A run in progress, shared by its thread, the API and the streams.
pub struct RunControl {
    pub live: bool,
    stop: StopFlag,
    inbox: Mutex<Inbox>,
    pub wake: Condvar,
    pub hub: Hub,
    /// External-world sessions: telemetry in, plans out.
    pub session: Option<Arc<Session>>,
    /// The claim's generation of a run a worker claimed.
    pub claim: Option<i64>,
}

impl RunControl {
    pub fn new(live: bool, speed: f64, session: Option<Arc<Session>>) -> Self {
        RunControl {
            session,
            live,
            stop: StopFlag::default(),
            inbox: Mutex::new(Inbox {
                orders: VecDeque::new(),
                paused: false,
                speed,
                // A live run takes orders from its creation: those that come
                // while it is still queued wait for its first step.
                open: live,
            }),
            wake: Condvar::new(),
            hub: Hub::default(),
            claim: None,
        }
    }

    /// The same control for a run claimed with generation `claim`.
    pub fn claimed(mut self, claim: Option<i64>) -> Self {
        self.claim = claim;
        self
    }

    /// Refuses further orders and drops those not taken (their senders
    /// hear that the run ended).
    pub fn close_inbox(&self) {
        let mut inbox = self.inbox();
        inbox.open = false;
        inbox.orders.clear();
    }

    pub fn inbox(&self) -> MutexGuard<'_, Inbox> {
        self.inbox
            .lock()
            .expect("no thread panics holding the inbox")
    }

    /// Asks the run to stop at its next step.
    pub fn halt(&self, why: Stop) {
        self.stop.set(why);
        let _guard = self.inbox();
        self.wake.notify_all();
    }

    /// Wakes the run's thread (a report arrived: the step may not need to
    /// wait for its interval).
    pub fn poke(&self) {
        let _guard = self.inbox();
        self.wake.notify_all();
    }

    pub fn stopping(&self) -> Stop {
        self.stop.get()
    }

    /// `(paused, speed)` now.
    pub fn pacing(&self) -> (bool, f64) {
        let i = self.inbox();
        (i.paused, i.speed)
    }

    /// Hands `order` to the run's thread; the answer comes on the
    /// receiver once it is applied.
    pub fn submit(
        &self,
        order: Order,
    ) -> Result<oneshot::Receiver<Result<Event, CommandError>>, Refusal> {
        let (tx, rx) = oneshot::channel();
        let mut inbox = self.inbox();
        if !inbox.open {
            return Err(Refusal::Ended);
        }
        inbox.orders.push_back((order, tx));
        self.wake.notify_all();
        Ok(rx)
    }

    /// Waits on the run's wake-up (an order, a stop, a report) for at most
    /// `limit`, giving the inbox back.
    pub fn wait<'a>(
        &self,
        inbox: MutexGuard<'a, Inbox>,
        limit: std::time::Duration,
    ) -> MutexGuard<'a, Inbox> {
        self.wake
            .wait_timeout(inbox, limit)
            .expect("no thread panics holding the inbox")
            .0
    }
}
