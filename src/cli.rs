//! The `uavsearch` command line (service spec "One binary, two commands").
//!
//! Each command parses its flags, calls the library and prints; errors come
//! back as [`CliError`] with the field that is wrong.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crate::engine::sim::{RunOutput, RunTiming};
use crate::experiment::{self, ExperimentSpec, bench};
use crate::mission::{Mission, MissionError, scenarios};

/// What went wrong in a command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("invalid mission: {0}")]
    Mission(#[from] MissionError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}")]
    Usage(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| CliError::Io {
        path: path.display().to_string(),
        source,
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "uavsearch",
    version,
    about = "Cooperative search by heterogeneous UAV fleets"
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
    /// A self-contained HTML report: the paper's figures, the baselines
    /// and the solvers, each plot with a reading of what it shows.
    Report(ReportArgs),
    /// List the built-in scenarios, or print one as JSON.
    Scenarios { name: Option<String> },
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
}

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// SQLite database file (created and migrated at start).
    #[arg(long, default_value = "uavsearch.db")]
    pub db: PathBuf,
    /// Runs that simulate at once (default: the number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// When set, every /api call needs `Authorization: Bearer TOKEN`.
    #[arg(long)]
    pub token: Option<String>,
    /// Allow cross-origin requests from this origin (repeatable, e.g.
    /// `--cors-origin https://ops.example.org`); CORS is off without it.
    #[arg(long = "cors-origin", value_name = "ORIGIN")]
    pub cors_origins: Vec<String>,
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
    /// Write the summary, series and events as JSON.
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
}

/// Loads the mission a command names.
pub fn load(source: &Source) -> Result<Mission, CliError> {
    match (&source.scenario, &source.mission) {
        (Some(name), _) => Ok(scenarios::scenario(name)?),
        (None, Some(path)) => {
            let meta = std::fs::metadata(path).map_err(io_err(path))?;
            if meta.len() > crate::mission::limits::MAX_DOCUMENT_BYTES as u64 {
                return Err(MissionError::new("", "mission file is larger than 1 MiB").into());
            }
            let text = std::fs::read_to_string(path).map_err(io_err(path))?;
            Ok(Mission::from_json(&text)?)
        }
        (None, None) => Err(CliError::Usage("give --scenario or --mission".into())),
    }
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), CliError> {
    let text = serde_json::to_string(value).expect("results serialise");
    std::fs::write(path, text).map_err(io_err(path))
}

fn bar(len: u64) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Experiment(a) => experiment(a),
        Command::BenchDecision(a) => bench_decision(a),
        Command::Report(a) => report(a),
        Command::Scenarios { name } => {
            match name {
                None => {
                    for n in scenarios::NAMES {
                        let m = scenarios::scenario(n)?;
                        println!("{n:20} variants {:?}  {}", m.variant_names(), m.description);
                    }
                }
                Some(n) => {
                    let doc = scenarios::document(&n).ok_or_else(|| {
                        CliError::Usage(format!(
                            "unknown scenario {n:?}; built-in: {}",
                            scenarios::NAMES.join(", ")
                        ))
                    })?;
                    println!("{}", serde_json::to_string_pretty(&doc).expect("json"));
                }
            }
            Ok(())
        }
        Command::Serve(a) => serve(a),
        Command::Emulate(a) => emulate(a),
    }
}

fn emulate(a: EmulateArgs) -> Result<(), CliError> {
    let o = crate::emulator::Options {
        server: a.server,
        run: a.run,
        seed: a.seed,
        token: a.token,
        silence: a.silence,
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Usage(format!("cannot start the runtime: {e}")))?;
    let r = rt
        .block_on(crate::emulator::run(&o))
        .map_err(|e| CliError::Usage(e.to_string()))?;
    println!(
        "run {}: {} steps flown, {} reports accepted, {} refused, {} detections; session {}",
        o.run, r.steps, r.reports_accepted, r.reports_refused, r.detections, r.status
    );
    Ok(())
}

