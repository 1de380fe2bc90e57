//! Helpers of the service tests: a server on a real port with a real
//! SQLite file, and a minimal HTTP/1.1 client over a real socket.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use futures_util::StreamExt;
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpSocket, TcpStream};
use tokio_tungstenite::WebSocketStream;
use tokio_tungstenite::tungstenite::Message;

use uavsearch::engine::metrics::StepRecord;

use uavsearch::server::{AppState, bind, serve};
use uavsearch::store::Store;

pub struct App {
    pub addr: SocketAddr,
    pub db: PathBuf,
    pub state: AppState,
    pub shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    pub stopped: Option<tokio::task::JoinHandle<()>>,
}

pub async fn spawn_app(token: Option<&str>) -> App {
    spawn_app_on(token, None).await
}

/// A server on `db` (a fresh file when `None`).
pub async fn spawn_app_on(token: Option<&str>, db: Option<PathBuf>) -> App {
    spawn_app_with(token, db, &[]).await
}

/// A server allowing CORS from `cors`.
pub async fn spawn_app_with(token: Option<&str>, db: Option<PathBuf>, cors: &[&str]) -> App {
    let dir = std::env::temp_dir().join(format!(
        "uavsearch-server-{}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let db = db.unwrap_or_else(|| dir.join("test.db"));
    let store = Store::open(&db).await.unwrap();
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

/// A minimal HTTP/1.1 client over a real socket: (status, headers, body).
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

pub async fn request(
    app: &impl Target,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> (u16, String, Vec<u8>) {
    let mut s = tokio::net::TcpStream::connect(app.addr()).await.unwrap();
    let mut head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\nContent-Length: {}\r\n",
        app.addr(),
        body.len()
    );
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes()).await.unwrap();
    let _ = s.write_all(body).await;
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw).await;
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a response head");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status: u16 = head.split(' ').nth(1).unwrap().parse().unwrap();
    let mut body = raw[split + 4..].to_vec();
    if head
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked")
    {
        body = dechunk(&body);
    }
    (status, head, body)
}

pub fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let line_end = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let size =
            usize::from_str_radix(std::str::from_utf8(&b[..line_end]).unwrap().trim(), 16).unwrap();
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&b[line_end + 2..line_end + 2 + size]);
        b = &b[line_end + 2 + size + 2..];
    }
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
                o.retain(|k, _| !k.starts_with("decision_ms"));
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
