//! Deleting what is no longer wanted: a run with every row that belongs
//! to it, an experiment, a mission (with its runs when asked to cascade),
//! and the finished batch runs past the retention age. Each deletion is
//! one transaction; a queued or running run is never deleted (its thread
//! and writer still use it). The freed pages then go back to the file
//! system ([`Store::reclaim`]).

use sqlx::SqliteConnection;

use super::{Result, Store};
use crate::protocol::{ExperimentStatus, Mode, RunStatus};

/// The tables that hold a run's rows besides `runs` itself, children of
/// `runs(id)` by `run_id` (every table of `migrations/` but `missions`,
/// `runs` and `experiments`).
pub const RUN_TABLES: [&str; 5] = ["steps", "uav_steps", "frames", "events", "session_inputs"];

/// What a deletion did, or why it did not.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Deletion {
    /// Deleted, with this many runs (the run itself, or a mission's runs).
    Deleted { runs: u64 },
    /// No such row.
    NotFound,
    /// The run or experiment is queued or running: its status.
    Active(String),
    /// Runs of the mission are queued or running (their ids); a cascade
    /// never deletes those.
    ActiveRuns(Vec<i64>),
    /// Runs use the mission (how many), and no cascade was asked for.
    InUse(i64),
}

/// Deletes run `id`'s rows from every table, the run's own row last.
async fn delete_run_rows(tx: &mut SqliteConnection, id: i64) -> Result<()> {
    for table in RUN_TABLES {
        sqlx::query(&format!("DELETE FROM {table} WHERE run_id = ?"))
            .bind(id)
            .execute(&mut *tx)
            .await?;
    }
    sqlx::query("DELETE FROM runs WHERE id = ?")
        .bind(id)
        .execute(&mut *tx)
        .await?;
    Ok(())
}

impl Store {
    /// Deletes run `id` and every row that belongs to it, in one
    /// transaction, unless it is queued or running.
    pub async fn delete_run(&self, id: i64) -> Result<Deletion> {
        let mut tx = self.writer.begin_with("BEGIN IMMEDIATE").await?;
        let status: Option<RunStatus> = sqlx::query_scalar("SELECT status FROM runs WHERE id = ?")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let done = match status {
            None => Deletion::NotFound,
            Some(s) if s.is_active() => Deletion::Active(s.to_string()),
            Some(_) => {
                delete_run_rows(&mut tx, id).await?;
                Deletion::Deleted { runs: 1 }
            }
        };
        tx.commit().await?;
        if matches!(done, Deletion::Deleted { .. }) {
            self.reclaim().await?;
        }
        Ok(done)
    }

    /// Deletes experiment `id` unless it is queued or running.
    pub async fn delete_experiment(&self, id: i64) -> Result<Deletion> {
        let mut tx = self.writer.begin_with("BEGIN IMMEDIATE").await?;
        let status: Option<ExperimentStatus> =
            sqlx::query_scalar("SELECT status FROM experiments WHERE id = ?")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
        let done = match status {
            None => Deletion::NotFound,
            Some(s @ (ExperimentStatus::Queued | ExperimentStatus::Running)) => {
                Deletion::Active(s.to_string())
            }
            Some(_) => {
                sqlx::query("DELETE FROM experiments WHERE id = ?")
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
                Deletion::Deleted { runs: 0 }
            }
        };
        tx.commit().await?;
        if matches!(done, Deletion::Deleted { .. }) {
            self.reclaim().await?;
        }
        Ok(done)
    }

    /// Deletes mission `id`. Runs that use it refuse the deletion unless
    /// `cascade`, which deletes them with it, each with all its rows, in
    /// the same transaction; queued or running runs refuse it either way.
    pub async fn delete_mission(&self, id: i64, cascade: bool) -> Result<Deletion> {
        let mut tx = self.writer.begin_with("BEGIN IMMEDIATE").await?;
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM missions WHERE id = ?")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let runs: Vec<(i64, RunStatus)> =
            sqlx::query_as("SELECT id, status FROM runs WHERE mission_id = ? ORDER BY id")
                .bind(id)
                .fetch_all(&mut *tx)
                .await?;
        let active: Vec<i64> = runs
            .iter()
            .filter(|(_, s)| s.is_active())
            .map(|(r, _)| *r)
            .collect();
        let done = if exists.is_none() {
            Deletion::NotFound
        } else if !active.is_empty() {
            Deletion::ActiveRuns(active)
        } else if !runs.is_empty() && !cascade {
            Deletion::InUse(runs.len() as i64)
        } else {
            for (run, _) in &runs {
                delete_run_rows(&mut tx, *run).await?;
            }
            sqlx::query("DELETE FROM missions WHERE id = ?")
                .bind(id)
                .execute(&mut *tx)
                .await?;
            Deletion::Deleted {
                runs: runs.len() as u64,
            }
        };
        tx.commit().await?;
        if matches!(done, Deletion::Deleted { .. }) {
            self.reclaim().await?;
        }
        Ok(done)
    }

    /// Finished batch runs (done, failed or cancelled) that finished more
    /// than `days` days ago, in id order.
    pub async fn expired_runs(&self, days: u32) -> Result<Vec<i64>> {
        // Times are stored as NOW writes them: RFC 3339 text, which
        // compares in time order.
        Ok(sqlx::query_scalar(
            "SELECT id FROM runs WHERE mode = ? AND status IN (?, ?, ?) AND finished_at IS NOT NULL \
             AND finished_at < strftime('%Y-%m-%dT%H:%M:%fZ', 'now', ?) ORDER BY id",
        )
            .bind(Mode::Batch)
            .bind(RunStatus::Done)
            .bind(RunStatus::Failed)
            .bind(RunStatus::Cancelled)
            .bind(format!("-{days} days"))
            .fetch_all(&self.pool)
            .await?)
    }

    /// Gives the database's free pages back to the file system
    /// (`PRAGMA incremental_vacuum`, the file being in incremental
    /// auto-vacuum mode since [`Store::open`]), then copies the
    /// write-ahead log into the file without waiting for readers, so that
    /// the file shrinks now rather than at the next automatic checkpoint.
    pub async fn reclaim(&self) -> Result<()> {
        sqlx::query("PRAGMA incremental_vacuum")
            .execute(&self.writer)
            .await?;
        sqlx::query("PRAGMA wal_checkpoint(PASSIVE)")
            .execute(&self.writer)
            .await?;
        Ok(())
    }
}
