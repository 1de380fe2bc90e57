//! Storage: the only place that writes SQL. Two backends behind one
//! [`Store`]: SQLite (the embedded default: a file, WAL mode) and
//! PostgreSQL (the shared engine behind several processes), both through
//! sqlx, each with its own migrations (`migrations/sqlite`,
//! `migrations/postgres`) applied at open. Everything else sees typed
//! rows ([`crate::protocol::rest`]); statuses, modes and worlds are bound
//! and read as their enums ([`crate::protocol::status`]), stored as the
//! same words on both.
//!
//! The SQL is written once, generic over the backend ([`Sql`]): the
//! statements use `$n` placeholders, which both drivers bind by number,
//! and what differs between the two engines (the clock, how a write
//! transaction begins, giving freed space back, the integrity check) is
//! the backend's [`Backend`] constants. [`Store`] holds one of the two and
//! forwards each call to it.
//!
//! Per-step records are written as a run goes, a transaction per batch of
//! steps ([`steps`]), so a crash loses at most the batch in flight. At
//! start, runs left `running` by a crash become `interrupted`.
//!
//! - this file: the store's interface and the backend bounds;
//! - [`sqlite`], [`postgres`]: opening each backend, and its dialect;
//! - [`runs`]: missions and runs;
//! - [`steps`]: the per-step tables (steps, UAV steps, frames, events,
//!   session inputs);
//! - [`experiments`]: Monte Carlo experiments;
//! - [`delete`]: deleting runs, experiments and missions, the retention
//!   sweep's finished batch runs, and giving the freed space back.

mod delete;
mod experiments;
mod postgres;
mod runs;
mod sqlite;
mod steps;

use std::path::Path;

use sqlx::{Database, Decode, Encode, Pool, Type};

use crate::engine::metrics::{Event, StepRecord};
use crate::protocol::TimedRecord;
use crate::protocol::rest::{Experiment, ExperimentRow, MissionBrief, StoredInput};
pub use crate::protocol::rest::{MissionRow, RunRow};
use crate::protocol::{ExperimentStatus, Mode, RunStatus, World};
pub use delete::{Deletion, RUN_TABLES};
pub use postgres::{
    Beat, COMMANDS_CHANNEL, Claim, Command, CommandKind, DEFAULT_POOL, JobClaim, QUEUE_CHANNEL,
    REPLIES_CHANNEL, STEPS_CHANNEL, WorkerRow,
};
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
    /// A write of a claimed run (or experiment run) whose claim no longer
    /// holds: another worker took it over, and this one must stop writing.
    #[error("{what}: this process's claim no longer holds")]
    Fenced { what: String },
    #[error("{0} needs PostgreSQL (serve --db postgres://...)")]
    NeedsPostgres(&'static str),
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

/// What differs between the two engines, as SQL text the shared
/// statements are built with.
pub trait Backend: Database {
    /// `"sqlite"` or `"postgres"` (the health endpoint's `backend`).
    const NAME: &'static str;
    /// The current UTC time as RFC 3339 text with milliseconds
    /// (`2026-12-17T19:41:53.123Z`): what every time column holds, so that
    /// times compare in time order as text and read the same from either
    /// backend.
    const NOW: &'static str;
    /// How a transaction that writes begins (SQLite takes the write lock
    /// at once, so that two writers never deadlock on an upgrade).
    const BEGIN_WRITE: &'static str;
    /// Statements that give a deletion's freed space back (none where the
    /// engine's own vacuum does it).
    const RECLAIM: &'static [&'static str];
    /// What makes a `SELECT` lock the rows it reads until the transaction
    /// ends (nothing on SQLite, whose write transaction locks the file).
    const LOCK_ROW: &'static str;
    /// A statement that tells the other processes, when the transaction
    /// commits, that a run has new steps or ended (its one parameter:
    /// `"RUN:STEP"`, or `"RUN:end"`); none where one process serves.
    const NOTIFY_STEPS: Option<&'static str>;
    /// Statements run before the connections close at shutdown.
    const CLOSE: &'static [&'static str];
    /// A statement answering `"ok"` when the database is sound, if the
    /// engine has one.
    const INTEGRITY: Option<&'static str>;

    /// The UTC time `param` (a placeholder holding whole days) days ago,
    /// in [`Backend::NOW`]'s form.
    fn days_ago(param: &str) -> String;

    /// Rows a statement changed.
    fn rows_affected(done: &Self::QueryResult) -> u64;
}

