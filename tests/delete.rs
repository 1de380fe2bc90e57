//! Deleting runs, experiments and missions (`DELETE /api/...`), the
//! retention sweep of `serve --retain-days`, and the space given back:
//! against the real server on a real port with a real SQLite file, which
//! the tests that count rows and pages also read with a connection of
//! their own (those run on SQLite whatever the suite's backend; the
//! others run on it, and tests/backends.rs sets the two side by side).

mod common;

use std::path::Path;
use std::time::Duration;

use common::{
    App, connect, get_json, next_json, post_json, request, spawn_app, spawn_app_on, wait_run,
};
use futures_util::StreamExt;
use serde_json::{Value, json};
use sqlx::sqlite::{SqliteConnectOptions, SqlitePool, SqlitePoolOptions};
use tokio_tungstenite::tungstenite::Message;
use uavsearch::server::retention;
use uavsearch::store::{Batch, RUN_TABLES};

async fn start(app: &App, body: Value) -> i64 {
    let (s, v) = post_json(app, "/api/runs", &body.to_string()).await;
    assert_eq!(s, 202, "{v}");
    v["id"].as_i64().unwrap()
}

async fn delete(app: &App, path: &str) -> (u16, Value) {
    let (s, _, b) = request(app, "DELETE", path, &[], b"").await;
    (s, serde_json::from_slice(&b).unwrap_or(Value::Null))
}

