//! `serve --retain-days N`: once at start and then every [`INTERVAL`],
//! deletes the finished batch runs (done, failed or cancelled) that
//! finished more than N days ago, each with all its rows, in a
//! transaction of its own (so that running runs' writes wait behind one
//! run's deletion at most), then gives the space back. Live runs,
//! interrupted runs, missions and experiments are never swept.

use std::time::Duration;

use crate::store::{Deletion, Result, Store};

/// How often the sweep runs.
pub const INTERVAL: Duration = Duration::from_secs(3600);
/// The longest retention `--retain-days` takes (a century).
pub const MAX_DAYS: u32 = 36_500;

/// Deletes the finished batch runs older than `days` days; returns how
/// many it deleted.
pub async fn sweep(store: &Store, days: u32) -> Result<u64> {
    let mut deleted = 0;
    for id in store.expired_runs(days).await? {
        // Checked again inside the deletion's transaction.
        if let Deletion::Deleted { runs } = store.delete_run(id).await? {
            deleted += runs;
        }
    }
    Ok(deleted)
}

/// Sweeps now and then every `every` until `closing` turns true.
pub fn spawn(
    store: Store,
    days: u32,
    every: Duration,
    mut closing: tokio::sync::watch::Receiver<bool>,
) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(every);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                _ = tick.tick() => {}
                _ = closing.wait_for(|c| *c) => return,
            }
            match sweep(&store, days).await {
                Ok(0) => {}
                Ok(n) => tracing::info!(runs = n, days, "retention: deleted finished batch runs"),
                Err(e) => tracing::warn!(error = %e, "retention sweep failed"),
            }
        }
    })
}
