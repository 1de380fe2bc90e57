//! Fan-out of one run's frames to its WebSocket clients.
//!
//! The simulation publishes each frame once; clients receive it through a
//! bounded broadcast channel, so the simulation never waits for a client
//! and a slow client costs at most [`CAPACITY`] frames of memory: when it
//! falls further behind, the channel tells it how many frames it missed and
//! it catches up from storage. The hub also keeps the last [`RECENT`]
//! frames, which covers every step not yet written to storage (a run
//! hands its writer a batch at least every [`BATCH`] steps, and at most
//! [`WRITE_QUEUE`] wait behind the one being written); a client
//! that subscribes gets them together with its receiver, atomically, so
//! storage, then the recent frames, then the channel give it every step
//! once and in order.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use tokio::sync::broadcast;

use super::limits::{BATCH, WRITE_QUEUE};
use crate::protocol::StepFrame;

/// Frames a client may fall behind before it is told it lagged.
pub const CAPACITY: usize = 256;
/// Frames the hub keeps for clients that subscribe.
pub const RECENT: usize = (WRITE_QUEUE + 2) * BATCH;

/// A step frame with its serialised text (serialised once for every
/// client).
#[derive(Debug)]
pub struct LiveFrame {
    pub frame: StepFrame,
    pub json: String,
}

/// What a hub publishes.
#[derive(Clone, Debug)]
pub enum Message {
    Step(Arc<LiveFrame>),
    /// The run ended; the text is the `done` frame.
    Done(Arc<str>),
    /// An external session's `plan` frame (not kept among the recent
    /// frames: only the latest plan matters, and clients get it from the
    /// session).
    Plan(Arc<str>),
}

impl Message {
    fn step(&self) -> Option<u32> {
        match self {
            Message::Step(f) => Some(f.frame.record.record.step),
            Message::Done(_) | Message::Plan(_) => None,
        }
    }
}

/// One run's fan-out.
#[derive(Debug)]
pub struct Hub {
    inner: Mutex<Inner>,
}

#[derive(Debug)]
struct Inner {
    recent: VecDeque<Message>,
    tx: broadcast::Sender<Message>,
}

/// A client's view at the moment it subscribed.
pub struct Subscription {
    /// The recent frames, oldest first (the last may be `Done`).
    pub recent: Vec<Message>,
    pub rx: broadcast::Receiver<Message>,
}

impl Subscription {
    /// The oldest step the recent frames hold.
    pub fn first_step(&self) -> Option<u32> {
        self.recent.iter().find_map(Message::step)
    }
}

impl Default for Hub {
    fn default() -> Self {
        Hub {
            inner: Mutex::new(Inner {
                recent: VecDeque::with_capacity(RECENT + 1),
                tx: broadcast::channel(CAPACITY).0,
            }),
        }
    }
}

impl Hub {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().expect("no thread panics holding the hub")
    }

    /// Sends `m` to every client and keeps it among the recent frames.
    pub fn publish(&self, m: Message) {
        let mut inner = self.lock();
        if inner.recent.len() >= RECENT {
            inner.recent.pop_front();
        }
        inner.recent.push_back(m.clone());
        // No receiver is not an error: nobody is watching.
        let _ = inner.tx.send(m);
    }

    /// Sends `m` to the clients subscribed now, without keeping it.
    pub fn publish_transient(&self, m: Message) {
        let _ = self.lock().tx.send(m);
    }

    pub fn subscribe(&self) -> Subscription {
        let inner = self.lock();
        Subscription {
            recent: inner.recent.iter().cloned().collect(),
            rx: inner.tx.subscribe(),
        }
    }

    /// Clients subscribed now.
    pub fn clients(&self) -> usize {
        self.lock().tx.receiver_count()
    }

    /// Frames held in memory for clients: the recent ones plus those the
    /// slowest client has not taken yet (at most `RECENT + CAPACITY`).
    pub fn held(&self) -> usize {
        let inner = self.lock();
        inner.recent.len() + inner.tx.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::protocol::Outgoing;
    use crate::server::frame::Maps;

    fn frame(step: u32) -> Message {
        let mission = crate::mission::scenarios::scenario("paper-homogeneous").unwrap();
        let sim = mission.simulation(0).unwrap();
        let mut f = StepFrame::initial(&sim, &Maps::zero(0));
        f.record.record.step = step;
        Message::Step(Arc::new(LiveFrame {
            json: f.to_text(),
            frame: f,
        }))
    }

    #[tokio::test]
    async fn a_client_that_falls_behind_is_told_how_far_and_memory_stays_bounded() {
        let hub = Hub::default();
        let template = frame(0);
        let mut sub = hub.subscribe();
        assert_eq!(sub.first_step(), None);
        let Message::Step(f) = template else {
            unreachable!()
        };
        for step in 0..(CAPACITY as u32 + 40) {
            let mut g = f.frame.clone();
            g.record.record.step = step;
            hub.publish(Message::Step(Arc::new(LiveFrame {
                json: String::new(),
                frame: g,
            })));
            assert!(hub.held() <= RECENT + CAPACITY);
        }
        match sub.rx.recv().await {
            Err(broadcast::error::RecvError::Lagged(n)) => assert_eq!(n, 40),
            other => panic!("expected a lag, got {other:?}"),
        }
        // A new subscriber sees the last RECENT frames, then what follows.
        let late = hub.subscribe();
        assert_eq!(late.recent.len(), RECENT);
        assert_eq!(
            late.first_step(),
            Some(CAPACITY as u32 + 40 - RECENT as u32)
        );
        assert_eq!(hub.clients(), 2);
    }
}
