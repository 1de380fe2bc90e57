//! Missions and runs (tables `missions` and `runs`), the database's
//! start and end.

use sqlx::{ColumnIndex, Encode, Executor, IntoArguments, Row, Type};

use super::{Backend, Column, NewRun, Result, RunFilter, Sql, StoreError};
use crate::protocol::rest::{MissionBrief, MissionRow, RunRow};
use crate::protocol::{ExperimentStatus, Mode, RunStatus, World};

/// A row of `missions`.
#[derive(sqlx::FromRow)]
struct MissionRecord {
    id: i64,
    name: String,
    created_at: String,
    document: String,
}

/// A row of `runs` as stored (the summary is JSON text).
#[derive(sqlx::FromRow)]
struct RunRecord {
    id: i64,
    mission_id: Option<i64>,
    scenario: Option<String>,
    variant: Option<String>,
    seed: i64,
    mode: Mode,
    speed: f64,
    status: RunStatus,
    steps_total: i64,
    steps_done: i64,
    summary: Option<String>,
    error: Option<String>,
    created_at: String,
    started_at: Option<String>,
    finished_at: Option<String>,
    world: World,
    heartbeat_timeout: Option<f64>,
}

impl RunRecord {
    fn into_row(self) -> Result<RunRow> {
        Ok(RunRow {
            id: self.id,
            mission_id: self.mission_id,
            scenario: self.scenario,
            variant: self.variant,
            seed: self.seed,
            mode: self.mode,
            speed: self.speed,
            status: self.status,
            steps_total: self.steps_total,
            steps_done: self.steps_done,
            summary: self.summary.map(|s| serde_json::from_str(&s)).transpose()?,
            error: self.error,
            created_at: self.created_at,
            started_at: self.started_at,
            finished_at: self.finished_at,
            world: self.world,
            heartbeat_timeout: self.heartbeat_timeout,
        })
    }
}

