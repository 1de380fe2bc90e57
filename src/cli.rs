//! The `uavsearch` command line (service spec "One binary, two commands").
//!
//! Each command parses its flags, calls the library and prints; errors come
//! back as [`CliError`] with the field that is wrong, and say by their
//! [`ErrorKind`] which exit status the binary ends with ([`EXIT_STATUS`]).
//!
//! Layout: this file runs the commands; `cli/args.rs` holds the commands
//! and flags as clap parses them, `cli/error.rs` the errors and exit
//! statuses.

mod args;
mod error;

use std::io::Write;
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};

use crate::engine::sim::RunOutput;
use crate::experiment::{self, ExperimentSpec, bench};
use crate::mission::{Mission, MissionError, scenarios};
pub use args::{
    BenchArgs, BenchScaleArgs, Cli, Command, EmulateArgs, ExperimentArgs, ImportArgs, ReportArgs,
    Seeds, ServeArgs, SimulateArgs, Source,
};
pub use error::{CliError, EXIT_STATUS, ErrorKind};
use error::{read_err, write_err};

/// Loads the mission a command names.
pub fn load(source: &Source) -> Result<Mission, CliError> {
    match (&source.scenario, &source.mission) {
        (Some(name), _) => Ok(scenarios::scenario(name)?),
        (None, Some(path)) => {
            let meta = std::fs::metadata(path).map_err(read_err(path))?;
            if meta.len() > crate::mission::limits::MAX_DOCUMENT_BYTES as u64 {
                return Err(MissionError::new("", "mission file is larger than 1 MiB").into());
            }
            let text = std::fs::read_to_string(path).map_err(read_err(path))?;
            Ok(Mission::from_json(&text)?)
        }
        (None, None) => Err(CliError::Usage("give --scenario or --mission".into())),
    }
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), CliError> {
    let text = serde_json::to_string(value).expect("results serialise");
    std::fs::write(path, text).map_err(write_err(path))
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
        Command::BenchScale(a) => bench_scale(a),
        Command::Report(a) => report(a),
        Command::Scenarios { name } => list_scenarios(name),
        Command::Import(a) => import(a),
        Command::Serve(a) => serve(a),
        Command::Emulate(a) => emulate(a),
    }
}

/// The base mission of an import: a built-in scenario's name, else a
/// mission file.
pub fn base_mission(base: &str) -> Result<Mission, CliError> {
    if scenarios::NAMES.contains(&base) {
        return Ok(scenarios::scenario(base)?);
    }
    load(&Source {
        scenario: None,
        mission: Some(base.into()),
    })
}

fn import(a: ImportArgs) -> Result<(), CliError> {
    use crate::mission::import::{self, Format};
    let format: Format = match &a.format {
        Some(f) => f.parse()?,
        None => a
            .file
            .extension()
            .and_then(|e| e.to_str())
            .and_then(Format::of_extension)
            .unwrap_or(Format::GeoJson),
    };
    let base = base_mission(&a.base)?;
    let meta = std::fs::metadata(&a.file).map_err(read_err(&a.file))?;
    if meta.len() > crate::mission::limits::MAX_DOCUMENT_BYTES as u64 {
        return Err(MissionError::new("", "the file is larger than 1 MiB").into());
    }
    let file = std::fs::read(&a.file).map_err(read_err(&a.file))?;
    let mission = import::import(&file, format, &base)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&mission).expect("a mission serialises")
    );
    Ok(())
}

fn list_scenarios(name: Option<String>) -> Result<(), CliError> {
    match name {
        None => {
            for n in scenarios::NAMES {
                let m = scenarios::scenario(n)?;
                println!("{n:20} variants {:?}  {}", m.variant_names(), m.description);
            }
        }
        Some(n) => {
            let doc = scenarios::document(&n).ok_or_else(|| {
                CliError::Input(format!(
                    "unknown scenario {n:?}; built-in: {}",
                    scenarios::NAMES.join(", ")
                ))
            })?;
            println!("{}", serde_json::to_string_pretty(&doc).expect("json"));
        }
    }
    Ok(())
}