/// `rows` groups of `columns` numbered placeholders, `($1, $2), ($3, $4)`,
/// for a statement that inserts several rows.
fn placeholders(rows: usize, columns: usize) -> String {
    let mut sql = String::with_capacity(rows * columns * 5);
    for r in 0..rows {
        sql.push_str(if r == 0 { "(" } else { ", (" });
        for c in 0..columns {
            if c > 0 {
                sql.push_str(", ");
            }
            sql.push('$');
            sql.push_str(&(r * columns + c + 1).to_string());
        }
        sql.push(')');
    }
    sql
}

/// A Rust type the store writes to a column and reads back, on `D`.
pub trait Column<D: Database>:
    for<'q> Encode<'q, D> + for<'r> Decode<'r, D> + Type<D> + Send + Sync
{
}

impl<D: Database, T> Column<D> for T where
    T: for<'q> Encode<'q, D> + for<'r> Decode<'r, D> + Type<D> + Send + Sync
{
}

/// One backend's database: a pool of readers and the pool that writes
/// (on SQLite a single connection, so writers never contend and WAL lets
/// the readers read while it writes; on PostgreSQL the same pool).
#[derive(Debug)]
pub struct Sql<D: Database> {
    pool: Pool<D>,
    writer: Pool<D>,
}

impl<D: Database> Clone for Sql<D> {
    fn clone(&self) -> Self {
        Sql {
            pool: self.pool.clone(),
            writer: self.writer.clone(),
        }
    }
}

/// The two backends.
#[derive(Clone, Debug)]
enum Engine {
    Sqlite(Sql<sqlx::Sqlite>),
    Postgres(Sql<sqlx::Postgres>),
}

/// The database the service keeps its missions, runs and experiments in.
#[derive(Clone, Debug)]
pub struct Store {
    engine: Engine,
}

/// Whether `db` names a PostgreSQL database (a `postgres://` or
/// `postgresql://` URL) rather than a SQLite file.
pub fn is_postgres(db: &str) -> bool {
    db.starts_with("postgres://") || db.starts_with("postgresql://")
}

/// `db` with the password of a URL's user replaced by `***`, for logs
/// and error messages.
pub fn redacted(db: &str) -> String {
    let Some((scheme, rest)) = db.split_once("://") else {
        return db.to_string();
    };
    let (authority, path) = rest.split_at(rest.find('/').unwrap_or(rest.len()));
    match authority.rsplit_once('@') {
        Some((user, host)) if user.contains(':') => {
            let name = user.split(':').next().unwrap_or("");
            format!("{scheme}://{name}:***@{host}{path}")
        }
        _ => db.to_string(),
    }
}

impl Store {
    /// Opens (creating if missing) and migrates the SQLite database file
    /// at `path`; runs that were `running` become `interrupted`.
    pub async fn open(path: &Path) -> Result<Store> {
        let store = Store {
            engine: Engine::Sqlite(sqlite::open(path).await?),
        };
        store.interrupt_unfinished().await?;
        Ok(store)
    }

    /// Opens the database `db` names for its one process: [`Store::attach`],
    /// then the runs and experiments a stopped process left unfinished
    /// become `interrupted` ([`Store::interrupt_unfinished`]).
    pub async fn connect(db: &str, pool: u32) -> Result<Store> {
        let store = Store::attach(db, pool).await?;
        store.interrupt_unfinished().await?;
        Ok(store)
    }

    /// Opens and migrates the database `db` names, touching no run: a
    /// `postgres://` URL (with a pool of `pool` connections), a `sqlite:`
    /// URL or a SQLite file's path.
    pub async fn attach(db: &str, pool: u32) -> Result<Store> {
        let engine = if is_postgres(db) {
            Engine::Postgres(postgres::open(db, pool).await?)
        } else {
            let path = db.strip_prefix("sqlite://").or(db.strip_prefix("sqlite:"));
            Engine::Sqlite(sqlite::open(Path::new(path.unwrap_or(db))).await?)
        };
        Ok(Store { engine })
    }

