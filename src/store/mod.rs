//! Storage: SQLite through sqlx, WAL mode, schema in `migrations/` applied
//! at start. This module is the only place that writes SQL; everything
//! else sees typed rows ([`crate::protocol::rest`]), and statuses, modes
//! and worlds are bound and read as their enums
//! ([`crate::protocol::status`]), stored as the same words as ever.
//!
//! Per-step records are written as a run goes, a transaction per batch of
//! steps ([`steps`]), so a crash loses at most the batch in flight. At
//! start, runs left `running` by a crash become `interrupted`.
//!
//! - this file: opening, missions and runs;
//! - [`steps`]: the per-step tables (steps, UAV steps, frames, events,
//!   session inputs);
//! - [`experiments`]: Monte Carlo experiments;
//! - [`delete`]: deleting runs, experiments and missions, the retention
//!   sweep's finished batch runs, and giving the freed pages back.
//!
//! The file is in incremental auto-vacuum mode: a deletion frees pages,
//! and [`Store::reclaim`] hands them back to the file system. A file made
//! before that mode existed is converted once at open (a full `VACUUM`).

mod delete;
mod experiments;
mod steps;

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use sqlx::sqlite::{
    SqliteAutoVacuum, SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions,
    SqliteSynchronous,
};
use sqlx::{QueryBuilder, Row, Sqlite};

use crate::protocol::rest::MissionBrief;
pub use crate::protocol::rest::{MissionRow, RunRow};
use crate::protocol::{ExperimentStatus, Mode, RunStatus, World};
pub use delete::{Deletion, RUN_TABLES};
pub use steps::{Batch, FrameRow, Lateness};

/// What can go wrong in storage.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Sqlx(#[from] sqlx::Error),
    #[error("migration: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("stored JSON does not parse: {0}")]
    Json(#[from] serde_json::Error),
}

pub type Result<T> = std::result::Result<T, StoreError>;

/// A run to create.
#[derive(Clone, Debug)]
pub struct NewRun {
    pub mission_id: Option<i64>,
    pub scenario: Option<String>,
    pub variant: Option<String>,
    pub seed: u64,
    pub mode: Mode,
    pub speed: f64,
    pub steps_total: u32,
    pub mission: String,
    pub world: World,
    pub heartbeat_timeout: Option<f64>,
}

/// Filters of a run listing.
#[derive(Clone, Debug, Default)]
pub struct RunFilter {
    pub mission_id: Option<i64>,
    pub status: Option<RunStatus>,
    pub limit: i64,
    pub offset: i64,
}

const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

/// A row of `missions`.
#[derive(sqlx::FromRow)]
struct MissionRecord {
    id: i64,
    name: String,
    created_at: String,
    document: String,
}

/// A row of `runs` as SQLite holds it (the summary is JSON text).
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

/// Puts a file made without incremental auto-vacuum into that mode. On a
/// file that holds tables the setting takes effect only through a full
/// `VACUUM`, which rewrites the file (a one-time cost: time in proportion
/// to its size, and as much free disk again while it runs); a file that
/// is already in the mode, such as every file made by this version, is
/// left alone.
async fn make_incremental(writer: &SqlitePool) -> Result<()> {
    const INCREMENTAL: i64 = 2;
    let mode: i64 = sqlx::query_scalar("PRAGMA auto_vacuum")
        .fetch_one(writer)
        .await?;
    if mode != INCREMENTAL {
        tracing::info!("converting the database to incremental auto-vacuum (VACUUM, once)");
        sqlx::query("PRAGMA auto_vacuum = INCREMENTAL")
            .execute(writer)
            .await?;
        sqlx::query("VACUUM").execute(writer).await?;
    }
    Ok(())
}

/// The database: one writer connection (so writers never contend, and
/// every transaction starts `BEGIN IMMEDIATE`) and a pool of readers,
/// which WAL lets read while it writes.
#[derive(Clone, Debug)]
pub struct Store {
    pool: SqlitePool,
    writer: SqlitePool,
}

