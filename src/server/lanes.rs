//! Scheduling lanes: every run's simulation has an OS thread of its own,
//! at the priority of its kind, so that the kernel, not a queue of ours,
//! decides who computes next. In order:
//!
//! 1. external-world sessions (vehicles in the air wait for their plans):
//!    nice 0, the service's own priority;
//! 2. simulated live runs: nice 2;
//! 3. batch runs and experiments: nice 10.
//!
//! Linux's scheduler gives a runnable thread CPU in proportion to its
//! weight (nice 0 weighs about nine times nice 10) and lets a thread that
//! wakes from sleep preempt one that has been running: a live step of a
//! millisecond, woken when it is due, runs at once while batch work
//! saturates every core, and batch work gets everything live steps leave.
//! A live run's thread sleeps between its steps and takes no worker place
//! (admission is by kind, `Runner`). A thread only ever lowers its own
//! priority, which needs no privilege, and dies with its run, so no
//! priority outlives the work it was set for.

use std::panic::AssertUnwindSafe;

/// Which kind of work a thread does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lane {
    External,
    Live,
    Batch,
}

impl Lane {
    /// The thread's nice value.
    pub fn nice(self) -> i32 {
        match self {
            Lane::External => 0,
            Lane::Live => 2,
            Lane::Batch => 10,
        }
    }
}

/// Puts the calling thread, new and at the priority of the thread that
/// made it, in `lane`: its nice value rises by the lane's (Linux;
/// elsewhere threads keep the process's priority).
pub fn enter(lane: Lane) {
    #[cfg(target_os = "linux")]
    {
        if lane.nice() == 0 {
            return;
        }
        // SAFETY: getpriority and setpriority with `who = 0` read and
        // change only the calling thread's nice value (a per-thread
        // attribute on Linux); they have no memory effects.
        let r = unsafe {
            let base = libc::getpriority(libc::PRIO_PROCESS, 0);
            libc::setpriority(libc::PRIO_PROCESS, 0, (base + lane.nice()).min(19))
        };
        if r != 0 {
            tracing::debug!(?lane, "could not set the thread's priority");
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = lane;
}

/// Runs `f` on a new thread of `lane` named `name`; its result when it
/// ends, or what it panicked with.
pub async fn run_on<T: Send + 'static>(
    lane: Lane,
    name: String,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, String> {
    let (tx, rx) = tokio::sync::oneshot::channel();
    let spawned = std::thread::Builder::new().name(name).spawn(move || {
        enter(lane);
        let out = std::panic::catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into())
        });
        let _ = tx.send(out);
    });
    if let Err(e) = spawned {
        return Err(format!("no thread for the run: {e}"));
    }
    rx.await
        .unwrap_or_else(|_| Err("the run's thread ended without an answer".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    fn own_nice() -> i32 {
        // SAFETY: reads the calling thread's nice value.
        unsafe { libc::getpriority(libc::PRIO_PROCESS, 0) }
    }

    #[tokio::test]
    async fn a_lane_thread_runs_at_its_priority_and_reports_panics() {
        #[cfg(target_os = "linux")]
        {
            let base = own_nice();
            let got = run_on(Lane::Batch, "t".into(), own_nice).await.unwrap();
            assert_eq!(got, (base + 10).min(19));
            let got = run_on(Lane::External, "t".into(), own_nice).await.unwrap();
            assert_eq!(
                got, base,
                "an external session keeps the service's priority"
            );
        }
        let e = run_on(Lane::Live, "t".into(), || -> u8 { panic!("boom") })
            .await
            .unwrap_err();
        assert!(e.contains("boom"), "{e}");
    }
}
