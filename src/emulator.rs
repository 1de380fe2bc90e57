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
//! It talks to the service through [`crate::protocol::client`] (plain
//! `http://`, a connection per request) and reads and writes the
//! protocol's types: the run's row, its mission, [`Plan`] frames, and
//! [`Telemetry`] reports.

use std::time::Duration;

use crate::engine::motion::Pose;
use crate::engine::sim::Simulation;
use crate::mission::Mission;
use crate::protocol::client::{Client, ClientError};
use crate::protocol::frames::{Plan, PlanUav, Position, Telemetry};
use crate::protocol::{RunRow, RunStatus, UavStatus, World};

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
    /// How long to keep trying when the service goes away mid-session (a
    /// restart): the vehicles then follow the plan the resumed session
    /// publishes.
    pub reconnect: Duration,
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

impl From<ClientError> for EmulatorError {
    fn from(e: ClientError) -> Self {
        match e {
            ClientError::Url(u) => EmulatorError::Url(u),
            ClientError::Io(e) => EmulatorError::Io(e),
            ClientError::Http(e) => EmulatorError::Answer(e),
        }
    }
}

/// `GET path`, which must answer 200 with a `T`.
async fn get_ok<T: serde::de::DeserializeOwned>(
    client: &Client,
    path: &str,
) -> Result<T, EmulatorError> {
    let r = client.get(path).await?;
    if r.status != 200 {
        return Err(EmulatorError::Http {
            method: "GET",
            path: path.into(),
            status: r.status,
            body: r.json().to_string(),
        });
    }
    r.parse().map_err(|e| EmulatorError::Answer(e.to_string()))
}

/// The session's mission and the world's seed (the session's unless
/// `--seed` says otherwise).
async fn session_of(client: &Client, o: &Options) -> Result<(Mission, u64), EmulatorError> {
    let row: RunRow = get_ok(client, &format!("/api/runs/{}", o.run)).await?;
    if row.world != World::External {
        return Err(EmulatorError::Answer(format!(
            "run {} is not an external-world session",
            o.run
        )));
    }
    let mission: Mission = get_ok(client, &format!("/api/runs/{}/mission", o.run)).await?;
    let seed = match o.seed {
        Some(s) => s,
        None => u64::try_from(row.seed)
            .map_err(|_| EmulatorError::Answer("the run has no seed".into()))?,
    };
    Ok((mission, seed))
}

/// What `GET .../next` gave.
enum Next {
    Plan(Box<Plan>),
    /// No plan yet: the session is queued or starting.
    Wait,
    /// The session ended with this status.
    Ended(String),
}

/// The latest plan after step `after` (a long poll), or why there is
/// none.
async fn next_plan(client: &Client, run: i64, after: Option<u32>) -> Result<Next, EmulatorError> {
    let path = match after {
        Some(k) => format!("/api/runs/{run}/next?after={k}"),
        None => format!("/api/runs/{run}/next"),
    };
    let r = client.get(&path).await?;
    if r.status == 200 {
        return r
            .parse()
            .map(|p| Next::Plan(Box::new(p)))
            .map_err(|e| EmulatorError::Answer(format!("plan: {e}: {}", r.json())));
    }
    let row: RunRow = get_ok(client, &format!("/api/runs/{run}")).await?;
    Ok(match row.status {
        // Queued, or between the run's start and its first plan.
        RunStatus::Queued | RunStatus::Running => Next::Wait,
        other => Next::Ended(other.to_string()),
    })
}

/// The vehicles as the emulator flies them.
struct Fleet<'a> {
    client: &'a Client,
    o: &'a Options,
    mission: &'a Mission,
    /// The truth: targets and sensing draws as a batch run from the seed.
    truth: Simulation,
    /// Where each vehicle last was.
    at: Vec<Option<Pose>>,
}

