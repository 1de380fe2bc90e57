//! The per-step tables of a run: `steps`, `uav_steps`, `frames`, `events`
//! and `session_inputs`, written a batch per transaction and read back in
//! step order, and an external session's latest plan (`plans`).

use sqlx::{ColumnIndex, Encode, Executor, IntoArguments, Row, Type};

use super::{Backend, Column, Result, Sql, StoreError, placeholders};
use crate::engine::metrics::{Event, FlightState, FlightStep, StepRecord, UavStep};
use crate::protocol::TimedRecord;
use crate::protocol::rest::StoredInput;
use crate::protocol::{ExperimentStatus, Mode, RunStatus, World};

/// The stream's part of a step (table `frames`).
#[derive(Clone, Debug, PartialEq, sqlx::FromRow)]
pub struct FrameRow {
    #[sqlx(try_from = "i64")]
    pub step: u32,
    /// JSON text.
    pub links: String,
    /// JSON text.
    pub areas: String,
    pub cells: Vec<u8>,
}

/// How late a live run's steps were (`Store::lateness`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Lateness {
    /// Steps with a recorded lateness (live runs' steps).
    pub steps: u64,
    /// Of those, steps later than the tolerance asked for.
    pub late: u64,
    pub max_ms: Option<f64>,
}

/// What one transaction of a running run writes.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub steps: Vec<TimedRecord>,
    pub events: Vec<Event>,
    pub frames: Vec<FrameRow>,
    /// External sessions: each step's input, JSON text.
    pub inputs: Vec<(u32, String)>,
    /// External sessions: the latest plan frame (its step, its text), for
    /// the API servers of other processes.
    pub plan: Option<(u32, String)>,
}