const RUN_COLUMNS: &str = "id, mission_id, scenario, variant, seed, mode, speed, status, steps_total, \
    steps_done, summary, error, created_at, started_at, finished_at, world, heartbeat_timeout";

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
    pub(super) async fn interrupt_unfinished(&self) -> Result<()> {
        sqlx::query("UPDATE runs SET status = $1 WHERE status IN ($2, $3) AND claimed_by IS NULL")
            .bind(RunStatus::Interrupted)
            .bind(RunStatus::Queued)
            .bind(RunStatus::Running)
            .execute(&self.writer)
            .await?;
        // An experiment of workers' jobs carries on with them.
        sqlx::query(
            "UPDATE experiments SET status = $1 WHERE status IN ($2, $3) \
             AND NOT EXISTS (SELECT 1 FROM experiment_runs j WHERE j.experiment_id = experiments.id)",
        )
            .bind(ExperimentStatus::Interrupted)
            .bind(ExperimentStatus::Queued)
            .bind(ExperimentStatus::Running)
            .execute(&self.writer)
            .await?;
        Ok(())
    }

    pub(super) async fn close(&self) -> Result<()> {
        for statement in D::CLOSE {
            sqlx::query(statement).execute(&self.writer).await?;
        }
        self.writer.close().await;
        self.pool.close().await;
        Ok(())
    }

    pub(super) async fn integrity_check(&self) -> Result<String> {
        let statement = D::INTEGRITY.unwrap_or("SELECT 'ok'");
        Ok(sqlx::query(statement)
            .fetch_one(&self.writer)
            .await?
            .try_get(0)?)
    }

    /// Stores a validated mission document.
    pub async fn insert_mission(&self, name: &str, document: &str) -> Result<i64> {
        let q = format!(
            "INSERT INTO missions (name, created_at, document) VALUES ($1, {now}, $2) RETURNING id",
            now = D::NOW
        );
        Ok(sqlx::query(&q)
            .bind(name)
            .bind(document)
            .fetch_one(&self.writer)
            .await?
            .try_get(0)?)
    }

    pub async fn mission(&self, id: i64) -> Result<Option<MissionRow>> {
        let row: Option<MissionRecord> =
            sqlx::query_as("SELECT id, name, created_at, document FROM missions WHERE id = $1")
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
        row.map(|m| {
            Ok(MissionRow {
                id: m.id,
                name: m.name,
                created_at: m.created_at,
                mission: serde_json::from_str(&m.document)?,
            })
        })
        .transpose()
    }

    /// Missions without their documents, in id order.
    pub async fn missions(&self, limit: i64, offset: i64) -> Result<Vec<MissionBrief>> {
        Ok(sqlx::query_as::<_, (i64, String, String)>(
            "SELECT id, name, created_at FROM missions ORDER BY id LIMIT $1 OFFSET $2",
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(|(id, name, created_at)| MissionBrief {
            id,
            name,
            created_at,
        })
        .collect())
    }

    pub async fn insert_run(&self, r: &NewRun) -> Result<i64> {
        let q = format!(
            "INSERT INTO runs (mission_id, scenario, variant, seed, mode, speed, status, steps_total, mission, \
             world, heartbeat_timeout, created_at) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, {now}) RETURNING id",
            now = D::NOW
        );
        Ok(sqlx::query(&q)
            .bind(r.mission_id)
            .bind(&r.scenario)
            .bind(&r.variant)
            .bind(r.seed as i64)
            .bind(r.mode)
            .bind(r.speed)
            .bind(RunStatus::Queued)
            .bind(r.steps_total as i64)
            .bind(&r.mission)
            .bind(r.world)
            .bind(r.heartbeat_timeout)
            .fetch_one(&self.writer)
            .await?
            .try_get(0)?)
    }

    pub async fn run(&self, id: i64) -> Result<Option<RunRow>> {
        let row: Option<RunRecord> =
            sqlx::query_as(&format!("SELECT {RUN_COLUMNS} FROM runs WHERE id = $1"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
        row.map(RunRecord::into_row).transpose()
    }

    /// The mission document a run runs.
    pub async fn run_mission(&self, id: i64) -> Result<Option<String>> {
        Ok(sqlx::query_scalar("SELECT mission FROM runs WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    pub async fn runs(&self, f: &RunFilter) -> Result<Vec<RunRow>> {
        // The filters given, then the page, numbered in that order.
        let mut sql = format!("SELECT {RUN_COLUMNS} FROM runs WHERE 1 = 1");
        let mut n = 0;
        let mut next = || {
            n += 1;
            n
        };
        if f.mission_id.is_some() {
            sql += &format!(" AND mission_id = ${}", next());
        }
        if f.status.is_some() {
            sql += &format!(" AND status = ${}", next());
        }
        sql += &format!(" ORDER BY id LIMIT ${} OFFSET ${}", next(), next());
        let mut q = sqlx::query_as::<D, RunRecord>(&sql);
        if let Some(m) = f.mission_id {
            q = q.bind(m);
        }
        if let Some(s) = f.status {
            q = q.bind(s);
        }
        q.bind(f.limit)
            .bind(f.offset)
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .map(RunRecord::into_row)
            .collect()
    }

    pub async fn mark_running(&self, id: i64) -> Result<()> {
        sqlx::query(&format!(
            "UPDATE runs SET status = $1, started_at = COALESCE(started_at, {now}) WHERE id = $2",
            now = D::NOW
        ))
        .bind(RunStatus::Running)
        .bind(id)
        .execute(&self.writer)
        .await?;
        Ok(())
    }

    /// Ends a run with `status` (and its summary or error).
    pub async fn finish(
        &self,
        id: i64,
        status: RunStatus,
        summary: Option<&str>,
        error: Option<&str>,
        fence: Option<i64>,
    ) -> Result<()> {
        let done = sqlx::query(&format!(
            "UPDATE runs SET status = $1, summary = $2, error = $3, finished_at = {now}, \
             claimed_by = NULL, lease_until = NULL WHERE id = $4 AND ($5 IS NULL OR generation = $5)",
            now = D::NOW
        ))
        .bind(status)
        .bind(summary)
        .bind(error)
        .bind(id)
        .bind(fence)
        .execute(&self.writer)
        .await?;
        if fence.is_some() && D::rows_affected(&done) == 0 {
            return Err(StoreError::Fenced {
                what: format!("run {id}"),
            });
        }
        if let Some(notify) = D::NOTIFY_STEPS {
            sqlx::query(notify)
                .bind(format!("{id}:end"))
                .execute(&self.writer)
                .await?;
        }
        Ok(())
    }

    /// Gives claimed run `id` back to the queue (its holder stops without
    /// finishing it: another worker resumes it from its stored steps);
    /// false when the claim of `generation` no longer holds.
    pub async fn release(&self, id: i64, generation: i64) -> Result<bool> {
        let done = sqlx::query(
            "UPDATE runs SET status = $1, claimed_by = NULL, lease_until = NULL \
             WHERE id = $2 AND generation = $3 AND status = $4",
        )
        .bind(RunStatus::Queued)
        .bind(id)
        .bind(generation)
        .bind(RunStatus::Running)
        .execute(&self.writer)
        .await?;
        Ok(D::rows_affected(&done) == 1)
    }

    /// Cancels run `id` from a process that does not hold it: a queued run
    /// nobody claimed ends `cancelled` at once; a claimed one is flagged,
    /// and its worker stops it at its next heartbeat. False when the run
    /// is neither.
    pub async fn request_cancel(&self, id: i64) -> Result<bool> {
        let done = sqlx::query(&format!(
            "UPDATE runs SET status = $1, finished_at = {now} \
             WHERE id = $2 AND status = $3 AND claimed_by IS NULL",
            now = D::NOW
        ))
        .bind(RunStatus::Cancelled)
        .bind(id)
        .bind(RunStatus::Queued)
        .execute(&self.writer)
        .await?;
        if D::rows_affected(&done) == 1 {
            if let Some(notify) = D::NOTIFY_STEPS {
                sqlx::query(notify)
                    .bind(format!("{id}:end"))
                    .execute(&self.writer)
                    .await?;
            }
            return Ok(true);
        }
        let done = sqlx::query(
            "UPDATE runs SET cancel_requested = $1 WHERE id = $2 AND status = $3 AND claimed_by IS NOT NULL",
        )
        .bind(true)
        .bind(id)
        .bind(RunStatus::Running)
        .execute(&self.writer)
        .await?;
        Ok(D::rows_affected(&done) == 1)
    }

    pub async fn requeue(&self, id: i64) -> Result<bool> {
        let done = sqlx::query(
            "UPDATE runs SET status = $1, finished_at = NULL WHERE id = $2 AND status = $3",
        )
        .bind(RunStatus::Queued)
        .bind(id)
        .bind(RunStatus::Interrupted)
        .execute(&self.writer)
        .await?;
        Ok(D::rows_affected(&done) == 1)
    }
}
