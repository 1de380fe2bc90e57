//! The shared backend: a PostgreSQL database (`--db postgres://...`),
//! one pool for reads and writes, schema in `migrations/postgres`.

use std::time::Duration;

use sqlx::Postgres;
use sqlx::postgres::PgPoolOptions;

use super::{Backend, Result, Sql, StoreError};

/// Connections a process keeps to PostgreSQL unless told otherwise.
pub const DEFAULT_POOL: u32 = 8;

impl Backend for Postgres {
    const NAME: &'static str = "postgres";
    const NOW: &'static str =
        "to_char(clock_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')";
    const BEGIN_WRITE: &'static str = "BEGIN";
    // Autovacuum gives dead rows' space back on its own.
    const RECLAIM: &'static [&'static str] = &[];
    const LOCK_ROW: &'static str = " FOR UPDATE";
    const NOTIFY_STEPS: Option<&'static str> = Some("SELECT pg_notify('uavsearch_steps', $1)");
    const CLOSE: &'static [&'static str] = &[];
    const INTEGRITY: Option<&'static str> = None;

    fn rows_affected(done: &Self::QueryResult) -> u64 {
        done.rows_affected()
    }

    fn days_ago(param: &str) -> String {
        format!(
            "to_char(clock_timestamp() AT TIME ZONE 'UTC' - make_interval(days => {param}::int), \
             'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')"
        )
    }
}

/// Connects to the database at `url` with a pool of `pool` connections
/// and migrates it.
pub(super) async fn open(url: &str, pool: u32) -> Result<Sql<Postgres>> {
    let pool = PgPoolOptions::new()
        .max_connections(pool.max(1))
        .acquire_timeout(Duration::from_secs(10))
        .connect(url)
        .await?;
    sqlx::migrate!("./migrations/postgres").run(&pool).await?;
    Ok(Sql {
        writer: pool.clone(),
        pool,
    })
}

/// A run a worker claimed: its id and the claim's generation, which every
/// later write of the run carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Claim {
    pub run: i64,
    pub generation: i64,
}

/// An experiment's run a worker claimed: which, its variant and seed,
/// and the claim's generation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JobClaim {
    pub experiment: i64,
    pub job: i64,
    pub variant: usize,
    pub seed: u64,
    pub generation: i64,
}

/// What a worker's heartbeat learns of the runs it holds.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Beat {
    /// Runs whose claim no longer holds (the lease ran out and another
    /// worker took them, or they were deleted): stop them, write nothing.
    pub lost: Vec<i64>,
    /// Runs an operator asked to cancel from another process.
    pub cancel: Vec<i64>,
    /// Experiment runs whose claim no longer holds.
    pub lost_jobs: Vec<(i64, i64)>,
}

/// A process attached to the database (`GET /api/cluster`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, sqlx::FromRow)]
pub struct WorkerRow {
    pub id: String,
    pub role: String,
    pub host: String,
    pub pid: i64,
    pub started_at: String,
    /// RFC 3339 UTC text, milliseconds.
    pub heartbeat_at: String,
    /// Seconds since its last heartbeat.
    pub silent_s: f64,
    /// Runs it holds now.
    pub claims: Vec<i64>,
}

/// The notification channel of new work: a run or experiment job queued.
pub const QUEUE_CHANNEL: &str = "uavsearch_queue";
/// The notification channel of operators' orders for a worker's run
/// (payload `"RUN:ID"`).
pub const COMMANDS_CHANNEL: &str = "uavsearch_commands";

/// What a command carries to the worker of a live run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandKind {
    /// An operator's order (`POST /api/runs/{id}/commands`).
    Order,
    /// A vehicle's report of an external session (REST or WebSocket).
    Telemetry,
}

impl CommandKind {
    pub fn as_str(self) -> &'static str {
        match self {
            CommandKind::Order => "order",
            CommandKind::Telemetry => "telemetry",
        }
    }
}

/// A command a worker took.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    pub id: i64,
    pub kind: CommandKind,
    pub body: String,
}
/// The notification channel of the workers' replies to orders (payload
/// the command's id).
pub const REPLIES_CHANNEL: &str = "uavsearch_replies";

