//! Several processes on one PostgreSQL database, as real `uavsearch serve`
//! processes: an API server and three workers that claim runs. One worker
//! is killed with SIGKILL while it holds runs, another is stopped with
//! SIGSTOP past its lease and then continued, a third is stopped with
//! SIGTERM. Every run still ends `done` exactly once, with the series an
//! uninterrupted run of the library gives. Runs only with
//! `UAVSEARCH_TEST_POSTGRES` (`.ci/run` sets it).

mod common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use common::{fresh_postgres, get_json, post_json, postgres_server, resolved, without_timing};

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
async fn claims(api: std::net::SocketAddr) -> Vec<(i64, Vec<i64>)> {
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
async fn holding(api: std::net::SocketAddr, pid: i64) -> Vec<i64> {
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
async fn wait_experiment(api: std::net::SocketAddr, id: i64) -> Value {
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

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn workers_that_die_stall_or_stop_lose_no_run_and_write_nothing_twice() {
    let Some(server) = postgres_server() else {
        eprintln!("UAVSEARCH_TEST_POSTGRES is not set: skipped");
        return;
    };
    let db = fresh_postgres(&server).await;
    let dir = std::env::temp_dir().join(format!("uavsearch-cluster-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let api_addr: std::net::SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let api = serve(
        &db,
        &dir,
        "api",
        &["--role", "api", "--addr", &api_addr.to_string()],
    );
    let until = Instant::now() + Duration::from_secs(30);
    let client = uavsearch::protocol::client::Client::at(api_addr);
    while !client
        .request("GET", "/api/health", &[], Vec::new())
        .await
        .is_ok_and(|r| r.status == 200)
    {
        assert!(
            Instant::now() < until,
            "the API server did not start: {}",
            api.log()
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (_, health) = get_json(&api_addr, "/api/health").await;
    assert_eq!(
        (health["role"].as_str(), health["backend"].as_str()),
        (Some("api"), Some("postgres"))
    );
    // One live place each, so that every worker holds a live run (paced:
    // it lasts) when the test stops it.
    let worker = |name: &str| {
        let args = ["--role", "worker", "--workers", "1", "--live-sessions", "1"];
        serve(&db, &dir, name, &args)
    };
    let (a, b, c) = (worker("a"), worker("b"), worker("c"));

    // Paced live runs (20 s each) and batch runs.
    let mut runs: Vec<(i64, &str, Option<&str>, u64, f64)> = Vec::new();
    for seed in 0..4u64 {
        let body = format!(
            r#"{{"scenario": "paper-dynamic", "seed": {seed}, "duration": 300, "mode": "live", "speed": 15}}"#
        );
        let (s, v) = post_json(&api_addr, "/api/runs", &body).await;
        assert_eq!(s, 202, "{v}");
        runs.push((
            v["id"].as_i64().unwrap(),
            "paper-dynamic",
            None,
            seed,
            300.0,
        ));
    }
    for seed in 10..18u64 {
        let body = format!(
            r#"{{"scenario": "paper-homogeneous", "variant": "S3", "seed": {seed}, "duration": 400}}"#
        );
        let (s, v) = post_json(&api_addr, "/api/runs", &body).await;
        assert_eq!(s, 202, "{v}");
        runs.push((
            v["id"].as_i64().unwrap(),
            "paper-homogeneous",
            Some("S3"),
            seed,
            400.0,
        ));
    }

    // A client of the API server follows the first live run, whichever
    // worker simulates it, across the kill below.
    let (ws, _) =
        tokio_tungstenite::connect_async(format!("ws://{api_addr}/api/runs/{}/stream", runs[0].0))
            .await
            .unwrap();
    let follower = tokio::spawn(async move {
        use futures_util::StreamExt;
        let mut ws = ws;
        let mut frames: Vec<Value> = Vec::new();
        while let Ok(Some(Ok(m))) = tokio::time::timeout(Duration::from_secs(120), ws.next()).await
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
    });

    // Orders through the API server reach the worker that runs the live
    // run and come back as the command event (pacing: the series stays
    // the uninterrupted one); a bad one is refused by the API server.
    let commands = format!("/api/runs/{}/commands", runs[1].0);
    let (s, v) = post_json(
        &api_addr,
        &commands,
        r#"{"kind": "set_speed", "speed": 120}"#,
    )
    .await;
    assert_eq!((s, v["kind"].as_str()), (200, Some("command")), "{v}");
    let (s, v) = post_json(
        &api_addr,
        &commands,
        r#"{"kind": "set_speed", "speed": -1}"#,
    )
    .await;
    assert_eq!(s, 422, "{v}");
    let batch = format!("/api/runs/{}/commands", runs[4].0);
    let (s, v) = post_json(&api_addr, &batch, r#"{"kind": "pause"}"#).await;
    assert_eq!(s, 409, "{v}");

    // An experiment: each of its runs a job of its own.
    let experiment_body = r#"{"scenario": "paper-homogeneous", "variants": ["S1", "S2"], "runs": 6, "seed_base": 5, "duration": 60, "paired": [{"a": "S1", "b": "S2"}]}"#;
    let (s, v) = post_json(&api_addr, "/api/experiments", experiment_body).await;
    assert_eq!(s, 202, "{v}");
    let experiment = v["id"].as_i64().unwrap();

    // A dies while it holds runs.
    let held = holding(api_addr, a.pid()).await;
    a.signal("-KILL");
    eprintln!("killed worker a holding {held:?}");
    // D has room to take over what A and B leave.
    let d = serve(&db, &dir, "d", &["--role", "worker", "--workers", "2"]);
    // B stalls past its lease, then carries on: its writes must be refused.
    let stalled = holding(api_addr, b.pid()).await;
    b.signal("-STOP");
    tokio::time::sleep(Duration::from_secs_f64(LEASE * 2.5)).await;
    b.signal("-CONT");
    eprintln!("stalled worker b holding {stalled:?}");
    // C stops cleanly: its runs go back to the queue.
    let stopped = holding(api_addr, c.pid()).await;
    c.signal("-TERM");
    eprintln!("stopped worker c holding {stopped:?}");

    let until = Instant::now() + Duration::from_secs(300);
    for &(id, scenario, variant, seed, duration) in &runs {
        let row: Value = loop {
            let (_, r) = get_json(&api_addr, &format!("/api/runs/{id}")).await;
            if !matches!(r["status"].as_str(), Some("queued" | "running")) {
                break r;
            }
            assert!(
                Instant::now() < until,
                "run {id} did not end: {r}\nb: {}\nd: {}",
                b.log(),
                d.log()
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        };
        assert_eq!(row["status"], "done", "run {id}: {row}");
        let (_, m) = get_json(&api_addr, &format!("/api/runs/{id}/metrics")).await;
        let expected = resolved(scenario, variant, duration)
            .simulation(seed)
            .unwrap()
            .run();
        assert_eq!(
            without_timing(m["series"].clone()),
            without_timing(serde_json::to_value(&expected.series).unwrap()),
            "run {id} (seed {seed}) differs from an uninterrupted run"
        );
        assert_eq!(
            row["summary"]["targets_found"], expected.summary.targets_found,
            "run {id}"
        );
    }
    // The follower got every step once, in order, then `done`.
    let frames = follower.await.unwrap();
    let steps: Vec<u64> = frames
        .iter()
        .filter(|f| f["type"] == "step")
        .map(|f| f["step"].as_u64().unwrap())
        .collect();
    assert_eq!(
        steps,
        (0..=300).collect::<Vec<u64>>(),
        "the stream from the API server"
    );
    let last = frames.last().unwrap();
    assert_eq!(
        (last["type"].as_str(), last["status"].as_str()),
        (Some("done"), Some("done")),
        "{last}"
    );

    // The experiment, assembled from its jobs, equals the one a single
    // process computes on SQLite.
    let distributed = wait_experiment(api_addr, experiment).await;
    assert_eq!(distributed["runs_done"], 12, "{distributed}");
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

    // The stalled worker learnt it had lost its runs and wrote no more.
    let log = b.log();
    assert!(
        log.contains("lease lost") || log.contains("took the run over"),
        "worker b did not notice it lost its claim:\n{log}"
    );
    // The cleanly stopped worker gave its runs back and left the members.
    assert!(c.log().contains("given back to the queue"), "{}", c.log());
    let members: Vec<i64> = claims(api_addr).await.into_iter().map(|(p, _)| p).collect();
    assert!(!members.contains(&c.pid()), "{members:?}");
    drop((a, b, c, d, api));
}