fn serve(a: ServeArgs) -> Result<(), CliError> {
    let workers = a
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .clamp(1, 256);
    let cors = a
        .cors_origins
        .iter()
        .map(|o| {
            let ok = (o.starts_with("http://") || o.starts_with("https://"))
                && !o.ends_with('/')
                && !o.contains(char::is_whitespace);
            ok.then(|| axum::http::HeaderValue::from_str(o).ok())
                .flatten()
                .ok_or_else(|| {
                    CliError::Usage(format!(
                        "--cors-origin {o:?}: give scheme://host[:port], without a path"
                    ))
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Usage(format!("cannot start the runtime: {e}")))?;
    rt.block_on(async move {
        let store = crate::store::Store::open(&a.db)
            .await
            .map_err(|e| CliError::Usage(format!("{}: {e}", a.db.display())))?;
        let listener = crate::server::bind(&a.addr)
            .await
            .map_err(|e| CliError::Usage(format!("--addr {}: {e}", a.addr)))?;
        let local = listener
            .local_addr()
            .map_err(|e| CliError::Usage(e.to_string()))?;
        tracing::info!(%local, db = %a.db.display(), workers, "serving");
        eprintln!(
            "uavsearch serving on http://{local} (database {})",
            a.db.display()
        );
        let state = crate::server::AppState::new(store, workers, a.token).with_cors(cors);
        crate::server::serve(listener, state, crate::server::shutdown_signal())
            .await
            .map_err(|e| CliError::Usage(format!("server: {e}")))
    })
}

fn simulate(a: SimulateArgs) -> Result<(), CliError> {
    let mission = load(&a.source)?;
    let m = experiment::resolve(&mission, a.variant.as_deref(), a.duration)?;
    let started = std::time::Instant::now();
    let sim = m.simulation(a.seed)?;
    let steps = m.steps();
    let pb = bar(steps as u64);
    let mut sim = sim;
    let mut series = vec![sim.last_record().clone()];
    let mut decision_ms = vec![sim.decision_ms()];
    let mut events = Vec::new();
    while !sim.is_finished() {
        let r = sim.step();
        series.push(r.record);
        decision_ms.push(r.decision_ms);
        events.extend(r.events);
        if sim.step_index() % 50 == 0 {
            pb.set_position(sim.step_index() as u64);
        }
    }
    pb.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let out = RunOutput {
        summary: sim.summary(),
        series,
        events,
        timing: RunTiming {
            decision_ms,
            times: sim.decision_times(),
        },
    };
    print_summary(&m, a.variant.as_deref(), a.seed, &out, wall);
    if let Some(p) = &a.csv {
        std::fs::write(p, crate::server::export::series_csv(&out.series)).map_err(io_err(p))?;
    }
    if let Some(p) = &a.out {
        write_json(p, &crate::protocol::RunDocument::from(out))?;
    }
    Ok(())
}

fn fmt_time(t: Option<f64>) -> String {
    t.map_or("-".into(), |t| format!("{t:.0} s"))
}

fn print_summary(m: &Mission, variant: Option<&str>, seed: u64, out: &RunOutput, wall: f64) {
    let s = &out.summary;
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "{} {} seed {seed}: {} s simulated in {wall:.2} s wall",
        m.name,
        variant.unwrap_or("base"),
        s.duration
    );
    let _ = writeln!(
        o,
        "  targets found   {}/{}  first {}  all {}",
        s.targets_found,
        s.targets_total,
        fmt_time(s.time_first_found),
        fmt_time(s.time_all_found)
    );
    let _ = writeln!(
        o,
        "  uncertainty     final {:.3}  area under curve {:.1} s  coverage {:.1}%",
        s.final_uncertainty,
        s.uncertainty_auc,
        100.0 * s.final_coverage
    );
    let _ = writeln!(
        o,
        "  residual prob.  {:.3}   false confirmations {}",
        s.final_residual_probability, s.false_confirmations
    );
    let _ = writeln!(
        o,
        "  messages        {} delivered, {} bytes sent",
        s.messages, s.bytes_sent
    );
    let _ = writeln!(
        o,
        "  safety          {} constraint violations, {} near misses, {} steps without a feasible plan",
        s.constraint_violations, s.near_misses, s.no_feasible_plan
    );
    let _ = writeln!(
        o,
        "  decisions       mean {:.3} ms, max {:.3} ms",
        out.timing.times.decision_ms_mean, out.timing.times.decision_ms_max
    );
}

/// Runs `work` on a pool of `threads` workers (default: rayon's global
/// pool, one per core).
fn on_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> Result<T, CliError> {
    Ok(match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| CliError::Usage(format!("--threads: {e}")))?
            .install(work),
        None => work(),
    })
}