/// The notification channel of runs' new steps and ends (payload
/// `"RUN:STEP"`, `"RUN:end"`), sent as the writing transaction commits.
pub const STEPS_CHANNEL: &str = "uavsearch_steps";

impl Sql<Postgres> {
    /// Claims the oldest run this worker may take: a queued run nobody
    /// holds, or a running one whose lease ran out (its worker died or
    /// stalled; it resumes from its stored steps). `batch` and `live` say
    /// which kinds the worker has room for. The lease runs `lease_s`
    /// seconds from now, renewed by [`Sql::beat`].
    pub async fn claim(
        &self,
        worker: &str,
        lease_s: f64,
        batch: bool,
        live: bool,
    ) -> Result<Option<Claim>> {
        let q = format!(
            "UPDATE runs SET status = 'running', claimed_by = $1, \
             lease_until = clock_timestamp() + make_interval(secs => $2), \
             generation = generation + 1, cancel_requested = FALSE, \
             started_at = COALESCE(started_at, {now}) \
             WHERE id = (SELECT id FROM runs \
                 WHERE ((status = 'queued' AND claimed_by IS NULL) \
                        OR (status = 'running' AND lease_until < clock_timestamp())) \
                   AND ((mode = 'batch' AND $3) OR (mode = 'live' AND $4)) \
                 ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED) \
             RETURNING id, generation",
            now = <Postgres as Backend>::NOW
        );
        let row: Option<(i64, i64)> = sqlx::query_as(&q)
            .bind(worker)
            .bind(lease_s)
            .bind(batch)
            .bind(live)
            .fetch_optional(&self.writer)
            .await?;
        Ok(row.map(|(run, generation)| Claim { run, generation }))
    }

    /// Renews worker `worker`'s heartbeat and the leases of the runs it
    /// holds (`held`), for `lease_s` seconds more; says which it lost and
    /// which an operator asked to cancel.
    pub async fn beat(
        &self,
        worker: &str,
        lease_s: f64,
        held: &[Claim],
        jobs: &[JobClaim],
    ) -> Result<Beat> {
        sqlx::query("UPDATE workers SET heartbeat_at = clock_timestamp() WHERE id = $1")
            .bind(worker)
            .execute(&self.writer)
            .await?;
        let runs: Vec<i64> = held.iter().map(|c| c.run).collect();
        let generations: Vec<i64> = held.iter().map(|c| c.generation).collect();
        let renewed: Vec<(i64, bool)> = sqlx::query_as(
            "UPDATE runs SET lease_until = clock_timestamp() + make_interval(secs => $2) \
             FROM unnest($3::bigint[], $4::bigint[]) AS h(run, generation) \
             WHERE runs.id = h.run AND runs.generation = h.generation \
               AND runs.status = 'running' AND runs.claimed_by = $1 \
             RETURNING runs.id, runs.cancel_requested",
        )
        .bind(worker)
        .bind(lease_s)
        .bind(&runs)
        .bind(&generations)
        .fetch_all(&self.writer)
        .await?;
        let kept: std::collections::HashSet<i64> = renewed.iter().map(|(r, _)| *r).collect();
        let experiments: Vec<i64> = jobs.iter().map(|j| j.experiment).collect();
        let numbers: Vec<i64> = jobs.iter().map(|j| j.job).collect();
        let generations: Vec<i64> = jobs.iter().map(|j| j.generation).collect();
        let kept_jobs: std::collections::HashSet<(i64, i64)> = sqlx::query_as::<_, (i64, i64)>(
            "UPDATE experiment_runs e SET lease_until = clock_timestamp() + make_interval(secs => $2) \
             FROM unnest($3::bigint[], $4::bigint[], $5::bigint[]) AS h(experiment, job, generation) \
             WHERE e.experiment_id = h.experiment AND e.job = h.job AND e.generation = h.generation \
               AND e.status = 'running' AND e.claimed_by = $1 \
             RETURNING e.experiment_id, e.job",
        )
        .bind(worker)
        .bind(lease_s)
        .bind(&experiments)
        .bind(&numbers)
        .bind(&generations)
        .fetch_all(&self.writer)
        .await?
        .into_iter()
        .collect();
        Ok(Beat {
            lost: runs.into_iter().filter(|r| !kept.contains(r)).collect(),
            cancel: renewed
                .into_iter()
                .filter(|(_, c)| *c)
                .map(|(r, _)| r)
                .collect(),
            lost_jobs: jobs
                .iter()
                .map(|j| (j.experiment, j.job))
                .filter(|k| !kept_jobs.contains(k))
                .collect(),
        })
    }

