//! `uavsearch emulate`: a software-in-the-loop stand-in for the vehicles of
//! an external-world session.
//!
//! It is for people integrating a ground station (run a session, watch the
//! plans and the dashboard, without vehicles) and for the tests. It reads
//! the session's mission, builds the simulated world of `--seed` (true
//! targets as a batch simulation from that seed places them), and then, at
//! every plan the service publishes, flies each active vehicle to its next
//! search point, senses its footprint there with `P_D`/`P_F` (the very draws
//! a batch simulation from the seed makes at that step) and reports the
//! telemetry over REST. Driven this way, a session from seed S flies and
//! plans as the batch simulation of the mission from seed S.
//!
//! `--silence UAV:FROM:TO` keeps a vehicle quiet for steps `FROM..TO` (it
//! hovers where it was, and reports from there again at `TO`), to watch
//! the heartbeat timeout, the loss and the rejoin.
//!
//! The HTTP client is a minimal HTTP/1.1 one over plain TCP (`http://`
//! only), a connection per request.

use std::time::Duration;

use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

use crate::engine::motion::Pose;
use crate::mission::Mission;

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    #[error("bad server URL {0:?}: give http://HOST:PORT")]
    Url(String),
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{method} {path}: HTTP {status}: {body}")]
    Http {
        method: &'static str,
        path: String,
        status: u16,
        body: String,
    },
    #[error("the server's answer does not parse: {0}")]
    Answer(String),
    #[error("the session's mission does not build: {0}")]
    Mission(String),
}

/// A vehicle kept quiet for steps `from..to`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Silence {
    pub uav: u32,
    pub from: u32,
    pub to: u32,
}

impl std::str::FromStr for Silence {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(':').collect();
        let bad = || format!("{s:?}: give UAV:FROM:TO, e.g. 2:10:30");
        let [u, f, t] = parts.as_slice() else {
            return Err(bad());
        };
        let n = |x: &str| x.parse::<u32>().map_err(|_| bad());
        Ok(Silence {
            uav: n(u)?,
            from: n(f)?,
            to: n(t)?,
        })
    }
}

/// What to emulate.
#[derive(Clone, Debug)]
pub struct Options {
    /// `http://host:port`.
    pub server: String,
    pub run: i64,
    /// The world's seed; the session's when `None`.
    pub seed: Option<u64>,
    /// Bearer token, when the server needs one.
    pub token: Option<String>,
    pub silence: Vec<Silence>,
}

/// What the emulator did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Report {
    pub steps: u32,
    pub reports_accepted: u64,
    pub reports_refused: u64,
    pub detections: u64,
    pub status: String,
}

struct Client {
    host: String,
    token: Option<String>,
}

impl Client {
    fn new(url: &str, token: Option<String>) -> Result<Client, EmulatorError> {
        let rest = url
            .strip_prefix("http://")
            .ok_or_else(|| EmulatorError::Url(url.into()))?;
        let host = rest.trim_end_matches('/');
        if host.is_empty() || host.contains('/') {
            return Err(EmulatorError::Url(url.into()));
        }
        Ok(Client {
            host: host.to_string(),
            token,
        })
    }

    /// One request; `(status, JSON body)` (`Null` when it does not parse).
    async fn call(
        &self,
        method: &'static str,
        path: &str,
        body: Option<&Value>,
    ) -> Result<(u16, Value), EmulatorError> {
        let mut s = tokio::net::TcpStream::connect(&self.host).await?;
        s.set_nodelay(true)?;
        let body = body.map(Value::to_string).unwrap_or_default();
        let mut head = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\nContent-Length: {}\r\n",
            self.host,
            body.len()
        );
        if !body.is_empty() {
            head.push_str("Content-Type: application/json\r\n");
        }
        if let Some(t) = &self.token {
            head.push_str(&format!("Authorization: Bearer {t}\r\n"));
        }
        head.push_str("\r\n");
        head.push_str(&body);
        s.write_all(head.as_bytes()).await?;
        let mut raw = Vec::new();
        s.read_to_end(&mut raw).await?;
        let split = raw
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .ok_or_else(|| EmulatorError::Answer("no response head".into()))?;
        let head = String::from_utf8_lossy(&raw[..split]).to_string();
        let status = head
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse::<u16>().ok())
            .ok_or_else(|| EmulatorError::Answer(format!("status line {head:?}")))?;
        let mut body = raw[split + 4..].to_vec();
        if head
            .to_ascii_lowercase()
            .contains("transfer-encoding: chunked")
        {
            body = dechunk(&body).ok_or_else(|| EmulatorError::Answer("bad chunks".into()))?;
        }
        Ok((status, serde_json::from_slice(&body).unwrap_or(Value::Null)))
    }

    async fn ok(&self, path: &str) -> Result<Value, EmulatorError> {
        let (status, v) = self.call("GET", path, None).await?;
        if status != 200 {
            return Err(EmulatorError::Http {
                method: "GET",
                path: path.into(),
                status,
                body: v.to_string(),
            });
        }
        Ok(v)
    }
}

