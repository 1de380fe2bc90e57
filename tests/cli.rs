//! The `uavsearch` binary, run as a user runs it.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uavsearch"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("uavsearch-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `cmd` (which writes `--out path`) to success and reads what it
/// wrote.
fn written_json(cmd: &mut Command, path: &std::path::Path) -> serde_json::Value {
    let out = cmd.arg("--out").arg(path).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn simulate_writes_json_and_csv_and_prints_a_summary() {
    let dir = scratch("simulate");
    let (json, csv) = (dir.join("run.json"), dir.join("steps.csv"));
    let out = bin()
        .args([
            "simulate",
            "--scenario",
            "paper-homogeneous",
            "--variant",
            "S3",
            "--seed",
            "3",
            "--duration",
            "60",
        ])
        .arg("--out")
        .arg(&json)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("targets found") && text.contains("seed 3"),
        "{text}"
    );
    let run: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for key in [
        "targets_total",
        "targets_found",
        "time_first_found",
        "time_all_found",
        "final_uncertainty",
        "uncertainty_auc",
        "messages",
        "bytes_sent",
        "constraint_violations",
        "near_misses",
        "decision_ms_mean",
        "decision_ms_max",
    ] {
        assert!(run["summary"].get(key).is_some(), "summary.{key}");
    }
    let series = run["series"].as_array().unwrap();
    assert_eq!(series.len(), 61);
    for key in [
        "t",
        "uncertainty",
        "residual_probability",
        "targets_found",
        "coverage",
        "uavs",
    ] {
        assert!(series[10].get(key).is_some(), "series.{key}");
    }
    let uav = &series[10]["uavs"][4];
    for key in [
        "id",
        "type",
        "x",
        "y",
        "heading",
        "j",
        "m",
        "active",
        "uncertainty",
        "residual_probability",
    ] {
        assert!(uav.get(key).is_some(), "uavs.{key}");
    }
    assert_eq!(uav["type"], "fixed_wing");
    // paper-homogeneous's areas stay where the mission puts them.
    assert!(run.get("areas").is_none());
    let csv = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 62);
    assert!(lines[0].starts_with("step,t,uncertainty,residual_probability"));
    assert_eq!(lines[0].split(',').count(), lines[5].split(',').count());
}

#[test]
fn simulate_out_holds_where_moving_areas_were_at_every_record() {
    let dir = scratch("areas");
    let json = dir.join("run.json");
    let run = written_json(
        bin()
            .args(["simulate", "--scenario", "paper-dynamic", "--variant", "S1"])
            .args(["--seed", "4", "--duration", "40"]),
        &json,
    );
    let series = run["series"].as_array().unwrap();
    let areas = run["areas"].as_array().unwrap();
    assert_eq!(areas.len(), series.len());
    // The engine's own world, stepped to each record's time.
    let mission = uavsearch::mission::scenarios::scenario("paper-dynamic").unwrap();
    let m = uavsearch::experiment::resolve(&mission, Some("S1"), Some(40.0)).unwrap();
    let sim = m.simulation(4).unwrap();
    let world = &sim.world().areas;
    let cm = |v: f64| (v * 100.0).round() / 100.0;
    for (record, at) in series.iter().zip(areas) {
        let t = record["t"].as_f64().unwrap();
        let at = at.as_array().unwrap();
        assert_eq!(at.len(), world.len(), "t = {t}");
        for (a, truth) in at.iter().zip(world) {
            assert_eq!(a["id"], truth.id);
            let shape = &a["shape"];
            match truth.geometry_at(t) {
                uavsearch::engine::threat::Geometry::Circle { x, y, radius } => {
                    assert_eq!(shape["kind"], "circle", "area {}", truth.id);
                    for (k, v) in [("x", x), ("y", y), ("radius", radius)] {
                        assert_eq!(
                            shape[k].as_f64(),
                            Some(cm(v)),
                            "area {} {k} at {t}",
                            truth.id
                        );
                    }
                }
                uavsearch::engine::threat::Geometry::Polygon { points } => {
                    let got: Vec<[f64; 2]> =
                        serde_json::from_value(shape["points"].clone()).unwrap();
                    let want: Vec<[f64; 2]> = points.iter().map(|p| [cm(p[0]), cm(p[1])]).collect();
                    assert_eq!(got, want, "area {} at {t}", truth.id);
                }
            }
        }
    }
    // They moved: the first record's areas are not the last one's.
    assert_ne!(areas[0], areas[areas.len() - 1]);
}