    /// Claims the oldest experiment run nobody holds, or one whose lease
    /// ran out; its experiment becomes `running`.
    pub async fn claim_job(&self, worker: &str, lease_s: f64) -> Result<Option<JobClaim>> {
        let row: Option<(i64, i64, i64, i64, i64)> = sqlx::query_as(
            "UPDATE experiment_runs SET status = 'running', claimed_by = $1, \
             lease_until = clock_timestamp() + make_interval(secs => $2), generation = generation + 1 \
             WHERE (experiment_id, job) = (SELECT experiment_id, job FROM experiment_runs \
                 WHERE (status = 'queued' OR (status = 'running' AND lease_until < clock_timestamp())) \
                   AND EXISTS (SELECT 1 FROM experiments x WHERE x.id = experiment_id \
                               AND x.status IN ('queued', 'running')) \
                 ORDER BY experiment_id, job LIMIT 1 FOR UPDATE SKIP LOCKED) \
             RETURNING experiment_id, job, variant, seed, generation",
        )
        .bind(worker)
        .bind(lease_s)
        .fetch_optional(&self.writer)
        .await?;
        let Some((experiment, job, variant, seed, generation)) = row else {
            return Ok(None);
        };
        sqlx::query(
            "UPDATE experiments SET status = 'running' WHERE id = $1 AND status = 'queued'",
        )
        .bind(experiment)
        .execute(&self.writer)
        .await?;
        Ok(Some(JobClaim {
            experiment,
            job,
            variant: variant as usize,
            seed: seed as u64,
            generation,
        }))
    }

