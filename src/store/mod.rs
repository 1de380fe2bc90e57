//! Storage: SQLite through sqlx, WAL mode, schema in `migrations/` applied
//! at start. This module is the only place that writes SQL; everything
//! else sees typed rows.
//!
//! Per-step records are written as a run goes, a transaction per batch of
//! steps, so a crash loses at most the batch in flight. At start, runs left
//! `running` by a crash become `interrupted`.

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use serde::Serialize;
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};
use sqlx::{QueryBuilder, Row, Sqlite};

use crate::engine::metrics::{Event, StepRecord, UavStep};
use crate::protocol::TimedRecord;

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

/// A stored mission.
#[derive(Clone, Debug, Serialize)]
pub struct MissionRow {
    pub id: i64,
    pub name: String,
    pub created_at: String,
    pub mission: serde_json::Value,
}

/// A run as stored.
#[derive(Clone, Debug, Serialize)]
pub struct RunRow {
    pub id: i64,
    pub mission_id: Option<i64>,
    pub scenario: Option<String>,
    pub variant: Option<String>,
    pub seed: i64,
    pub mode: String,
    pub speed: f64,
    pub status: String,
    pub steps_total: i64,
    pub steps_done: i64,
    pub summary: Option<serde_json::Value>,
    pub error: Option<String>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// `simulated` or `external` (a live planning session for vehicles
    /// that report telemetry).
    pub world: String,
    /// External sessions: seconds of silence before a vehicle is lost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heartbeat_timeout: Option<f64>,
}

/// A run to create.
#[derive(Clone, Debug)]
pub struct NewRun {
    pub mission_id: Option<i64>,
    pub scenario: Option<String>,
    pub variant: Option<String>,
    pub seed: u64,
    pub mode: String,
    pub speed: f64,
    pub steps_total: u32,
    pub mission: String,
    pub world: String,
    pub heartbeat_timeout: Option<f64>,
}

/// Filters of a run listing.
#[derive(Clone, Debug, Default)]
pub struct RunFilter {
    pub mission_id: Option<i64>,
    pub status: Option<String>,
    pub limit: i64,
    pub offset: i64,
}

/// Each row's first column, JSON text, parsed.
fn parse_data<T: serde::de::DeserializeOwned>(
    rows: Vec<sqlx::sqlite::SqliteRow>,
) -> Result<Vec<T>> {
    rows.into_iter()
        .map(|r| Ok(serde_json::from_str(r.get::<&str, _>(0))?))
        .collect()
}

const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

/// The stream's part of a step (table `frames`).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRow {
    pub step: u32,
    /// JSON text.
    pub links: String,
    /// JSON text.
    pub areas: String,
    pub cells: Vec<u8>,
}

/// What one transaction of a running run writes.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub steps: Vec<TimedRecord>,
    pub events: Vec<Event>,
    pub frames: Vec<FrameRow>,
    /// External sessions: each step's input, JSON text.
    pub inputs: Vec<(u32, String)>,
}