#[test]
fn experiment_writes_mean_curves_and_summaries() {
    let dir = scratch("experiment");
    let json = dir.join("exp.json");
    let out = bin()
        .args([
            "experiment",
            "--scenario",
            "paper-homogeneous",
            "--variants",
            "S1,S2",
            "--runs",
            "2",
            "--seed-base",
            "4",
            "--duration",
            "30",
        ])
        .arg("--out")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("S1") && text.contains("S2") && text.contains("seeds 4..5"),
        "{text}"
    );
    let exp: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let v = &exp["variants"][1];
    assert_eq!(v["name"], "S2");
    assert_eq!(v["runs"], 2);
    let step = &v["mean_series"][30];
    assert_eq!(step["t"], 30.0);
    for key in ["uncertainty", "residual_probability", "targets_found"] {
        let e = &step[key];
        assert!(e["lo"].as_f64().unwrap() <= e["mean"].as_f64().unwrap());
        assert!(e["mean"].as_f64().unwrap() <= e["hi"].as_f64().unwrap());
    }
    for key in [
        "all_found_share",
        "all_found_within_300s_share",
        "time_all_found_mean",
        "uncertainty_auc_mean",
    ] {
        assert!(v["summary"][key]["mean"].is_number(), "{key}");
    }
}

#[test]
fn bench_decision_writes_rows() {
    let dir = scratch("bench");
    let json = dir.join("bench.json");
    let b = written_json(
        bin().args([
            "bench-decision",
            "--repeats",
            "1",
            "--horizons",
            "4",
            "--jumps",
            "2,8",
        ]),
        &json,
    );
    let rows = b["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for r in rows {
        for key in ["solver", "m", "j", "median_ms", "max_ms", "gap"] {
            assert!(r.get(key).is_some(), "{key}");
        }
        assert!(r["gap"].as_f64().unwrap() >= -1e-12);
    }
    assert_eq!(rows[0]["solver"], "exact");
    assert_eq!(rows[3]["solver"], "ga");
    // One solver alone.
    let b = written_json(
        bin()
            .args(["bench-decision", "--repeats", "1", "--horizons", "4"])
            .args(["--jumps", "2", "--solvers", "ga"]),
        &json,
    );
    let rows = b["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["solver"], "ga");
}

#[test]
fn a_bad_mission_file_is_refused_with_the_field() {
    let dir = scratch("bad");
    let path = dir.join("m.json");
    let mut doc = uavsearch::mission::scenarios::document("paper-dynamic").unwrap();
    doc["fleet"][0]["y"] = serde_json::json!(-40);
    std::fs::write(&path, doc.to_string()).unwrap();
    let out = bin()
        .arg("simulate")
        .arg("--mission")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("fleet[0]") && err.contains("outside"), "{err}");
    let out = bin()
        .args(["simulate", "--scenario", "nowhere"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(
        String::from_utf8(out.stderr)
            .unwrap()
            .contains("unknown scenario")
    );
}

#[test]
fn report_is_one_self_contained_page_with_every_plot() {
    let dir = scratch("report");
    let html = dir.join("report.html");
    let out = bin()
        .args([
            "report",
            "--scenario",
            "paper-homogeneous",
            "--runs",
            "2",
            "--duration",
            "130",
        ])
        .arg("--out")
        .arg(&html)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.starts_with("<!doctype html>") && page.trim_end().ends_with("</html>"));
    // Self-contained: no scripts, styles or images from elsewhere; the only
    // links are to its own sections.
    for outside in ["<script", "<link", "<img", "src=", "url(", "@import"] {
        assert!(!page.contains(outside), "the report refers to {outside}");
    }
    for href in page.split("href=\"").skip(1) {
        assert!(
            href.starts_with('#'),
            "a link out: {}",
            &href[..40.min(href.len())]
        );
    }
    // Every plot: three single runs (S1, S2, S3), two strategy curves,
    // decision time, two baseline plots, two GA plots, and the planners:
    // time, POS AUC and POS curves on the published and the offset priors
    // and one track plot per planner (5); each section with a reading.
    assert_eq!(page.matches("<svg").count(), 10 + 3 * 2 + 5);
    for id in [
        "individual",
        "strategies",
        "decision-time",
        "baselines",
        "ga",
        "planners",
    ] {
        assert!(
            page.contains(&format!("<section id=\"{id}\">")),
            "{id} missing"
        );
    }
    assert_eq!(page.matches("class=\"reading\"").count(), 6);
    for figure in [
        "Figs. 14, 18, 20",
        "Figs. 21-22",
        "Fig. 23",
        "lawnmower",
        "expanding-square",
        "probability of success",
        "gap",
        "S1-offset priors",
        "hedac: where each UAV flew",
        "guided_mpc: where each UAV flew",
        "time ratio to mpc",
        "mpc to hedac",
    ] {
        assert!(page.contains(figure), "{figure} missing");
    }
    // Readings are written from the numbers, never left unfilled.
    assert!(!page.contains("NaN") && !page.contains("{}"));
    // Bad input is refused with a message.
    let out = bin()
        .args(["report", "--scenario", "paper-homogeneous", "--runs", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--runs"));
}

/// The exit status and the stderr of a finished command.
fn failure(out: std::process::Output) -> (Option<i32>, String) {
    assert!(out.status.code().is_some(), "killed by a signal");
    (out.status.code(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn usage_errors_exit_2_and_help_lists_every_status() {
    for args in [
        &["simulate"][..],
        &["simulate", "--scenario", "paper-dynamic", "--seeed", "1"],
        &[
            "experiment",
            "--scenario",
            "paper-dynamic",
            "--paired",
            "S1",
        ],
        &["emulate", "--run", "1"],
        &["launch"],
    ] {
        let (code, err) = failure(bin().args(args).output().unwrap());
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains("--help"), "{args:?}: {err}");
    }
    let out = bin().arg("--help").output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for line in [
        "Exit status:",
        "  2  bad usage",
        "  3  bad input",
        "  4  runtime",
    ] {
        assert!(help.contains(line), "{line:?} missing from --help:\n{help}");
    }
}

#[test]
fn bad_input_exits_3() {
    let dir = scratch("input");
    let garbled = dir.join("garbled.json");
    std::fs::write(&garbled, "{\"name\": ").unwrap();
    let missing = dir.join("missing.json");
    let cases: Vec<(Vec<std::ffi::OsString>, &str)> = vec![
        (
            vec!["simulate".into(), "--mission".into(), garbled.into()],
            "invalid mission",
        ),
        (
            vec![
                "simulate".into(),
                "--mission".into(),
                missing.clone().into(),
            ],
            "missing.json",
        ),
        (
            ["simulate", "--scenario", "paper-dynamic", "--variant", "S9"]
                .map(Into::into)
                .to_vec(),
            "S9",
        ),
        (
            [
                "experiment",
                "--scenario",
                "paper-dynamic",
                "--variants",
                "S1,S2",
                "--paired",
                "S1:S3",
                "--runs",
                "1",
            ]
            .map(Into::into)
            .to_vec(),
            "paired[0]",
        ),
        (
            ["bench-decision", "--horizons", "13"]
                .map(Into::into)
                .to_vec(),
            "--horizons must lie in 1..=12 (got 13)",
        ),
        (
            ["bench-decision", "--jumps", "4,33"]
                .map(Into::into)
                .to_vec(),
            "--jumps must lie in 1..=32 (got 33)",
        ),
        (
            ["bench-decision", "--solvers", "exact,simplex"]
                .map(Into::into)
                .to_vec(),
            "unknown solver \"simplex\" (known: exact, ga)",
        ),
        (
            ["scenarios", "nowhere"].map(Into::into).to_vec(),
            "unknown scenario",
        ),
        (
            ["emulate", "--server", "127.0.0.1:1", "--run", "1"]
                .map(Into::into)
                .to_vec(),
            "bad server URL",
        ),
    ];
    for (args, text) in cases {
        let (code, err) = failure(bin().args(&args).output().unwrap());
        assert_eq!(code, Some(3), "{args:?}: {err}");
        assert!(err.contains(text), "{args:?}: {text:?} not in {err}");
    }
}

#[test]
fn runtime_failures_exit_4() {
    let dir = scratch("runtime");
    // An output path that cannot be written: a directory.
    let (code, err) = failure(
        bin()
            .args([
                "simulate",
                "--scenario",
                "paper-homogeneous",
                "--duration",
                "5",
            ])
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap(),
    );
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains(&dir.display().to_string()), "{err}");

    // An address already in use.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let mut child = bin()
        .args(["serve", "--addr", &addr])
        .arg("--db")
        .arg(dir.join("serve.db"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            panic!("serve on an address in use did not stop");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(4), "{err}");
    assert!(err.contains("--addr"), "{err}");
    drop(taken);

    // An emulator whose service does not answer: a port nobody listens on.
    let closed = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap()
    };
    let (code, err) = failure(
        bin()
            .args(["emulate", "--run", "1", "--server"])
            .arg(format!("http://{closed}"))
            .output()
            .unwrap(),
    );
    assert_eq!(code, Some(4), "{err}");
    assert!(err.starts_with("error: "), "{err}");
}