fn emulate(a: EmulateArgs) -> Result<(), CliError> {
    let o = crate::emulator::Options {
        server: a.server,
        run: a.run,
        seed: a.seed,
        token: a.token,
        silence: a.silence,
        reconnect: std::time::Duration::from_secs(u64::from(a.reconnect)),
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Runtime(format!("cannot start the runtime: {e}")))?;
    let r = rt.block_on(crate::emulator::run(&o))?;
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
                    CliError::Input(format!(
                        "--cors-origin {o:?}: give scheme://host[:port], without a path"
                    ))
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(t) = &a.tiles {
        let ok = (t.starts_with("http://") || t.starts_with("https://"))
            && ["{z}", "{x}", "{y}"].iter().all(|k| t.contains(k))
            && !t.contains(char::is_whitespace);
        if !ok {
            return Err(CliError::Input(format!(
                "--tiles {t:?}: give an http(s) URL template with {{z}}, {{x}} and {{y}}"
            )));
        }
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Runtime(format!("cannot start the runtime: {e}")))?;
    rt.block_on(async move {
        use crate::server::cluster::{self, Role};
        let db = crate::store::redacted(&a.db);
        let store = crate::store::Store::attach(&a.db, a.db_pool)
            .await
            .map_err(|e| CliError::Runtime(format!("--db {db}: {e}")))?;
        let timing = cluster::Timing {
            lease: std::time::Duration::from_secs_f64(a.lease),
            heartbeat: std::time::Duration::from_secs_f64(a.heartbeat),
            ..cluster::DEFAULT_TIMING
        };
        if a.heartbeat * 3.0 > a.lease {
            return Err(CliError::Input(format!(
                "--heartbeat {} s: give less than a third of --lease ({} s), so that a lease outlives a late heartbeat",
                a.heartbeat, a.lease
            )));
        }
        cluster::check_role(&store, a.role, timing.lease)
            .await
            .map_err(|e| CliError::Input(format!("--role {}: {e}", a.role.as_str())))?;
        if a.role == Role::All {
            store
                .interrupt_unfinished()
                .await
                .map_err(|e| CliError::Runtime(format!("--db {db}: {e}")))?;
        }
        // A worker listens only on its health port, if it has one.
        let addr = match a.role {
            Role::Worker => a.health_addr.clone(),
            _ => Some(a.addr.clone()),
        };
        let listener = match &addr {
            Some(addr) => Some(crate::server::bind(addr).await.map_err(|e| {
                let flag = if a.role == Role::Worker { "--health-addr" } else { "--addr" };
                let message = format!("{flag} {addr}: {e}");
                // Not an address at all, rather than one that cannot be bound.
                if e.kind() == std::io::ErrorKind::InvalidInput {
                    CliError::Input(message)
                } else {
                    CliError::Runtime(message)
                }
            })?),
            None => None,
        };
        let mut state = crate::server::AppState::new(store, workers, a.token)
            .with_cors(cors)
            .with_tiles(a.tiles.clone())
            .with_live_sessions(a.live_sessions as usize)
            .with_role(a.role);
        if state.store.is_shared() {
            let id = cluster::join(&state, a.role, timing)
                .await
                .map_err(|e| CliError::Runtime(format!("--db {db}: {e}")))?;
            state.member = Some(id);
            if a.role == Role::Api {
                let heard = cluster::follow(&state)
                    .await
                    .map_err(|e| CliError::Runtime(format!("--db {db}: {e}")))?;
                state.news = Some(heard.news);
                state.replies = Some(heard.replies);
            }
        }
        let local = match &listener {
            Some(l) => Some(l.local_addr().map_err(|e| CliError::Runtime(e.to_string()))?),
            None => None,
        };
        let at = local.map_or("no HTTP".to_string(), |l| format!("http://{l}"));
        tracing::info!(%at, %db, role = a.role.as_str(), workers, live_sessions = a.live_sessions, "serving");
        eprintln!(
            "uavsearch {} on {at} (database {db}, {}{})",
            if a.role == Role::Worker { "working" } else { "serving" },
            state.store.backend(),
            state.member.as_deref().map_or(String::new(), |m| format!(", member {m}"))
        );
        if a.role == Role::All && !a.no_auto_resume {
            let resumed = crate::server::routes::resume_interrupted(&state).await;
            if !resumed.is_empty() {
                eprintln!("resumed interrupted live sessions {resumed:?}");
            }
        }
        if let (Some(days), true) = (a.retain_days, a.role != Role::Worker) {
            use crate::server::retention;
            let closing = state.closing.subscribe();
            retention::spawn(state.store.clone(), days, retention::INTERVAL, closing);
        }
        let signal = crate::server::shutdown_signal();
        let served = match (listener, a.role) {
            (Some(l), Role::Worker) => {
                let router = crate::server::health_app(state.clone());
                crate::server::serve_router(l, state, router, signal).await
            }
            (Some(l), _) => crate::server::serve(l, state, signal).await,
            (None, _) => {
                crate::server::work(state, signal).await;
                Ok(())
            }
        };
        served.map_err(|e| CliError::Runtime(format!("server: {e}")))
    })
}

