//! The embedded backend: a SQLite file in WAL mode, one writer connection
//! and a pool of read-only readers, schema in `migrations/sqlite`.
//!
//! The file is in incremental auto-vacuum mode: a deletion frees pages,
//! and [`super::Store::reclaim`] hands them back to the file system. A
//! file made before that mode existed is converted once at open (a full
//! `VACUUM`).

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use sqlx::Sqlite;
use sqlx::sqlite::{
    SqliteAutoVacuum, SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions,
    SqliteSynchronous,
};

use super::{Backend, Result, Sql};

impl Backend for Sqlite {
    const NAME: &'static str = "sqlite";
    const NOW: &'static str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";
    const BEGIN_WRITE: &'static str = "BEGIN IMMEDIATE";
    const RECLAIM: &'static [&'static str] = &[
        // The free pages back to the file system (the file is in
        // incremental auto-vacuum mode since `open`), then the write-ahead
        // log into the file without waiting for readers, so that the file
        // shrinks now.
        "PRAGMA incremental_vacuum",
        "PRAGMA wal_checkpoint(PASSIVE)",
    ];
    const LOCK_ROW: &'static str = "";
    const NOTIFY_STEPS: Option<&'static str> = None;
    const CLOSE: &'static [&'static str] = &["PRAGMA wal_checkpoint(TRUNCATE)"];
    const INTEGRITY: Option<&'static str> = Some("PRAGMA integrity_check");

    fn rows_affected(done: &Self::QueryResult) -> u64 {
        done.rows_affected()
    }

    fn days_ago(param: &str) -> String {
        format!("strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-' || {param} || ' days')")
    }
}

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

/// Opens (creating if missing) and migrates the database at `path`.
pub(super) async fn open(path: &Path) -> Result<Sql<Sqlite>> {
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
    sqlx::migrate!("./migrations/sqlite").run(&writer).await?;
    let pool = SqlitePoolOptions::new()
        .max_connections(4)
        .connect_with(options.read_only(true))
        .await?;
    Ok(Sql { pool, writer })
}
