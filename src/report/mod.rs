//! The report: one self-contained HTML page of SVG plots, each with a
//! paragraph that reads it (`uavsearch report`), and the experiment plots
//! the API serves (`GET /api/experiments/{id}/plot.svg`).
//!
//! The readings are written from the numbers of the run, not by hand: a
//! report of another version or mission says what *its* plots show.
//!
//! Sections, after the paper's figures:
//! - individual against global state of one run per strategy (Figs. 14, 18,
//!   20);
//! - the strategies' mean curves with 95% bands (Figs. 21-22);
//! - decision time by horizon `m` and jump `j`, both solvers (Fig. 23);
//! - the MPC against the lawnmower and the expanding square: time to find
//!   every target and POS over time;
//! - the GA against the exact solver: optimality gap and the effect on the
//!   search;
//! - the planners: the paper's MPC, the guided MPC, HEDAC and the two
//!   survey patterns, on the published priors and (where the mission has
//!   `S1-offset`) on the offset ones: time to find every target and POS
//!   AUC with paired ratios against the MPC and HEDAC, POS curves, and
//!   where each planner flew.

//!
//! Layout: this file holds the entry points ([`build`], [`experiment_svg`])
//! and the report's plan; `sections.rs` one function per section;
//! `page.rs` the HTML around them; `plot.rs` the charts.

mod page;
pub mod plot;
mod sections;

use serde_json::json;

use crate::experiment::{self, Estimate, ExperimentOutput, ExperimentSpec};
use crate::mission::{Mission, MissionError};
use plot::{Axes, Bar, Line, PlotError, colour};

/// What can go wrong in a report or an experiment plot.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A plot metric that is neither one of [`CURVES`] nor of [`BARS`].
    #[error("metric must be one of {known}, not {0:?}", known = metric_names())]
    UnknownMetric(String),
    /// The mission, a variant or the experiment is refused.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// A chart could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

impl ReportError {
    /// Whether the error is about what the caller asked for (a metric, a
    /// mission) rather than a failure while drawing.
    pub fn is_input(&self) -> bool {
        !matches!(self, ReportError::Plot(_))
    }
}

/// What to report on.
pub struct ReportSpec {
    pub mission: Mission,
    /// How the mission was named on the command line (for the page).
    pub source: String,
    pub runs: usize,
    pub seed_base: u64,
    pub duration: Option<f64>,
}

/// Metrics an experiment plot can show: curves over time...
pub const CURVES: [&str; 4] = [
    "uncertainty",
    "residual_probability",
    "targets_found",
    "pos",
];
/// ...and per-variant summaries as bars.
pub const BARS: [&str; 4] = [
    "time_all_found",
    "pos_auc",
    "uncertainty_auc",
    "targets_found_final",
];

fn label(metric: &str) -> &'static str {
    match metric {
        "uncertainty" => "uncertainty chi",
        "residual_probability" => "residual probability",
        "targets_found" => "targets found",
        "pos" => "probability of success",
        "time_all_found" => "time to find every target (s)",
        "pos_auc" => "area under the POS curve (s)",
        "uncertainty_auc" => "area under the uncertainty curve (s)",
        _ => "targets found at the end",
    }
}

fn band(e: &Estimate) -> (f64, f64) {
    (e.lo, e.hi)
}