    /// Stores claimed job `claim`'s output while the claim holds
    /// ([`StoreError::Fenced`] once another worker took it); returns how
    /// many of its experiment's jobs are not done yet.
    pub async fn finish_job(&self, claim: &JobClaim, output: &str) -> Result<i64> {
        let done = sqlx::query(
            "UPDATE experiment_runs SET status = 'done', output = $1, claimed_by = NULL, lease_until = NULL \
             WHERE experiment_id = $2 AND job = $3 AND generation = $4 AND status = 'running'",
        )
        .bind(output)
        .bind(claim.experiment)
        .bind(claim.job)
        .bind(claim.generation)
        .execute(&self.writer)
        .await?;
        if done.rows_affected() == 0 {
            return Err(StoreError::Fenced {
                what: format!("experiment {} run {}", claim.experiment, claim.job),
            });
        }
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM experiment_runs WHERE experiment_id = $1 AND status <> 'done'",
        )
        .bind(claim.experiment)
        .fetch_one(&self.writer)
        .await?)
    }

    /// Records this process in `workers` (again, if it was).
    pub async fn register(&self, id: &str, role: &str, host: &str, pid: i64) -> Result<()> {
        let q = format!(
            "INSERT INTO workers (id, role, host, pid, started_at, heartbeat_at) \
             VALUES ($1, $2, $3, $4, {now}, clock_timestamp()) \
             ON CONFLICT (id) DO UPDATE SET heartbeat_at = clock_timestamp(), stopped_at = NULL",
            now = <Postgres as Backend>::NOW
        );
        sqlx::query(&q)
            .bind(id)
            .bind(role)
            .bind(host)
            .bind(pid)
            .execute(&self.writer)
            .await?;
        Ok(())
    }

    /// Marks this process stopped (a clean shutdown).
    pub async fn deregister(&self, id: &str) -> Result<()> {
        let q = format!(
            "UPDATE workers SET stopped_at = {now} WHERE id = $1",
            now = <Postgres as Backend>::NOW
        );
        sqlx::query(&q).bind(id).execute(&self.writer).await?;
        Ok(())
    }

    /// The processes not stopped and heard from within `within_s`
    /// seconds, newest heartbeat first, with the runs each holds.
    pub async fn workers(&self, within_s: f64) -> Result<Vec<WorkerRow>> {
        let q = "SELECT w.id, w.role, w.host, w.pid, w.started_at, \
             to_char(w.heartbeat_at AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"') AS heartbeat_at, \
             EXTRACT(EPOCH FROM clock_timestamp() - w.heartbeat_at)::float8 AS silent_s, \
             COALESCE(ARRAY(SELECT r.id FROM runs r WHERE r.claimed_by = w.id AND r.status = 'running' ORDER BY r.id), '{}') AS claims \
             FROM workers w WHERE w.stopped_at IS NULL \
               AND w.heartbeat_at > clock_timestamp() - make_interval(secs => $1) \
             ORDER BY w.heartbeat_at DESC, w.id";
        Ok(sqlx::query_as(q)
            .bind(within_s)
            .fetch_all(&self.pool)
            .await?)
    }

    /// Stores a message for live run `run` (an order, or a report of an
    /// external session) and tells its worker; the command's id.
    pub async fn submit_command(&self, run: i64, kind: CommandKind, body: &str) -> Result<i64> {
        let q = format!(
            "INSERT INTO commands (run_id, kind, body, status, created_at) \
             VALUES ($1, $2, $3, 'pending', {now}) RETURNING id",
            now = <Postgres as Backend>::NOW
        );
        let mut tx = self.writer.begin().await?;
        let id: i64 = sqlx::query_scalar(&q)
            .bind(run)
            .bind(kind.as_str())
            .bind(body)
            .fetch_one(&mut *tx)
            .await?;
        sqlx::query("SELECT pg_notify($1, $2)")
            .bind(COMMANDS_CHANNEL)
            .bind(format!("{run}:{id}"))
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(id)
    }

    /// Takes run `run`'s pending commands, in the order they came.
    pub async fn take_commands(&self, run: i64) -> Result<Vec<Command>> {
        let mut taken: Vec<(i64, String, String)> = sqlx::query_as(
            "UPDATE commands SET status = 'taken' WHERE id IN (SELECT id FROM commands \
             WHERE run_id = $1 AND status = 'pending' ORDER BY id FOR UPDATE SKIP LOCKED) \
             RETURNING id, kind, body",
        )
        .bind(run)
        .fetch_all(&self.writer)
        .await?;
        taken.sort_by_key(|(id, _, _)| *id);
        Ok(taken
            .into_iter()
            .map(|(id, kind, body)| Command {
                id,
                kind: if kind == CommandKind::Telemetry.as_str() {
                    CommandKind::Telemetry
                } else {
                    CommandKind::Order
                },
                body,
            })
            .collect())
    }

    /// Writes the reply to command `id` and tells the API servers.
    pub async fn answer_command(&self, id: i64, reply: &str) -> Result<()> {
        let mut tx = self.writer.begin().await?;
        sqlx::query("UPDATE commands SET status = 'answered', reply = $1 WHERE id = $2")
            .bind(reply)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("SELECT pg_notify($1, $2)")
            .bind(REPLIES_CHANNEL)
            .bind(id.to_string())
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// The reply to command `id` once written, taken: the command is
    /// deleted with it (the run's events keep what an order did).
    pub async fn take_reply(&self, id: i64) -> Result<Option<String>> {
        Ok(sqlx::query_scalar::<_, String>(
            "DELETE FROM commands WHERE id = $1 AND status = 'answered' RETURNING reply",
        )
        .bind(id)
        .fetch_optional(&self.writer)
        .await?)
    }

    /// A listener of `channels` on a connection of its own.
    pub async fn listen_all(&self, channels: &[&str]) -> Result<sqlx::postgres::PgListener> {
        let mut l = sqlx::postgres::PgListener::connect_with(&self.writer).await?;
        l.listen_all(channels.iter().copied()).await?;
        Ok(l)
    }

    /// Tells the workers that work was queued.
    pub async fn notify_queue(&self) -> Result<()> {
        sqlx::query("SELECT pg_notify($1, '')")
            .bind(QUEUE_CHANNEL)
            .execute(&self.writer)
            .await?;
        Ok(())
    }
}
