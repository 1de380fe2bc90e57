//! The shared backend: a PostgreSQL database (`--db postgres://...`),
//! one pool for reads and writes, schema in `migrations/postgres`.

use std::time::Duration;

use sqlx::Postgres;
use sqlx::postgres::PgPoolOptions;

use super::{Backend, Result, Sql};

/// Connections a process keeps to PostgreSQL unless told otherwise.
pub const DEFAULT_POOL: u32 = 8;

impl Backend for Postgres {
    const NAME: &'static str = "postgres";
    const NOW: &'static str =
        "to_char(clock_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')";
    const BEGIN_WRITE: &'static str = "BEGIN";
    // Autovacuum gives dead rows' space back on its own.
    const RECLAIM: &'static [&'static str] = &[];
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
/// and migrates it; runs that were `running` become `interrupted`.
pub(super) async fn open(url: &str, pool: u32) -> Result<Sql<Postgres>> {
    let pool = PgPoolOptions::new()
        .max_connections(pool.max(1))
        .acquire_timeout(Duration::from_secs(10))
        .connect(url)
        .await?;
    sqlx::migrate!("./migrations/postgres").run(&pool).await?;
    let db = Sql {
        writer: pool.clone(),
        pool,
    };
    db.interrupt_unfinished().await?;
    Ok(db)
}