/// A server on a fresh SQLite file, for the tests that read the file.
async fn sqlite_app() -> App {
    let dir = std::env::temp_dir().join(format!(
        "uavsearch-delete-{}-{}",
        std::process::id(),
        common::rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    spawn_app_on(None, Some(dir.join("test.db").display().to_string())).await
}

/// A connection of the test's own to the server's database file.
async fn open(db: impl AsRef<Path>) -> SqlitePool {
    SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(
            SqliteConnectOptions::new()
                .filename(db.as_ref())
                .busy_timeout(Duration::from_secs(10)),
        )
        .await
        .unwrap()
}

/// Rows that belong to run `id`, per table: every table of the file with a
/// `run_id` column, and `runs` itself.
async fn rows_of(db: &SqlitePool, id: i64) -> Vec<(String, i64)> {
    let tables: Vec<String> = sqlx::query_scalar(
        "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY name",
    )
    .fetch_all(db)
    .await
    .unwrap();
    let mut out = Vec::new();
    for t in tables {
        let columns: Vec<String> =
            sqlx::query_scalar(&format!("SELECT name FROM pragma_table_info('{t}')"))
                .fetch_all(db)
                .await
                .unwrap();
        let key = if t == "runs" {
            "id"
        } else if columns.iter().any(|c| c == "run_id") {
            "run_id"
        } else {
            continue;
        };
        let n: i64 = sqlx::query_scalar(&format!("SELECT COUNT(*) FROM {t} WHERE {key} = ?"))
            .bind(id)
            .fetch_one(db)
            .await
            .unwrap();
        out.push((t, n));
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deleted_run_leaves_no_row_and_answers_404() {
    let app = sqlite_app().await;
    let id = start(
        &app,
        json!({"scenario": "paper-dynamic", "seed": 3, "duration": 60}),
    )
    .await;
    let keep = start(
        &app,
        json!({"scenario": "paper-dynamic", "seed": 4, "duration": 60}),
    )
    .await;
    assert_eq!(wait_run(&app, id).await["status"], "done");
    assert_eq!(wait_run(&app, keep).await["status"], "done");
    // A simulated run has no session inputs or plan: give it them through
    // the store, so that every table holds rows of it.
    let batch = Batch {
        inputs: vec![(0, r#"{"lost": [], "reports": []}"#.into())],
        plan: Some((0, r#"{"type": "plan"}"#.into())),
        ..Batch::default()
    };
    app.state.store.append(id, &batch, None).await.unwrap();
    app.state
        .store
        .set_live_state(id, r#"{"paused": false, "speed": 1.0, "session": null}"#)
        .await
        .unwrap();
    let db = open(&app.db).await;
    // Nor an order a worker answered (a PostgreSQL cluster's table).
    sqlx::query(
        "INSERT INTO commands (run_id, body, status, reply, created_at) \
         VALUES (?, '{\"kind\": \"pause\"}', 'answered', '{\"ended\": true}', 'then')",
    )
    .bind(id)
    .execute(&db)
    .await
    .unwrap();
    let before = rows_of(&db, id).await;
    let tables: Vec<&str> = before.iter().map(|(t, _)| t.as_str()).collect();
    let mut expected: Vec<&str> = RUN_TABLES.iter().copied().chain(["runs"]).collect();
    expected.sort();
    assert_eq!(
        tables, expected,
        "a table holds rows of runs the deletion misses"
    );
    assert!(before.iter().all(|(_, n)| *n > 0), "{before:?}");
    let kept = rows_of(&db, keep).await;

    let (s, v) = delete(&app, &format!("/api/runs/{id}")).await;
    assert_eq!(s, 204, "{v}");

    let after = rows_of(&db, id).await;
    assert!(after.iter().all(|(_, n)| *n == 0), "{after:?}");
    assert_eq!(rows_of(&db, keep).await, kept, "another run lost rows");
    for path in [
        "",
        "/metrics",
        "/metrics?format=csv",
        "/events",
        "/tracks",
        "/mission",
        "/inputs",
        "/uavs/1/plan",
        "/stream",
    ] {
        let (s, v) = get_json(&app, &format!("/api/runs/{id}{path}")).await;
        assert_eq!(s, 404, "{path}: {v}");
        assert!(v["error"].is_string(), "{path}: {v}");
    }
    let (s, v) = delete(&app, &format!("/api/runs/{id}")).await;
    assert_eq!(s, 404);
    assert_eq!(v["error"], format!("run {id} not found"));
    for bad in ["0", "x", "999"] {
        let (s, _) = delete(&app, &format!("/api/runs/{bad}")).await;
        assert_eq!(s, 404, "{bad}");
    }
    let (_, runs) = get_json(&app, "/api/runs").await;
    assert_eq!(runs.as_array().unwrap().len(), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_deleted_while_streamed_closes_the_stream_cleanly() {
    let app = spawn_app(None).await;
    // 900 steps: far more than the stream reads from storage at a time and
    // than the socket buffers hold.
    let id = start(&app, json!({"scenario": "paper-homogeneous", "seed": 1})).await;
    assert_eq!(wait_run(&app, id).await["status"], "done");
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), Some(8 << 10)).await;
    assert_eq!(next_json(&mut ws).await.unwrap()["type"], "hello");
    assert_eq!(next_json(&mut ws).await.unwrap()["step"], 0);

    let (s, v) = delete(&app, &format!("/api/runs/{id}")).await;
    assert_eq!(s, 204, "{v}");

    let mut steps = 1;
    let close = loop {
        let m = tokio::time::timeout(Duration::from_secs(30), ws.next())
            .await
            .expect("the stream ends");
        match m {
            Some(Ok(Message::Text(t))) => {
                let f: Value = serde_json::from_str(&t).unwrap();
                assert_eq!(f["type"], "step", "{f}");
                steps += 1;
            }
            Some(Ok(Message::Close(c))) => break c,
            Some(Ok(_)) => {}
            other => panic!("the stream ended without a close frame: {other:?}"),
        }
    };
    let close = close.expect("a close frame with a code");
    assert_eq!(u16::from(close.code), uavsearch::server::stream::DELETED);
    assert_eq!(close.reason.as_str(), "run deleted");
    assert!(
        steps < 901,
        "every step was sent: the deletion came too late"
    );
    // The server goes on serving; a new stream of the run is a 404.
    let (s, _) = get_json(&app, "/api/health").await;
    assert_eq!(s, 200);
    let (s, _) = get_json(&app, &format!("/api/runs/{id}/stream")).await;
    assert_eq!(s, 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn queued_and_running_work_is_not_deleted() {
    let app = spawn_app(None).await;
    // A live run at real time: running for minutes.
    let live = start(
        &app,
        json!({"scenario": "paper-homogeneous", "mode": "live", "speed": 1}),
    )
    .await;
    let (s, v) = delete(&app, &format!("/api/runs/{live}")).await;
    assert_eq!(s, 409, "{v}");
    let e = v["error"].as_str().unwrap();
    assert!(e.contains("queued") || e.contains("running"), "{e}");
    let (s, _) = get_json(&app, &format!("/api/runs/{live}")).await;
    assert_eq!(s, 200);

    let (s, x) = post_json(
        &app,
        "/api/experiments",
        &json!({"scenario": "paper-homogeneous", "variants": ["S1"], "runs": 2, "duration": 300})
            .to_string(),
    )
    .await;
    assert_eq!(s, 202, "{x}");
    let xid = x["id"].as_i64().unwrap();
    let (s, v) = delete(&app, &format!("/api/experiments/{xid}")).await;
    assert_eq!(s, 409, "{v}");

    // Once ended, both go.
    let (s, _) = post_json(&app, &format!("/api/runs/{live}/cancel"), "").await;
    assert_eq!(s, 202);
    assert_eq!(wait_run(&app, live).await["status"], "cancelled");
    let (s, v) = delete(&app, &format!("/api/runs/{live}")).await;
    assert_eq!(s, 204, "{v}");
    let x = loop {
        let (_, x) = get_json(&app, &format!("/api/experiments/{xid}")).await;
        if !matches!(x["status"].as_str(), Some("queued" | "running")) {
            break x;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(x["status"], "done");
    let (s, v) = delete(&app, &format!("/api/experiments/{xid}")).await;
    assert_eq!(s, 204, "{v}");
    for path in [
        format!("/api/experiments/{xid}"),
        format!("/api/experiments/{xid}/plot.svg"),
    ] {
        let (s, _) = get_json(&app, &path).await;
        assert_eq!(s, 404, "{path}");
    }
    let (s, _) = delete(&app, &format!("/api/experiments/{xid}")).await;
    assert_eq!(s, 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_used_mission_goes_only_with_its_runs_and_never_with_running_ones() {
    let app = sqlite_app().await;
    let (_, doc) = get_json(&app, "/api/scenarios/paper-dynamic").await;
    let (s, m) = post_json(&app, "/api/missions", &doc.to_string()).await;
    assert_eq!(s, 201, "{m}");
    let mid = m["id"].as_i64().unwrap();
    let (s, m) = post_json(&app, "/api/missions", &doc.to_string()).await;
    assert_eq!(s, 201, "{m}");
    let unused = m["id"].as_i64().unwrap();
    let a = start(&app, json!({"mission_id": mid, "seed": 1, "duration": 40})).await;
    let b = start(&app, json!({"mission_id": mid, "seed": 2, "duration": 40})).await;
    let other = start(&app, json!({"scenario": "paper-dynamic", "duration": 40})).await;
    for id in [a, b, other] {
        assert_eq!(wait_run(&app, id).await["status"], "done");
    }

    // Used: 409 without cascade; a bad cascade value is a 400 naming it.
    let (s, v) = delete(&app, &format!("/api/missions/{mid}")).await;
    assert_eq!(s, 409, "{v}");
    assert!(v["error"].as_str().unwrap().contains("2 stored run"), "{v}");
    for bad in ["yes", "1", ""] {
        let (s, v) = delete(&app, &format!("/api/missions/{mid}?cascade={bad}")).await;
        assert_eq!(
            (s, v["field"].as_str()),
            (400, Some("cascade")),
            "{bad}: {v}"
        );
    }
    let (s, _) = delete(&app, &format!("/api/missions/{mid}?cascade=false")).await;
    assert_eq!(s, 409);

    // A running run of the mission refuses even a cascade, naming it.
    let live = start(&app, json!({"mission_id": mid, "mode": "live", "speed": 1})).await;
    let (s, v) = delete(&app, &format!("/api/missions/{mid}?cascade=true")).await;
    assert_eq!(s, 409, "{v}");
    assert!(
        v["error"]
            .as_str()
            .unwrap()
            .contains(&format!("run {live}")),
        "{v}"
    );
    let (s, _) = get_json(&app, &format!("/api/runs/{a}")).await;
    assert_eq!(s, 200, "a refused cascade deleted a run");
    let (s, _) = post_json(&app, &format!("/api/runs/{live}/cancel"), "").await;
    assert_eq!(s, 202);
    wait_run(&app, live).await;

    // Cascade: the mission and its three finished runs, nothing else.
    let (s, v) = delete(&app, &format!("/api/missions/{mid}?cascade=true")).await;
    assert_eq!(s, 204, "{v}");
    let db = open(&app.db).await;
    for id in [a, b, live] {
        let (s, _) = get_json(&app, &format!("/api/runs/{id}")).await;
        assert_eq!(s, 404);
        assert!(rows_of(&db, id).await.iter().all(|(_, n)| *n == 0));
    }
    let (s, _) = get_json(&app, &format!("/api/missions/{mid}")).await;
    assert_eq!(s, 404);
    let (s, _) = get_json(&app, &format!("/api/runs/{other}")).await;
    assert_eq!(s, 200);
    // An unused mission needs no cascade; an unknown one is a 404.
    let (s, _) = delete(&app, &format!("/api/missions/{unused}")).await;
    assert_eq!(s, 204);
    let (s, _) = delete(&app, &format!("/api/missions/{unused}")).await;
    assert_eq!(s, 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deleting_most_runs_shrinks_the_file() {
    let mut app = sqlite_app().await;
    let mut ids = Vec::new();
    for seed in 0..5 {
        ids.push(
            start(
                &app,
                json!({"scenario": "paper-homogeneous", "seed": seed, "duration": 600}),
            )
            .await,
        );
    }
    for id in &ids {
        assert_eq!(wait_run(&app, *id).await["status"], "done");
    }
    // Stopping checkpoints the write-ahead log into the file.
    app.stop().await;
    let full = std::fs::metadata(&app.db).unwrap().len();

    let mut app = spawn_app_on(None, Some(app.db.clone())).await;
    for id in &ids[1..] {
        let (s, v) = delete(&app, &format!("/api/runs/{id}")).await;
        assert_eq!(s, 204, "{v}");
    }
    app.stop().await;
    let after = std::fs::metadata(&app.db).unwrap().len();
    assert!(
        after * 3 < full,
        "the file went from {full} to {after} bytes after deleting 4 runs of 5"
    );
    let db = open(&app.db).await;
    let (mode, free): (i64, i64) =
        sqlx::query_as("SELECT * FROM pragma_auto_vacuum, pragma_freelist_count")
            .fetch_one(&db)
            .await
            .unwrap();
    assert_eq!(
        (mode, free),
        (2, 0),
        "incremental auto-vacuum, no free page left"
    );
    // What is left still reads.
    let app = spawn_app_on(None, Some(app.db.clone())).await;
    let (s, m) = get_json(&app, &format!("/api/runs/{}/metrics", ids[0])).await;
    assert_eq!(s, 200);
    assert_eq!(m["series"].as_array().unwrap().len(), 601);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_database_of_the_previous_version_is_converted_once() {
    let dir = std::env::temp_dir().join(format!(
        "uavsearch-vacuum-{}-{}",
        std::process::id(),
        common::rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("v0.db");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/v0.db"),
        &path,
    )
    .unwrap();
    let mode = |p: &Path| {
        let p = p.to_path_buf();
        async move {
            let db = open(&p).await;
            let m: i64 = sqlx::query_scalar("PRAGMA auto_vacuum")
                .fetch_one(&db)
                .await
                .unwrap();
            db.close().await;
            m
        }
    };
    assert_eq!(mode(&path).await, 0, "the fixture predates auto-vacuum");
    let store = uavsearch::store::Store::open(&path).await.unwrap();
    assert_eq!(store.integrity_check().await.unwrap(), "ok");
    store.close().await.unwrap();
    assert_eq!(mode(&path).await, 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_deletes_only_old_finished_batch_runs() {
    let app = sqlite_app().await;
    let run = |body: Value| start(&app, body);
    let old_done = run(json!({"scenario": "paper-dynamic", "duration": 30})).await;
    let old_cancelled = run(json!({"scenario": "paper-dynamic", "mode": "live", "speed": 1})).await;
    let recent = run(json!({"scenario": "paper-dynamic", "seed": 2, "duration": 30})).await;
    let old_live =
        run(json!({"scenario": "paper-dynamic", "mode": "live", "speed": 1000, "duration": 30}))
            .await;
    let (s, _) = post_json(&app, &format!("/api/runs/{old_cancelled}/cancel"), "").await;
    assert_eq!(s, 202);
    for id in [old_done, old_cancelled, recent, old_live] {
        wait_run(&app, id).await;
    }
    // A batch run that was cancelled and one that was interrupted, both
    // long ago (set here in SQL: runs cannot be made to finish in the past).
    let old_batch_cancelled =
        run(json!({"scenario": "paper-dynamic", "seed": 3, "duration": 30})).await;
    let old_interrupted =
        run(json!({"scenario": "paper-dynamic", "seed": 4, "duration": 30})).await;
    for id in [old_batch_cancelled, old_interrupted] {
        wait_run(&app, id).await;
    }
    let db = open(&app.db).await;
    sqlx::query("UPDATE runs SET status = 'cancelled' WHERE id = ?")
        .bind(old_batch_cancelled)
        .execute(&db)
        .await
        .unwrap();
    sqlx::query("UPDATE runs SET status = 'interrupted' WHERE id = ?")
        .bind(old_interrupted)
        .execute(&db)
        .await
        .unwrap();
    let long_ago = "2020-01-01T00:00:00.000Z";
    let eight_days_ago: String =
        sqlx::query_scalar("SELECT strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-8 days')")
            .fetch_one(&db)
            .await
            .unwrap();
    for (id, at) in [
        (old_done, long_ago),
        (old_cancelled, long_ago),
        (old_live, long_ago),
        (old_batch_cancelled, eight_days_ago.as_str()),
        (old_interrupted, long_ago),
    ] {
        sqlx::query("UPDATE runs SET finished_at = ? WHERE id = ?")
            .bind(at)
            .bind(id)
            .execute(&db)
            .await
            .unwrap();
    }
    // `old_cancelled` is a live run: kept, like the interrupted one.
    let exists = |id: i64| {
        let app = &app;
        async move { get_json(app, &format!("/api/runs/{id}")).await.0 == 200 }
    };

    // Nine days: only the run of 2020 goes.
    assert_eq!(retention::sweep(&app.state.store, 9).await.unwrap(), 1);
    assert!(!exists(old_done).await);
    assert!(exists(old_batch_cancelled).await);

    // The hourly task, at a test's pace: sweeps at once, then each interval.
    let (tx, rx) = tokio::sync::watch::channel(false);
    let task = retention::spawn(app.state.store.clone(), 7, Duration::from_millis(20), rx);
    for _ in 0..200 {
        if !exists(old_batch_cancelled).await {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    tx.send_replace(true);
    task.await.unwrap();
    assert!(!exists(old_batch_cancelled).await);
    assert!(
        rows_of(&db, old_batch_cancelled)
            .await
            .iter()
            .all(|(_, n)| *n == 0)
    );
    for id in [old_cancelled, recent, old_live, old_interrupted] {
        assert!(exists(id).await, "run {id} was swept");
    }
}

#[test]
fn retain_days_must_be_a_positive_whole_number() {
    for bad in ["0", "-3", "1.5", "week", "99999999"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
            .args([
                "serve",
                "--addr",
                "127.0.0.1:1",
                "--db",
                "/nonexistent/x.db",
            ])
            .arg(format!("--retain-days={bad}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--retain-days") && err.contains("whole number of days"),
            "{bad}: {err}"
        );
    }
}