fn simulate(a: SimulateArgs) -> Result<(), CliError> {
    let mission = load(&a.source)?;
    let m = experiment::resolve(&mission, a.variant.as_deref(), a.duration)?;
    let started = std::time::Instant::now();
    let pb = bar(m.steps() as u64);
    let sim = m.simulation(a.seed)?;
    // Moving areas' positions go into --out, one list per record.
    let track_areas = a.out.is_some() && sim.world().areas.iter().any(|a| !a.is_static());
    let mut areas = Vec::new();
    let mut note_areas = |sim: &crate::engine::sim::Simulation| {
        if track_areas {
            areas.push(crate::server::frame::areas(sim));
        }
    };
    note_areas(&sim);
    let out = sim.run_observed(|sim| {
        note_areas(sim);
        if sim.step_index() % 50 == 0 {
            pb.set_position(sim.step_index() as u64);
        }
    });
    pb.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    print_summary(&m, a.variant.as_deref(), a.seed, &out, wall);
    if let Some(p) = &a.csv {
        std::fs::write(p, crate::server::export::series_csv(&out.series)).map_err(write_err(p))?;
    }
    if let Some(p) = &a.out {
        let doc = crate::protocol::RunDocument {
            areas,
            ..crate::protocol::RunDocument::from(out)
        };
        write_json(p, &doc)?;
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
            .map_err(|e| CliError::Runtime(format!("--threads: {e}")))?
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
    let max_runs = experiment::Limits::LOCAL.runs;
    if a.seeds.runs == 0 || a.seeds.runs > max_runs {
        return Err(CliError::Input(format!(
            "--runs must lie in 1..={max_runs}"
        )));
    }
    let spec = crate::report::ReportSpec {
        mission,
        source,
        runs: a.seeds.runs,
        seed_base: a.seeds.seed_base,
        duration: a.seeds.duration,
    };
    let pb = bar(crate::report::runs_total(&spec)? as u64);
    let started = std::time::Instant::now();
    let html = on_threads(a.seeds.threads, || {
        crate::report::build(&spec, &|| pb.inc(1))
    })??;
    pb.finish_and_clear();
    std::fs::write(&a.out, html).map_err(write_err(&a.out))?;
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

fn bench_scale(a: BenchScaleArgs) -> Result<(), CliError> {
    use crate::experiment::scale::{self, Size};
    let sizes = a
        .sizes
        .iter()
        .map(|s| s.parse::<Size>().map_err(CliError::Input))
        .collect::<Result<Vec<_>, _>>()?;
    if sizes.is_empty() {
        return Err(CliError::Input("--sizes names no size".into()));
    }
    if let Some(dir) = &a.missions {
        for size in &sizes {
            let mission = scale::mission(*size, a.duration, a.seed, &a.planner)?;
            let path = dir.join(format!("scale-{}x{}.json", size.uavs, size.cells));
            write_json(&path, &mission)?;
            println!("{}", path.display());
        }
        return Ok(());
    }
    let pb = bar(0);
    let out = scale::run(&sizes, a.duration, a.seed, &a.planner, &|k, step, total| {
        if step == 1 {
            pb.set_length(total as u64);
            pb.set_message(format!("{} UAVs, {} cells", sizes[k].uavs, sizes[k].cells));
        }
        pb.set_position(step as u64);
    })?;
    pb.finish_and_clear();
    println!(
        "bench-scale: {} s simulated per size, seed {}, planner {}, one thread",
        a.duration, a.seed, a.planner
    );
    println!(
        "{:>5} {:>9} {:>6} {:>9} {:>8} {:>9} {:>10} {:>10} {:>7}",
        "UAVs", "cells", "steps", "wall s", "steps/s", "x real", "peak MiB", "B/cell/map", "found"
    );
    for r in &out.rows {
        let peak = r.peak_bytes.map_or("-".to_string(), |b| {
            format!("{:.0}", b as f64 / (1 << 20) as f64)
        });
        println!(
            "{:>5} {:>9} {:>6} {:>9.1} {:>8.1} {:>9.1} {:>10} {:>10} {:>3}/{:<3}",
            r.uavs,
            r.cells,
            r.steps,
            r.wall_s,
            r.steps_per_s,
            r.real_time_factor,
            peak,
            r.map_bytes_per_cell,
            r.targets_found,
            r.targets_total
        );
    }
    if let Some(p) = &a.out {
        write_json(p, &out)?;
    }
    Ok(())
}

fn bench_decision(a: BenchArgs) -> Result<(), CliError> {
    let mut spec = bench::BenchSpec::paper(&a.variant)?;
    spec.repeats = a.repeats.max(1);
    spec.as_paper_mpc = a.as_mpc;
    if let Some(m) = a.horizons.iter().find(|m| !(1..=12).contains(*m)) {
        return Err(CliError::Input(format!(
            "--horizons must lie in 1..=12 (got {m})"
        )));
    }
    let max_jump = crate::engine::motion::MAX_JUMP;
    if let Some(j) = a.jumps.iter().find(|j| !(1..=max_jump).contains(*j)) {
        return Err(CliError::Input(format!(
            "--jumps must lie in 1..={max_jump} (got {j})"
        )));
    }
    let known = &crate::experiment::bench::SOLVERS;
    if a.solvers.is_empty() {
        return Err(CliError::Input(format!(
            "--solvers must name at least one of {}",
            known.join(", ")
        )));
    }
    if let Some(s) = a.solvers.iter().find(|s| !known.contains(&s.as_str())) {
        return Err(CliError::Input(format!(
            "--solvers: unknown solver {s:?} (known: {})",
            known.join(", ")
        )));
    }
    spec.horizons = a.horizons;
    spec.jumps = a.jumps;
    spec.solvers = a.solvers;
    let pb = bar((spec.solvers.len() * spec.horizons.len() * spec.jumps.len()) as u64);
    let out = bench::run(&spec, &|done, _| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    println!(
        "decision time (ms) on paper-homogeneous {} mid-mission states, expert systems off{}",
        a.variant,
        if a.as_mpc {
            ", solved by the paper's MPC"
        } else {
            ""
        }
    );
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
