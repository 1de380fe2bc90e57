//! Live sessions on a busy server (issue 16): admitted by kind, never
//! queued behind batch work, on time while an experiment saturates every
//! core, and answering their operators at once.
//!
//! Tolerance stated here: a step counts as on time when its frame goes out
//! within 400 ms of when it was due (the service flags steps later than
//! 100 ms in `pacing.late_steps`; the test allows a loaded CI machine more:
//! what it catches is a session queued behind batch work, seconds late;
//! the figures measured on this machine are in the README). The two tests
//! run one at a time, so that neither loads the other's machine.

mod common;

use std::time::{Duration, Instant};

use common::{App, get_json, post_json, spawn_app, wait_run};
use serde_json::{Value, json};

const TOLERANCE_MS: f64 = 400.0;

/// One test of this file at a time.
static ALONE: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// Posts a run; its id once it is running, and how long that took.
async fn start_live(app: &App, body: Value) -> (i64, Duration) {
    let posted = Instant::now();
    let (s, v) = post_json(app, "/api/runs", &body.to_string()).await;
    assert_eq!(s, 202, "{v}");
    let id = v["id"].as_i64().unwrap();
    loop {
        let (_, r) = get_json(app, &format!("/api/runs/{id}")).await;
        if r["status"] != "queued" {
            return (id, posted.elapsed());
        }
        assert!(
            posted.elapsed() < Duration::from_secs(30),
            "run {id} stays queued"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Every stored step's lateness, ms.
async fn lateness(app: &App, id: i64) -> Vec<f64> {
    let (_, m) = get_json(app, &format!("/api/runs/{id}/metrics")).await;
    m["series"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|r| r["late_ms"].as_f64())
        .collect()
}

fn emulate(app: &App, id: i64) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args(["emulate", "--server", &format!("http://{}", app.addr)])
        .args(["--run", &id.to_string(), "--seed", "3"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("the emulator starts")
}

/// Times an operator's command to a live run.
async fn command(app: &App, id: i64, body: Value) -> Duration {
    let t = Instant::now();
    let (s, v) = post_json(app, &format!("/api/runs/{id}/commands"), &body.to_string()).await;
    assert_eq!(s, 200, "{v}");
    t.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_sessions_keep_their_pace_while_an_experiment_saturates_every_core() {
    let _alone = ALONE.lock().await;
    let mut app = spawn_app(None).await;
    // 90 runs of 900 s on the two workers' cores: longer than the
    // sessions below.
    let (s, e) = post_json(
        &app,
        "/api/experiments",
        &json!({"scenario": "paper-homogeneous", "variants": ["S1", "S2"], "runs": 45}).to_string(),
    )
    .await;
    assert_eq!(s, 202, "{e}");
    let exp = e["id"].as_i64().unwrap();
    loop {
        let (_, v) = get_json(&app, &format!("/api/experiments/{exp}")).await;
        if v["status"] == "running" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    let mut live = Vec::new();
    for k in 0..20 {
        let body = json!({"scenario": "paper-dynamic", "mode": "live", "speed": 2, "seed": k, "duration": 20});
        live.push(start_live(&app, body).await);
    }
    let mut external = Vec::new();
    let mut emulators = Vec::new();
    for _ in 0..2 {
        let body = json!({"scenario": "paper-homogeneous", "mode": "live", "world": "external",
                          "speed": 2, "duration": 20, "heartbeat_timeout": 5});
        let (id, took) = start_live(&app, body).await;
        emulators.push(emulate(&app, id));
        external.push((id, took));
    }
    for (id, took) in live.iter().chain(&external) {
        assert!(
            *took < Duration::from_secs(1),
            "run {id} started after {took:?}"
        );
    }

    // Operators are answered at once under load.
    let (probe, _) = live[0];
    for c in [json!({"kind": "pause"}), json!({"kind": "resume"})] {
        let took = command(&app, probe, c).await;
        assert!(took < Duration::from_secs(1), "a command took {took:?}");
    }

    for (id, _) in live.iter().chain(&external) {
        let r = wait_run(&app, *id).await;
        assert_eq!(r["status"], "done", "run {id}: {r}");
    }
    for mut e in emulators {
        assert!(e.wait().unwrap().success());
    }
    let (_, v) = get_json(&app, &format!("/api/experiments/{exp}")).await;
    assert_eq!(
        v["status"], "running",
        "the experiment was running all along"
    );

    for (id, _) in live.iter().chain(&external) {
        let late = lateness(&app, *id).await;
        assert_eq!(late.len(), 20, "run {id}: every step is timed");
        let worst = late.iter().copied().fold(0.0, f64::max);
        // The probe was paused and resumed: its step after the resume is
        // due at once.
        assert!(worst <= TOLERANCE_MS, "run {id}: a step {worst:.0} ms late");
        let (_, r) = get_json(&app, &format!("/api/runs/{id}")).await;
        assert_eq!(r["pacing"]["steps"], 20, "{r}");
        assert_eq!(r["pacing"]["tolerance_ms"], 100.0);
    }
    app.stop().await;
}

/// A small mission: one rotor over 200 x 200 m.
fn tiny() -> Value {
    json!({
        "name": "tiny",
        "area": {"width": 200, "height": 200, "cell": 4},
        "duration": 7200,
        "vehicle_types": {"rotor": {
            "role": "rotor", "altitude": 40, "speed_min": 0, "speed_max": 20, "accel_max": 10,
            "sensor": {"width": 20, "length": 20}, "comm_range": 100, "perception_range": 100
        }},
        "fleet": [{"type": "rotor", "x": 100, "y": 100}]
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_65th_live_session_is_refused_while_64_run_and_batch_work_is_still_taken() {
    let _alone = ALONE.lock().await;
    let mut app = spawn_app(None).await;
    let body = json!({"mission": tiny(), "mode": "live", "speed": 0.01}).to_string();
    let mut ids = Vec::new();
    for _ in 0..64 {
        let (s, v) = post_json(&app, "/api/runs", &body).await;
        assert_eq!(s, 202, "{v}");
        ids.push(v["id"].as_i64().unwrap());
    }
    assert_eq!(app.state.runner.live_sessions(), 64);
    let (s, head, b) = common::request(
        &app,
        "POST",
        "/api/runs",
        &[("Content-Type", "application/json")],
        body.as_bytes(),
    )
    .await;
    assert_eq!(s, 429, "{}", String::from_utf8_lossy(&b));
    assert!(head.to_ascii_lowercase().contains("retry-after"), "{head}");
    // Live sessions hold no worker: a batch run is taken and ends.
    let (s, v) = post_json(
        &app,
        "/api/runs",
        &json!({"mission": tiny(), "duration": 20}).to_string(),
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let r = wait_run(&app, v["id"].as_i64().unwrap()).await;
    assert_eq!(r["status"], "done");
    // Every one of the 64 is running, and cancels at once.
    for id in &ids {
        let (_, r) = get_json(&app, &format!("/api/runs/{id}")).await;
        assert_eq!(r["status"], "running", "{r}");
    }
    let t = Instant::now();
    for id in &ids {
        let (s, _) = post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
        assert_eq!(s, 202);
    }
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    for id in &ids {
        assert_eq!(wait_run(&app, *id).await["status"], "cancelled");
    }
    // Their places are given back.
    let (s, v) = post_json(&app, "/api/runs", &body).await;
    assert_eq!(s, 202, "{v}");
    app.stop().await;
}