impl Batch {
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
            && self.events.is_empty()
            && self.frames.is_empty()
            && self.inputs.is_empty()
            && self.plan.is_none()
    }

    pub fn clear(&mut self) {
        self.steps.clear();
        self.events.clear();
        self.frames.clear();
        self.inputs.clear();
        self.plan = None;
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
    /// Each row's first column, JSON text, parsed.
    fn parse_data<T: serde::de::DeserializeOwned>(rows: Vec<D::Row>) -> Result<Vec<T>> {
        rows.into_iter()
            .map(|r| Ok(serde_json::from_str(&r.try_get::<String, _>(0)?)?))
            .collect()
    }

    /// Column `i` of `r` as an unsigned count stored as INTEGER.
    fn count<T: TryFrom<i64>>(r: &D::Row, i: usize) -> Result<T> {
        let v: i64 = r.try_get(i)?;
        T::try_from(v).map_err(|_| {
            sqlx::Error::ColumnDecode {
                index: i.to_string(),
                source: format!("{v} is out of range").into(),
            }
            .into()
        })
    }

    /// A row of `steps`, columns by position (in the order selected): name
    /// lookups cost more than the decoding for thousands of rows.
    fn step_of(r: &D::Row) -> Result<TimedRecord> {
        let mut timed = TimedRecord::new(
            StepRecord {
                step: Self::count(r, 0)?,
                t: r.try_get(1)?,
                uncertainty: r.try_get(2)?,
                residual_probability: r.try_get(3)?,
                targets_found: Self::count(r, 4)?,
                false_confirmations: Self::count(r, 5)?,
                coverage: r.try_get(6)?,
                repeated_looks: Self::count(r, 7)?,
                messages: Self::count(r, 8)?,
                bytes_sent: Self::count(r, 9)?,
                pos: r.try_get(10)?,
                uavs: Vec::new(),
            },
            Vec::new(),
        );
        timed.late_ms = r.try_get(11)?;
        Ok(timed)
    }

    /// A row of `uav_steps` (after its step, column 0), by position.
    fn uav_of(r: &D::Row) -> Result<UavStep> {
        Ok(UavStep {
            id: Self::count(r, 1)?,
            vehicle_type: r.try_get(2)?,
            x: r.try_get(3)?,
            y: r.try_get(4)?,
            heading: r.try_get(5)?,
            j: Self::count(r, 6)?,
            m: Self::count(r, 7)?,
            kw: [r.try_get(8)?, r.try_get(9)?, r.try_get(10)?],
            active: r.try_get(11)?,
            uncertainty: r.try_get(12)?,
            residual_probability: r.try_get(13)?,
            messages_sent: Self::count(r, 14)?,
            messages_received: Self::count(r, 15)?,
            bytes_sent: Self::count(r, 16)?,
            bytes_received: Self::count(r, 17)?,
            plan_value: r.try_get(19)?,
            flight: Self::flight_of(r, 20)?,
        })
    }

    /// The battery columns of a `uav_steps` row from column `i` on (state,
    /// endurance, flight time, returns): all NULL for a vehicle without one.
    fn flight_of(r: &D::Row, i: usize) -> Result<Option<FlightStep>> {
        let Some(state) = r.try_get::<Option<String>, _>(i)? else {
            return Ok(None);
        };
        let state = FlightState::parse(&state).ok_or_else(|| sqlx::Error::ColumnDecode {
            index: i.to_string(),
            source: format!("unknown flight state {state:?}").into(),
        })?;
        Ok(Some(FlightStep {
            state,
            endurance: r.try_get(i + 1)?,
            flight_time: r.try_get(i + 2)?,
            returns: Self::count(r, i + 3)?,
        }))
    }

    /// The global rows of `steps` (64 to a statement).
    async fn insert_steps(
        tx: &mut D::Connection,
        run_id: i64,
        steps: &[TimedRecord],
    ) -> Result<()> {
        for chunk in steps.chunks(64) {
            let sql = format!(
                "INSERT INTO steps (run_id, step, t, uncertainty, residual_probability, targets_found, \
                 false_confirmations, coverage, repeated_looks, messages, bytes_sent, pos, late_ms) VALUES {}",
                placeholders(chunk.len(), 13)
            );
            let mut q = sqlx::query(&sql);
            for timed in chunk {
                let s = &timed.record;
                q = q
                    .bind(run_id)
                    .bind(s.step as i64)
                    .bind(s.t)
                    .bind(s.uncertainty)
                    .bind(s.residual_probability)
                    .bind(s.targets_found as i64)
                    .bind(s.false_confirmations as i64)
                    .bind(s.coverage)
                    .bind(s.repeated_looks as i64)
                    .bind(s.messages as i64)
                    .bind(s.bytes_sent as i64)
                    .bind(s.pos)
                    .bind(timed.late_ms);
            }
            q.execute(&mut *tx).await?;
        }
        Ok(())
    }

    /// Every UAV's row of `steps`, with its decision time (40 to a statement).
    async fn insert_uav_steps(
        tx: &mut D::Connection,
        run_id: i64,
        steps: &[TimedRecord],
    ) -> Result<()> {
        let rows: Vec<(u32, &UavStep, f64)> = steps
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
            let sql = format!(
                "INSERT INTO uav_steps (run_id, step, uav, type, x, y, heading, j, m, kw1, kw2, kw3, active, \
                 uncertainty, residual_probability, messages_sent, messages_received, bytes_sent, bytes_received, \
                 decision_ms, plan_value, flight, endurance, flight_time, returns) VALUES {}",
                placeholders(chunk.len(), 25)
            );
            let mut q = sqlx::query(&sql);
            for (step, u, ms) in chunk {
                let f = u.flight.as_ref();
                q = q
                    .bind(run_id)
                    .bind(*step as i64)
                    .bind(u.id as i64)
                    .bind(&u.vehicle_type)
                    .bind(u.x)
                    .bind(u.y)
                    .bind(u.heading)
                    .bind(u.j as i64)
                    .bind(u.m as i64)
                    .bind(u.kw[0])
                    .bind(u.kw[1])
                    .bind(u.kw[2])
                    .bind(u.active)
                    .bind(u.uncertainty)
                    .bind(u.residual_probability)
                    .bind(u.messages_sent as i64)
                    .bind(u.messages_received as i64)
                    .bind(u.bytes_sent as i64)
                    .bind(u.bytes_received as i64)
                    .bind(*ms)
                    .bind(u.plan_value)
                    .bind(f.map(|f| f.state.as_str()))
                    .bind(f.map(|f| f.endurance))
                    .bind(f.map(|f| f.flight_time))
                    .bind(f.map(|f| f.returns as i64));
            }
            q.execute(&mut *tx).await?;
        }
        Ok(())
    }

    /// Writes a batch of steps, their UAV rows, stream frames and events,
    /// and the run's progress, in one `BEGIN IMMEDIATE` transaction.
    pub async fn append(&self, run_id: i64, batch: &Batch, fence: Option<i64>) -> Result<()> {
        if batch.is_empty() {
            return Ok(());
        }
        let mut tx = self.writer.begin_with(D::BEGIN_WRITE).await?;
        if let Some(generation) = fence {
            // The claim still holds, and holds until the commit: the row
            // stays locked, so a new claim waits for this batch or finds
            // it written.
            let held: Option<i64> = sqlx::query_scalar(&format!(
                "SELECT id FROM runs WHERE id = $1 AND generation = $2 AND status = $3{}",
                D::LOCK_ROW
            ))
            .bind(run_id)
            .bind(generation)
            .bind(RunStatus::Running)
            .fetch_optional(&mut *tx)
            .await?;
            if held.is_none() {
                return Err(StoreError::Fenced {
                    what: format!("run {run_id}"),
                });
            }
        }
        Self::insert_steps(&mut tx, run_id, &batch.steps).await?;
        Self::insert_uav_steps(&mut tx, run_id, &batch.steps).await?;
        for f in &batch.frames {
            sqlx::query(
                "INSERT INTO frames (run_id, step, links, areas, cells) VALUES ($1, $2, $3, $4, $5)",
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
            sqlx::query("INSERT INTO session_inputs (run_id, step, input) VALUES ($1, $2, $3)")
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
            sqlx::query(
                "INSERT INTO events (run_id, step, t, kind, data) VALUES ($1, $2, $3, $4, $5)",
            )
            .bind(run_id)
            .bind(e.step as i64)
            .bind(e.t)
            .bind(kind)
            .bind(data)
            .execute(&mut *tx)
            .await?;
        }
        if let Some((step, body)) = &batch.plan {
            sqlx::query(
                "INSERT INTO plans (run_id, step, body) VALUES ($1, $2, $3) \
                 ON CONFLICT (run_id) DO UPDATE SET step = excluded.step, body = excluded.body",
            )
            .bind(run_id)
            .bind(*step as i64)
            .bind(body)
            .execute(&mut *tx)
            .await?;
        }
        if let Some(last) = batch.steps.last() {
            sqlx::query("UPDATE runs SET steps_done = $1 WHERE id = $2")
                .bind(last.record.step as i64)
                .bind(run_id)
                .execute(&mut *tx)
                .await?;
        }
        // New steps, or a session's new plan, for other processes.
        let step = batch
            .steps
            .last()
            .map(|l| l.record.step)
            .or(batch.plan.as_ref().map(|(step, _)| *step));
        if let (Some(step), Some(notify)) = (step, D::NOTIFY_STEPS) {
            sqlx::query(notify)
                .bind(format!("{run_id}:{step}"))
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
        self.records_with(run_id, from, to, true).await
    }

    /// Stored steps `from..to` of a run, with every UAV's rows when
    /// `uavs` (else the global metrics alone: a hundred-vehicle run's
    /// whole series without them is a thousandth of the rows).
    pub async fn records_with(
        &self,
        run_id: i64,
        from: u32,
        to: u32,
        uavs: bool,
    ) -> Result<Vec<TimedRecord>> {
        let (from, to) = (from as i64, to as i64);
        let steps = sqlx::query(
            "SELECT step, t, uncertainty, residual_probability, targets_found, false_confirmations, coverage, \
             repeated_looks, messages, bytes_sent, pos, late_ms FROM steps WHERE run_id = $1 AND step >= $2 AND step < $3 ORDER BY step",
        )
        .bind(run_id)
        .bind(from)
        .bind(to)
        .fetch_all(&self.pool)
        .await?;
        if !uavs {
            return steps.iter().map(Self::step_of).collect();
        }
        let uavs = sqlx::query(
            "SELECT step, uav, type, x, y, heading, j, m, kw1, kw2, kw3, active, uncertainty, residual_probability, \
             messages_sent, messages_received, bytes_sent, bytes_received, decision_ms, plan_value, \
             flight, endurance, flight_time, returns \
             FROM uav_steps WHERE run_id = $1 AND step >= $2 AND step < $3 ORDER BY step, uav",
        )
        .bind(run_id)
        .bind(from)
        .bind(to)
        .fetch_all(&self.pool)
        .await?;
        let mut out = steps
            .iter()
            .map(Self::step_of)
            .collect::<Result<Vec<_>>>()?;
        let mut k = 0;
        for r in &uavs {
            let step: u32 = Self::count(r, 0)?;
            while k < out.len() && out[k].record.step < step {
                k += 1;
            }
            let Some(rec) = out.get_mut(k).filter(|s| s.record.step == step) else {
                continue;
            };
            rec.decision_ms.push(r.try_get(18)?);
            rec.record.uavs.push(Self::uav_of(r)?);
        }
        Ok(out)
    }

    /// How late a live run's stored steps were published: steps timed,
    /// steps later than `tolerance_ms`, the largest lateness (ms).
    pub async fn lateness(&self, run_id: i64, tolerance_ms: f64) -> Result<Lateness> {
        let r = sqlx::query(
            "SELECT COUNT(late_ms), COUNT(*) FILTER (WHERE late_ms > $1), MAX(late_ms) FROM steps WHERE run_id = $2",
        )
        .bind(tolerance_ms)
        .bind(run_id)
        .fetch_one(&self.pool)
        .await?;
        Ok(Lateness {
            steps: Self::count(&r, 0)?,
            late: Self::count(&r, 1)?,
            max_ms: r.try_get(2)?,
        })
    }

    /// The last stored step of a run, if any.
    pub async fn last_step(&self, run_id: i64) -> Result<Option<u32>> {
        let v: Option<i64> = sqlx::query_scalar("SELECT MAX(step) FROM steps WHERE run_id = $1")
            .bind(run_id)
            .fetch_one(&self.pool)
            .await?;
        Ok(v.map(|v| v as u32))
    }

    /// Stored stream frames `from..to` of a run, in step order.
    pub async fn frames(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<FrameRow>> {
        Ok(sqlx::query_as(
            "SELECT step, links, areas, cells FROM frames WHERE run_id = $1 AND step >= $2 AND step < $3 ORDER BY step",
        )
        .bind(run_id)
        .bind(from as i64)
        .bind(to as i64)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Events of steps `from..to` of a run, in order.
    pub async fn events_between(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<Event>> {
        let rows = sqlx::query(
            "SELECT data FROM events WHERE run_id = $1 AND step >= $2 AND step < $3 ORDER BY id",
        )
        .bind(run_id)
        .bind(from as i64)
        .bind(to as i64)
        .fetch_all(&self.pool)
        .await?;
        Self::parse_data(rows)
    }

    /// The operators' commands of a run, in the order they were applied.
    pub async fn commands(&self, run_id: i64) -> Result<Vec<Event>> {
        let rows = sqlx::query(
            "SELECT data FROM events WHERE run_id = $1 AND kind = 'command' ORDER BY id",
        )
        .bind(run_id)
        .fetch_all(&self.pool)
        .await?;
        Self::parse_data(rows)
    }

    /// The stored inputs of an external session, in step order.
    pub async fn inputs(&self, run_id: i64) -> Result<Vec<StoredInput>> {
        sqlx::query_as::<_, (i64, String)>(
            "SELECT step, input FROM session_inputs WHERE run_id = $1 ORDER BY step",
        )
        .bind(run_id)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(|(step, input)| {
            Ok(StoredInput {
                step: step as u32,
                input: serde_json::from_str(&input)?,
            })
        })
        .collect()
    }

    /// The latest stored plan frame of an external session: its step and
    /// its text.
    pub async fn plan(&self, run_id: i64) -> Result<Option<(u32, String)>> {
        Ok(
            sqlx::query_as::<_, (i64, String)>("SELECT step, body FROM plans WHERE run_id = $1")
                .bind(run_id)
                .fetch_optional(&self.pool)
                .await?
                .map(|(step, body)| (step as u32, body)),
        )
    }

    /// Stores live run `run_id`'s pacing and session state (JSON text).
    pub async fn set_live_state(&self, run_id: i64, state: &str) -> Result<()> {
        sqlx::query(
            "INSERT INTO live_state (run_id, state) VALUES ($1, $2) \
             ON CONFLICT (run_id) DO UPDATE SET state = excluded.state",
        )
        .bind(run_id)
        .bind(state)
        .execute(&self.writer)
        .await?;
        Ok(())
    }

    /// Live run `run_id`'s pacing and session state as last stored.
    pub async fn live_state(&self, run_id: i64) -> Result<Option<String>> {
        Ok(
            sqlx::query_scalar::<_, String>("SELECT state FROM live_state WHERE run_id = $1")
                .bind(run_id)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// Events of a run, in order, as stored (the documents are served as
    /// they were written, whatever version wrote them).
    pub async fn events(&self, run_id: i64) -> Result<Vec<serde_json::Value>> {
        let rows = sqlx::query("SELECT data FROM events WHERE run_id = $1 ORDER BY id")
            .bind(run_id)
            .fetch_all(&self.pool)
            .await?;
        Self::parse_data(rows)
    }
}