impl Fleet<'_> {
    /// Where vehicle `u` flies for `step`, if it reports: its next point,
    /// or where it hovered while silent.
    fn pose(&self, u: &PlanUav, step: u32) -> Option<(usize, Pose)> {
        let i = (u.uav as usize)
            .checked_sub(1)
            .filter(|i| *i < self.at.len())?;
        let quiet = self
            .o
            .silence
            .iter()
            .any(|s| s.uav == u.uav && (s.from..s.to).contains(&step));
        if quiet {
            return None;
        }
        match (u.status, &u.route) {
            (UavStatus::Active, Some(r)) => Some((i, r.next.pose.into())),
            // Silent: it hovered where it last was, and reports again.
            (UavStatus::Silent, _) => self.at[i].map(|p| (i, p)),
            _ => None,
        }
    }

    /// Every reporting vehicle flies to its point of `plan`, senses there
    /// and reports.
    async fn fly(&mut self, plan: &Plan, report: &mut Report) -> Result<(), EmulatorError> {
        let step = plan.step + 1;
        let mut uavs: Vec<&PlanUav> = plan.uavs.iter().collect();
        // Vehicles that rejoin report first: once every active vehicle
        // has reported, the service takes the step.
        uavs.sort_by_key(|u| u.status != UavStatus::Silent);
        for u in uavs {
            let Some((i, pose)) = self.pose(u, step) else {
                continue;
            };
            self.at[i] = Some(pose);
            let detections = self.truth.true_detections(i, pose, step);
            report.detections += detections.len() as u64;
            let (x, y) = self.truth.grid().centre(pose.cx, pose.cy);
            let m = self.mission;
            let body = Telemetry {
                uav: u.uav,
                step,
                t: f64::from(step) * m.dt,
                x: Some(x),
                y: Some(y),
                lat: None,
                lon: None,
                heading: pose.heading,
                altitude: Some(m.vehicle_types[&m.fleet[i].vehicle_type].altitude),
                detections: detections
                    .into_iter()
                    .map(|cell| Position::Cell { cell })
                    .collect(),
                battery: None,
            };
            let path = format!("/api/runs/{}/telemetry", self.o.run);
            match self.client.post_json(&path, &body).await?.status {
                202 => report.reports_accepted += 1,
                _ => report.reports_refused += 1,
            }
        }
        Ok(())
    }
}

/// Flies the session's vehicles until the session ends.
pub async fn run(o: &Options) -> Result<Report, EmulatorError> {
    let client = Client::new(&o.server)?.with_token(o.token.clone());
    let (mission, seed) = session_of(&client, o).await?;
    let truth = mission
        .simulation(seed)
        .map_err(|e| EmulatorError::Mission(e.to_string()))?;
    let mut fleet = Fleet {
        client: &client,
        o,
        mission: &mission,
        truth,
        at: vec![None; mission.fleet.len()],
    };
    let mut report = Report::default();
    let mut after: Option<u32> = None;
    let mut gone: Option<std::time::Instant> = None;
    loop {
        let next = match next_plan(&client, o.run, after).await {
            // The service went away (a restart): keep trying, then follow
            // whatever plan the resumed session publishes.
            Err(EmulatorError::Io(e)) => {
                let since = *gone.get_or_insert_with(std::time::Instant::now);
                if since.elapsed() > o.reconnect {
                    return Err(EmulatorError::Io(e));
                }
                tokio::time::sleep(Duration::from_millis(200)).await;
                after = None;
                continue;
            }
            other => other?,
        };
        gone = None;
        let plan = match next {
            Next::Plan(p) => p,
            Next::Wait => {
                tokio::time::sleep(Duration::from_millis(20)).await;
                continue;
            }
            Next::Ended(status) => {
                report.status = status;
                return Ok(report);
            }
        };
        if after.is_some_and(|k| plan.step <= k) {
            continue; // the long poll ended without a new plan
        }
        after = Some(plan.step);
        if plan.step + 1 > mission.steps() {
            continue; // the session ends with this plan
        }
        match fleet.fly(&plan, &mut report).await {
            // Gone while reporting: the next poll finds out for how long.
            Err(EmulatorError::Io(_)) => continue,
            other => other?,
        }
        report.steps = plan.step + 1;
    }
}
