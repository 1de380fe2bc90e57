//! Monte Carlo experiments run by the service (table `experiments`).

use sqlx::{ColumnIndex, Encode, Executor, IntoArguments, Type};

use super::{Backend, Column, Result, Sql, placeholders};
use crate::protocol::rest::{Experiment, ExperimentRow};
use crate::protocol::{ExperimentStatus, Mode, RunStatus, World};

/// A row of `experiments` as SQLite holds it (documents are JSON text).
#[derive(sqlx::FromRow)]
struct ExperimentRecord {
    id: i64,
    status: ExperimentStatus,
    request: String,
    runs_total: i64,
    #[sqlx(default)]
    result: Option<String>,
    error: Option<String>,
    created_at: String,
    finished_at: Option<String>,
}

impl ExperimentRecord {
    fn row(self) -> Result<(ExperimentRow, Option<String>)> {
        Ok((
            ExperimentRow {
                id: self.id,
                status: self.status,
                request: serde_json::from_str(&self.request)?,
                runs_total: self.runs_total,
                error: self.error,
                created_at: self.created_at,
                finished_at: self.finished_at,
            },
            self.result,
        ))
    }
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
    pub async fn insert_experiment(
        &self,
        request: &str,
        runs_total: i64,
        jobs: &[(usize, u64)],
    ) -> Result<i64> {
        let q = format!(
            "INSERT INTO experiments (status, request, runs_total, created_at) VALUES ($1, $2, $3, {now}) RETURNING id",
            now = D::NOW
        );
        let mut tx = self.writer.begin_with(D::BEGIN_WRITE).await?;
        let id: i64 = sqlx::query_scalar(&q)
            .bind(ExperimentStatus::Queued)
            .bind(request)
            .bind(runs_total)
            .fetch_one(&mut *tx)
            .await?;
        for (k, chunk) in jobs.chunks(200).enumerate() {
            let sql = format!(
                "INSERT INTO experiment_runs (experiment_id, job, variant, seed, status) VALUES {}",
                placeholders(chunk.len(), 5)
            );
            let mut q = sqlx::query(&sql);
            for (i, &(variant, seed)) in chunk.iter().enumerate() {
                q = q
                    .bind(id)
                    .bind((k * 200 + i) as i64)
                    .bind(variant as i64)
                    .bind(seed as i64)
                    .bind("queued".to_string());
            }
            q.execute(&mut *tx).await?;
        }
        tx.commit().await?;
        Ok(id)
    }

    pub async fn jobs_done(&self, id: i64) -> Result<i64> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM experiment_runs WHERE experiment_id = $1 AND status = 'done'",
        )
        .bind(id)
        .fetch_one(&self.pool)
        .await?)
    }

    pub async fn job_outputs(&self, id: i64) -> Result<Option<Vec<String>>> {
        let rows: Vec<(String, Option<String>)> = sqlx::query_as(
            "SELECT status, output FROM experiment_runs WHERE experiment_id = $1 ORDER BY job",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(|(status, output)| output.filter(|_| status == "done"))
            .collect())
    }

    pub async fn set_experiment_status(&self, id: i64, status: ExperimentStatus) -> Result<()> {
        sqlx::query("UPDATE experiments SET status = $1 WHERE id = $2")
            .bind(status)
            .bind(id)
            .execute(&self.writer)
            .await?;
        Ok(())
    }

    /// Ends an experiment with its result or error.
    pub async fn finish_experiment(
        &self,
        id: i64,
        status: ExperimentStatus,
        result: Option<&str>,
        error: Option<&str>,
    ) -> Result<bool> {
        let done = sqlx::query(&format!(
            "UPDATE experiments SET status = $1, result = $2, error = $3, finished_at = {now} \
             WHERE id = $4 AND status IN ($5, $6)",
            now = D::NOW
        ))
        .bind(status)
        .bind(result)
        .bind(error)
        .bind(id)
        .bind(ExperimentStatus::Queued)
        .bind(ExperimentStatus::Running)
        .execute(&self.writer)
        .await?;
        Ok(D::rows_affected(&done) == 1)
    }

    /// Experiments without their results, newest first.
    pub async fn experiments(&self, limit: i64, offset: i64) -> Result<Vec<ExperimentRow>> {
        sqlx::query_as::<_, ExperimentRecord>(
            "SELECT id, status, request, runs_total, error, created_at, finished_at FROM experiments \
             ORDER BY id DESC LIMIT $1 OFFSET $2",
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(|r| Ok(r.row()?.0))
        .collect()
    }

    /// An experiment with its result (`runs_done` is the caller's to
    /// fill: 0 here).
    pub async fn experiment(&self, id: i64) -> Result<Option<Experiment>> {
        let Some(r) = sqlx::query_as::<_, ExperimentRecord>(
            "SELECT id, status, request, runs_total, result, error, created_at, finished_at FROM experiments WHERE id = $1",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?
        else {
            return Ok(None);
        };
        let (row, result) = r.row()?;
        let result = match result {
            Some(s) => serde_json::from_str(&s)?,
            None => serde_json::Value::Null,
        };
        Ok(Some(Experiment {
            row,
            result,
            runs_done: 0,
        }))
    }
}
