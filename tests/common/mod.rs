//! Helpers of the service tests: a server on a real port with a real
//! database (a SQLite file; a fresh PostgreSQL database of the server
//! `UAVSEARCH_TEST_POSTGRES` names, when it is set), requests through the crate's own HTTP client
//! (`uavsearch::protocol::client`, what `uavsearch emulate` uses), a
//! WebSocket client, and the mission fixtures the test files share.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::time::Duration;

use futures_util::StreamExt;
use serde_json::Value;
use tokio::net::{TcpSocket, TcpStream};
use tokio_tungstenite::WebSocketStream;
use tokio_tungstenite::tungstenite::Message;

use uavsearch::engine::metrics::StepRecord;
use uavsearch::mission::Mission;
use uavsearch::protocol::client::Client;

use uavsearch::server::{AppState, bind, serve};
use uavsearch::store::Store;

pub struct App {
    pub addr: SocketAddr,
    /// The database, as `serve --db` takes it: a file's path or a URL.
    pub db: String,
    pub state: AppState,
    pub shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    pub stopped: Option<tokio::task::JoinHandle<()>>,
}

pub async fn spawn_app(token: Option<&str>) -> App {
    spawn_app_on(token, None).await
}

/// A server on `db` (a fresh database when `None`).
pub async fn spawn_app_on(token: Option<&str>, db: Option<String>) -> App {
    spawn_app_with(token, db, &[]).await
}

/// The PostgreSQL server the tests run against instead of SQLite files,
/// `postgres://USER@HOST:PORT` without a database (`.ci/run` starts one).
pub fn postgres_server() -> Option<String> {
    std::env::var("UAVSEARCH_TEST_POSTGRES")
        .ok()
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('/').to_string())
}

