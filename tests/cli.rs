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
    let csv = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 62);
    assert!(lines[0].starts_with("step,t,uncertainty,residual_probability"));
    assert_eq!(lines[0].split(',').count(), lines[5].split(',').count());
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
    let out = bin()
        .args([
            "bench-decision",
            "--repeats",
            "1",
            "--horizons",
            "4",
            "--jumps",
            "2,8",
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
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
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
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("fleet[0]") && err.contains("outside"), "{err}");
    let out = bin()
        .args(["simulate", "--scenario", "nowhere"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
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
    // decision time, two baseline plots, two GA plots; each with a reading.
    assert_eq!(page.matches("<svg").count(), 10);
    for id in [
        "individual",
        "strategies",
        "decision-time",
        "baselines",
        "ga",
    ] {
        assert!(
            page.contains(&format!("<section id=\"{id}\">")),
            "{id} missing"
        );
    }
    assert_eq!(page.matches("class=\"reading\"").count(), 5);
    for figure in [
        "Figs. 14, 18, 20",
        "Figs. 21-22",
        "Fig. 23",
        "lawnmower",
        "expanding-square",
        "probability of success",
        "gap",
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
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--runs"));
}
