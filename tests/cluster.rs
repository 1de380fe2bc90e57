//! Several processes on one PostgreSQL database, as real `uavsearch serve`
//! processes: two API servers and three workers that claim runs, with 200
//! short batch runs, a 60-run experiment, four paced live runs (two of
//! them given orders) and an external session that the real `uavsearch
//! emulate` drives through API server A while a client streams it from B.
//! One worker is killed with SIGKILL while it holds runs, another is
//! stopped with SIGSTOP past its lease and then continued, a third is
//! stopped with SIGTERM (a fourth has joined by then). Every run still ends
//! `done` exactly once, with the series and events an uninterrupted run of
//! the library gives, the experiment equals the single-process one, and
//! every client got every frame once and in order. Runs only with
//! `UAVSEARCH_TEST_POSTGRES` (`.ci/run` sets it).

mod common;

use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use common::{
    comparable, fresh_postgres, get_json, post_json, postgres_server, resolved, without_timing,
};
use uavsearch::engine::metrics::StepRecord;
use uavsearch::mission::Mission;

/// Seconds a claim holds without a heartbeat, in this test.
const LEASE: f64 = 2.0;

struct Process {
    child: Child,
    log: std::path::PathBuf,
}

impl Process {
    fn pid(&self) -> i64 {
        self.child.id() as i64
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {sig}");
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(db: &str, dir: &std::path::Path, name: &str, args: &[&str]) -> Process {
    let log = dir.join(format!("{name}.log"));
    let child = Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .arg("serve")
        .args([
            "--db",
            db,
            "--lease",
            &LEASE.to_string(),
            "--heartbeat",
            "0.4",
        ])
        .args(args)
        .env("UAVSEARCH_LOG", "uavsearch=info")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    Process { child, log }
}

/// The runs each process holds, by process id (`GET /api/cluster`).
async fn claims(api: SocketAddr) -> Vec<(i64, Vec<i64>)> {
    let (s, v) = get_json(&api, "/api/cluster").await;
    assert_eq!(s, 200, "{v}");
    v.as_array()
        .unwrap()
        .iter()
        .map(|w| {
            let runs = w["claims"].as_array().unwrap();
            (
                w["pid"].as_i64().unwrap(),
                runs.iter().map(|r| r.as_i64().unwrap()).collect(),
            )
        })
        .collect()
}

/// Waits until process `pid` holds a run; returns the runs it holds.
async fn holding(api: SocketAddr, pid: i64) -> Vec<i64> {
    let until = Instant::now() + Duration::from_secs(60);
    while Instant::now() < until {
        if let Some((_, runs)) = claims(api).await.into_iter().find(|(p, _)| *p == pid)
            && !runs.is_empty()
        {
            return runs;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    panic!("process {pid} never held a run");
}

/// Polls experiment `id` until it is done; returns it.
async fn wait_experiment(api: SocketAddr, id: i64) -> Value {
    let until = Instant::now() + Duration::from_secs(300);
    loop {
        let (_, e) = get_json(&api, &format!("/api/experiments/{id}")).await;
        match e["status"].as_str() {
            Some("done") => return e,
            Some("queued" | "running") => {}
            _ => panic!("experiment {id}: {e}"),
        }
        assert!(Instant::now() < until, "experiment {id} did not end: {e}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// A fresh PostgreSQL database and a scratch directory for the processes'
/// logs; `None` (the test skips) without `UAVSEARCH_TEST_POSTGRES`.
async fn cluster_db(name: &str) -> Option<(String, std::path::PathBuf)> {
    let Some(server) = postgres_server() else {
        eprintln!("UAVSEARCH_TEST_POSTGRES is not set: skipped");
        return None;
    };
    let db = fresh_postgres(&server).await;
    let dir = std::env::temp_dir().join(format!("uavsearch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Some((db, dir))
}

/// Starts an API server; returns it once it answers, with its address.
async fn api_server(db: &str, dir: &std::path::Path, name: &str) -> (Process, SocketAddr) {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let p = serve(
        db,
        dir,
        name,
        &["--role", "api", "--addr", &addr.to_string()],
    );
    let until = Instant::now() + Duration::from_secs(30);
    let client = uavsearch::protocol::client::Client::at(addr);
    while !client
        .request("GET", "/api/health", &[], Vec::new())
        .await
        .is_ok_and(|r| r.status == 200)
    {
        assert!(Instant::now() < until, "{name} did not start: {}", p.log());
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (_, health) = get_json(&addr, "/api/health").await;
    assert_eq!(
        (health["role"].as_str(), health["backend"].as_str()),
        (Some("api"), Some("postgres"))
    );
    (p, addr)
}

/// A WebSocket client of `api` that follows run `run` from step 0 until
/// `done`; gives every frame it got.
async fn follow(api: SocketAddr, run: i64) -> tokio::task::JoinHandle<Vec<Value>> {
    let (ws, _) = tokio_tungstenite::connect_async(format!("ws://{api}/api/runs/{run}/stream"))
        .await
        .unwrap();
    tokio::spawn(async move {
        use futures_util::StreamExt;
        let mut ws = ws;
        let mut frames: Vec<Value> = Vec::new();
        while let Ok(Some(Ok(m))) = tokio::time::timeout(Duration::from_secs(180), ws.next()).await
        {
            if let tokio_tungstenite::tungstenite::Message::Text(t) = m {
                let v: Value = serde_json::from_str(&t).unwrap();
                let done = v["type"] == "done";
                frames.push(v);
                if done {
                    break;
                }
            }
        }
        frames
    })
}

/// A follower's frames hold every step `0..=last` once, in order, then
/// `done` with status `done`.
fn assert_every_frame_once(frames: &[Value], last: u64, what: &str) {
    let steps: Vec<u64> = frames
        .iter()
        .filter(|f| f["type"] == "step")
        .map(|f| f["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (0..=last).collect::<Vec<u64>>(), "{what}");
    let end = frames.last().unwrap();
    assert_eq!(
        (end["type"].as_str(), end["status"].as_str()),
        (Some("done"), Some("done")),
        "{what}: {end}"
    );
}

/// Waits until run `id` ends; returns its row.
async fn wait_end(api: SocketAddr, id: i64, until: Instant, logs: &[&Process]) -> Value {
    loop {
        let (_, r) = get_json(&api, &format!("/api/runs/{id}")).await;
        if !matches!(r["status"].as_str(), Some("queued" | "running")) {
            return r;
        }
        if Instant::now() >= until {
            let logs: Vec<String> = logs.iter().map(|p| p.log()).collect();
            panic!("run {id} did not end: {r}\n{}", logs.join("\n---\n"));
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// A run the test submitted: how the library runs it uninterrupted.
struct Submitted {
    id: i64,
    mission: Mission,
    seed: u64,
    /// Orders given to it (each an event of its own).
    orders: usize,
}

/// How many command events run `id` has stored.
async fn command_events(api: SocketAddr, id: i64) -> usize {
    let (_, events) = get_json(&api, &format!("/api/runs/{id}/events")).await;
    events
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "command")
        .count()
}

async fn submit(api: SocketAddr, body: Value, mission: Mission, seed: u64) -> Submitted {
    let (s, v) = post_json(&api, "/api/runs", &body.to_string()).await;
    assert_eq!(s, 202, "{v}");
    Submitted {
        id: v["id"].as_i64().unwrap(),
        mission,
        seed,
        orders: 0,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn workers_that_die_stall_or_stop_lose_no_run_and_write_nothing_twice() {
    let Some((db, dir)) = cluster_db("cluster").await else {
        return;
    };
    let (api_a, a_addr) = api_server(&db, &dir, "api-a").await;
    let (api_b, b_addr) = api_server(&db, &dir, "api-b").await;
    // One live place each, so that every worker holds a live run (paced:
    // it lasts) when the test stops it.
    let worker = |name: &str| {
        let args = ["--role", "worker", "--workers", "1", "--live-sessions", "1"];
        serve(&db, &dir, name, &args)
    };
    let (a, b, c) = (worker("a"), worker("b"), worker("c"));

    // Paced live runs (20 s each), through both API servers.
    let mut runs: Vec<Submitted> = Vec::new();
    for seed in 0..4u64 {
        let api = [a_addr, b_addr][seed as usize % 2];
        let body = serde_json::json!({"scenario": "paper-dynamic", "seed": seed, "duration": 300,
                                      "mode": "live", "speed": 15});
        let m = resolved("paper-dynamic", None, 300.0);
        runs.push(submit(api, body, m, seed).await);
    }
    // 200 short batch runs, half through each API server.
    for seed in 100..300u64 {
        let api = [a_addr, b_addr][seed as usize % 2];
        let (variant, duration) = match seed % 3 {
            0 => (Some("S3"), 20.0),
            1 => (Some("S1"), 12.0),
            _ => (None, 16.0),
        };
        let scenario = if variant.is_some() {
            "paper-homogeneous"
        } else {
            "paper-dynamic"
        };
        let mut body =
            serde_json::json!({"scenario": scenario, "seed": seed, "duration": duration});
        if let Some(v) = variant {
            body["variant"] = v.into();
        }
        let m = resolved(scenario, variant, duration);
        runs.push(submit(api, body, m, seed).await);
    }
    // An experiment of 60 runs, each a job of its own.
    let experiment_body = r#"{"scenario": "paper-homogeneous", "variants": ["S1", "S2"], "runs": 30, "seed_base": 5, "duration": 40, "paired": [{"a": "S1", "b": "S2"}]}"#;
    let (s, v) = post_json(&b_addr, "/api/experiments", experiment_body).await;
    assert_eq!(s, 202, "{v}");
    let experiment = v["id"].as_i64().unwrap();

    // Clients of each API server follow live runs, whichever worker
    // simulates them, across the kill below.
    let followers = [
        (follow(b_addr, runs[0].id).await, runs[0].id),
        (follow(a_addr, runs[1].id).await, runs[1].id),
    ];

    // Orders through either API server reach the worker that runs the
    // live run and come back as the command event (pacing: the series
    // stays the uninterrupted one); a bad one is refused by the API server.
    // Either API server shows the pacing the worker applied.
    for (api, run, order, paused) in [
        (a_addr, 1, r#"{"kind": "set_speed", "speed": 120}"#, false),
        (b_addr, 2, r#"{"kind": "pause"}"#, true),
        (a_addr, 2, r#"{"kind": "resume"}"#, false),
    ] {
        let path = format!("/api/runs/{}/commands", runs[run].id);
        let (s, v) = post_json(&api, &path, order).await;
        assert_eq!((s, v["kind"].as_str()), (200, Some("command")), "{v}");
        runs[run].orders += 1;
        let other = if api == a_addr { b_addr } else { a_addr };
        let (_, view) = get_json(&other, &format!("/api/runs/{}", runs[run].id)).await;
        assert_eq!(view["paused"], paused, "{view}");
    }
    let (_, view) = get_json(&b_addr, &format!("/api/runs/{}", runs[1].id)).await;
    assert_eq!(view["speed"], 120.0, "{view}");
    let commands = format!("/api/runs/{}/commands", runs[1].id);
    let (s, v) = post_json(&b_addr, &commands, r#"{"kind": "set_speed", "speed": -1}"#).await;
    assert_eq!(s, 422, "{v}");
    let batch = format!("/api/runs/{}/commands", runs[4].id);
    let (s, v) = post_json(&a_addr, &batch, r#"{"kind": "pause"}"#).await;
    assert_eq!(s, 409, "{v}");
    // A worker stores an order's event with the run's next step (a live
    // run's batch within a second): wait for that before killing one, so
    // that the orders are part of what every run must keep.
    let until = Instant::now() + Duration::from_secs(20);
    for r in runs.iter().filter(|r| r.orders > 0) {
        while command_events(a_addr, r.id).await < r.orders {
            assert!(Instant::now() < until, "run {}: orders not stored", r.id);
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    // A dies while it holds runs.
    let held = holding(a_addr, a.pid()).await;
    a.signal("-KILL");
    eprintln!("killed worker a holding {held:?}");
    // D takes A's place.
    let d = serve(
        &db,
        &dir,
        "d",
        &["--role", "worker", "--workers", "1", "--live-sessions", "2"],
    );
    // B stalls past its lease, then carries on: its writes must be refused.
    let stalled = holding(b_addr, b.pid()).await;
    b.signal("-STOP");
    tokio::time::sleep(Duration::from_secs_f64(LEASE * 2.5)).await;
    b.signal("-CONT");
    eprintln!("stalled worker b holding {stalled:?}");
    // C stops cleanly: its runs go back to the queue.
    let stopped = holding(a_addr, c.pid()).await;
    c.signal("-TERM");
    eprintln!("stopped worker c holding {stopped:?}");

    // An external session: the real emulator drives it through A (its
    // reports and plans cross to the worker that runs it) while a client
    // of B streams it.
    let session_mission = common::scenario_mission("paper-homogeneous", 60.0);
    let body = serde_json::json!({"mission": session_mission, "seed": 3, "mode": "live",
                                  "world": "external", "speed": 0.05, "heartbeat_timeout": 60});
    let session = submit(a_addr, body, session_mission, 3).await;
    let session_follower = follow(b_addr, session.id).await;
    let id = session.id;
    // Reports to B reach the session's worker too, refused as that worker
    // refuses them, over REST and the WebSocket (before the vehicles fly:
    // the session waits for the first step's reports).
    let until = Instant::now() + Duration::from_secs(60);
    while get_json(&b_addr, &format!("/api/runs/{id}/next")).await.0 != 200 {
        assert!(Instant::now() < until, "session {id} published no plan");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let telemetry = format!("/api/runs/{id}/telemetry");
    let stranger = r#"{"uav": 9, "step": 1, "t": 1.0, "x": 10.0, "y": 10.0, "heading": 0.0}"#;
    let (s, v) = post_json(&b_addr, &telemetry, stranger).await;
    assert_eq!((s, v["reason"].as_str()), (422, Some("unknown_uav")), "{v}");
    let (s, v) = post_json(&b_addr, &telemetry, "{not json").await;
    assert_eq!(s, 400, "{v}");
    {
        use futures_util::{SinkExt, StreamExt};
        let url = format!("ws://{b_addr}/api/runs/{id}/stream");
        let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
        let frame = format!(r#"{{"type": "telemetry", {}"#, &stranger[1..]);
        ws.send(tokio_tungstenite::tungstenite::Message::Text(frame.into()))
            .await
            .unwrap();
        let answer = loop {
            let m = ws.next().await.unwrap().unwrap();
            let v: Value = serde_json::from_str(m.to_text().unwrap()).unwrap();
            if v["type"] == "telemetry_error" || v["type"] == "telemetry_ack" {
                break v;
            }
        };
        assert_eq!(
            (answer["type"].as_str(), answer["reason"].as_str()),
            (Some("telemetry_error"), Some("unknown_uav")),
            "{answer}"
        );
    }

    // A shows the session's counts as its worker keeps them.
    let (_, view) = get_json(&a_addr, &format!("/api/runs/{id}")).await;
    let counts = &view["session"]["telemetry"];
    assert_eq!(
        (counts["unknown_uav"].as_u64(), counts["invalid"].as_u64()),
        (Some(2), Some(1)),
        "{view}"
    );

    // Now the vehicles (the interval is 20 s: every step waits for them).
    let emulator = tokio::task::spawn_blocking(move || {
        Command::new(env!("CARGO_BIN_EXE_uavsearch"))
            .args(["emulate", "--server", &format!("http://{a_addr}")])
            .args(["--run", &id.to_string()])
            .output()
            .unwrap()
    });

    let until = Instant::now() + Duration::from_secs(300);
    let logs = [&b, &d, &api_a, &api_b];
    for r in &runs {
        let row = wait_end(a_addr, r.id, until, &logs).await;
        assert_eq!(row["status"], "done", "run {}: {row}", r.id);
        let (_, m) = get_json(&b_addr, &format!("/api/runs/{}/metrics", r.id)).await;
        let expected = r.mission.simulation(r.seed).unwrap().run();
        assert_eq!(
            without_timing(m["series"].clone()),
            without_timing(serde_json::to_value(&expected.series).unwrap()),
            "run {} (seed {}) differs from an uninterrupted run",
            r.id,
            r.seed
        );
        assert_eq!(
            row["summary"]["targets_found"], expected.summary.targets_found,
            "run {}",
            r.id
        );
        // Its events once each: none written twice by a worker that lost
        // the run, none lost.
        let (_, events) = get_json(&a_addr, &format!("/api/runs/{}/events", r.id)).await;
        let stored: Vec<Value> = events
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["kind"] != "command")
            .cloned()
            .collect();
        let commands = events.as_array().unwrap().len() - stored.len();
        assert_eq!(commands, r.orders, "run {}: its orders", r.id);
        assert_eq!(
            stored,
            serde_json::to_value(&expected.events)
                .unwrap()
                .as_array()
                .unwrap()
                .clone(),
            "run {}: its events",
            r.id
        );
    }
    for (follower, run) in followers {
        let frames = follower.await.unwrap();
        assert_every_frame_once(&frames, 300, &format!("the stream of live run {run}"));
    }

    // The session flew as the batch simulation from its seed, every report
    // taken, and B's client got every step and plans.
    let row = wait_end(b_addr, session.id, until, &logs).await;
    assert_eq!(row["status"], "done", "{row}");
    let out = emulator.await.unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("0 refused"),
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (_, stored) = get_json(&b_addr, &format!("/api/runs/{}/metrics", session.id)).await;
    let stored: Vec<StepRecord> = serde_json::from_value(stored["series"].clone()).unwrap();
    let (_, resolved) = get_json(&a_addr, &format!("/api/runs/{}/mission", session.id)).await;
    let resolved: Mission = serde_json::from_value(resolved).unwrap();
    let batch = resolved.simulation(3).unwrap().run();
    assert_eq!(stored.len(), batch.series.len());
    for (x, y) in stored.iter().zip(&batch.series) {
        assert_eq!(
            comparable(x),
            comparable(y),
            "the session's step {}",
            x.step
        );
    }
    let frames = session_follower.await.unwrap();
    assert_every_frame_once(&frames, 60, "the session's stream from B");
    let plans = frames.iter().filter(|f| f["type"] == "plan").count();
    assert!(plans >= 30, "plan frames on B's stream: {plans}");

    // The experiment, assembled from its jobs, equals the one a single
    // process computes on SQLite.
    let distributed = wait_experiment(a_addr, experiment).await;
    assert_eq!(distributed["runs_done"], 60, "{distributed}");
    let mut single =
        common::spawn_app_on(None, Some(dir.join("single.db").display().to_string())).await;
    let (s, v) = post_json(&single, "/api/experiments", experiment_body).await;
    assert_eq!(s, 202, "{v}");
    let alone = wait_experiment(single.addr, v["id"].as_i64().unwrap()).await;
    assert!(
        distributed["result"] == alone["result"],
        "the distributed experiment differs:\n{:.600}\n{:.600}",
        distributed["result"],
        alone["result"]
    );
    single.stop().await;

    // The stalled worker learnt it had lost its runs (and wrote nothing
    // after: every run's series and events above are stored once).
    let log = b.log();
    assert!(
        log.contains("lease lost") || log.contains("took the run over"),
        "worker b did not notice it lost its claim:\n{log}"
    );
    // The cleanly stopped worker gave its runs back and left the members.
    assert!(c.log().contains("given back to the queue"), "{}", c.log());
    let members: Vec<i64> = claims(a_addr).await.into_iter().map(|(p, _)| p).collect();
    assert!(!members.contains(&c.pid()), "{members:?}");
    drop((a, b, c, d, api_a, api_b));
}

/// An API server with no worker: a session stays queued, its reports and
/// plans are refused as a single process refuses them before it starts,
/// and an order waits for a worker's answer, then gets 504.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_api_server_without_workers_queues_refuses_and_times_out() {
    let Some((db, dir)) = cluster_db("alone").await else {
        return;
    };
    let (api, addr) = api_server(&db, &dir, "api").await;
    let m = common::scenario_mission("paper-homogeneous", 30.0);
    let body = serde_json::json!({"mission": m, "seed": 1, "mode": "live",
                                  "world": "external", "speed": 1, "heartbeat_timeout": 60});
    let (s, v) = post_json(&addr, "/api/runs", &body.to_string()).await;
    assert_eq!((s, v["status"].as_str()), (202, Some("queued")), "{v}");
    let id = v["id"].as_i64().unwrap();
    let (s, v) = get_json(&addr, &format!("/api/runs/{id}/next")).await;
    assert_eq!(s, 409, "{v}");
    assert!(
        v["error"]
            .as_str()
            .unwrap()
            .contains("queued: no plans yet"),
        "{v}"
    );
    let report = r#"{"uav": 1, "step": 1, "t": 1.0, "x": 10.0, "y": 10.0, "heading": 0.0}"#;
    let (s, v) = post_json(&addr, &format!("/api/runs/{id}/telemetry"), report).await;
    assert_eq!((s, v["reason"].as_str()), (409, Some("not_running")), "{v}");
    // An order for a queued live run waits for the worker that claims it.
    let (s, v) = post_json(
        &addr,
        &format!("/api/runs/{id}/commands"),
        r#"{"kind": "pause"}"#,
    )
    .await;
    assert_eq!(s, 504, "{v}");
    let (_, row) = get_json(&addr, &format!("/api/runs/{id}")).await;
    assert_eq!(row["status"], "queued", "{row}");
    drop(api);
}

/// The figure issue 15 asks for, measured, not asserted: how long after a
/// worker commits a batch its frames reach WebSocket clients of API
/// servers. The commit time is when a listener of the test's own gets the
/// batch's `uavsearch_steps` notification (PostgreSQL delivers it at
/// commit). `cargo test --test cluster -- --ignored --nocapture
/// frame_latency` with `UAVSEARCH_TEST_POSTGRES` set.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a measurement: run it by name"]
async fn frame_latency_across_api_servers() {
    let Some((db, dir)) = cluster_db("latency").await else {
        return;
    };
    let (api_a, a_addr) = api_server(&db, &dir, "api-a").await;
    let (api_b, b_addr) = api_server(&db, &dir, "api-b").await;
    let worker = serve(&db, &dir, "w", &["--role", "worker"]);
    let mut listener = sqlx::postgres::PgListener::connect(&db).await.unwrap();
    listener.listen("uavsearch_steps").await.unwrap();

    let runs = 4usize;
    let steps = 600u32;
    let mut ids = Vec::new();
    for seed in 0..runs as u64 {
        let body = serde_json::json!({"scenario": "paper-dynamic", "seed": seed,
                                      "duration": steps, "mode": "live", "speed": 20});
        let (s, v) = post_json(&a_addr, "/api/runs", &body.to_string()).await;
        assert_eq!(s, 202, "{v}");
        ids.push(v["id"].as_i64().unwrap());
    }
    // Two clients of each run, one on each API server.
    let mut clients = Vec::new();
    for &id in &ids {
        for api in [a_addr, b_addr] {
            let (ws, _) =
                tokio_tungstenite::connect_async(format!("ws://{api}/api/runs/{id}/stream"))
                    .await
                    .unwrap();
            clients.push(tokio::spawn(async move {
                use futures_util::StreamExt;
                let mut ws = ws;
                let mut got: Vec<(u32, Instant)> = Vec::new();
                while let Ok(Some(Ok(m))) =
                    tokio::time::timeout(Duration::from_secs(120), ws.next()).await
                {
                    if let tokio_tungstenite::tungstenite::Message::Text(t) = m {
                        let at = Instant::now();
                        let v: Value = serde_json::from_str(&t).unwrap();
                        match v["type"].as_str() {
                            Some("step") => got.push((v["step"].as_u64().unwrap() as u32, at)),
                            Some("done") => break,
                            _ => {}
                        }
                    }
                }
                (id, got)
            }));
        }
    }
    // Commits: (run, last step of the batch, when).
    let commits = tokio::spawn(async move {
        let mut commits: Vec<(i64, u32, Instant)> = Vec::new();
        let mut ended = 0;
        while let Ok(Ok(n)) = tokio::time::timeout(Duration::from_secs(60), listener.recv()).await {
            let at = Instant::now();
            let (run, step) = n.payload().split_once(':').unwrap();
            match step.parse::<u32>() {
                Ok(step) => commits.push((run.parse().unwrap(), step, at)),
                Err(_) => {
                    ended += 1;
                    if ended == runs {
                        break;
                    }
                }
            }
        }
        commits
    });
    let mut received = Vec::new();
    for c in clients {
        received.push(c.await.unwrap());
    }
    let commits = commits.await.unwrap();
    // Each frame from its batch's commit (the clients joined before the
    // runs started: every frame is live). A frame may beat the test's own
    // listener to it: 0.
    let mut latencies: Vec<f64> = Vec::new();
    for (id, got) in &received {
        for &(step, at) in got {
            let commit = commits
                .iter()
                .filter(|(r, s, _)| r == id && *s >= step)
                .map(|(_, _, t)| *t)
                .min()
                .expect("every frame's batch was announced");
            latencies.push(at.saturating_duration_since(commit).as_secs_f64() * 1e3);
        }
    }
    latencies.sort_by(f64::total_cmp);
    let q = |p: f64| latencies[((latencies.len() - 1) as f64 * p).round() as usize];
    eprintln!(
        "frame latency from commit, {} frames of {runs} live runs x 2 clients (one on each API server): median {:.1} ms, p95 {:.1} ms, max {:.1} ms",
        latencies.len(),
        q(0.5),
        q(0.95),
        q(1.0)
    );
    drop((worker, api_a, api_b));
}