fn report(a: ReportArgs) -> Result<(), CliError> {
    let mission = load(&a.source)?;
    let source = match (&a.source.scenario, &a.source.mission) {
        (Some(s), _) => format!("--scenario {s}"),
        (None, Some(p)) => format!("--mission {}", p.display()),
        (None, None) => unreachable!("clap requires one source"),
    };
    if a.seeds.runs == 0 || a.seeds.runs > experiment::MAX_RUNS {
        return Err(CliError::Usage(format!(
            "--runs must lie in 1..={}",
            experiment::MAX_RUNS
        )));
    }
    let spec = crate::report::ReportSpec {
        mission,
        source,
        runs: a.seeds.runs,
        seed_base: a.seeds.seed_base,
        duration: a.seeds.duration,
    };
    let pb = bar(crate::report::runs_total(&spec).map_err(CliError::Usage)? as u64);
    let started = std::time::Instant::now();
    let html = on_threads(a.seeds.threads, || {
        crate::report::build(&spec, &|| pb.inc(1))
    })?
    .map_err(CliError::Usage)?;
    pb.finish_and_clear();
    std::fs::write(&a.out, html).map_err(|source| CliError::Io {
        path: a.out.display().to_string(),
        source,
    })?;
    println!(
        "{}: report written in {:.1} s wall",
        a.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn experiment(a: ExperimentArgs) -> Result<(), CliError> {
    let mission = load(&a.source)?;
    let variants = if a.variants.is_empty() {
        mission.variant_names()
    } else {
        a.variants.clone()
    };
    let spec = ExperimentSpec {
        mission,
        variants,
        runs: a.seeds.runs,
        seed_base: a.seeds.seed_base,
        duration: a.seeds.duration,
        paired: a.paired.clone(),
    };
    let total = spec.runs * spec.variants.len().max(1);
    let pb = bar(total as u64);
    let started = std::time::Instant::now();
    let out = on_threads(a.seeds.threads, || experiment::run(&spec, &|| pb.inc(1)))??;
    pb.finish_and_clear();
    println!(
        "{}: {} runs per variant, seeds {}..{}, {} s each, {:.1} s wall",
        out.mission,
        out.runs,
        out.seed_base,
        out.seed_base + out.runs as u64 - 1,
        out.duration,
        started.elapsed().as_secs_f64()
    );
    println!("{}", experiment_table(&out));
    if let Some(p) = &a.out {
        write_json(p, &out)?;
    }
    Ok(())
}

fn est(e: &experiment::Estimate, digits: usize) -> String {
    format!("{:.d$} [{:.d$}, {:.d$}]", e.mean, e.lo, e.hi, d = digits)
}

/// The experiment's summary table.
pub fn experiment_table(out: &experiment::ExperimentOutput) -> String {
    let mut s = format!(
        "{:<17} {:<22} {:<22} {:<24} {:<24} {:<24} {:<20}\n",
        "variant",
        "all found",
        "all within 300 s",
        "time all found (s)",
        "uncertainty AUC (s)",
        "POS AUC (s)",
        "targets found"
    );
    for v in &out.variants {
        let m = &v.summary;
        s.push_str(&format!(
            "{:<17} {:<22} {:<22} {:<24} {:<24} {:<24} {:<20}\n",
            v.name,
            est(&m.all_found_share, 2),
            est(&m.all_found_within_300s_share, 2),
            est(&m.time_all_found_mean, 0),
            est(&m.uncertainty_auc_mean, 0),
            est(&m.pos_auc_mean, 0),
            est(&m.targets_found_mean, 1),
        ));
    }
    for p in &out.paired {
        s.push_str(&format!(
            "\n{} - {} (paired, same seeds): time all found {} s, ratio {}; POS AUC {} s; uncertainty AUC {} s; targets found {}",
            p.a,
            p.b,
            est(&p.time_all_found_diff, 0),
            est(&p.time_all_found_ratio, 2),
            est(&p.pos_auc_diff, 0),
            est(&p.uncertainty_auc_diff, 0),
            est(&p.targets_found_diff, 2),
        ));
    }
    s
}

fn bench_decision(a: BenchArgs) -> Result<(), CliError> {
    let mut spec = bench::BenchSpec::paper()?;
    spec.repeats = a.repeats.max(1);
    if a.horizons.iter().any(|m| !(1..=12).contains(m)) {
        return Err(CliError::Usage("--horizons must lie in 1..=12".into()));
    }
    if a.jumps
        .iter()
        .any(|j| !(1..=crate::engine::motion::MAX_JUMP).contains(j))
    {
        return Err(CliError::Usage("--jumps must lie in 1..=32".into()));
    }
    spec.horizons = a.horizons;
    spec.jumps = a.jumps;
    let pb = bar((2 * spec.horizons.len() * spec.jumps.len()) as u64);
    let out = bench::run(&spec, &|done, _| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    println!("decision time (ms) on paper-homogeneous mid-mission states, expert systems off");
    println!(
        "{:<6} {:>3} {:>3} {:>11} {:>10} {:>9} {:>8} {:>8}",
        "solver", "m", "j", "median ms", "max ms", "gap", "reduced", "samples"
    );
    for r in &out.rows {
        println!(
            "{:<6} {:>3} {:>3} {:>11.3} {:>10.3} {:>9.5} {:>8} {:>8}",
            r.solver, r.m, r.j, r.median_ms, r.max_ms, r.gap, r.reduced, r.samples
        );
    }
    if let Some(p) = &a.out {
        write_json(p, &out)?;
    }
    Ok(())
}