/// One of an experiment's plots as SVG: `metric` is one of [`CURVES`]
/// (mean curves with 95% bands, one per variant) or [`BARS`] (means with
/// their bootstrap intervals).
pub fn experiment_svg(out: &ExperimentOutput, metric: &str) -> Result<String, ReportError> {
    if CURVES.contains(&metric) {
        let lines: Vec<Line> = out
            .variants
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let pick = |s: &experiment::MeanStep| match metric {
                    "uncertainty" => s.uncertainty,
                    "residual_probability" => s.residual_probability,
                    "targets_found" => s.targets_found,
                    _ => s.pos,
                };
                let pts = v.mean_series.iter().map(|s| (s.t, pick(s).mean)).collect();
                let bands = v
                    .mean_series
                    .iter()
                    .map(|s| {
                        let (lo, hi) = band(&pick(s));
                        (s.t, lo, hi)
                    })
                    .collect();
                Line::new(v.name.clone(), colour(k), pts).with_band(bands)
            })
            .collect();
        let title = format!("{}: mean {} (95% band)", out.mission, label(metric));
        return Ok(plot::lines(
            &Axes {
                title: &title,
                x: "t (s)",
                y: label(metric),
            },
            &lines,
        )?);
    }
    if BARS.contains(&metric) {
        let bars: Vec<Bar> = out
            .variants
            .iter()
            .map(|v| {
                let e = match metric {
                    "time_all_found" => v.summary.time_all_found_mean,
                    "pos_auc" => v.summary.pos_auc_mean,
                    "uncertainty_auc" => v.summary.uncertainty_auc_mean,
                    _ => v.summary.targets_found_mean,
                };
                Bar {
                    name: v.name.clone(),
                    mean: e.mean,
                    lo: e.lo,
                    hi: e.hi,
                }
            })
            .collect();
        let title = format!("{}: {} (mean, 95% interval)", out.mission, label(metric));
        return Ok(plot::bars(
            &Axes {
                title: &title,
                x: "variant",
                y: label(metric),
            },
            &bars,
        )?);
    }
    Err(ReportError::UnknownMetric(metric.to_string()))
}

/// Every metric an experiment plot can show, comma-separated.
fn metric_names() -> String {
    CURVES
        .iter()
        .chain(BARS.iter())
        .copied()
        .collect::<Vec<_>>()
        .join(", ")
}

/// The variant the comparisons start from: `S1` when the mission has it.
fn reference(m: &Mission) -> Option<String> {
    m.variants.contains_key("S1").then(|| "S1".to_string())
}

/// The mission with the variants the report needs added: the baselines
/// and the GA, each the reference with one change.
fn with_report_variants(m: &Mission) -> Result<(Mission, Vec<String>, String), MissionError> {
    let mut m = m.clone();
    let base = reference(&m);
    let patch = base.as_ref().map_or(json!({}), |b| m.variants[b].clone());
    let refname = base.unwrap_or_else(|| "base".to_string());
    let mut add = |name: &str, key: &str, value: serde_json::Value| {
        if !m.variants.contains_key(name) {
            let mut p = patch.clone();
            p[key] = value;
            m.variants.insert(name.to_string(), p);
        }
    };
    add("lawnmower", "planner", json!("lawnmower"));
    add("expanding-square", "planner", json!("expanding_square"));
    add("guided", "planner", json!("guided_mpc"));
    add("hedac", "planner", json!("hedac"));
    add("ga", "solver", json!({"kind": "ga", "measure_gap": true}));
    // The planners on the offset priors: `S1-offset` with each.
    if let Some(offset) = m.variants.get(OFFSET).cloned() {
        for (name, planner) in PLANNERS.iter().skip(1) {
            let mut p = offset.clone();
            p["planner"] = json!(planner);
            m.variants.entry(format!("{OFFSET}/{name}")).or_insert(p);
        }
    }
    // The strategies: the mission's own S-variants, else the reference.
    let strategies: Vec<String> = ["S1", "S2", "S3"]
        .iter()
        .filter(|s| m.variants.contains_key(**s))
        .map(|s| s.to_string())
        .collect();
    let strategies = if strategies.is_empty() {
        vec![refname.clone()]
    } else {
        strategies
    };
    Ok((m, strategies, refname))
}

/// The offset variant the planners are compared on too.
const OFFSET: &str = "S1-offset";

/// The planners section's variants (name as the reference's, or as
/// `S1-offset/NAME`) and planners, the reference (the paper's MPC) first.
const PLANNERS: [(&str, &str); 5] = [
    ("mpc", "mpc"),
    ("guided", "guided_mpc"),
    ("hedac", "hedac"),
    ("lawnmower", "lawnmower"),
    ("expanding-square", "expanding_square"),
];

/// HEDAC's place in [`PLANNERS`]: the second reference of the section.
const HEDAC: usize = 2;

