//! The commands and their flags, as clap parses them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use super::EXIT_STATUS;

#[derive(Parser, Debug)]
#[command(
    name = "uavsearch",
    version,
    about = "Cooperative search by heterogeneous UAV fleets",
    after_help = EXIT_STATUS
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one mission and print a summary.
    Simulate(SimulateArgs),
    /// Monte Carlo comparison of variants over seeds (paper Figs. 21-22).
    Experiment(ExperimentArgs),
    /// Decision time by horizon and jump value for both solvers (Fig. 23).
    BenchDecision(BenchArgs),
    /// Wall time, steps per second and peak memory as fleets and areas
    /// grow (6 UAVs on 80k cells, 32 on 250k, 100 on 1M by default).
    BenchScale(BenchScaleArgs),
    /// A self-contained HTML report: the paper's figures, the baselines
    /// and the solvers, each plot with a reading of what it shows.
    Report(ReportArgs),
    /// List the built-in scenarios, or print one as JSON.
    Scenarios { name: Option<String> },
    /// A mission document from a map file (GeoJSON), completed from a base
    /// mission; printed as JSON.
    Import(ImportArgs),
    /// Start the HTTP service.
    Serve(ServeArgs),
    /// Fly an external-world session's vehicles in a simulated world
    /// (software in the loop), following the service's plans.
    Emulate(EmulateArgs),
}

#[derive(Args, Debug)]
pub struct EmulateArgs {
    /// The service, http://HOST:PORT.
    #[arg(long)]
    pub server: String,
    /// The session (a run with "world": "external").
    #[arg(long)]
    pub run: i64,
    /// Seed of the simulated world (true targets, sensing); default the
    /// session's.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Bearer token of the service.
    #[arg(long)]
    pub token: Option<String>,
    /// Keep a vehicle quiet for steps FROM..TO: UAV:FROM:TO (repeatable).
    #[arg(long, value_name = "UAV:FROM:TO")]
    pub silence: Vec<crate::emulator::Silence>,
    /// Seconds to keep trying when the service goes away mid-session (a
    /// restart); the vehicles then follow the resumed session's plans.
    #[arg(long, default_value_t = 30, value_name = "SECONDS")]
    pub reconnect: u32,
}

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// The database: a SQLite file (created and migrated at start) or a
    /// PostgreSQL URL, postgres://USER[:PASSWORD]@HOST[:PORT]/DATABASE
    /// (migrated at start; the database must exist).
    #[arg(long, default_value = "uavsearch.db", value_name = "PATH|URL")]
    pub db: String,
    /// Connections kept to PostgreSQL (SQLite keeps one writer and four
    /// readers whatever this says).
    #[arg(long, default_value_t = crate::store::DEFAULT_POOL, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub db_pool: u32,
    /// What this process does: all (accept and simulate; the one process
    /// of its database), api (REST, WebSocket and dashboard; never
    /// simulates) or worker (claims and simulates runs; no HTTP besides
    /// --health-addr). api and worker need PostgreSQL.
    #[arg(long, value_enum, default_value_t = crate::server::cluster::Role::All)]
    pub role: crate::server::cluster::Role,
    /// Seconds a worker's claim holds without a heartbeat; past it another
    /// worker takes the run over and resumes it.
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS", value_parser = parse_lease)]
    pub lease: f64,
    /// Seconds between a process's heartbeats (a worker renews its leases
    /// with them); less than a third of --lease.
    #[arg(long, default_value_t = 2.0, value_name = "SECONDS", value_parser = parse_lease)]
    pub heartbeat: f64,
    /// A worker's health port: GET /api/health there, nothing else.
    #[arg(long, value_name = "ADDR")]
    pub health_addr: Option<String>,
    /// Runs that simulate at once (default: the number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Live runs (simulated or external) admitted at once, besides the
    /// workers' batch work; beyond it POST /api/runs answers 429.
    #[arg(long, default_value_t = crate::server::limits::LIVE_SESSIONS as u32,
          value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub live_sessions: u32,
    /// When set, every /api call needs `Authorization: Bearer TOKEN`.
    #[arg(long)]
    pub token: Option<String>,
    /// Allow cross-origin requests from this origin (repeatable, e.g.
    /// `--cors-origin https://ops.example.org`); CORS is off without it.
    #[arg(long = "cors-origin", value_name = "ORIGIN")]
    pub cors_origins: Vec<String>,
    /// A base map under the dashboard's map on geographic missions: a
    /// tile URL template in Web Mercator (XYZ), e.g.
    /// https://tile.openstreetmap.org/{z}/{x}/{y}.png (off by default; the
    /// browser fetches the tiles, mind the provider's usage policy).
    #[arg(long, value_name = "URL_TEMPLATE")]
    pub tiles: Option<String>,
    /// Do not resume interrupted live sessions at start (by default they
    /// carry on by themselves, external-world sessions first).
    #[arg(long)]
    pub no_auto_resume: bool,
    /// Delete finished batch runs (done, failed, cancelled) that finished
    /// more than DAYS days ago: at start, then hourly. Off unless given.
    #[arg(long, value_name = "DAYS", value_parser = parse_retain_days)]
    pub retain_days: Option<u32>,
}

