//! Deleting what is no longer wanted: a run with every row that belongs
//! to it, an experiment, a mission (with its runs when asked to cascade),
//! and the finished batch runs past the retention age. Each deletion is
//! one transaction; a queued or running run is never deleted (its thread
//! and writer still use it). The freed pages then go back to the file
//! system ([`super::Store::reclaim`]).

use sqlx::{ColumnIndex, Encode, Executor, IntoArguments, Type};

use super::{Backend, Column, Result, Sql};
use crate::protocol::{ExperimentStatus, Mode, RunStatus, World};

/// The tables that hold a run's rows besides `runs` itself, children of
/// `runs(id)` by `run_id` (every table of `migrations/` but `missions`,
/// `runs` and `experiments`).
pub const RUN_TABLES: [&str; 8] = [
    "steps",
    "uav_steps",
    "frames",
    "events",
    "session_inputs",
    "commands",
    "plans",
    "live_state",
];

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

impl<D: Backend> Sql<D>
where
    for<'c> &'c mut D::Connection: Executor<'c, Database = D>,
    for<'q> D::Arguments<'q>: IntoArguments<'q, D>,
    usize: ColumnIndex<D::Row>,
    for<'n> &'n str: ColumnIndex<D::Row>,
    i64: Column<D>,
    f64: Column<D>,
    bool: Column<D>,
    String: Column<D>,
    Vec<u8>: Column<D>,
    for<'q> &'q str: Encode<'q, D> + Type<D>,
    Option<i64>: Column<D>,
    Option<f64>: Column<D>,
    Option<String>: Column<D>,
    for<'q> Option<&'q str>: Encode<'q, D>,
    RunStatus: Column<D>,
    ExperimentStatus: Column<D>,
    Mode: Column<D>,
    World: Column<D>,
{
    /// Deletes run `id`'s rows from every table, the run's own row last.
    async fn delete_run_rows(tx: &mut D::Connection, id: i64) -> Result<()> {
        for table in RUN_TABLES {
            sqlx::query(&format!("DELETE FROM {table} WHERE run_id = $1"))
                .bind(id)
                .execute(&mut *tx)
                .await?;
        }
        sqlx::query("DELETE FROM runs WHERE id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        Ok(())
    }

    /// Deletes run `id` and every row that belongs to it, in one
    /// transaction, unless it is queued or running.
    pub async fn delete_run(&self, id: i64) -> Result<Deletion> {
        let mut tx = self.writer.begin_with(D::BEGIN_WRITE).await?;
        let status: Option<RunStatus> = sqlx::query_scalar("SELECT status FROM runs WHERE id = $1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let done = match status {
            None => Deletion::NotFound,
            Some(s) if s.is_active() => Deletion::Active(s.to_string()),
            Some(_) => {
                Self::delete_run_rows(&mut tx, id).await?;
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
        let mut tx = self.writer.begin_with(D::BEGIN_WRITE).await?;
        let status: Option<ExperimentStatus> =
            sqlx::query_scalar("SELECT status FROM experiments WHERE id = $1")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
        let done = match status {
            None => Deletion::NotFound,
            Some(s @ (ExperimentStatus::Queued | ExperimentStatus::Running)) => {
                Deletion::Active(s.to_string())
            }
            Some(_) => {
                sqlx::query("DELETE FROM experiment_runs WHERE experiment_id = $1")
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
                sqlx::query("DELETE FROM experiments WHERE id = $1")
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
        let mut tx = self.writer.begin_with(D::BEGIN_WRITE).await?;
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM missions WHERE id = $1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let runs: Vec<(i64, RunStatus)> =
            sqlx::query_as("SELECT id, status FROM runs WHERE mission_id = $1 ORDER BY id")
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
                Self::delete_run_rows(&mut tx, *run).await?;
            }
            sqlx::query("DELETE FROM missions WHERE id = $1")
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

    pub async fn expired_runs(&self, days: u32) -> Result<Vec<i64>> {
        // Times are stored as NOW writes them: RFC 3339 text, which
        // compares in time order.
        let q = format!(
            "SELECT id FROM runs WHERE mode = $1 AND status IN ($2, $3, $4) AND finished_at IS NOT NULL \
             AND finished_at < {} ORDER BY id",
            D::days_ago("$5")
        );
        Ok(sqlx::query_scalar(&q)
            .bind(Mode::Batch)
            .bind(RunStatus::Done)
            .bind(RunStatus::Failed)
            .bind(RunStatus::Cancelled)
            .bind(i64::from(days))
            .fetch_all(&self.pool)
            .await?)
    }

    pub async fn reclaim(&self) -> Result<()> {
        for statement in D::RECLAIM {
            sqlx::query(statement).execute(&self.writer).await?;
        }
        Ok(())
    }
}