/// The planners section's variants for one set of priors: `base` (the
/// reference or `S1-offset`) for the MPC, then the others.
fn planner_variants(base: &str, refname: &str) -> Vec<String> {
    PLANNERS
        .iter()
        .map(|(name, _)| match (*name, base == refname) {
            ("mpc", _) => base.to_string(),
            (n, true) => n.to_string(),
            (n, false) => format!("{base}/{n}"),
        })
        .collect()
}

/// The report's experiment: the mission with its added variants, the
/// variants to run, the strategies and the reference.
fn plan(spec: &ReportSpec) -> Result<(Mission, Vec<String>, Vec<String>, String), ReportError> {
    let (mission, strategies, refname) = with_report_variants(&spec.mission)?;
    let mut variants = strategies.clone();
    let mut wanted: Vec<String> = [refname.as_str(), "lawnmower", "expanding-square", "ga"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for base in planner_bases(&mission, &refname) {
        wanted.extend(planner_variants(&base, &refname));
    }
    for v in wanted {
        if !variants.contains(&v) {
            variants.push(v);
        }
    }
    Ok((mission, variants, strategies, refname))
}

/// The priors the planners are compared on: the reference's, and the
/// offset ones when the mission has them.
fn planner_bases(m: &Mission, refname: &str) -> Vec<String> {
    let mut bases = vec![refname.to_string()];
    if m.variants.contains_key(OFFSET) && refname != OFFSET {
        bases.push(OFFSET.to_string());
    }
    bases
}

/// How many runs [`build`] simulates in its experiment (its progress
/// callback is called once per run).
pub fn runs_total(spec: &ReportSpec) -> Result<usize, ReportError> {
    Ok(plan(spec)?.1.len() * spec.runs)
}

/// Builds the report; `progress` is called once per finished run.
pub fn build(spec: &ReportSpec, progress: &(dyn Fn() + Sync)) -> Result<String, ReportError> {
    let (mission, variants, strategies, refname) = plan(spec)?;
    let mut pairs = vec![
        (refname.clone(), "lawnmower".to_string()),
        (refname.clone(), "expanding-square".to_string()),
        ("ga".to_string(), refname.clone()),
    ];
    let bases = planner_bases(&mission, &refname);
    for base in &bases {
        let v = planner_variants(base, &refname);
        // Every planner against the MPC and against HEDAC.
        for (k, other) in v.iter().enumerate().skip(1) {
            pairs.push((other.clone(), v[0].clone()));
            if k != HEDAC {
                pairs.push((other.clone(), v[HEDAC].clone()));
            }
        }
        pairs.push((v[0].clone(), v[HEDAC].clone()));
    }
    let exp = experiment::run(
        &ExperimentSpec {
            mission: mission.clone(),
            variants: variants.clone(),
            runs: spec.runs,
            seed_base: spec.seed_base,
            duration: spec.duration,
            paired: pairs,
        },
        progress,
    )?;
    let study = sections::Study {
        spec,
        mission,
        strategies,
        refname,
        exp,
    };
    let sections = [
        sections::individual(&study)?,
        sections::strategies(&study)?,
        sections::decision_time(&study)?,
        sections::baselines(&study)?,
        sections::ga(&study)?,
        sections::planners(&study, &bases)?,
    ];
    Ok(page::page(spec, &study.exp, &sections))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_metric_is_a_typed_error_with_the_known_ones() {
        let out = ExperimentOutput {
            mission: "m".into(),
            runs: 1,
            seed_base: 0,
            duration: 10.0,
            variants: Vec::new(),
            paired: Vec::new(),
        };
        let e = experiment_svg(&out, "nope").unwrap_err();
        assert!(matches!(&e, ReportError::UnknownMetric(m) if m == "nope"));
        assert!(e.is_input());
        assert_eq!(
            e.to_string(),
            "metric must be one of uncertainty, residual_probability, targets_found, pos, \
             time_all_found, pos_auc, uncertainty_auc, targets_found_final, not \"nope\""
        );
        assert!(experiment_svg(&out, "pos").unwrap().starts_with("<svg"));
        let plot = ReportError::from(PlotError("backend".into()));
        assert!(!plot.is_input());
        assert_eq!(plot.to_string(), "plot: backend");
    }
}