/// `--lease`, `--heartbeat`: seconds, from 0.1 to 3600.
fn parse_lease(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (0.1..=3600.0).contains(&v) => Ok(v),
        _ => Err("give seconds from 0.1 to 3600".into()),
    }
}

/// `--retain-days`: a whole number of days, at least 1.
fn parse_retain_days(s: &str) -> Result<u32, String> {
    let max = crate::server::retention::MAX_DAYS;
    match s.trim().parse::<u32>() {
        Ok(d) if (1..=max).contains(&d) => Ok(d),
        _ => Err(format!("give a whole number of days from 1 to {max}")),
    }
}

/// Which mission.
#[derive(Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct Source {
    /// A built-in scenario.
    #[arg(long)]
    pub scenario: Option<String>,
    /// A mission document (JSON).
    #[arg(long)]
    pub mission: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub source: Source,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub variant: Option<String>,
    /// Override the mission's duration, seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Write the summary, series and events as JSON (with where the denied
    /// areas were at every step, when one moves).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the per-step series as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub source: Source,
    /// Comma-separated variant names (default: every variant, or the
    /// mission itself when it has none).
    #[arg(long, value_delimiter = ',')]
    pub variants: Vec<String>,
    #[command(flatten)]
    pub seeds: Seeds,
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Compare two variants seed by seed, `A:B` (repeatable).
    #[arg(long, value_parser = parse_pair)]
    pub paired: Vec<(String, String)>,
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    match s.split_once(':') {
        Some((a, b)) if !a.is_empty() && !b.is_empty() => Ok((a.to_string(), b.to_string())),
        _ => Err(format!("expected A:B (two variant names), not {s:?}")),
    }
}

/// The Monte Carlo runs of `experiment` and `report`.
#[derive(Args, Debug)]
pub struct Seeds {
    /// Runs per variant.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Seeds are seed_base .. seed_base + runs - 1.
    #[arg(long, default_value_t = 0)]
    pub seed_base: u64,
    #[arg(long)]
    pub duration: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Args, Debug)]
pub struct ReportArgs {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub seeds: Seeds,
    #[arg(long, default_value = "report.html")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct BenchScaleArgs {
    /// Comma-separated sizes, UAVSxCELLS.
    #[arg(long, value_delimiter = ',', default_values_t = crate::experiment::scale::Size::ISSUE.map(|s| format!("{}x{}", s.uavs, s.cells)).to_vec())]
    pub sizes: Vec<String>,
    /// Simulated seconds of each run.
    #[arg(long, default_value_t = 3600.0)]
    pub duration: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The rotors' planner: `mpc` (the paper's, the README's table),
    /// `guided_mpc` (new missions' default), `hedac`, ...
    #[arg(long, default_value = "mpc")]
    pub planner: String,
    /// Write the table as JSON.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write each size's mission document into this directory
    /// (`scale-UAVSxCELLS.json`) and run nothing: the missions of the
    /// service's measurement (`web/tests/fleet-bench.mjs`).
    #[arg(long)]
    pub missions: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Solves of each state per cell.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Comma-separated horizons.
    #[arg(long, value_delimiter = ',', default_values_t = vec![4, 6, 8, 10, 12])]
    pub horizons: Vec<usize>,
    /// Comma-separated jump values.
    #[arg(long, value_delimiter = ',', default_values_t = vec![2, 4, 8, 12])]
    pub jumps: Vec<i32>,
    /// The variant of paper-homogeneous whose states and planner are
    /// timed: `S1` (the paper's MPC) or `guided` (the guided MPC, its
    /// potential read by every predicted state).
    #[arg(long, default_value = "S1")]
    pub variant: String,
    /// Time the paper's MPC on the variant's states instead of its own
    /// planner: with `--variant guided`, both planners on the same states.
    #[arg(long)]
    pub as_mpc: bool,
    /// Comma-separated solvers to time: `exact`, `ga` or both.
    #[arg(long, value_delimiter = ',', default_values_t = vec!["exact".to_string(), "ga".to_string()])]
    pub solvers: Vec<String>,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    /// The file: a GeoJSON FeatureCollection, a QGroundControl .plan, a
    /// KML document, or a raster prior (GeoTIFF, Esri ASCII grid) for the
    /// base mission (see the README's "Imports").
    pub file: PathBuf,
    /// geojson, plan, kml, geotiff or ascii (default: from the file's
    /// extension: .geojson/.json, .plan, .kml, .tif/.tiff, .asc; else
    /// geojson).
    #[arg(long)]
    pub format: Option<String>,
    /// What the file does not say (vehicle types, sensing, comms,
    /// duration, cell): a built-in scenario's name or a mission file.
    #[arg(long, default_value = "paper-homogeneous")]
    pub base: String,
}
