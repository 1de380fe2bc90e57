//! Load figure for the stream: a batch run streamed to N WebSocket clients
//! against one with none.
//!
//! ```sh
//! cargo run --release -- serve --db /tmp/load.db &
//! cargo run --release --example stream_load -- 127.0.0.1:8080 50 5
//! ```
//!
//! Arguments: server address, clients, repetitions. Each repetition starts
//! a `paper-dynamic` batch run with no client and one with N clients
//! subscribed from its start, and reports the run's own wall time (from
//! the database's `started_at` to `finished_at`) for both, and how long the
//! clients took to receive every frame.

use std::time::{Duration, Instant};

use futures_util::StreamExt;
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_tungstenite::tungstenite::Message;

async fn http(addr: &str, method: &str, path: &str, body: &str) -> Value {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).await.unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).await.unwrap();
    let at = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    serde_json::from_slice(&raw[at + 4..]).unwrap_or(Value::Null)
}

fn seconds(ts: &str) -> f64 {
    // "2026-12-13T12:00:01.234Z": seconds within the day is enough here.
    let t = &ts[11..ts.len() - 1];
    let p: Vec<f64> = t.split(':').map(|x| x.parse().unwrap()).collect();
    p[0] * 3600.0 + p[1] * 60.0 + p[2]
}

/// Starts a run, subscribes `clients`; returns (run wall s, clients' s, lagged frames).
async fn once(addr: &str, clients: usize, seed: u64) -> (f64, f64, u64) {
    let body = format!(r#"{{"scenario": "paper-dynamic", "seed": {seed}}}"#);
    let id = http(addr, "POST", "/api/runs", &body).await["id"]
        .as_i64()
        .unwrap();
    let t0 = Instant::now();
    let mut tasks = Vec::new();
    for _ in 0..clients {
        let url = format!("ws://{addr}/api/runs/{id}/stream");
        tasks.push(tokio::spawn(async move {
            let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
            let (mut steps, mut lagged) = (0u64, 0u64);
            while let Some(Ok(m)) = ws.next().await {
                // The clients share the machine with the server: they read
                // the frame type from its prefix instead of parsing it.
                if let Message::Text(t) = m {
                    if t.starts_with(r#"{"type":"step""#) {
                        steps += 1;
                        continue;
                    }
                    let v: Value = serde_json::from_str(&t).unwrap();
                    match v["type"].as_str() {
                        Some("lagged") => lagged += 1,
                        Some("done") => break,
                        _ => {}
                    }
                }
            }
            assert_eq!(steps, 901, "every step once");
            lagged
        }));
    }
    let mut lagged = 0;
    for t in tasks {
        lagged += t.await.unwrap();
    }
    let clients_s = t0.elapsed().as_secs_f64();
    let row = loop {
        let r = http(addr, "GET", &format!("/api/runs/{id}"), "").await;
        if r["status"] == "done" {
            break r;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let run_s = seconds(row["finished_at"].as_str().unwrap())
        - seconds(row["started_at"].as_str().unwrap());
    (run_s, clients_s, lagged)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let addr = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "127.0.0.1:8080".into());
    let n: usize = args.get(2).map_or(50, |a| a.parse().unwrap());
    let reps: usize = args.get(3).map_or(5, |a| a.parse().unwrap());
    let (mut alone, mut watched, mut delivered) = (Vec::new(), Vec::new(), Vec::new());
    let mut lagged = 0;
    for r in 0..reps {
        alone.push(once(&addr, 0, r as u64).await.0);
        let (run, clients, l) = once(&addr, n, r as u64).await;
        watched.push(run);
        delivered.push(clients);
        lagged += l;
    }
    let (a, w) = (median(alone), median(watched));
    println!("paper-dynamic batch run, median of {reps}:");
    println!("  no client:   {a:.3} s");
    println!(
        "  {n} clients: {w:.3} s ({:.2}x); every client had every frame after {:.3} s; {lagged} lagged frames in all",
        w / a,
        median(delivered)
    );
}
