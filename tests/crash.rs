//! The server as a child process, killed with SIGKILL while live runs
//! are writing: the database survives, finished runs are intact, running
//! ones become `interrupted`, and a resumed run's series equals an
//! uninterrupted run's.

mod common;

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::{Value, json};
use sqlx::Connection;

use common::*;

/// Starts `uavsearch serve` on a free port; returns it and its address.
fn serve(db: &Path) -> (Child, SocketAddr) {
    serve_on(db, "127.0.0.1:0", &[])
}

/// Starts `uavsearch serve` on `addr` with `extra` flags.
fn serve_on(db: &Path, addr: &str, extra: &[&str]) -> (Child, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args(["serve", "--addr", addr, "--workers", "4"])
        .args(extra)
        .arg("--db")
        .arg(db)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.split("serving on http://").nth(1) {
                let addr = rest.split_whitespace().next().unwrap().to_string();
                let _ = tx.send(addr);
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the server says where it listens");
    (child, addr.parse().unwrap())
}

async fn integrity(db: &Path) -> String {
    let options = sqlx::sqlite::SqliteConnectOptions::new().filename(db);
    let mut c = sqlx::SqliteConnection::connect_with(&options)
        .await
        .unwrap();
    let (v,): (String,) = sqlx::query_as("PRAGMA integrity_check")
        .fetch_one(&mut c)
        .await
        .unwrap();
    v
}

fn expected(seed: u64, duration: f64) -> Value {
    let m = resolved("paper-homogeneous", None, duration);
    without_timing(serde_json::to_value(m.simulation(seed).unwrap().run().series).unwrap())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_server_loses_nothing_finished_and_resumes_deterministically() {
    let dir = std::env::temp_dir().join(format!("uavsearch-crash-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("crash.db");
    let _ = std::fs::remove_file(&db);
    let (mut child, addr) = serve(&db);

    let post = |body: Value| async move {
        let (s, v) = post_json(&addr, "/api/runs", &body.to_string()).await;
        assert_eq!(s, 202, "{v}");
        v["id"].as_i64().unwrap()
    };
    let finished = post(json!({"scenario": "paper-homogeneous", "seed": 7, "duration": 150})).await;
    assert_eq!(wait_run(&addr, finished).await["status"], "done");
    let (_, before) = get_json(&addr, &format!("/api/runs/{finished}/metrics")).await;

    let mut live = Vec::new();
    for seed in [1, 2, 3] {
        live.push(
            post(
                json!({"scenario": "paper-homogeneous", "seed": seed, "duration": 500,
                        "mode": "live", "speed": 40}),
            )
            .await,
        );
    }
    // Until each has written some batches.
    for &id in &live {
        loop {
            let (_, r) = get_json(&addr, &format!("/api/runs/{id}")).await;
            if r["steps_done"].as_i64().unwrap() >= 60 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    assert_eq!(integrity(&db).await, "ok");
    // Interrupted runs stay interrupted until resumed by hand.
    let (mut child, addr) = serve_on(&db, "127.0.0.1:0", &["--no-auto-resume"]);
    let (_, after) = get_json(&addr, &format!("/api/runs/{finished}/metrics")).await;
    assert_eq!(after, before, "a finished run changed");
    let (_, row) = get_json(&addr, &format!("/api/runs/{finished}")).await;
    assert_eq!(row["status"], "done");
    for &id in &live {
        let (_, r) = get_json(&addr, &format!("/api/runs/{id}")).await;
        assert_eq!(r["status"], "interrupted", "{r}");
        // What was stored is a prefix of the run, step for step.
        let (_, m) = get_json(&addr, &format!("/api/runs/{id}/metrics")).await;
        let stored = m["series"].as_array().unwrap().len();
        assert_eq!(stored as i64, r["steps_done"].as_i64().unwrap() + 1);
    }

    let id = live[1];
    let (s, v) = post_json(&addr, &format!("/api/runs/{id}/resume"), "").await;
    assert_eq!(s, 202, "{v}");
    let (s, v) = command_once_running(&addr, id, r#"{"kind": "set_speed", "speed": 1000}"#).await;
    assert_eq!(s, 200, "{v}");
    assert_eq!(wait_run(&addr, id).await["status"], "done");
    let (_, m) = get_json(&addr, &format!("/api/runs/{id}/metrics")).await;
    assert_eq!(without_timing(m["series"].clone()), expected(2, 500.0));

    // SIGTERM shuts down cleanly, and the file is still sound.
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    assert!(exit.success(), "{exit:?}");
    assert_eq!(integrity(&db).await, "ok");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A port nobody listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_server_resumes_an_external_session_by_itself() {
    let dir = std::env::temp_dir().join(format!("uavsearch-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("restart.db");
    let _ = std::fs::remove_file(&db);
    let at = format!("127.0.0.1:{}", free_port());
    let (mut child, addr) = serve_on(&db, &at, &[]);
    let body = json!({"scenario": "paper-homogeneous", "seed": 3, "duration": 60, "mode": "live",
                      "world": "external", "speed": 5, "heartbeat_timeout": 3});
    let (s, v) = post_json(&addr, "/api/runs", &body.to_string()).await;
    assert_eq!(s, 202, "{v}");
    let id = v["id"].as_i64().unwrap();
    let emulator = Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args([
            "emulate",
            "--server",
            &format!("http://{at}"),
            "--run",
            &id.to_string(),
        ])
        .args(["--reconnect", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Until a few batches are written.
    let written = loop {
        let (_, r) = get_json(&addr, &format!("/api/runs/{id}")).await;
        let done = r["steps_done"].as_i64().unwrap();
        if done >= 15 {
            break done as usize;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    child.kill().unwrap(); // SIGKILL, vehicles in the air
    child.wait().unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    // Back on the same address: the session resumes by itself and the
    // emulator's vehicles follow its plans again.
    let (mut child, addr) = serve_on(&db, &at, &[]);
    let r = wait_run(&addr, id).await;
    assert_eq!(r["status"], "done", "{r}");
    assert_eq!(r["steps_done"], 60);
    let out = emulator.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );

    // Up to the crash the session is the batch simulation of its seed
    // (but for what only the truth knows); after it, the same but for the
    // steps the outage made silent, and its stored inputs re-plan it
    // offline to the same last step.
    let (_, m) = get_json(&addr, &format!("/api/runs/{id}/metrics")).await;
    let series: Vec<uavsearch::engine::metrics::StepRecord> =
        serde_json::from_value(m["series"].clone()).unwrap();
    assert_eq!(series.len(), 61);
    let mission = resolved("paper-homogeneous", None, 60.0);
    let batch = mission.simulation(3).unwrap().run();
    for (a, b) in series.iter().zip(&batch.series).take(written + 1) {
        assert_eq!(comparable(a), comparable(b), "step {}", a.step);
    }
    let inputs = stored_inputs(&addr, id).await;
    assert_eq!(inputs.len(), 60, "every step's input is stored once");
    let (_, events) = get_json(&addr, &format!("/api/runs/{id}/events")).await;
    let commands: Vec<(u32, uavsearch::mission::Command)> = events
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "command")
        .map(|e| {
            let step = e["step"].as_u64().unwrap() as u32;
            (step, serde_json::from_value(e["command"].clone()).unwrap())
        })
        .collect();
    let stored = uavsearch::server::replay::Stored { commands, inputs };
    let offline = uavsearch::server::replay::replay(
        &mission,
        3,
        uavsearch::protocol::World::External,
        &stored,
        u32::MAX,
    )
    .unwrap();
    assert_eq!(offline.sim.last_record(), series.last().unwrap());

    child.kill().unwrap();
    child.wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