impl Batch {
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
            && self.events.is_empty()
            && self.frames.is_empty()
            && self.inputs.is_empty()
    }

    pub fn clear(&mut self) {
        self.steps.clear();
        self.events.clear();
        self.frames.clear();
        self.inputs.clear();
    }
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
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .connect_with(options.clone())
            .await?;
        sqlx::migrate!("./migrations").run(&writer).await?;
        // Queued runs were only in this process's memory: they are
        // interrupted too, and can be resumed.
        sqlx::query("UPDATE runs SET status = 'interrupted' WHERE status IN ('queued', 'running')")
            .execute(&writer)
            .await?;
        sqlx::query(
            "UPDATE experiments SET status = 'interrupted' WHERE status IN ('queued', 'running')",
        )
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
            .get(0))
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
            .get(0))
    }

    fn mission_row(row: sqlx::sqlite::SqliteRow) -> Result<MissionRow> {
        Ok(MissionRow {
            id: row.get("id"),
            name: row.get("name"),
            created_at: row.get("created_at"),
            mission: serde_json::from_str(row.get::<&str, _>("document"))?,
        })
    }

    pub async fn mission(&self, id: i64) -> Result<Option<MissionRow>> {
        sqlx::query("SELECT id, name, created_at, document FROM missions WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .map(Self::mission_row)
            .transpose()
    }

    pub async fn missions(&self, limit: i64, offset: i64) -> Result<Vec<MissionRow>> {
        sqlx::query(
            "SELECT id, name, created_at, document FROM missions ORDER BY id LIMIT ? OFFSET ?",
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(Self::mission_row)
        .collect()
    }

    pub async fn insert_run(&self, r: &NewRun) -> Result<i64> {
        let q = format!(
            "INSERT INTO runs (mission_id, scenario, variant, seed, mode, speed, status, steps_total, mission, \
             world, heartbeat_timeout, created_at) \
             VALUES (?, ?, ?, ?, ?, ?, 'queued', ?, ?, ?, ?, {NOW}) RETURNING id"
        );
        Ok(sqlx::query(&q)
            .bind(r.mission_id)
            .bind(&r.scenario)
            .bind(&r.variant)
            .bind(r.seed as i64)
            .bind(&r.mode)
            .bind(r.speed)
            .bind(r.steps_total as i64)
            .bind(&r.mission)
            .bind(&r.world)
            .bind(r.heartbeat_timeout)
            .fetch_one(&self.writer)
            .await?
            .get(0))
    }

    fn run_row(row: sqlx::sqlite::SqliteRow) -> Result<RunRow> {
        let summary: Option<String> = row.get("summary");
        Ok(RunRow {
            id: row.get("id"),
            mission_id: row.get("mission_id"),
            scenario: row.get("scenario"),
            variant: row.get("variant"),
            seed: row.get("seed"),
            mode: row.get("mode"),
            speed: row.get("speed"),
            status: row.get("status"),
            steps_total: row.get("steps_total"),
            steps_done: row.get("steps_done"),
            summary: summary.map(|s| serde_json::from_str(&s)).transpose()?,
            error: row.get("error"),
            created_at: row.get("created_at"),
            started_at: row.get("started_at"),
            finished_at: row.get("finished_at"),
            world: row.get("world"),
            heartbeat_timeout: row.get("heartbeat_timeout"),
        })
    }

    const RUN_COLUMNS: &'static str = "id, mission_id, scenario, variant, seed, mode, speed, status, steps_total, \
        steps_done, summary, error, created_at, started_at, finished_at, world, heartbeat_timeout";

    pub async fn run(&self, id: i64) -> Result<Option<RunRow>> {
        sqlx::query(&format!(
            "SELECT {} FROM runs WHERE id = ?",
            Self::RUN_COLUMNS
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?
        .map(Self::run_row)
        .transpose()
    }

    /// The mission document a run runs.
    pub async fn run_mission(&self, id: i64) -> Result<Option<String>> {
        Ok(sqlx::query("SELECT mission FROM runs WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .map(|r| r.get(0)))
    }

    pub async fn runs(&self, f: &RunFilter) -> Result<Vec<RunRow>> {
        let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(format!(
            "SELECT {} FROM runs WHERE 1 = 1",
            Self::RUN_COLUMNS
        ));
        if let Some(m) = f.mission_id {
            q.push(" AND mission_id = ").push_bind(m);
        }
        if let Some(s) = &f.status {
            q.push(" AND status = ").push_bind(s.clone());
        }
        q.push(" ORDER BY id LIMIT ")
            .push_bind(f.limit)
            .push(" OFFSET ")
            .push_bind(f.offset);
        q.build()
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .map(Self::run_row)
            .collect()
    }

    pub async fn mark_running(&self, id: i64) -> Result<()> {
        sqlx::query(&format!(
            "UPDATE runs SET status = 'running', started_at = COALESCE(started_at, {NOW}) WHERE id = ?"
        ))
        .bind(id)
        .execute(&self.writer)
        .await?;
        Ok(())
    }

    /// Ends a run with `status` (and its summary or error).
    pub async fn finish(
        &self,
        id: i64,
        status: &str,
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

    /// Writes a batch of steps, their UAV rows, stream frames and events,
    /// and the run's progress, in one `BEGIN IMMEDIATE` transaction.
    pub async fn append(&self, run_id: i64, batch: &Batch) -> Result<()> {
        if batch.is_empty() {
            return Ok(());
        }
        let mut tx = self.writer.begin_with("BEGIN IMMEDIATE").await?;
        for chunk in batch.steps.chunks(64) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(
                "INSERT INTO steps (run_id, step, t, uncertainty, residual_probability, targets_found, \
                 false_confirmations, coverage, repeated_looks, messages, bytes_sent, pos) ",
            );
            q.push_values(chunk, |mut b, s| {
                let s = &s.record;
                b.push_bind(run_id)
                    .push_bind(s.step as i64)
                    .push_bind(s.t)
                    .push_bind(s.uncertainty)
                    .push_bind(s.residual_probability)
                    .push_bind(s.targets_found as i64)
                    .push_bind(s.false_confirmations as i64)
                    .push_bind(s.coverage)
                    .push_bind(s.repeated_looks as i64)
                    .push_bind(s.messages as i64)
                    .push_bind(s.bytes_sent as i64)
                    .push_bind(s.pos);
            });
            q.build().execute(&mut *tx).await?;
        }
        let rows: Vec<(u32, &UavStep, f64)> = batch
            .steps
            .iter()
            .flat_map(|s| {
                s.record
                    .uavs
                    .iter()
                    .zip(s.decision_ms.iter().chain(std::iter::repeat(&0.0)))
                    .map(move |(u, ms)| (s.record.step, u, *ms))
            })
            .collect();
        for chunk in rows.chunks(40) {
            let mut q: QueryBuilder<Sqlite> = QueryBuilder::new(
                "INSERT INTO uav_steps (run_id, step, uav, type, x, y, heading, j, m, kw1, kw2, kw3, active, \
                 uncertainty, residual_probability, messages_sent, messages_received, bytes_sent, bytes_received, \
                 decision_ms, plan_value) ",
            );
            q.push_values(chunk, |mut b, (step, u, ms)| {
                b.push_bind(run_id)
                    .push_bind(*step as i64)
                    .push_bind(u.id as i64)
                    .push_bind(u.vehicle_type.clone())
                    .push_bind(u.x)
                    .push_bind(u.y)
                    .push_bind(u.heading)
                    .push_bind(u.j as i64)
                    .push_bind(u.m as i64)
                    .push_bind(u.kw[0])
                    .push_bind(u.kw[1])
                    .push_bind(u.kw[2])
                    .push_bind(u.active)
                    .push_bind(u.uncertainty)
                    .push_bind(u.residual_probability)
                    .push_bind(u.messages_sent as i64)
                    .push_bind(u.messages_received as i64)
                    .push_bind(u.bytes_sent as i64)
                    .push_bind(u.bytes_received as i64)
                    .push_bind(*ms)
                    .push_bind(u.plan_value);
            });
            q.build().execute(&mut *tx).await?;
        }
        for f in &batch.frames {
            sqlx::query(
                "INSERT INTO frames (run_id, step, links, areas, cells) VALUES (?, ?, ?, ?, ?)",
            )
            .bind(run_id)
            .bind(f.step as i64)
            .bind(&f.links)
            .bind(&f.areas)
            .bind(&f.cells)
            .execute(&mut *tx)
            .await?;
        }
        for (step, input) in &batch.inputs {
            sqlx::query("INSERT INTO session_inputs (run_id, step, input) VALUES (?, ?, ?)")
                .bind(run_id)
                .bind(*step as i64)
                .bind(input)
                .execute(&mut *tx)
                .await?;
        }
        for e in &batch.events {
            let data = serde_json::to_string(e)?;
            let kind = serde_json::to_value(&e.kind)?["kind"]
                .as_str()
                .unwrap_or("")
                .to_string();
            sqlx::query("INSERT INTO events (run_id, step, t, kind, data) VALUES (?, ?, ?, ?, ?)")
                .bind(run_id)
                .bind(e.step as i64)
                .bind(e.t)
                .bind(kind)
                .bind(data)
                .execute(&mut *tx)
                .await?;
        }
        if let Some(last) = batch.steps.last() {
            sqlx::query("UPDATE runs SET steps_done = ? WHERE id = ?")
                .bind(last.record.step as i64)
                .bind(run_id)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// The stored series of a run without its decision times.
    pub async fn series(&self, run_id: i64) -> Result<Vec<StepRecord>> {
        let timed = self.metrics(run_id).await?;
        Ok(timed.into_iter().map(|t| t.record).collect())
    }

    /// The stored series of a run, with every UAV's rows, in step order.
    pub async fn metrics(&self, run_id: i64) -> Result<Vec<TimedRecord>> {
        self.records(run_id, 0, u32::MAX).await
    }

    /// Stored steps `from..to` of a run, with every UAV's rows.
    pub async fn records(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<TimedRecord>> {
        let (from, to) = (from as i64, to as i64);
        let steps = sqlx::query(
            "SELECT step, t, uncertainty, residual_probability, targets_found, false_confirmations, coverage, \
             repeated_looks, messages, bytes_sent, pos FROM steps WHERE run_id = ? AND step >= ? AND step < ? ORDER BY step",
        )
        .bind(run_id)
        .bind(from)
        .bind(to)
        .fetch_all(&self.pool)
        .await?;
        let uavs = sqlx::query(
            "SELECT step, uav, type, x, y, heading, j, m, kw1, kw2, kw3, active, uncertainty, residual_probability, \
             messages_sent, messages_received, bytes_sent, bytes_received, decision_ms, plan_value \
             FROM uav_steps WHERE run_id = ? AND step >= ? AND step < ? ORDER BY step, uav",
        )
        .bind(run_id)
        .bind(from)
        .bind(to)
        .fetch_all(&self.pool)
        .await?;
        // Columns by position (in the order selected): name lookups cost
        // more than the decoding for thousands of rows.
        let mut out: Vec<TimedRecord> = steps
            .into_iter()
            .map(|r| {
                TimedRecord::new(
                    StepRecord {
                        step: r.get::<i64, _>(0) as u32,
                        t: r.get(1),
                        uncertainty: r.get(2),
                        residual_probability: r.get(3),
                        targets_found: r.get::<i64, _>(4) as u32,
                        false_confirmations: r.get::<i64, _>(5) as u32,
                        coverage: r.get(6),
                        repeated_looks: r.get::<i64, _>(7) as u64,
                        messages: r.get::<i64, _>(8) as u64,
                        bytes_sent: r.get::<i64, _>(9) as u64,
                        pos: r.get(10),
                        uavs: Vec::new(),
                    },
                    Vec::new(),
                )
            })
            .collect();
        let mut k = 0;
        for r in uavs {
            let step = r.get::<i64, _>(0) as u32;
            while k < out.len() && out[k].record.step < step {
                k += 1;
            }
            let Some(rec) = out.get_mut(k).filter(|s| s.record.step == step) else {
                continue;
            };
            rec.decision_ms.push(r.get(18));
            rec.record.uavs.push(UavStep {
                id: r.get::<i64, _>(1) as u32,
                vehicle_type: r.get(2),
                x: r.get(3),
                y: r.get(4),
                heading: r.get(5),
                j: r.get::<i64, _>(6) as i32,
                m: r.get::<i64, _>(7) as usize,
                kw: [r.get(8), r.get(9), r.get(10)],
                active: r.get(11),
                uncertainty: r.get(12),
                residual_probability: r.get(13),
                messages_sent: r.get::<i64, _>(14) as u64,
                messages_received: r.get::<i64, _>(15) as u64,
                bytes_sent: r.get::<i64, _>(16) as u64,
                bytes_received: r.get::<i64, _>(17) as u64,
                plan_value: r.get(19),
            });
        }
        Ok(out)
    }

    /// The last stored step of a run, if any.
    pub async fn last_step(&self, run_id: i64) -> Result<Option<u32>> {
        let v: Option<i64> = sqlx::query("SELECT MAX(step) FROM steps WHERE run_id = ?")
            .bind(run_id)
            .fetch_one(&self.pool)
            .await?
            .get(0);
        Ok(v.map(|v| v as u32))
    }

    /// Stored stream frames `from..to` of a run, in step order.
    pub async fn frames(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<FrameRow>> {
        Ok(sqlx::query(
            "SELECT step, links, areas, cells FROM frames WHERE run_id = ? AND step >= ? AND step < ? ORDER BY step",
        )
        .bind(run_id)
        .bind(from as i64)
        .bind(to as i64)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(|r| FrameRow {
            step: r.get::<i64, _>("step") as u32,
            links: r.get("links"),
            areas: r.get("areas"),
            cells: r.get("cells"),
        })
        .collect())
    }

    /// Events of steps `from..to` of a run, in order.
    pub async fn events_between(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<Event>> {
        let rows = sqlx::query(
            "SELECT data FROM events WHERE run_id = ? AND step >= ? AND step < ? ORDER BY id",
        )
        .bind(run_id)
        .bind(from as i64)
        .bind(to as i64)
        .fetch_all(&self.pool)
        .await?;
        parse_data(rows)
    }

    /// The operators' commands of a run, in the order they were applied.
    pub async fn commands(&self, run_id: i64) -> Result<Vec<Event>> {
        let rows = sqlx::query(
            "SELECT data FROM events WHERE run_id = ? AND kind = 'command' ORDER BY id",
        )
        .bind(run_id)
        .fetch_all(&self.pool)
        .await?;
        parse_data(rows)
    }

    /// The stored inputs of an external session, in step order.
    pub async fn inputs(&self, run_id: i64) -> Result<Vec<(u32, serde_json::Value)>> {
        sqlx::query("SELECT step, input FROM session_inputs WHERE run_id = ? ORDER BY step")
            .bind(run_id)
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .map(|r| {
                Ok((
                    r.get::<i64, _>(0) as u32,
                    serde_json::from_str(r.get::<&str, _>(1))?,
                ))
            })
            .collect()
    }

    /// Puts an interrupted run back in the queue; false when it is not
    /// interrupted.
    pub async fn requeue(&self, id: i64) -> Result<bool> {
        Ok(sqlx::query(
            "UPDATE runs SET status = 'queued', finished_at = NULL WHERE id = ? AND status = 'interrupted'",
        )
        .bind(id)
        .execute(&self.writer)
        .await?
        .rows_affected()
            == 1)
    }

    /// Stores an accepted experiment request.
    pub async fn insert_experiment(&self, request: &str, runs_total: i64) -> Result<i64> {
        let q = format!(
            "INSERT INTO experiments (status, request, runs_total, created_at) VALUES ('queued', ?, ?, {NOW}) RETURNING id"
        );
        Ok(sqlx::query(&q)
            .bind(request)
            .bind(runs_total)
            .fetch_one(&self.writer)
            .await?
            .get(0))
    }

    pub async fn set_experiment_status(&self, id: i64, status: &str) -> Result<()> {
        sqlx::query("UPDATE experiments SET status = ? WHERE id = ?")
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
        status: &str,
        result: Option<&str>,
        error: Option<&str>,
    ) -> Result<()> {
        sqlx::query(&format!(
            "UPDATE experiments SET status = ?, result = ?, error = ?, finished_at = {NOW} WHERE id = ?"
        ))
        .bind(status)
        .bind(result)
        .bind(error)
        .bind(id)
        .execute(&self.writer)
        .await?;
        Ok(())
    }

    /// Experiments without their results, newest first:
    /// `{id, status, request, runs_total, error, created_at, finished_at}`.
    pub async fn experiments(&self, limit: i64, offset: i64) -> Result<Vec<serde_json::Value>> {
        sqlx::query(
            "SELECT id, status, request, runs_total, error, created_at, finished_at FROM experiments \
             ORDER BY id DESC LIMIT ? OFFSET ?",
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(|r| {
            Ok(serde_json::json!({
                "id": r.get::<i64, _>(0),
                "status": r.get::<String, _>(1),
                "request": serde_json::from_str::<serde_json::Value>(r.get::<&str, _>(2))?,
                "runs_total": r.get::<i64, _>(3),
                "error": r.get::<Option<String>, _>(4),
                "created_at": r.get::<String, _>(5),
                "finished_at": r.get::<Option<String>, _>(6),
            }))
        })
        .collect()
    }

    /// An experiment: `{id, status, request, runs_total, result, error, created_at, finished_at}`.
    pub async fn experiment(&self, id: i64) -> Result<Option<serde_json::Value>> {
        let Some(r) = sqlx::query(
            "SELECT id, status, request, runs_total, result, error, created_at, finished_at FROM experiments WHERE id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?
        else {
            return Ok(None);
        };
        let parse = |s: Option<String>| -> Result<serde_json::Value> {
            Ok(match s {
                Some(s) => serde_json::from_str(&s)?,
                None => serde_json::Value::Null,
            })
        };
        Ok(Some(serde_json::json!({
            "id": r.get::<i64, _>("id"),
            "status": r.get::<String, _>("status"),
            "request": parse(Some(r.get("request")))?,
            "runs_total": r.get::<i64, _>("runs_total"),
            "result": parse(r.get("result"))?,
            "error": r.get::<Option<String>, _>("error"),
            "created_at": r.get::<String, _>("created_at"),
            "finished_at": r.get::<Option<String>, _>("finished_at"),
        })))
    }

    /// Events of a run, in order.
    pub async fn events(&self, run_id: i64) -> Result<Vec<serde_json::Value>> {
        let rows = sqlx::query("SELECT data FROM events WHERE run_id = ? ORDER BY id")
            .bind(run_id)
            .fetch_all(&self.pool)
            .await?;
        parse_data(rows)
    }
}
