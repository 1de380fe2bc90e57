//! The two backends answer alike. The same missions, runs and experiment
//! on a SQLite file and on a PostgreSQL database give the same answers
//! from every endpoint that reads what was stored (the REST API, the
//! WebSocket stream of a finished run, the exports), but for the times
//! rows were written and the decision times. The rest of the suite runs
//! on PostgreSQL too when `UAVSEARCH_TEST_POSTGRES` is set (`.ci/run`
//! does); this file is where the two are set side by side.

mod common;

use serde_json::{Value, json};

use common::{
    App, connect, fresh_postgres, get_json, next_json, post_json, postgres_server, request,
    spawn_app_on, wait_run, without_timing,
};

/// `v` without the times rows were written at.
fn timeless(mut v: Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(o) => {
                o.retain(|k, _| !matches!(k.as_str(), "created_at" | "started_at" | "finished_at"));
                o.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    without_timing(v)
}

/// Every message the stream of finished run `id` sends, in order.
async fn streamed(app: &App, id: i64) -> Vec<Value> {
    let mut ws = connect(app, &format!("/api/runs/{id}/stream"), None).await;
    let mut out = Vec::new();
    while let Some(m) = next_json(&mut ws).await {
        out.push(timeless(m));
    }
    out
}

/// What `app` answers after the same work: one list of (what, answer).
async fn answers(app: &App) -> Vec<(String, Value)> {
    let mut out: Vec<(String, Value)> = Vec::new();
    // Batteries, so that every column of the UAV rows is written (flight
    // state, endurance, returns).
    let battery_mission = serde_json::to_string(&common::walled(140.0, 260.0)).unwrap();
    let (s, m) = post_json(app, "/api/missions", &battery_mission).await;
    assert_eq!(s, 201, "{m}");
    let mission = m["id"].as_i64().unwrap();
    let (s, r) = post_json(
        app,
        "/api/runs",
        &json!({"mission_id": mission, "seed": 11}).to_string(),
    )
    .await;
    assert_eq!(s, 202, "{r}");
    let battery = r["id"].as_i64().unwrap();
    let (s, r) = post_json(
        app,
        "/api/runs",
        r#"{"scenario": "paper-dynamic", "variant": "S3", "seed": 4, "duration": 120}"#,
    )
    .await;
    assert_eq!(s, 202, "{r}");
    let dynamic = r["id"].as_i64().unwrap();
    for id in [battery, dynamic] {
        assert_eq!(wait_run(app, id).await["status"], "done");
    }
    let (s, e) = post_json(
        app,
        "/api/experiments",
        r#"{"scenario": "paper-homogeneous", "variants": ["S1", "S2"], "runs": 2, "seed_base": 5, "duration": 40, "paired": [{"a": "S1", "b": "S2"}]}"#,
    )
    .await;
    assert_eq!(s, 202, "{e}");
    let experiment = e["id"].as_i64().unwrap();
    let mut done = false;
    for _ in 0..1200 {
        let (_, e) = get_json(app, &format!("/api/experiments/{experiment}")).await;
        if e["status"] == "done" {
            done = true;
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert!(done, "experiment {experiment} did not end");

    let mut paths = vec![
        "/api/missions".to_string(),
        format!("/api/missions/{mission}"),
        "/api/runs".to_string(),
        "/api/runs?status=done&limit=1&offset=1".to_string(),
        format!("/api/runs?mission_id={mission}"),
        "/api/experiments".to_string(),
        format!("/api/experiments/{experiment}"),
    ];
    for id in [battery, dynamic] {
        for p in [
            "",
            "/mission",
            "/metrics",
            "/events",
            "/tracks",
            "/area.geojson",
        ] {
            paths.push(format!("/api/runs/{id}{p}"));
        }
        paths.push(format!("/api/runs/{id}/metrics?from=10&to=20"));
    }
    for p in paths {
        let (s, v) = get_json(app, &p).await;
        assert_eq!(s, 200, "{p}: {v}");
        out.push((p, timeless(v)));
    }
    // Binary and text exports, byte for byte.
    for p in [
        format!("/api/runs/{battery}/maps/pos.tif?step=60"),
        format!("/api/experiments/{experiment}/plot.svg"),
    ] {
        let (s, _, body) = request(app, "GET", &p, &[], b"").await;
        assert_eq!(s, 200, "{p}");
        out.push((p, json!(body)));
    }
    for id in [battery, dynamic] {
        let messages = streamed(app, id).await;
        assert!(
            messages.len() > 100,
            "the stream of run {id} sent {}",
            messages.len()
        );
        out.push((format!("stream {id}"), json!(messages)));
    }
    // What is compared is the real thing: whole series, batteries in use.
    let (_, m) = get_json(app, &format!("/api/runs/{battery}/metrics")).await;
    let series = m["series"].as_array().unwrap();
    assert!(series.len() > 250, "{} steps", series.len());
    assert!(
        series
            .iter()
            .any(|s| s["uavs"][0]["flight"]["state"] == "landed"),
        "no rotor landed"
    );
    // Deleting: the battery run, then the mission (no runs left), then a
    // run that is gone.
    for (method, p) in [
        ("DELETE", format!("/api/runs/{battery}")),
        ("DELETE", format!("/api/missions/{mission}")),
        ("GET", format!("/api/runs/{battery}")),
        ("DELETE", format!("/api/experiments/{experiment}")),
    ] {
        let (s, _, body) = request(app, method, &p, &[], b"").await;
        let v: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
        out.push((format!("{method} {p}"), json!([s, timeless(v)])));
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sqlite_and_postgres_answer_alike() {
    let Some(server) = postgres_server() else {
        eprintln!("UAVSEARCH_TEST_POSTGRES is not set: nothing to compare SQLite with here");
        return;
    };
    let dir = std::env::temp_dir().join(format!("uavsearch-backends-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sqlite = dir.join("alike.db");
    let _ = std::fs::remove_file(&sqlite);
    let mut a = spawn_app_on(None, Some(sqlite.display().to_string())).await;
    let mut b = spawn_app_on(None, Some(fresh_postgres(&server).await)).await;
    let (_, ha) = get_json(&a, "/api/health").await;
    let (_, hb) = get_json(&b, "/api/health").await;
    assert_eq!(
        (ha["backend"].as_str(), hb["backend"].as_str()),
        (Some("sqlite"), Some("postgres"))
    );

    let (on_sqlite, on_postgres) = (answers(&a).await, answers(&b).await);
    assert_eq!(on_sqlite.len(), on_postgres.len());
    for ((what, x), (_, y)) in on_sqlite.iter().zip(&on_postgres) {
        assert!(
            x == y,
            "{what} differs:\nsqlite:   {x:.400}\npostgres: {y:.400}"
        );
    }
    // The times are the same text on both: RFC 3339 UTC, milliseconds.
    for app in [&a, &b] {
        let (_, runs) = get_json(app, "/api/runs").await;
        for t in ["created_at", "started_at", "finished_at"] {
            let t = runs[0][t].as_str().unwrap().to_string();
            let shape: String = t
                .chars()
                .map(|c| if c.is_ascii_digit() { '9' } else { c })
                .collect();
            assert_eq!(shape, "9999-99-99T99:99:99.999Z", "{t}");
        }
    }
    a.stop().await;
    b.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_a_stopped_process_left_on_postgres_is_interrupted_and_requeued_once() {
    let Some(server) = postgres_server() else {
        eprintln!("UAVSEARCH_TEST_POSTGRES is not set: skipped");
        return;
    };
    let db = fresh_postgres(&server).await;
    let mut app = spawn_app_on(None, Some(db.clone())).await;
    let (s, r) = post_json(
        &app,
        "/api/runs",
        r#"{"scenario": "paper-dynamic", "seed": 9, "mode": "live", "speed": 4}"#,
    )
    .await;
    assert_eq!(s, 202, "{r}");
    let id = r["id"].as_i64().unwrap();
    tokio::time::sleep(std::time::Duration::from_millis(1500)).await;
    // The process goes away without finishing the run.
    app.stop().await;
    let store = uavsearch::store::Store::connect(&db, 2).await.unwrap();
    let row = store.run(id).await.unwrap().unwrap();
    assert_eq!(row.status, uavsearch::protocol::RunStatus::Interrupted);
    assert!(store.requeue(id).await.unwrap());
    assert!(!store.requeue(id).await.unwrap(), "requeued twice");
    store.close().await.unwrap();
}

/// A run of `store`, finished `done` as a batch run.
async fn finished_run(store: &uavsearch::store::Store) -> i64 {
    use uavsearch::protocol::{Mode, RunStatus, World};
    let id = store
        .insert_run(&uavsearch::store::NewRun {
            mission_id: None,
            scenario: Some("paper-dynamic".into()),
            variant: None,
            seed: 1,
            mode: Mode::Batch,
            speed: 1.0,
            steps_total: 0,
            mission: "{}".into(),
            world: World::Simulated,
            heartbeat_timeout: None,
        })
        .await
        .unwrap();
    store.mark_running(id).await.unwrap();
    store
        .finish(id, RunStatus::Done, None, None, None)
        .await
        .unwrap();
    id
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_counts_days_alike_on_both_backends() {
    use sqlx::Connection;
    let dir = std::env::temp_dir().join(format!("uavsearch-retain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sqlite = dir.join("retain.db");
    let _ = std::fs::remove_file(&sqlite);
    let mut dbs = vec![sqlite.display().to_string()];
    if let Some(server) = postgres_server() {
        dbs.push(fresh_postgres(&server).await);
    }
    for db in dbs {
        let store = uavsearch::store::Store::connect(&db, 2).await.unwrap();
        let (old, new) = (finished_run(&store).await, finished_run(&store).await);
        assert_eq!(
            store.expired_runs(1).await.unwrap(),
            Vec::<i64>::new(),
            "{db}"
        );
        // Run `old` finished eight days ago, in the text every time
        // column holds (SQLite's clock computes it for both).
        let mut clock = sqlx::SqliteConnection::connect("sqlite::memory:")
            .await
            .unwrap();
        let eight_days_ago: String =
            sqlx::query_scalar("SELECT strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-8 days')")
                .fetch_one(&mut clock)
                .await
                .unwrap();
        let set = "UPDATE runs SET finished_at = $1 WHERE id = $2";
        if uavsearch::store::is_postgres(&db) {
            let mut c = sqlx::PgConnection::connect(&db).await.unwrap();
            let q = sqlx::query(set).bind(&eight_days_ago).bind(old);
            q.execute(&mut c).await.unwrap();
        } else {
            let mut c = sqlx::SqliteConnection::connect(&format!("sqlite:{db}"))
                .await
                .unwrap();
            let q = sqlx::query(set).bind(&eight_days_ago).bind(old);
            q.execute(&mut c).await.unwrap();
        }
        assert_eq!(store.expired_runs(7).await.unwrap(), vec![old], "{db}");
        assert_eq!(
            store.expired_runs(9).await.unwrap(),
            Vec::<i64>::new(),
            "{db}"
        );
        assert!(new > old);
        store.close().await.unwrap();
    }
}