/// A fresh, empty PostgreSQL database on `server`: its URL.
pub async fn fresh_postgres(server: &str) -> String {
    use sqlx::Connection;
    let name = format!(
        "uavsearch_test_{}_{}_{}",
        std::process::id(),
        rand_suffix(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .subsec_nanos()
    );
    let mut c = sqlx::PgConnection::connect(&format!("{server}/postgres"))
        .await
        .unwrap_or_else(|e| panic!("UAVSEARCH_TEST_POSTGRES={server}: {e}"));
    // Two CREATE DATABASE at once may find the template busy: try again.
    let mut tries = 0;
    while let Err(e) = sqlx::query(&format!("CREATE DATABASE {name}"))
        .execute(&mut c)
        .await
    {
        tries += 1;
        assert!(tries < 50, "CREATE DATABASE {name}: {e}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    format!("{server}/{name}")
}

/// A fresh database for a test: a PostgreSQL database when
/// `UAVSEARCH_TEST_POSTGRES` is set, else a SQLite file in `dir`.
pub async fn fresh_db(dir: &std::path::Path) -> String {
    match postgres_server() {
        Some(server) => fresh_postgres(&server).await,
        None => dir.join("test.db").display().to_string(),
    }
}

/// A server allowing CORS from `cors`.
pub async fn spawn_app_with(token: Option<&str>, db: Option<String>, cors: &[&str]) -> App {
    let dir = std::env::temp_dir().join(format!(
        "uavsearch-server-{}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let db = match db {
        Some(db) => db,
        None => fresh_db(&dir).await,
    };
    let store = Store::connect(&db, 8).await.unwrap();
    let listener = bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let state = AppState::new(store, 2, token.map(String::from))
        .with_cors(cors.iter().map(|o| o.parse().unwrap()).collect());
    let served = state.clone();
    let stopped = tokio::spawn(async move {
        serve(listener, served, async {
            let _ = rx.await;
        })
        .await
        .unwrap();
    });
    App {
        addr,
        db,
        state,
        shutdown: Some(tx),
        stopped: Some(stopped),
    }
}

pub fn rand_suffix() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::SeqCst)
}

/// Anything with an address to send requests to.
pub trait Target {
    fn addr(&self) -> SocketAddr;
}

impl Target for App {
    fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Target for SocketAddr {
    fn addr(&self) -> SocketAddr {
        *self
    }
}

/// One request: (status, the status line and headers as text, body).
pub async fn request(
    app: &impl Target,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> (u16, String, Vec<u8>) {
    let r = Client::at(app.addr())
        .request(method, path, headers, body.to_vec())
        .await
        .unwrap_or_else(|e| panic!("{method} {path}: {e}"));
    (r.status, r.head(), r.body.to_vec())
}

pub async fn get_json(app: &impl Target, path: &str) -> (u16, Value) {
    let (s, _, b) = request(app, "GET", path, &[], b"").await;
    (s, serde_json::from_slice(&b).unwrap_or(Value::Null))
}

pub async fn post_json(app: &impl Target, path: &str, body: &str) -> (u16, Value) {
    let (s, _, b) = request(
        app,
        "POST",
        path,
        &[("Content-Type", "application/json")],
        body.as_bytes(),
    )
    .await;
    (s, serde_json::from_slice(&b).unwrap_or(Value::Null))
}

pub fn without_timing(mut v: Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(o) => {
                o.retain(|k, _| !k.starts_with("decision_ms") && k != "late_ms");
                o.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

impl App {
    /// Shuts the server down gracefully and waits until it has.
    pub async fn stop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.stopped.take() {
            h.await.unwrap();
        }
    }
}

/// Polls run `id` until it ends; returns its row.
pub async fn wait_run(app: &impl Target, id: i64) -> Value {
    for _ in 0..2400 {
        let (_, r) = get_json(app, &format!("/api/runs/{id}")).await;
        if !matches!(r["status"].as_str(), Some("queued" | "running")) {
            return r;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("run {id} did not end");
}

/// Posts a command to live run `id`, retrying while the run is still
/// queued (a resumed run re-simulates before it takes orders).
pub async fn command_once_running(app: &impl Target, id: i64, body: &str) -> (u16, Value) {
    for _ in 0..600 {
        let (s, v) = post_json(app, &format!("/api/runs/{id}/commands"), body).await;
        let queued = s == 409 && v["error"].as_str().is_some_and(|e| e.contains("is queued"));
        if !queued {
            return (s, v);
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("run {id} stayed queued");
}

pub type Ws = WebSocketStream<TcpStream>;

/// A WebSocket client on `path`, optionally with a small receive buffer.
pub async fn connect(app: &App, path: &str, rcvbuf: Option<u32>) -> Ws {
    let socket = TcpSocket::new_v4().unwrap();
    if let Some(b) = rcvbuf {
        socket.set_recv_buffer_size(b).unwrap();
    }
    let stream = socket.connect(app.addr).await.unwrap();
    let (ws, _) = tokio_tungstenite::client_async(format!("ws://{}{path}", app.addr), stream)
        .await
        .unwrap();
    ws
}

/// The next JSON text frame; `None` once the server closed.
pub async fn next_json(ws: &mut Ws) -> Option<Value> {
    loop {
        match tokio::time::timeout(Duration::from_secs(120), ws.next())
            .await
            .expect("a frame within two minutes")?
        {
            Ok(Message::Text(t)) => return Some(serde_json::from_str(&t).unwrap()),
            Ok(Message::Close(_)) | Err(_) => return None,
            Ok(_) => {}
        }
    }
}

/// The record without what an external session cannot know (the truth).
pub fn comparable(r: &StepRecord) -> StepRecord {
    let mut r = r.clone();
    r.targets_found = 0;
    r.false_confirmations = 0;
    r
}

/// Built-in scenario `name` with its duration set to `duration` seconds
/// (variants kept).
pub fn scenario_mission(name: &str, duration: f64) -> Mission {
    let mut m = uavsearch::mission::scenarios::scenario(name).unwrap();
    m.duration = duration;
    m
}

/// The mission a run of scenario `name` (variant `variant`, `duration`
/// seconds) runs: resolved as `POST /api/runs` resolves it.
pub fn resolved(name: &str, variant: Option<&str>, duration: f64) -> Mission {
    uavsearch::experiment::resolve(
        &uavsearch::mission::scenarios::scenario(name).unwrap(),
        variant,
        Some(duration),
    )
    .unwrap()
}

/// An external session's stored inputs as `GET /api/runs/{id}/inputs`
/// serves them, by step.
pub async fn stored_inputs(
    app: &impl Target,
    id: i64,
) -> Vec<(u32, uavsearch::engine::sim::StepInput)> {
    let (s, served) = get_json(app, &format!("/api/runs/{id}/inputs")).await;
    assert_eq!(s, 200, "{served}");
    served
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let step = e["step"].as_u64().unwrap() as u32;
            (step, serde_json::from_value(e["input"].clone()).unwrap())
        })
        .collect()
}

/// Every step of every UAV of a run is a legal jump-grid move: `j` rises
/// by at most one per step and stays `<= j_max`, and the move (on cells
/// of `cell` metres) is to the ring at Chebyshev distance `j`, to ring
/// cell `n + u` with `u` in {-1, 0, 1} and `n` the previous heading's
/// number on that ring (eqs. 21, 22, 24): the ring cell in that direction
/// when the last move was on the same ring, else the heading rounded onto
/// it. One step turns by one ring cell at most.
#[allow(dead_code)]
pub fn assert_legal_moves(series: &[StepRecord], cell: f64, j_max: i32, label: &str) {
    use uavsearch::engine::motion::{ring_from_heading, ring_offset, wrap_ring};
    for w in series.windows(2) {
        for (a, b) in w[0].uavs.iter().zip(&w[1].uavs) {
            if !b.active {
                continue;
            }
            let at = format!("{label}: UAV {} at t = {}", b.id, w[1].t);
            assert!(b.j <= a.j + 1, "{at}: j {} -> {}", a.j, b.j);
            assert!(b.j <= j_max, "{at}: j {}", b.j);
            let (dx, dy) = (
                ((b.x - a.x) / cell).round() as i32,
                ((b.y - a.y) / cell).round() as i32,
            );
            let j = a.j;
            let along = ((-4 * j + 1)..=(4 * j)).find(|&n| {
                let (ox, oy) = ring_offset(j, n);
                let h = (oy as f64).atan2(ox as f64).to_degrees();
                ((h - a.heading + 540.0) % 360.0 - 180.0).abs() < 1e-9
            });
            let legal = [along, Some(ring_from_heading(j, a.heading))]
                .into_iter()
                .flatten()
                .any(|n| {
                    [-1, 0, 1]
                        .iter()
                        .any(|u| ring_offset(j, wrap_ring(j, n + u)) == (dx, dy))
                });
            assert!(
                legal,
                "{at}: moved ({dx}, {dy}) at j {} from heading {}",
                a.j, a.heading
            );
        }
    }
}

/// Every active UAV's maps are the global maps, bit for bit.
pub fn assert_maps_are_global(sim: &uavsearch::engine::sim::Simulation) {
    for u in sim.uavs().iter().filter(|u| u.active) {
        assert!(
            u.belief.same_maps(sim.global()),
            "UAV {} at step {}",
            u.id,
            sim.step_index()
        );
    }
}

/// A 1600 x 800 m area whose priors lie east of a wall of denied area
/// (x 600-700, y 120-680) between them and the launch point in the west:
/// every way home goes round the wall's end. Rotors of `endurance` s
/// (reserve 20 s) relaunch after 30 s; a fixed-wing relay of 400 s
/// (reserve 40 s) lands too.
pub fn walled(endurance: f64, duration: f64) -> Mission {
    Mission::from_json(
        &serde_json::json!({
            "name": "walled",
            "area": {"width": 1600, "height": 800, "cell": 8},
            "duration": duration,
            "priors": [{"x": 1300, "y": 250, "c": 0.5, "v": 80}, {"x": 1250, "y": 600, "c": 0.5, "v": 80}],
            "targets": {"kind": "explicit", "positions": [{"x": 1320, "y": 240}, {"x": 1230, "y": 610}]},
            "denied_areas": [
                {"shape": {"kind": "polygon", "points": [[600, 120], [700, 120], [700, 680], [600, 680]]}}
            ],
            "vehicle_types": {
                "rotor": {
                    "role": "rotor", "altitude": 40, "speed_min": 0, "speed_max": 20, "accel_max": 10,
                    "sensor": {"width": 40, "length": 40, "forward": 0},
                    "comm_range": 300, "perception_range": 300,
                    "endurance": endurance, "reserve": 20
                },
                "relay": {
                    "role": "fixed_wing", "altitude": 40, "speed_min": 16, "speed_max": 32, "accel_max": 6,
                    "comm_range": 400, "perception_range": 400,
                    "endurance": 400, "reserve": 40
                }
            },
            "fleet": [
                {"type": "rotor", "x": 100, "y": 350, "relaunch": true, "turnaround": 30},
                {"type": "rotor", "x": 100, "y": 450, "relaunch": true, "turnaround": 30},
                {"type": "rotor", "x": 120, "y": 400, "launch": {"x": 100, "y": 400}},
                {"type": "relay", "x": 150, "y": 300, "relaunch": true, "turnaround": 30}
            ],
            "comms": {"mode": "range", "history": 50}
        })
        .to_string(),
    )
    .expect("the walled mission is valid")
}