fn dechunk(mut b: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    loop {
        let end = b.windows(2).position(|w| w == b"\r\n")?;
        let size = usize::from_str_radix(std::str::from_utf8(&b[..end]).ok()?.trim(), 16).ok()?;
        if size == 0 {
            return Some(out);
        }
        out.extend_from_slice(b.get(end + 2..end + 2 + size)?);
        b = b.get(end + 2 + size + 2..)?;
    }
}

fn pose_of(v: &Value) -> Option<Pose> {
    Some(Pose {
        cx: v["cx"].as_i64()? as i32,
        cy: v["cy"].as_i64()? as i32,
        heading: v["heading"].as_f64()?,
        j: v["j"].as_i64()? as i32,
        n: v["n"].as_i64()? as i32,
    })
}

/// Flies the session's vehicles until the session ends.
pub async fn run(o: &Options) -> Result<Report, EmulatorError> {
    let client = Client::new(&o.server, o.token.clone())?;
    let row = client.ok(&format!("/api/runs/{}", o.run)).await?;
    if row["world"] != "external" {
        return Err(EmulatorError::Answer(format!(
            "run {} is not an external-world session",
            o.run
        )));
    }
    let mission: Mission =
        serde_json::from_value(client.ok(&format!("/api/runs/{}/mission", o.run)).await?)
            .map_err(|e| EmulatorError::Answer(e.to_string()))?;
    let seed = o
        .seed
        .or_else(|| row["seed"].as_u64())
        .ok_or_else(|| EmulatorError::Answer("the run has no seed".into()))?;
    // The truth: targets and sensing draws as a batch run from the seed.
    let truth = mission
        .simulation(seed)
        .map_err(|e| EmulatorError::Mission(e.to_string()))?;
    let grid = truth.grid().clone();
    let mut at: Vec<Option<Pose>> = vec![None; mission.fleet.len()];
    let mut report = Report::default();
    let mut after: Option<u32> = None;
    loop {
        let path = match after {
            Some(k) => format!("/api/runs/{}/next?after={k}", o.run),
            None => format!("/api/runs/{}/next", o.run),
        };
        let (status, plan) = client.call("GET", &path, None).await?;
        if status != 200 {
            let row = client.ok(&format!("/api/runs/{}", o.run)).await?;
            match row["status"].as_str() {
                Some("queued") => {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                    continue;
                }
                Some("running") => {
                    // Between the run's start and its first plan.
                    tokio::time::sleep(Duration::from_millis(20)).await;
                    continue;
                }
                other => {
                    report.status = other.unwrap_or("unknown").to_string();
                    return Ok(report);
                }
            }
        }
        let Some(step) = plan["step"].as_u64().map(|s| s as u32) else {
            return Err(EmulatorError::Answer(format!(
                "plan without a step: {plan}"
            )));
        };
        if after.is_some_and(|k| step <= k) {
            continue; // the long poll ended without a new plan
        }
        after = Some(step);
        let next_step = step + 1;
        if next_step > mission.steps() {
            continue; // the session ends with this plan
        }
        let mut uavs = plan["uavs"].as_array().cloned().unwrap_or_default();
        // Vehicles that rejoin report first: once every active vehicle
        // has reported, the service takes the step.
        uavs.sort_by_key(|u| u["status"] != "silent");
        for u in uavs {
            let Some(id) = u["uav"].as_u64().map(|v| v as u32) else {
                continue;
            };
            let i = (id - 1) as usize;
            if i >= at.len() {
                continue;
            }
            if o.silence
                .iter()
                .any(|s| s.uav == id && (s.from..s.to).contains(&next_step))
            {
                continue;
            }
            let pose = match (u["status"].as_str(), pose_of(&u["next"]["pose"])) {
                (Some("active"), Some(p)) => p,
                // Silent: it hovered where it last was, and reports again.
                (Some("silent"), _) => match at[i] {
                    Some(p) => p,
                    None => continue,
                },
                _ => continue,
            };
            at[i] = Some(pose);
            let detections = truth.true_detections(i, pose, next_step);
            report.detections += detections.len() as u64;
            let (x, y) = grid.centre(pose.cx, pose.cy);
            let body = json!({
                "uav": id,
                "step": next_step,
                "t": f64::from(next_step) * mission.dt,
                "x": x,
                "y": y,
                "heading": pose.heading,
                "altitude": mission.vehicle_types[&mission.fleet[i].vehicle_type].altitude,
                "detections": detections.iter().map(|c| json!({"cell": c})).collect::<Vec<_>>(),
            });
            let (status, _) = client
                .call(
                    "POST",
                    &format!("/api/runs/{}/telemetry", o.run),
                    Some(&body),
                )
                .await?;
            if status == 202 {
                report.reports_accepted += 1;
            } else {
                report.reports_refused += 1;
            }
        }
        report.steps = next_step;
    }
}