    /// The PostgreSQL backend, for what only it does (`what`, for the
    /// error on SQLite).
    fn postgres(&self, what: &'static str) -> Result<&Sql<sqlx::Postgres>> {
        match &self.engine {
            Engine::Postgres(db) => Ok(db),
            Engine::Sqlite(_) => Err(StoreError::NeedsPostgres(what)),
        }
    }

    /// Whether several processes may share this database (PostgreSQL).
    pub fn is_shared(&self) -> bool {
        matches!(self.engine, Engine::Postgres(_))
    }

    /// Claims the oldest run `worker` may take (PostgreSQL):
    /// [`Sql::claim`].
    pub async fn claim(
        &self,
        worker: &str,
        lease_s: f64,
        batch: bool,
        live: bool,
    ) -> Result<Option<Claim>> {
        let db = self.postgres("claiming runs")?;
        db.claim(worker, lease_s, batch, live).await
    }

    /// A worker's heartbeat (PostgreSQL): [`Sql::beat`].
    pub async fn beat(
        &self,
        worker: &str,
        lease_s: f64,
        held: &[Claim],
        jobs: &[JobClaim],
    ) -> Result<Beat> {
        let db = self.postgres("heartbeats")?;
        db.beat(worker, lease_s, held, jobs).await
    }

    /// Claims the oldest experiment run nobody holds (PostgreSQL).
    pub async fn claim_job(&self, worker: &str, lease_s: f64) -> Result<Option<JobClaim>> {
        self.postgres("claiming runs")?
            .claim_job(worker, lease_s)
            .await
    }

    /// Stores claimed job `claim`'s output (PostgreSQL); the jobs of its
    /// experiment not done yet.
    pub async fn finish_job(&self, claim: &JobClaim, output: &str) -> Result<i64> {
        self.postgres("claiming runs")?
            .finish_job(claim, output)
            .await
    }

    /// Records this process among the database's (PostgreSQL).
    pub async fn register(&self, id: &str, role: &str, host: &str, pid: i64) -> Result<()> {
        let db = self.postgres("registering a process")?;
        db.register(id, role, host, pid).await
    }

    /// Marks this process stopped (PostgreSQL).
    pub async fn deregister(&self, id: &str) -> Result<()> {
        self.postgres("registering a process")?.deregister(id).await
    }

    /// The processes heard from within `within_s` seconds (PostgreSQL).
    pub async fn workers(&self, within_s: f64) -> Result<Vec<WorkerRow>> {
        self.postgres("listing processes")?.workers(within_s).await
    }

    /// Tells the workers that work was queued (PostgreSQL).
    pub async fn notify_queue(&self) -> Result<()> {
        self.postgres("notifying workers")?.notify_queue().await
    }

    /// Stores a message for a worker's live run and tells it (PostgreSQL).
    pub async fn submit_command(&self, run: i64, kind: CommandKind, body: &str) -> Result<i64> {
        self.postgres("orders across processes")?
            .submit_command(run, kind, body)
            .await
    }

    /// Takes a run's pending commands, in order (PostgreSQL).
    pub async fn take_commands(&self, run: i64) -> Result<Vec<Command>> {
        self.postgres("orders across processes")?
            .take_commands(run)
            .await
    }

    /// Writes the reply to a command and tells the API servers (PostgreSQL).
    pub async fn answer_command(&self, id: i64, reply: &str) -> Result<()> {
        self.postgres("orders across processes")?
            .answer_command(id, reply)
            .await
    }

    /// The reply to a command once written, taken with it (PostgreSQL).
    pub async fn take_reply(&self, id: i64) -> Result<Option<String>> {
        self.postgres("orders across processes")?
            .take_reply(id)
            .await
    }

    /// A listener of several notification channels (PostgreSQL).
    pub async fn listen_all(&self, channels: &[&str]) -> Result<sqlx::postgres::PgListener> {
        self.postgres("notifications")?.listen_all(channels).await
    }

    /// `"sqlite"` or `"postgres"`.
    pub fn backend(&self) -> &'static str {
        match &self.engine {
            Engine::Sqlite(_) => <sqlx::Sqlite as Backend>::NAME,
            Engine::Postgres(_) => <sqlx::Postgres as Backend>::NAME,
        }
    }
}

