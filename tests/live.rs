//! External-world sessions on the real server: telemetry in over REST and
//! the WebSocket, plans out, heartbeats, the emulator in a closed loop,
//! and the stored inputs replayed offline.

mod common;

use std::time::Duration;

use futures_util::SinkExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use common::*;
use uavsearch::engine::metrics::{EventKind, StepRecord};
use uavsearch::engine::sim::{Observation, Simulation, StepInput};
use uavsearch::mission::{CommsMode, Mission};
use uavsearch::protocol::World;
use uavsearch::protocol::frames::Frame;
use uavsearch::protocol::rest::StoredInput;
use uavsearch::server::replay::{Stored, replay};

fn mission(duration: f64) -> Mission {
    scenario_mission("paper-homogeneous", duration)
}

/// Starts an external session of `m`; returns its id once it takes
/// reports (its first plan is out).
async fn start(app: &App, m: &Mission, seed: u64, speed: f64, heartbeat: f64) -> i64 {
    let body = json!({"mission": m, "seed": seed, "mode": "live", "world": "external",
                      "speed": speed, "heartbeat_timeout": heartbeat});
    let (s, v) = post_json(app, "/api/runs", &body.to_string()).await;
    assert_eq!(s, 202, "{v}");
    let id = v["id"].as_i64().unwrap();
    for _ in 0..400 {
        let (s, _) = get_json(app, &format!("/api/runs/{id}/next")).await;
        if s == 200 {
            return id;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("session {id} published no plan");
}

async fn plan(app: &App, id: i64, after: u32) -> Value {
    let (s, p) = get_json(app, &format!("/api/runs/{id}/next?after={after}")).await;
    assert_eq!(s, 200, "{p}");
    p
}

/// The report of UAV `uav` flying its next point of `plan`, seeing what
/// `truth` draws there.
fn report_of(plan: &Value, uav: u32, truth: &Simulation) -> Value {
    let u = &plan["uavs"][(uav - 1) as usize];
    let p = &u["next"]["pose"];
    let pose = uavsearch::engine::motion::Pose {
        cx: p["cx"].as_i64().unwrap() as i32,
        cy: p["cy"].as_i64().unwrap() as i32,
        heading: p["heading"].as_f64().unwrap(),
        j: p["j"].as_i64().unwrap() as i32,
        n: p["n"].as_i64().unwrap() as i32,
    };
    let step = u["next"]["step"].as_u64().unwrap() as u32;
    let cells = truth.true_detections((uav - 1) as usize, pose, step);
    json!({"uav": uav, "step": step, "t": step as f64, "x": u["next"]["x"], "y": u["next"]["y"],
           "heading": pose.heading,
           "detections": cells.iter().map(|c| json!({"cell": c})).collect::<Vec<_>>()})
}

/// Runs the real `uavsearch emulate` against session `id` (blocking).
fn emulate(addr: std::net::SocketAddr, id: i64, extra: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args([
            "emulate",
            "--server",
            &format!("http://{addr}"),
            "--run",
            &id.to_string(),
        ])
        .args(extra)
        .output()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_emulator_driven_session_flies_and_plans_as_the_batch_simulation() {
    let mut app = spawn_app(None).await;
    // 120 steps, UAV 4 lost by the mission's schedule at 100 s. The
    // interval (dt / speed = 20 s) is far longer than the emulator takes:
    // every step waits for every vehicle's report.
    let m = mission(120.0);
    let id = start(&app, &m, 3, 0.05, 60.0).await;
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    let hello = next_json(&mut ws).await.unwrap();
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["world"], "external");
    assert_eq!(
        hello["targets"],
        json!([]),
        "no truth in an external session"
    );

    let addr = app.addr;
    let emulator = tokio::task::spawn_blocking(move || emulate(addr, id, &[]));
    let mut plans = std::collections::BTreeMap::new();
    let mut steps = 0;
    while let Some(f) = next_json(&mut ws).await {
        match f["type"].as_str() {
            Some("plan") => {
                plans.insert(f["step"].as_u64().unwrap() as u32, f);
            }
            Some("step") => steps += 1,
            Some("done") => {
                assert_eq!(f["status"], "done");
                break;
            }
            _ => {}
        }
    }
    let out = emulator.await.unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("0 refused"), "{text}");
    assert_eq!(steps, 121);
    assert!(
        plans.len() >= 100,
        "plan frames on the stream: {}",
        plans.len()
    );

    // The same per-step series and trajectories as the batch simulation.
    let (_, resolved) = get_json(&app, &format!("/api/runs/{id}/mission")).await;
    let resolved: Mission = serde_json::from_value(resolved).unwrap();
    let frame = resolved.frame();
    let batch = resolved.simulation(3).unwrap().run();
    let (_, stored) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    let stored: Vec<StepRecord> = serde_json::from_value(stored["series"].clone()).unwrap();
    assert_eq!(stored.len(), batch.series.len());
    for (a, b) in stored.iter().zip(&batch.series) {
        assert_eq!(comparable(a), comparable(b), "step {}", a.step);
    }
    assert!(batch.summary.targets_found > 0);
    let (_, events) = get_json(&app, &format!("/api/runs/{id}/events")).await;
    let kinds: Vec<EventKind> = events
        .as_array()
        .unwrap()
        .iter()
        .map(|e| serde_json::from_value::<uavsearch::engine::metrics::Event>(e.clone()).unwrap())
        .map(|e| e.kind)
        .collect();
    let truthless: Vec<EventKind> = batch
        .events
        .into_iter()
        .map(|e| e.kind)
        .filter(|k| !matches!(k, EventKind::TargetFound { .. }))
        .collect();
    assert_eq!(kinds, truthless);

    // Offline: the stored inputs re-plan to the same plans, step by step.
    let inputs = app.state.store.inputs(id).await.unwrap();
    assert_eq!(inputs.len(), 120);
    let mut sim = resolved.external_session(3).unwrap();
    let mut compared = 0;
    for StoredInput { step, input } in inputs {
        assert_eq!(step, sim.step_index() + 1);
        sim.step_external(&input).unwrap();
        if let Some(live) = plans.get(&step) {
            let Frame::Plan(live) = serde_json::from_value(live.clone()).unwrap() else {
                panic!("not a plan: {live}");
            };
            assert_eq!(
                uavsearch::server::plan::plan_frame(id, &resolved, &frame, &sim),
                *live,
                "plan of step {step}"
            );
            compared += 1;
        }
    }
    assert!(compared >= 100);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_telemetry_of_every_kind_is_refused_and_counted_never_applied_twice() {
    let mut app = spawn_app(None).await;
    let m = mission(60.0);
    let truth = m.simulation(4).unwrap();
    // A 100 s interval: the session waits for the reports.
    let id = start(&app, &m, 4, 0.01, 600.0).await;
    let path = format!("/api/runs/{id}/telemetry");
    let (_, p0) = get_json(&app, &format!("/api/runs/{id}/next")).await;
    assert_eq!(p0["step"], 0);
    let good = report_of(&p0, 1, &truth);
    let with = |k: &str, v: Value| {
        let mut r = good.clone();
        r[k] = v;
        r.to_string()
    };
    let cases: Vec<(String, u16, &str, Option<&str>)> = vec![
        ("{not json".into(), 400, "invalid", None),
        (with("colour", json!("red")), 422, "invalid", None),
        (with("uav", json!(9)), 422, "unknown_uav", Some("uav")),
        (with("uav", json!(0)), 422, "unknown_uav", Some("uav")),
        (with("x", json!(-5.0)), 422, "outside_area", Some("x")),
        (with("y", json!(1e9)), 422, "outside_area", Some("x")),
        (with("lat", json!(1.0)), 422, "invalid", Some("x")),
        (
            with("heading", json!("north")),
            422,
            "invalid",
            Some("heading"),
        ),
        (with("t", json!(-1.0)), 422, "invalid", Some("t")),
        (
            with("detections", json!([{"cell": 10_000_000}])),
            422,
            "outside_area",
            Some("detections[0].cell"),
        ),
        (
            with("detections", json!([{"x": 1.0, "y": -3.0}])),
            422,
            "outside_area",
            Some("detections[0].y"),
        ),
        (with("step", json!(5)), 409, "ahead", Some("step")),
    ];
    for (body, status, reason, field) in &cases {
        let (s, v) = post_json(&app, &path, body).await;
        assert_eq!(s, *status, "{body}: {v}");
        if *status != 400 {
            assert_eq!(v["reason"], *reason, "{body}: {v}");
        }
        if let Some(f) = field {
            assert!(
                v["field"]
                    .as_str()
                    .unwrap()
                    .starts_with(f.split('.').next().unwrap()),
                "{body}: {v}"
            );
        }
    }
    // No mission origin: lat/lon positions are refused, naming the field.
    let mut geo = good.clone();
    geo.as_object_mut().unwrap().remove("x");
    geo.as_object_mut().unwrap().remove("y");
    geo["lat"] = json!(0.001);
    geo["lon"] = json!(0.001);
    let (s, v) = post_json(&app, &path, &geo.to_string()).await;
    assert_eq!((s, v["field"].as_str()), (422, Some("lat")), "{v}");

    // The good report once; a second copy is a duplicate.
    let (s, v) = post_json(&app, &path, &good.to_string()).await;
    assert_eq!(s, 202, "{v}");
    assert_eq!(v["step"], 1);
    let (s, v) = post_json(&app, &path, &good.to_string()).await;
    assert_eq!((s, v["reason"].as_str()), (409, Some("duplicate")), "{v}");

    // Over the WebSocket: the same checks, answered in frames.
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    let mut frame = report_of(&p0, 2, &truth);
    frame["type"] = json!("telemetry");
    let mut dup = good.clone();
    dup["type"] = json!("telemetry");
    ws.send(Message::Text(dup.to_string().into()))
        .await
        .unwrap();
    ws.send(Message::Text(frame.to_string().into()))
        .await
        .unwrap();
    let mut acks = Vec::new();
    while acks.len() < 2 {
        let f = next_json(&mut ws).await.unwrap();
        if f["type"]
            .as_str()
            .is_some_and(|t| t.starts_with("telemetry"))
        {
            acks.push(f);
        }
    }
    assert_eq!(acks[0]["type"], "telemetry_error");
    assert_eq!(acks[0]["reason"], "duplicate");
    assert_eq!(acks[0]["status"], 409);
    assert_eq!(acks[1]["type"], "telemetry_ack", "{}", acks[1]);
    assert_eq!(
        (acks[1]["uav"].as_u64(), acks[1]["step"].as_u64()),
        (Some(2), Some(1))
    );

    // UAVs 3 and 4 report: every active vehicle has, so the step is taken
    // at once (not after the 100 s interval), and a plan frame follows.
    for uav in [3, 4] {
        let (s, v) = post_json(&app, &path, &report_of(&p0, uav, &truth).to_string()).await;
        assert_eq!(s, 202, "{v}");
    }
    let p1 = tokio::time::timeout(Duration::from_secs(10), plan(&app, id, 0))
        .await
        .expect("the step is taken once everyone reported");
    assert_eq!(p1["step"], 1);
    let mut got_plan = false;
    while !got_plan {
        let f = next_json(&mut ws).await.unwrap();
        got_plan = f["type"] == "plan" && f["step"] == 1;
    }
    // Late: the step is taken; never applied twice.
    let (s, v) = post_json(&app, &path, &good.to_string()).await;
    assert_eq!((s, v["reason"].as_str()), (409, Some("late")), "{v}");
    // Out of order: a report for step 2 older than the vehicle's last.
    let mut old = report_of(&p1, 1, &truth);
    old["t"] = json!(0.5);
    let (s, v) = post_json(&app, &path, &old.to_string()).await;
    assert_eq!(
        (s, v["reason"].as_str()),
        (409, Some("out_of_order")),
        "{v}"
    );
    // A vehicle lost by command: its reports are refused.
    let (s, v) = post_json(
        &app,
        &format!("/api/runs/{id}/commands"),
        r#"{"kind": "lose_uav", "uav": 4}"#,
    )
    .await;
    assert_eq!(s, 200, "{v}");
    let (s, v) = post_json(&app, &path, &report_of(&p1, 4, &truth).to_string()).await;
    assert_eq!((s, v["reason"].as_str()), (409, Some("lost_uav")), "{v}");
    let (s, v) = get_json(&app, &format!("/api/runs/{id}/uavs/4/next")).await;
    assert_eq!(s, 409, "{v}");
    let (s, _) = get_json(&app, &format!("/api/runs/{id}/uavs/7/next")).await;
    assert_eq!(s, 404);
    let (s, v) = get_json(&app, &format!("/api/runs/{id}/uavs/1/next")).await;
    assert_eq!(s, 200, "{v}");
    assert_eq!(v["next"]["step"], 2);
    assert_eq!(v["mission_item"]["command"], 16);
    assert_eq!(v["mission_item"]["params"][4], v["next"]["lat"]);
    assert_eq!(v["sequence"][0]["x"], v["next"]["x"]);

    // Every refusal counted by kind, every acceptance once.
    let (_, row) = get_json(&app, &format!("/api/runs/{id}")).await;
    let c = &row["session"]["telemetry"];
    assert_eq!(c["accepted"], 4, "{c}");
    assert_eq!(c["duplicate"], 2, "{c}");
    assert_eq!(c["late"], 1, "{c}");
    assert_eq!(c["ahead"], 1, "{c}");
    assert_eq!(c["out_of_order"], 1, "{c}");
    assert_eq!(c["unknown_uav"], 2, "{c}");
    assert_eq!(c["outside_area"], 4, "{c}");
    assert_eq!(c["lost_uav"], 1, "{c}");
    assert_eq!(c["invalid"], 6, "{c}");
    // The stored input of step 1 holds each of the four reports once.
    let (_, run) = post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
    let _ = run;
    wait_run(&app, id).await;
    let inputs = app.state.store.inputs(id).await.unwrap();
    let first = &inputs[0].input;
    let mut uavs: Vec<u32> = first.reports.iter().map(|r: &Observation| r.uav).collect();
    uavs.sort_unstable();
    assert_eq!(uavs, vec![1, 2, 3, 4]);

    // A simulated run takes no telemetry.
    let (s, v) = post_json(
        &app,
        "/api/runs",
        &json!({"scenario": "paper-homogeneous", "duration": 5}).to_string(),
    )
    .await;
    assert_eq!(s, 202);
    let batch = v["id"].as_i64().unwrap();
    let (s, v) = post_json(
        &app,
        &format!("/api/runs/{batch}/telemetry"),
        &good.to_string(),
    )
    .await;
    assert_eq!(s, 409, "{v}");
    let (s, _) = post_json(&app, "/api/runs/999/telemetry", &good.to_string()).await;
    assert_eq!(s, 404);
    // And an external world needs a live run.
    let (s, v) = post_json(
        &app,
        "/api/runs",
        &json!({"scenario": "paper-homogeneous", "world": "external"}).to_string(),
    )
    .await;
    assert_eq!((s, v["field"].as_str()), (422, Some("world")), "{v}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_vehicle_is_lost_after_the_timeout_the_others_replan_and_it_rejoins() {
    let mut app = spawn_app(None).await;
    // UAV 2 starts next to UAV 1 and every package reaches everyone, so
    // UAV 1's plans depend on UAV 2.
    let mut m = mission(80.0);
    m.comms.mode = CommsMode::Ideal;
    m.fleet[1].y = 140.0;
    let truth = m.simulation(1).unwrap();
    // Steps every 0.2 s of wall time at the latest; 1 s of silence is a
    // loss.
    let id = start(&app, &m, 1, 5.0, 1.0).await;
    let path = format!("/api/runs/{id}/telemetry");
    let mut after = None;
    let mut lost_at = None;
    let rejoined;
    let mut last_pose_2 = None;
    loop {
        let p = match after {
            None => get_json(&app, &format!("/api/runs/{id}/next")).await.1,
            Some(k) => plan(&app, id, k).await,
        };
        let step = p["step"].as_u64().unwrap() as u32;
        if after.is_some_and(|k| step <= k) {
            continue;
        }
        after = Some(step);
        let status_2 = p["uavs"][1]["status"].as_str().unwrap().to_string();
        if status_2 == "silent" && lost_at.is_none() {
            lost_at = Some(step);
            let (s, v) = get_json(&app, &format!("/api/runs/{id}/uavs/2/next")).await;
            assert_eq!(s, 409, "{v}");
            assert!(v["error"].as_str().unwrap().contains("silent"), "{v}");
        }
        if lost_at.is_some() && status_2 == "active" {
            rejoined = true;
            let _ = rejoined;
            let (s, _) = get_json(&app, &format!("/api/runs/{id}/uavs/2/next")).await;
            assert_eq!(s, 200);
            break;
        }
        // UAV 2 reports until step 3, then is quiet for 40 steps, then
        // reports again from where it was (before the others: once every
        // active vehicle has reported, the step is taken).
        if step < 3 {
            let r = report_of(&p, 2, &truth);
            last_pose_2 = Some(r.clone());
            post_json(&app, &path, &r.to_string()).await;
        } else if lost_at.is_some_and(|l| step >= l + 40) {
            let mut r = last_pose_2.clone().unwrap();
            r["step"] = json!(step + 1);
            r["t"] = json!(step as f64 + 1.0);
            r["detections"] = json!([]);
            let (s, v) = post_json(&app, &path, &r.to_string()).await;
            assert_eq!(s, 202, "{v}");
            assert_eq!(v["rejoins"], true);
        }
        for uav in [1u32, 3, 4] {
            if p["uavs"][(uav - 1) as usize]["status"] == "active" {
                let r = report_of(&p, uav, &truth);
                post_json(&app, &path, &r.to_string()).await;
            }
        }
        assert!(step < 79, "UAV 2 was never lost and back");
    }
    assert!(rejoined);
    let lost = lost_at.unwrap();
    post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
    wait_run(&app, id).await;
    let inputs: Vec<(u32, StepInput)> = app
        .state
        .store
        .inputs(id)
        .await
        .unwrap()
        .into_iter()
        .map(|i| (i.step, i.input))
        .collect();
    assert!(inputs.iter().any(|(_, i)| i.lost == vec![2]));
    let (_, events) = get_json(&app, &format!("/api/runs/{id}/events")).await;
    let events = events.as_array().unwrap();
    assert!(
        events
            .iter()
            .any(|e| e["kind"] == "uav_lost" && e["uav"] == 2 && e["reason"] == "silent")
    );
    assert!(
        events
            .iter()
            .any(|e| e["kind"] == "uav_rejoined" && e["uav"] == 2)
    );
    // The others re-planned without it: replayed from the stored inputs,
    // the session's plans for UAV 1 are those of the batch simulation (UAV
    // 2 always heard) until UAV 2 falls silent, and differ after its loss.
    let mut session = m.external_session(1).unwrap();
    let mut batch = m.simulation(1).unwrap();
    let mut differed = false;
    for (step, input) in &inputs {
        session.step_external(input).unwrap();
        batch.step();
        let same = session.uavs()[0].plan == batch.uavs()[0].plan;
        if *step < 3 {
            assert!(same, "step {step}");
        }
        if *step > lost && *step < lost + 40 && !same {
            differed = true;
        }
    }
    assert!(differed, "UAV 1 re-planned once UAV 2 was lost");
    app.stop().await;
}

/// Flies every active vehicle of session `id` by `truth` until the plan of
/// step `until` is out or the session ends.
async fn drive(app: &App, id: i64, truth: &Simulation, until: u32) {
    let total = truth.steps_total();
    let mut after: Option<u32> = None;
    loop {
        let path = match after {
            None => format!("/api/runs/{id}/next"),
            Some(k) => format!("/api/runs/{id}/next?after={k}"),
        };
        let (s, p) = get_json(app, &path).await;
        if s != 200 {
            return;
        }
        let step = p["step"].as_u64().unwrap() as u32;
        if after.is_some_and(|k| step <= k) {
            continue;
        }
        after = Some(step);
        if step >= until {
            return;
        }
        if step >= total {
            continue;
        }
        for uav in 1..=4u32 {
            if p["uavs"][(uav - 1) as usize]["status"] == "active" {
                let (s, v) = post_json(
                    app,
                    &format!("/api/runs/{id}/telemetry"),
                    &report_of(&p, uav, truth).to_string(),
                )
                .await;
                assert_eq!(s, 202, "{v}");
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_interrupted_session_resumes_from_its_stored_inputs() {
    let mut app = spawn_app(None).await;
    let m = mission(60.0);
    let truth = m.simulation(3).unwrap();
    let id = start(&app, &m, 3, 0.05, 60.0).await;
    drive(&app, id, &truth, 25).await;
    app.stop().await;

    let app = spawn_app_on(None, Some(app.db.clone())).await;
    let (_, row) = get_json(&app, &format!("/api/runs/{id}")).await;
    assert_eq!(row["status"], "interrupted", "{row}");
    assert_eq!(row["world"], "external");
    let (s, v) = post_json(&app, &format!("/api/runs/{id}/resume"), "").await;
    assert_eq!(s, 202, "{v}");
    for _ in 0..400 {
        if get_json(&app, &format!("/api/runs/{id}/next")).await.0 == 200 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    drive(&app, id, &truth, u32::MAX).await;
    let row = wait_run(&app, id).await;
    assert_eq!(row["status"], "done", "{row}");
    let (_, stored) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    let stored: Vec<StepRecord> = serde_json::from_value(stored["series"].clone()).unwrap();
    let batch = m.simulation(3).unwrap().run();
    assert_eq!(stored.len(), batch.series.len());
    for (a, b) in stored.iter().zip(&batch.series) {
        assert_eq!(comparable(a), comparable(b), "step {}", a.step);
    }
    // Re-planned offline from the stored inputs (as the API serves them):
    // the same last step.
    let inputs = common::stored_inputs(&app, id).await;
    assert_eq!(inputs.len(), 60);
    let stored_inputs = Stored {
        commands: Vec::new(),
        inputs,
    };
    let offline = replay(&m, 3, World::External, &stored_inputs, u32::MAX).unwrap();
    assert_eq!(offline.sim.last_record(), stored.last().unwrap());
}

#[test]
fn the_emulator_refuses_a_bad_server_url_and_an_unreachable_server() {
    for (server, says) in [
        ("ftp://127.0.0.1:1", "http://HOST:PORT"),
        ("http://127.0.0.1:1", "refused"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
            .args(["emulate", "--server", server, "--run", "1"])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.to_lowercase().contains(&says.to_lowercase()), "{err}");
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args([
            "emulate",
            "--server",
            "http://127.0.0.1:1",
            "--run",
            "1",
            "--silence",
            "2:x",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("UAV:FROM:TO"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_emulator_keeps_a_vehicle_quiet_and_it_is_lost_and_rejoins() {
    let mut app = spawn_app(None).await;
    // Steps every 0.2 s at the latest; 1 s of silence is a loss.
    let m = mission(60.0);
    let id = start(&app, &m, 2, 5.0, 1.0).await;
    let addr = app.addr;
    let out = tokio::task::spawn_blocking(move || emulate(addr, id, &["--silence", "2:3:40"]))
        .await
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("session done"), "{text}");
    let row = wait_run(&app, id).await;
    assert_eq!(row["status"], "done");
    let (_, events) = get_json(&app, &format!("/api/runs/{id}/events")).await;
    let events = events.as_array().unwrap();
    let lost = events
        .iter()
        .find(|e| e["kind"] == "uav_lost" && e["uav"] == 2 && e["reason"] == "silent")
        .expect("UAV 2 lost for silence");
    let back = events
        .iter()
        .find(|e| e["kind"] == "uav_rejoined" && e["uav"] == 2)
        .expect("UAV 2 rejoined");
    let (l, b) = (
        lost["step"].as_u64().unwrap(),
        back["step"].as_u64().unwrap(),
    );
    assert!((4..40).contains(&l) && b == 40, "lost at {l}, back at {b}");
    // It was active again to the end.
    let (_, stored) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    let last = stored["series"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(last["uavs"][1]["active"], true);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reported_battery_turns_a_vehicle_home_and_is_stored() {
    // paper-homogeneous with the rotors on 300 s batteries (30 s reserve).
    let mut m = mission(60.0);
    let rotor = m.vehicle_types.get_mut("rotor").unwrap();
    rotor.endurance = Some(300.0);
    rotor.reserve = Some(30.0);
    let truth = m.simulation(5).unwrap();
    let mut app = spawn_app(None).await;
    let id = start(&app, &m, 5, 1.0, 30.0).await;
    let (_, p) = get_json(&app, &format!("/api/runs/{id}/next")).await;
    assert_eq!(p["step"], 0);
    // Step 1: UAV 1 reports a tenth of a battery (30 s: its reserve), the
    // others nothing about theirs.
    for uav in 1..=4u32 {
        let mut r = report_of(&p, uav, &truth);
        if uav == 1 {
            r["battery"] = json!(0.1);
        }
        let (s, v) = post_json(&app, &format!("/api/runs/{id}/telemetry"), &r.to_string()).await;
        assert_eq!(s, 202, "{v}");
    }
    let after = plan(&app, id, 0).await;
    // The stored step: UAV 1 returning with 30 s, the others counted.
    let mut stored = Vec::new();
    for _ in 0..400 {
        let (_, v) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
        stored = serde_json::from_value::<Vec<StepRecord>>(v["series"].clone()).unwrap();
        if stored.len() >= 2 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    let f = stored[1].uavs[0].flight.expect("a battery");
    assert_eq!(f.state, uavsearch::engine::metrics::FlightState::Returning);
    assert!((f.endurance - 30.0).abs() < 1e-9, "{f:?}");
    assert_eq!(f.returns, 1);
    let other = stored[1].uavs[1].flight.expect("a battery");
    assert_eq!((other.endurance, other.flight_time), (299.0, 1.0));
    let (_, events) = get_json(&app, &format!("/api/runs/{id}/events")).await;
    assert!(
        events
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["kind"] == "return_started" && e["uav"] == 1),
        "{events}"
    );
    // A level outside 0..1 is refused with the field named.
    let mut bad = report_of(&after, 2, &truth);
    bad["battery"] = json!(1.5);
    let (s, v) = post_json(&app, &format!("/api/runs/{id}/telemetry"), &bad.to_string()).await;
    assert_eq!(s, 422, "{v}");
    assert_eq!(v["field"], "battery", "{v}");
    app.stop().await;
}