impl Store {
    /// Opens (creating if missing) and migrates the database at `path`;
    /// runs that were `running` become `interrupted`.
    pub async fn open(path: &Path) -> Result<Store> {
        let options = SqliteConnectOptions::from_str("sqlite:")?
            .filename(path)
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            // Stream frames are rows of 1-3 KB: 16 KiB pages hold them with
            // little waste (takes effect when the file is created).
            .page_size(16384)
            .busy_timeout(Duration::from_secs(10));
        // Incremental auto-vacuum, so that deletions can give pages back
        // (takes effect when the file is created; older files: below).
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .connect_with(options.clone().auto_vacuum(SqliteAutoVacuum::Incremental))
            .await?;
        make_incremental(&writer).await?;
        sqlx::migrate!("./migrations").run(&writer).await?;
        // Queued runs were only in this process's memory: they are
        // interrupted too, and can be resumed.
        sqlx::query("UPDATE runs SET status = ? WHERE status IN (?, ?)")
            .bind(RunStatus::Interrupted)
            .bind(RunStatus::Queued)
            .bind(RunStatus::Running)
            .execute(&writer)
            .await?;
        sqlx::query("UPDATE experiments SET status = ? WHERE status IN (?, ?)")
            .bind(ExperimentStatus::Interrupted)
            .bind(ExperimentStatus::Queued)
            .bind(ExperimentStatus::Running)
            .execute(&writer)
            .await?;
        let pool = SqlitePoolOptions::new()
            .max_connections(4)
            .connect_with(options.read_only(true))
            .await?;
        Ok(Store { pool, writer })
    }

    /// Copies the write-ahead log into the database file and closes every
    /// connection (at shutdown).
    pub async fn close(&self) -> Result<()> {
        sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
            .execute(&self.writer)
            .await?;
        self.writer.close().await;
        self.pool.close().await;
        Ok(())
    }

    /// `PRAGMA integrity_check`: `"ok"` when the file is sound.
    pub async fn integrity_check(&self) -> Result<String> {
        Ok(sqlx::query("PRAGMA integrity_check")
            .fetch_one(&self.writer)
            .await?
            .try_get(0)?)
    }

    /// Stores a validated mission document.
    pub async fn insert_mission(&self, name: &str, document: &str) -> Result<i64> {
        let q = format!(
            "INSERT INTO missions (name, created_at, document) VALUES (?, {NOW}, ?) RETURNING id"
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
            sqlx::query_as("SELECT id, name, created_at, document FROM missions WHERE id = ?")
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
            "SELECT id, name, created_at FROM missions ORDER BY id LIMIT ? OFFSET ?",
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
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, {NOW}) RETURNING id"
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
            sqlx::query_as(&format!("SELECT {RUN_COLUMNS} FROM runs WHERE id = ?"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
        row.map(RunRecord::into_row).transpose()
    }

    /// The mission document a run runs.
    pub async fn run_mission(&self, id: i64) -> Result<Option<String>> {
        Ok(sqlx::query_scalar("SELECT mission FROM runs WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    pub async fn runs(&self, f: &RunFilter) -> Result<Vec<RunRow>> {
        let mut q: QueryBuilder<Sqlite> =
            QueryBuilder::new(format!("SELECT {RUN_COLUMNS} FROM runs WHERE 1 = 1"));
        if let Some(m) = f.mission_id {
            q.push(" AND mission_id = ").push_bind(m);
        }
        if let Some(s) = f.status {
            q.push(" AND status = ").push_bind(s);
        }
        q.push(" ORDER BY id LIMIT ")
            .push_bind(f.limit)
            .push(" OFFSET ")
            .push_bind(f.offset);
        q.build_query_as::<RunRecord>()
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .map(RunRecord::into_row)
            .collect()
    }

    pub async fn mark_running(&self, id: i64) -> Result<()> {
        sqlx::query(&format!(
            "UPDATE runs SET status = ?, started_at = COALESCE(started_at, {NOW}) WHERE id = ?"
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
    ) -> Result<()> {
        sqlx::query(&format!(
            "UPDATE runs SET status = ?, summary = ?, error = ?, finished_at = {NOW} WHERE id = ?"
        ))
        .bind(status)
        .bind(summary)
        .bind(error)
        .bind(id)
        .execute(&self.writer)
        .await?;
        Ok(())
    }

    /// Puts an interrupted run back in the queue; false when it is not
    /// interrupted.
    pub async fn requeue(&self, id: i64) -> Result<bool> {
        Ok(sqlx::query(
            "UPDATE runs SET status = ?, finished_at = NULL WHERE id = ? AND status = ?",
        )
        .bind(RunStatus::Queued)
        .bind(id)
        .bind(RunStatus::Interrupted)
        .execute(&self.writer)
        .await?
        .rows_affected()
            == 1)
    }
}