/// [`Store`]'s methods, each forwarded to the backend it holds.
macro_rules! forward {
    ($($(#[$doc:meta])* fn $name:ident(&self $(, $arg:ident: $ty:ty)*) -> $ret:ty;)*) => {
        impl Store {
            $(
                $(#[$doc])*
                pub async fn $name(&self $(, $arg: $ty)*) -> $ret {
                    match &self.engine {
                        Engine::Sqlite(db) => db.$name($($arg),*).await,
                        Engine::Postgres(db) => db.$name($($arg),*).await,
                    }
                }
            )*
        }
    };
}

forward! {
    /// Marks the runs and experiments a stopped process left queued or
    /// running `interrupted` (they can be resumed); runs a worker holds by
    /// a claim are left to their leases.
    fn interrupt_unfinished(&self) -> Result<()>;
    /// Finishes what the engine keeps aside (SQLite copies the
    /// write-ahead log into the file) and closes every connection (at
    /// shutdown).
    fn close(&self) -> Result<()>;
    /// `"ok"` when the database is sound: SQLite's `PRAGMA
    /// integrity_check`; on PostgreSQL, which checks its own pages, `"ok"`
    /// when the server answers.
    fn integrity_check(&self) -> Result<String>;

    /// Stores a validated mission document.
    fn insert_mission(&self, name: &str, document: &str) -> Result<i64>;
    fn mission(&self, id: i64) -> Result<Option<MissionRow>>;
    /// Missions without their documents, in id order.
    fn missions(&self, limit: i64, offset: i64) -> Result<Vec<MissionBrief>>;
    fn insert_run(&self, r: &NewRun) -> Result<i64>;
    fn run(&self, id: i64) -> Result<Option<RunRow>>;
    /// The mission document a run runs.
    fn run_mission(&self, id: i64) -> Result<Option<String>>;
    fn runs(&self, f: &RunFilter) -> Result<Vec<RunRow>>;
    fn mark_running(&self, id: i64) -> Result<()>;
    /// Ends a run with `status` (and its summary or error). A claimed run
    /// gives its claim's `fence` (generation): refused with
    /// [`StoreError::Fenced`] once another claim took the run.
    fn finish(&self, id: i64, status: RunStatus, summary: Option<&str>, error: Option<&str>, fence: Option<i64>) -> Result<()>;
    /// Gives claimed run `id` back to the queue for another worker to
    /// resume; false when the claim of `generation` no longer holds.
    fn release(&self, id: i64, generation: i64) -> Result<bool>;
    /// Cancels run `id` from a process that does not run it: a queued run
    /// nobody claimed at once, a claimed one at its worker's next
    /// heartbeat; false when it is neither.
    fn request_cancel(&self, id: i64) -> Result<bool>;
    /// Puts an interrupted run back in the queue; false when it is not
    /// interrupted.
    fn requeue(&self, id: i64) -> Result<bool>;

    /// Writes a batch of steps, their UAV rows, stream frames and events,
    /// and the run's progress, in one write transaction; with a claim's
    /// `fence`, only while that claim holds ([`StoreError::Fenced`]).
    fn append(&self, run_id: i64, batch: &Batch, fence: Option<i64>) -> Result<()>;
    /// The stored series of a run without its decision times.
    fn series(&self, run_id: i64) -> Result<Vec<StepRecord>>;
    /// The stored series of a run, with every UAV's rows, in step order.
    fn metrics(&self, run_id: i64) -> Result<Vec<TimedRecord>>;
    /// Stored steps `from..to` of a run, with every UAV's rows.
    fn records(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<TimedRecord>>;
    /// Stored steps `from..to` of a run, with every UAV's rows when
    /// `uavs` (else the global metrics alone: a hundred-vehicle run's
    /// whole series without them is a thousandth of the rows).
    fn records_with(&self, run_id: i64, from: u32, to: u32, uavs: bool) -> Result<Vec<TimedRecord>>;
    /// How late a live run's stored steps were published: steps timed,
    /// steps later than `tolerance_ms`, the largest lateness (ms).
    fn lateness(&self, run_id: i64, tolerance_ms: f64) -> Result<Lateness>;
    /// The last stored step of a run, if any.
    fn last_step(&self, run_id: i64) -> Result<Option<u32>>;
    /// Stored stream frames `from..to` of a run, in step order.
    fn frames(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<FrameRow>>;
    /// Events of steps `from..to` of a run, in order.
    fn events_between(&self, run_id: i64, from: u32, to: u32) -> Result<Vec<Event>>;
    /// The operators' commands of a run, in the order they were applied.
    fn commands(&self, run_id: i64) -> Result<Vec<Event>>;
    /// The stored inputs of an external session, in step order.
    fn inputs(&self, run_id: i64) -> Result<Vec<StoredInput>>;
    /// The latest stored plan frame of an external session: its step and
    /// its text.
    fn plan(&self, run_id: i64) -> Result<Option<(u32, String)>>;
    /// Stores a live run's pacing and session state (JSON text).
    fn set_live_state(&self, run_id: i64, state: &str) -> Result<()>;
    /// A live run's pacing and session state as last stored.
    fn live_state(&self, run_id: i64) -> Result<Option<String>>;
    /// Events of a run, in order, as stored (the documents are served as
    /// they were written, whatever version wrote them).
    fn events(&self, run_id: i64) -> Result<Vec<serde_json::Value>>;

    /// Stores an accepted experiment request, with its runs as jobs for
    /// the workers (`jobs`: (variant, seed) in order; none when this
    /// process runs the experiment itself).
    fn insert_experiment(&self, request: &str, runs_total: i64, jobs: &[(usize, u64)]) -> Result<i64>;
    /// Of experiment `id`'s jobs, those done.
    fn jobs_done(&self, id: i64) -> Result<i64>;
    /// The stored outputs of experiment `id`'s jobs (JSON), in job order,
    /// once every job is done; `None` before.
    fn job_outputs(&self, id: i64) -> Result<Option<Vec<String>>>;
    fn set_experiment_status(&self, id: i64, status: ExperimentStatus) -> Result<()>;
    /// Ends an experiment with its result or error, unless it has ended:
    /// true when this call ended it.
    fn finish_experiment(&self, id: i64, status: ExperimentStatus, result: Option<&str>, error: Option<&str>) -> Result<bool>;
    /// Experiments without their results, newest first.
    fn experiments(&self, limit: i64, offset: i64) -> Result<Vec<ExperimentRow>>;
    /// An experiment with its result (`runs_done` is the caller's to
    /// fill: 0 here).
    fn experiment(&self, id: i64) -> Result<Option<Experiment>>;

    /// Deletes run `id` and every row that belongs to it, in one
    /// transaction, unless it is queued or running.
    fn delete_run(&self, id: i64) -> Result<Deletion>;
    /// Deletes experiment `id` unless it is queued or running.
    fn delete_experiment(&self, id: i64) -> Result<Deletion>;
    /// Deletes mission `id`. Runs that use it refuse the deletion unless
    /// `cascade`, which deletes them with it, each with all its rows, in
    /// the same transaction; queued or running runs refuse it either way.
    fn delete_mission(&self, id: i64, cascade: bool) -> Result<Deletion>;
    /// Finished batch runs (done, failed or cancelled) that finished more
    /// than `days` days ago, in id order.
    fn expired_runs(&self, days: u32) -> Result<Vec<i64>>;
    /// Gives the space deletions freed back (SQLite: the file's free
    /// pages to the file system, now rather than at the next automatic
    /// checkpoint; PostgreSQL's autovacuum does it on its own).
    fn reclaim(&self) -> Result<()>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_numbered_row_by_row() {
        assert_eq!(placeholders(1, 1), "($1)");
        assert_eq!(placeholders(2, 3), "($1, $2, $3), ($4, $5, $6)");
    }

    #[test]
    fn a_password_never_reaches_a_log() {
        assert_eq!(
            redacted("postgres://search:s3cret@db.example.org:5432/uav"),
            "postgres://search:***@db.example.org:5432/uav"
        );
        assert_eq!(
            redacted("postgres://search@db/uav"),
            "postgres://search@db/uav"
        );
        assert_eq!(redacted("uavsearch.db"), "uavsearch.db");
        assert!(is_postgres("postgresql://h/d") && !is_postgres("sqlite:x.db"));
    }
}
