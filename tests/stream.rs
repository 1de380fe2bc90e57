//! Live runs, commands, resume and the WebSocket stream, against a real
//! server on a real port with a real SQLite file and a real WebSocket
//! client.

mod common;

use std::time::Duration;

use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;

use common::*;
use uavsearch::engine::metrics::EventKind;
use uavsearch::mission::Command;
use uavsearch::server::frame::{Cells, Maps};

/// Every frame up to and including `done`.
async fn read_all(ws: &mut Ws) -> Vec<Value> {
    let mut out = Vec::new();
    while let Some(v) = next_json(ws).await {
        let done = v["type"] == "done";
        out.push(v);
        if done {
            break;
        }
    }
    out
}

fn steps(frames: &[Value]) -> Vec<&Value> {
    frames.iter().filter(|f| f["type"] == "step").collect()
}

fn cells(v: &Value) -> Cells {
    serde_json::from_value(v["cells"].clone()).unwrap()
}

async fn start(app: &App, body: Value) -> i64 {
    let (s, v) = post_json(app, "/api/runs", &body.to_string()).await;
    assert_eq!(s, 202, "{v}");
    v["id"].as_i64().unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_streamed_frame_matches_the_engine_and_storage() {
    let app = spawn_app(None).await;
    let id = start(
        &app,
        json!({"scenario": "paper-dynamic", "seed": 4, "duration": 120}),
    )
    .await;
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    let live = read_all(&mut ws).await;
    assert_eq!(live[0]["type"], "hello");
    assert_eq!(live[0]["run"], id);
    assert_eq!(live[0]["grid"]["nx"], 500);
    assert_eq!(live[0]["targets"].as_array().unwrap().len(), 7);
    let done = live.last().unwrap();
    assert_eq!(
        (done["type"].as_str(), done["status"].as_str()),
        (Some("done"), Some("done"))
    );
    let got = steps(&live);
    assert_eq!(got.len(), 121);

    // Frame by frame against the engine: records, links, found targets
    // and the quantised maps a client folds from the cells.
    let mission = resolved("paper-dynamic", None, 120.0);
    let mut sim = mission.simulation(4).unwrap();
    let mut client = Maps::zero(sim.grid().len());
    let record = |v: &Value| {
        let mut v = v.clone();
        let o = v.as_object_mut().unwrap();
        for k in ["type", "links", "found", "events", "areas", "cells", "full"] {
            o.remove(k);
        }
        without_timing(v)
    };
    for (k, f) in got.iter().enumerate() {
        assert_eq!(f["step"], k as u64);
        if k > 0 {
            let r = sim.step();
            assert_eq!(f["links"], json!(r.links), "step {k}");
            assert_eq!(f["found"], json!(r.found), "step {k}");
        }
        assert_eq!(
            record(f),
            without_timing(serde_json::to_value(sim.last_record()).unwrap()),
            "step {k}"
        );
        assert_eq!(
            f["areas"].as_array().unwrap().len(),
            sim.world().areas.len()
        );
        client.apply(&cells(f));
        assert!(client == Maps::of(&sim), "maps differ at step {k}");
    }
    assert_eq!(
        done["summary"]["targets_found"],
        json!(sim.summary().targets_found)
    );

    // The stored metrics are the streamed records.
    let (_, m) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    let series: Vec<Value> = got.iter().map(|f| record(f)).collect();
    assert_eq!(without_timing(m["series"].clone()), Value::Array(series));

    // The finished run streams again from storage, frame for frame.
    let mut again = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    let stored = read_all(&mut again).await;
    assert_eq!(steps(&stored), got);
    assert_eq!(stored.last(), live.last());

    // From step 90: the first frame holds the whole map at step 90.
    let mut late = connect(&app, &format!("/api/runs/{id}/stream?from_step=90"), None).await;
    let tail = read_all(&mut late).await;
    assert_eq!(tail[0]["from_step"], 90);
    let tail = steps(&tail);
    assert_eq!(tail.len(), 31);
    assert_eq!(tail[0]["full"], true);
    let mut folded = Maps::zero(sim.grid().len());
    for f in &got[..=90] {
        folded.apply(&cells(f));
    }
    let mut fresh = Maps::zero(sim.grid().len());
    fresh.apply(&cells(tail[0]));
    assert!(fresh == folded);
    assert_eq!(record(tail[0]), record(got[90]));
    assert_eq!(&tail[1..], &got[91..]);

    // A step beyond the run, and a plain GET, are refused with JSON.
    let (s, _, b) = request(
        &app,
        "GET",
        &format!("/api/runs/{id}/stream?from_step=500"),
        &[],
        b"",
    )
    .await;
    assert_eq!(s, 422, "{}", String::from_utf8_lossy(&b));
    let (s, _, _) = request(&app, "GET", &format!("/api/runs/{id}/stream"), &[], b"").await;
    assert!((400..500).contains(&s), "{s}");
    let (s, _, _) = request(&app, "GET", "/api/runs/999/stream", &[], b"").await;
    assert_eq!(s, 404);
}

/// Posts a command; returns (status, body).
async fn command(app: &App, id: i64, body: Value) -> (u16, Value) {
    post_json(app, &format!("/api/runs/{id}/commands"), &body.to_string()).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_commands_are_recorded_and_replay_to_the_same_series() {
    let app = spawn_app(None).await;
    let id = start(
        &app,
        json!({"scenario": "paper-homogeneous", "seed": 1, "duration": 300, "mode": "live", "speed": 40}),
    )
    .await;
    // Wait for it to run a few steps.
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    loop {
        let f = next_json(&mut ws).await.unwrap();
        if f["type"] == "step" && f["step"] == 5 {
            break;
        }
    }
    let (s, paused) = command(&app, id, json!({"kind": "pause"})).await;
    assert_eq!(s, 200, "{paused}");
    assert_eq!(paused["kind"], "command");
    let (_, row) = get_json(&app, &format!("/api/runs/{id}")).await;
    assert_eq!(
        (row["paused"].as_bool(), row["speed"].as_f64()),
        (Some(true), Some(40.0))
    );
    tokio::time::sleep(Duration::from_millis(400)).await; // 16 steps at speed 40
    let (s, lost) = command(&app, id, json!({"kind": "lose_uav", "uav": 2})).await;
    assert_eq!(s, 200, "{lost}");
    assert_eq!(lost["step"], paused["step"], "no step while paused");
    // Refused commands name the field and change nothing.
    let (s, e) = command(&app, id, json!({"kind": "lose_uav", "uav": 99})).await;
    assert_eq!((s, e["field"].as_str()), (422, Some("uav")), "{e}");
    let (s, e) = command(&app, id, json!({"kind": "set_speed", "speed": 0})).await;
    assert_eq!((s, e["field"].as_str()), (422, Some("speed")), "{e}");
    let (s, e) = command(&app, id, json!({"kind": "warp"})).await;
    assert_eq!(s, 422, "{e}");
    let (s, e) = command(&app, id, json!({"kind": "pause", "extra": 1})).await;
    assert_eq!(s, 422, "{e}");
    let (s, _) = post_json(&app, &format!("/api/runs/{id}/commands"), "{\"kind\":").await;
    assert_eq!(s, 400);
    for c in [
        json!({"kind": "add_denied_area", "area": {"shape": {"kind": "circle", "x": 800, "y": 400, "radius": 60}}}),
        json!({"kind": "add_prior", "prior": {"x": 1200, "y": 200, "c": 0.6, "v": 40}}),
        json!({"kind": "resume"}),
        json!({"kind": "set_speed", "speed": 400}),
    ] {
        let (s, v) = command(&app, id, c.clone()).await;
        assert_eq!(s, 200, "{c}: {v}");
    }
    loop {
        let f = next_json(&mut ws).await.unwrap();
        if f["type"] == "step" && f["step"].as_u64().unwrap() > lost["step"].as_u64().unwrap() + 3 {
            break;
        }
    }
    let (s, moved) = command(
        &app,
        id,
        json!({"kind": "move_denied_area", "id": 0, "x": 300, "y": 300}),
    )
    .await;
    assert_eq!(s, 200, "{moved}");
    let frames = read_all(&mut ws).await;
    assert_eq!(frames.last().unwrap()["status"], "done");
    let row = wait_run(&app, id).await;
    assert_eq!(row["status"], "done");
    // Commands after the end are refused.
    let (s, _) = command(&app, id, json!({"kind": "pause"})).await;
    assert_eq!(s, 409);

    // Re-simulating from the seed and the stored commands gives the
    // stored series.
    let (_, events) = get_json(&app, &format!("/api/runs/{id}/events")).await;
    let commands: Vec<(u64, Value)> = events
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "command")
        .map(|e| (e["step"].as_u64().unwrap(), e["command"].clone()))
        .collect();
    let kinds: Vec<&str> = commands
        .iter()
        .map(|c| c.1["kind"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "pause",
            "lose_uav",
            "add_denied_area",
            "add_prior",
            "resume",
            "set_speed",
            "move_denied_area"
        ]
    );
    let mission = resolved("paper-homogeneous", None, 300.0);
    let mut sim = mission.simulation(1).unwrap();
    let mut series = vec![sim.last_record().clone()];
    let mut k = 0;
    while !sim.is_finished() {
        while k < commands.len() && commands[k].0 == u64::from(sim.step_index()) + 1 {
            if let Ok(c) = serde_json::from_value::<Command>(commands[k].1.clone()) {
                mission.apply(&mut sim, &c).unwrap();
            }
            k += 1;
        }
        series.push(sim.step().record);
    }
    assert_eq!(k, commands.len());
    let (_, m) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    assert_eq!(
        without_timing(m["series"].clone()),
        without_timing(serde_json::to_value(&series).unwrap())
    );
    assert!(sim.summary().targets_total > 0);
    // The streamed frames carried the commands as events.
    assert!(steps(&frames).iter().any(|f| {
        f["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["kind"] == "command" && e["command"]["kind"] == "move_denied_area")
    }));

    // Batch runs take no commands.
    let batch = start(
        &app,
        json!({"scenario": "paper-homogeneous", "duration": 30}),
    )
    .await;
    let (s, e) = command(&app, batch, json!({"kind": "pause"})).await;
    assert_eq!(s, 409, "{e}");
    assert_eq!(wait_run(&app, batch).await["status"], "done");

    // Live runs never wait for a worker, and take orders from the moment
    // they are started: a pause posted at once is applied, never refused
    // as queued, however many live runs are on.
    let slow = json!({"scenario": "paper-homogeneous", "mode": "live", "speed": 0.01});
    let mut live = Vec::new();
    for _ in 0..3 {
        let id = start(&app, slow.clone()).await;
        let (s, e) = command(&app, id, json!({"kind": "pause"})).await;
        assert_eq!(s, 200, "{e}");
        assert_eq!(e["command"]["kind"], "pause", "{e}");
        live.push(id);
    }
    for id in live {
        let (s, _) = post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
        assert_eq!(s, 202);
        assert_eq!(wait_run(&app, id).await["status"], "cancelled");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_reading_lags_without_slowing_the_run() {
    let app = spawn_app(None).await;
    // 900 steps at 90 x real time: 10 s of wall time.
    let id = start(
        &app,
        json!({"scenario": "paper-homogeneous", "seed": 5, "mode": "live", "speed": 90}),
    )
    .await;
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), Some(8 << 10)).await;
    let mut seen = Vec::new();
    while seen.len() < 3 {
        let f = next_json(&mut ws).await.unwrap();
        if f["type"] == "step" {
            seen.push(f["step"].as_u64().unwrap());
        }
    }
    // Stop reading for 10 s; the run goes on at its pace meanwhile.
    let control = app.state.runner.control(id).expect("the run is active");
    let mut held = 0;
    let (_, before) = get_json(&app, &format!("/api/runs/{id}")).await;
    for _ in 0..10 {
        tokio::time::sleep(Duration::from_secs(1)).await;
        held = held.max(control.hub.held());
    }
    let (_, after) = get_json(&app, &format!("/api/runs/{id}")).await;
    let advanced = after["steps_done"].as_i64().unwrap() - before["steps_done"].as_i64().unwrap();
    assert!(
        advanced > 600 || after["status"] == "done",
        "the run advanced only {advanced} steps in 10 s: {after}"
    );
    assert!(held <= uavsearch::server::hub::RECENT + uavsearch::server::hub::CAPACITY);
    // Reading again: told it lagged, then every step once and in order.
    let mut lagged = 0;
    let mut done = None;
    while let Some(f) = next_json(&mut ws).await {
        match f["type"].as_str().unwrap() {
            "step" => seen.push(f["step"].as_u64().unwrap()),
            "lagged" => {
                lagged += 1;
                assert!(f["missed"].as_u64().unwrap() > 0);
                assert_eq!(f["next_step"].as_u64().unwrap(), *seen.last().unwrap() + 1);
            }
            "done" => {
                done = Some(f);
                break;
            }
            other => panic!("unexpected frame {other}"),
        }
    }
    assert!(lagged >= 1, "the client was never told it lagged");
    assert_eq!(done.unwrap()["status"], "done");
    assert_eq!(seen, (0..=900).collect::<Vec<u64>>());
    let _ = ws.close(None).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_closes_streams_interrupts_runs_and_resume_carries_on() {
    let mut app = spawn_app(None).await;
    let id = start(
        &app,
        json!({"scenario": "paper-homogeneous", "seed": 2, "duration": 400, "mode": "live", "speed": 25}),
    )
    .await;
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    loop {
        let f = next_json(&mut ws).await.unwrap();
        if f["type"] == "step" && f["step"] == 60 {
            break;
        }
    }
    app.stop().await;
    // The client gets a close frame saying the server is going away.
    let mut code = None;
    while let Some(m) = ws.next().await {
        if let Ok(Message::Close(Some(c))) = m {
            code = Some(u16::from(c.code));
            break;
        }
    }
    assert_eq!(code, Some(1001));

    let app = spawn_app_on(None, Some(app.db.clone())).await;
    let (_, row) = get_json(&app, &format!("/api/runs/{id}")).await;
    assert_eq!(row["status"], "interrupted", "{row}");
    let stopped_at = row["steps_done"].as_i64().unwrap();
    assert!(stopped_at >= 60, "{row}");
    let (s, v) = post_json(&app, &format!("/api/runs/{id}/resume"), "").await;
    assert_eq!((s, v["from_step"].as_i64()), (202, Some(stopped_at)), "{v}");
    let (s, _) = post_json(&app, &format!("/api/runs/{id}/resume"), "").await;
    assert_eq!(s, 409);
    let (s, v) = command_once_running(&app, id, r#"{"kind": "set_speed", "speed": 1000}"#).await;
    assert_eq!(s, 200, "{v}");
    let row = wait_run(&app, id).await;
    assert_eq!(row["status"], "done", "{row}");
    let (_, m) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    let expected = (resolved("paper-homogeneous", None, 400.0))
        .simulation(2)
        .unwrap()
        .run();
    assert_eq!(
        without_timing(m["series"].clone()),
        without_timing(serde_json::to_value(&expected.series).unwrap())
    );
    // And it streams whole from storage, across the interruption.
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    let frames = read_all(&mut ws).await;
    let got: Vec<u64> = steps(&frames)
        .iter()
        .map(|f| f["step"].as_u64().unwrap())
        .collect();
    assert_eq!(got, (0..=400).collect::<Vec<u64>>());
    let mut maps = Maps::zero(
        frames[0]["grid"]["nx"].as_u64().unwrap() as usize
            * frames[0]["grid"]["ny"].as_u64().unwrap() as usize,
    );
    for f in steps(&frames) {
        maps.apply(&cells(f));
    }
    let mut sim = (resolved("paper-homogeneous", None, 400.0))
        .simulation(2)
        .unwrap();
    while !sim.is_finished() {
        sim.step();
    }
    assert!(maps == Maps::of(&sim));
    assert!(
        expected
            .events
            .iter()
            .any(|e| matches!(e.kind, EventKind::UavLost { .. }))
    );
}

/// Opens the stream with `headers`; the handshake's HTTP status.
async fn handshake(app: &App, path: &str, headers: &[(&str, &str)]) -> u16 {
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    let mut req = format!("ws://{}{path}", app.addr)
        .into_client_request()
        .unwrap();
    for (k, v) in headers {
        let name: tokio_tungstenite::tungstenite::http::HeaderName = k.parse().unwrap();
        req.headers_mut().insert(name, v.parse().unwrap());
    }
    let stream = TcpStream::connect(app.addr).await.unwrap();
    match tokio_tungstenite::client_async(req, stream).await {
        Ok((mut ws, resp)) => {
            let hello = next_json(&mut ws).await.unwrap();
            assert_eq!(hello["type"], "hello");
            resp.status().as_u16()
        }
        Err(tokio_tungstenite::tungstenite::Error::Http(resp)) => resp.status().as_u16(),
        Err(e) => panic!("{e}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_a_token_the_stream_takes_it_as_a_query_and_checks_origin() {
    let app = spawn_app(Some("s3cret")).await;
    let auth = [("Authorization", "Bearer s3cret")];
    let (s, _, b) = request(
        &app,
        "POST",
        "/api/runs",
        &[auth[0], ("Content-Type", "application/json")],
        br#"{"scenario": "paper-homogeneous", "duration": 20}"#,
    )
    .await;
    assert_eq!(s, 202);
    let id = serde_json::from_slice::<Value>(&b).unwrap()["id"]
        .as_i64()
        .unwrap();
    let path = format!("/api/runs/{id}/stream");
    assert_eq!(handshake(&app, &path, &[]).await, 401);
    assert_eq!(
        handshake(&app, &format!("{path}?token=wrong"), &[]).await,
        401
    );
    assert_eq!(
        handshake(&app, &format!("{path}?token=s3cret"), &[]).await,
        101
    );
    assert_eq!(handshake(&app, &path, &auth).await, 101);
    // A page from another origin may not open it, even with the token.
    let foreign = [auth[0], ("Origin", "http://evil.example")];
    assert_eq!(handshake(&app, &path, &foreign).await, 403);
    let own = format!("http://{}", app.addr);
    let same = [auth[0], ("Origin", own.as_str())];
    assert_eq!(handshake(&app, &path, &same).await, 101);
    let (s, _, _) = request(
        &app,
        "GET",
        &format!("{path}?token=s3cret&from=1"),
        &[],
        b"",
    )
    .await;
    assert_eq!(s, 400, "unknown query fields are refused");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_frame_over_the_limit_closes_the_stream() {
    use futures_util::SinkExt;
    let app = spawn_app(None).await;
    // A slow live run: its stream would go on for minutes.
    let id = start(
        &app,
        json!({"scenario": "paper-homogeneous", "mode": "live", "speed": 1}),
    )
    .await;
    let mut ws = connect(&app, &format!("/api/runs/{id}/stream"), None).await;
    assert_eq!(next_json(&mut ws).await.unwrap()["type"], "hello");
    let big = "x".repeat(uavsearch::server::stream::MAX_INCOMING + 1);
    let _ = ws.send(Message::Text(big.into())).await;
    // The server drops the connection instead of reading on.
    let mut ended = false;
    for _ in 0..1000 {
        match tokio::time::timeout(Duration::from_secs(10), ws.next()).await {
            Ok(None) | Ok(Some(Err(_))) | Ok(Some(Ok(Message::Close(_)))) => {
                ended = true;
                break;
            }
            Ok(Some(Ok(_))) => {}
            Err(_) => break,
        }
    }
    assert!(ended, "the stream went on after an oversized frame");
    // The server itself is fine.
    let (s, _) = get_json(&app, "/api/health").await;
    assert_eq!(s, 200);
    // The run goes on (on a loaded machine it may still be waiting for
    // its lane: queued, then running; never failed or cancelled).
    let mut row = Value::Null;
    for _ in 0..300 {
        row = get_json(&app, &format!("/api/runs/{id}")).await.1;
        if row["status"] != "queued" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(row["status"], "running", "the run went on");
    let (s, _) = post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
    assert_eq!(s, 202);
}
