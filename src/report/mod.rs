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
//!   search.

pub mod plot;

use std::fmt::Write as _;

use rayon::prelude::*;
use serde_json::json;

use crate::engine::sim::RunOutput;
use crate::experiment::{self, Estimate, ExperimentOutput, ExperimentSpec, bench};
use crate::mission::{Mission, MissionError};
use plot::{Axes, Bar, Line, colour};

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
pub fn experiment_svg(out: &ExperimentOutput, metric: &str) -> Result<String, String> {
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
        return plot::lines(
            &Axes {
                title: &title,
                x: "t (s)",
                y: label(metric),
            },
            &lines,
        );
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
        return plot::bars(
            &Axes {
                title: &title,
                x: "variant",
                y: label(metric),
            },
            &bars,
        );
    }
    Err(format!(
        "metric must be one of {}, not {metric:?}",
        CURVES
            .iter()
            .chain(BARS.iter())
            .copied()
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn e0(e: &Estimate) -> String {
    format!("{:.0} [{:.0}, {:.0}]", e.mean, e.lo, e.hi)
}

fn e2(e: &Estimate) -> String {
    format!("{:.2} [{:.2}, {:.2}]", e.mean, e.lo, e.hi)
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
    add("ga", "solver", json!({"kind": "ga", "measure_gap": true}));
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

struct Section {
    id: &'static str,
    title: String,
    figures: Vec<(String, String)>,
    reading: String,
}

/// The report's experiment: the mission with its added variants, the
/// variants to run, the strategies and the reference.
fn plan(spec: &ReportSpec) -> Result<(Mission, Vec<String>, Vec<String>, String), String> {
    let (mission, strategies, refname) =
        with_report_variants(&spec.mission).map_err(|e| e.to_string())?;
    let mut variants = strategies.clone();
    for v in [refname.as_str(), "lawnmower", "expanding-square", "ga"] {
        if !variants.iter().any(|x| x == v) {
            variants.push(v.to_string());
        }
    }
    Ok((mission, variants, strategies, refname))
}

/// How many runs [`build`] simulates in its experiment (its progress
/// callback is called once per run).
pub fn runs_total(spec: &ReportSpec) -> Result<usize, String> {
    Ok(plan(spec)?.1.len() * spec.runs)
}

/// Builds the report; `progress` is called once per finished run.
pub fn build(spec: &ReportSpec, progress: &(dyn Fn() + Sync)) -> Result<String, String> {
    let (mission, variants, strategies, refname) = plan(spec)?;
    let pairs = vec![
        (refname.clone(), "lawnmower".to_string()),
        (refname.clone(), "expanding-square".to_string()),
        ("ga".to_string(), refname.clone()),
    ];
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
    )
    .map_err(|e| e.to_string())?;
    let get = |name: &str| {
        exp.variants
            .iter()
            .find(|v| v.name == name)
            .expect("run above")
    };
    let mut sections = Vec::new();

    // Figs. 14, 18, 20: one run per strategy, every UAV's own map against
    // the global one.
    let singles: Vec<(String, RunOutput)> = strategies
        .par_iter()
        .map(|v| {
            let m = experiment::resolve(&mission, Some(v), spec.duration)?;
            Ok((v.clone(), m.simulation(spec.seed_base)?.run()))
        })
        .collect::<Result<_, MissionError>>()
        .map_err(|e| e.to_string())?;
    let mut figures = Vec::new();
    let mut spreads = Vec::new();
    for (v, out) in &singles {
        let n = out.series[0].uavs.len();
        let mut lines: Vec<Line> = (0..n)
            .map(|u| {
                Line::new(
                    format!("UAV {} ({})", u + 1, out.series[0].uavs[u].vehicle_type),
                    colour(u),
                    out.series
                        .iter()
                        .map(|r| (r.t, r.uavs[u].uncertainty))
                        .collect(),
                )
                .with_width(1)
            })
            .collect();
        lines.push(
            Line::new(
                "global",
                plot::PALETTE[7],
                out.series.iter().map(|r| (r.t, r.uncertainty)).collect(),
            )
            .with_width(3),
        );
        let title = format!(
            "{v}: uncertainty of each UAV's own map and the global map (seed {})",
            spec.seed_base
        );
        figures.push((
            plot::lines(
                &Axes {
                    title: &title,
                    x: "t (s)",
                    y: "mean uncertainty chi",
                },
                &lines,
            )?,
            format!(
                "{v}, seed {}: individual (thin) and global (black) uncertainty.",
                spec.seed_base
            ),
        ));
        // The largest gap between a searching UAV's own map and the
        // global one, at the end (active UAVs only).
        let last = out.series.last().expect("a run has a record");
        let gap = last
            .uavs
            .iter()
            .filter(|u| u.active)
            .map(|u| u.uncertainty - last.uncertainty)
            .fold(0.0f64, f64::max);
        spreads.push(format!(
            "{v}: the global map ends at {:.3} and the UAV furthest from it at +{:.3}",
            last.uncertainty, gap
        ));
    }
    sections.push(Section {
        id: "individual",
        title: "Individual and global state of one run (paper Figs. 14, 18, 20)".into(),
        figures,
        reading: format!(
            "Each UAV keeps its own maps and knows only what it sensed or was told. The global map is what an observer with every message would hold. \
             The closer the thin lines stay to the black one, the more of the fleet's knowledge reaches each UAV. At the end of the run: {}. \
             A UAV that is lost stops learning, so its line levels off.",
            spreads.join("; ")
        ),
    });

    // Figs. 21-22: the strategies' mean curves.
    let strat = ExperimentOutput {
        variants: strategies.iter().map(|v| get(v).clone()).collect(),
        paired: Vec::new(),
        ..exp.clone()
    };
    let mut ranked: Vec<(&String, f64, &Estimate)> = strategies
        .iter()
        .map(|v| {
            (
                v,
                get(v).summary.uncertainty_auc_mean.mean,
                &get(v).summary.time_all_found_mean,
            )
        })
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    sections.push(Section {
        id: "strategies",
        title: "The strategies over seeds (paper Figs. 21-22)".into(),
        figures: vec![
            (
                experiment_svg(&strat, "uncertainty")?,
                format!("Mean uncertainty over {} seeds with 95% bands.", spec.runs),
            ),
            (
                experiment_svg(&strat, "targets_found")?,
                format!("Mean number of targets found over {} seeds with 95% bands.", spec.runs),
            ),
        ],
        reading: format!(
            "From the lowest area under the uncertainty curve to the highest: {}. The mean time to find every target (a run that does not find them all counts as the whole {} s) is {}. \
             Bands that do not overlap mark differences larger than the seed-to-seed noise.",
            ranked
                .iter()
                .map(|(v, auc, _)| format!("{v} ({auc:.0} s)"))
                .collect::<Vec<_>>()
                .join(", "),
            exp.duration,
            ranked
                .iter()
                .map(|(v, _, t)| format!("{v} {}", e0(t)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    });

    // Fig. 23: decision time by m and j.
    let bench_mission =
        experiment::resolve(&mission, Some(&refname), None).map_err(|e| e.to_string())?;
    let steps = bench_mission.steps();
    let table = bench::run(
        &bench::BenchSpec {
            mission: bench_mission,
            seed: spec.seed_base,
            // As `bench-decision` measures it.
            snapshots: [60, 120, 180, 240]
                .into_iter()
                .filter(|s| *s < steps)
                .collect(),
            horizons: vec![4, 6, 8, 10, 12],
            jumps: vec![2, 4, 8, 12],
            repeats: 3,
            ga: Default::default(),
        },
        &|_, _| {},
    )
    .map_err(|e| e.to_string())?;
    let lines: Vec<Line> = ["exact", "ga"]
        .iter()
        .flat_map(|solver| [2, 4, 8, 12].map(move |j| (*solver, j)))
        .enumerate()
        .map(|(k, (solver, j))| {
            let pts = table
                .rows
                .iter()
                .filter(|r| r.solver == solver && r.j == j)
                .map(|r| (r.m as f64, r.median_ms))
                .collect();
            let mut l = Line::new(format!("{solver} j={j}"), colour(k % 4), pts);
            l.width = if solver == "exact" { 3 } else { 1 };
            l
        })
        .collect();
    let slowest = |solver: &str| {
        table
            .rows
            .iter()
            .filter(|r| r.solver == solver)
            .max_by(|a, b| a.median_ms.total_cmp(&b.median_ms))
            .map(|r| format!("{:.2} ms (m = {}, j = {})", r.median_ms, r.m, r.j))
            .unwrap_or_default()
    };
    let m8 = |solver: &str| {
        table
            .rows
            .iter()
            .filter(|r| r.solver == solver && r.m == 8)
            .map(|r| r.median_ms)
            .fold(0.0f64, f64::max)
    };
    let gap = table
        .rows
        .iter()
        .filter(|r| r.solver == "ga")
        .map(|r| r.gap)
        .fold(0.0f64, f64::max);
    let at = |solver: &str, m: usize| {
        table
            .rows
            .iter()
            .filter(|r| r.solver == solver && r.m == m)
            .map(|r| r.median_ms)
            .fold(0.0f64, f64::max)
    };
    let growth = |solver: &str| at(solver, 12) / at(solver, 4).max(1e-9);
    sections.push(Section {
        id: "decision-time",
        title: "Decision time by horizon m and jump j (paper Fig. 23)".into(),
        figures: vec![(
            plot::log_lines(
                &Axes {
                    title: "Median decision time of one UAV (thick: exact, thin: GA)",
                    x: "horizon m",
                    y: "ms (log scale)",
                },
                &lines,
            )?,
            "Median wall time of one decision, expert systems off, from snapshots of one run. Measured on the machine that wrote this report.".into(),
        )],
        reading: format!(
            "The exact solver's slowest median is {} and the GA's {}; at m = 8 the slowest j takes {:.2} ms exact and {:.2} ms GA. \
             From m = 4 to m = 12 the sequences grow 3^8 = 6,561 times; the exact solver's slowest time grows {:.0} times and the GA's {:.1} times. \
             The exact search grows far slower than the tree because distinct states are far fewer than sequences and its bound cuts most branches. \
             The GA evaluates at most population x generations sequences and stops early once its best value settles, so its time depends on the state as much as on m; \
             its mean gap to the optimum reaches {:.1}% in the worst cell of the grid.",
            slowest("exact"),
            slowest("ga"),
            m8("exact"),
            m8("ga"),
            growth("exact"),
            growth("ga"),
            100.0 * gap
        ),
    });

    // The MPC against the survey patterns.
    let base_out = ExperimentOutput {
        variants: [refname.as_str(), "lawnmower", "expanding-square"]
            .iter()
            .map(|v| get(v).clone())
            .collect(),
        paired: Vec::new(),
        ..exp.clone()
    };
    let pair = |a: &str, b: &str| {
        exp.paired
            .iter()
            .find(|p| p.a == a && p.b == b)
            .expect("paired above")
    };
    let (pl, pe) = (
        pair(&refname, "lawnmower"),
        pair(&refname, "expanding-square"),
    );
    let share = |v: &str| get(v).summary.all_found_share.mean * 100.0;
    sections.push(Section {
        id: "baselines",
        title: "The MPC against the lawnmower and the expanding square".into(),
        figures: vec![
            (
                experiment_svg(&base_out, "time_all_found")?,
                format!("Mean time to find every target over {} seeds (a run that does not find them all counts as {} s).", spec.runs, exp.duration),
            ),
            (
                experiment_svg(&base_out, "pos")?,
                "Mean probability of success (share of the prior's target mass the looks have detected) with 95% bands.".into(),
            ),
        ],
        reading: format!(
            "{r} finds every target in {sr:.0}% of the runs, the lawnmower in {sl:.0}% and the expanding square in {se:.0}%. \
             Seed by seed, {r}'s time to find every target is {dl} s against the lawnmower's (ratio of the means {rl}) and {de} s against the expanding square's (ratio {re}); \
             {verdict} Where a baseline does not find every target its time is censored at {d} s, so its true mean is larger still and the ratio is an upper bound. \
             The POS curves show why: the patterns spend their looks evenly over the area, while the MPC goes first where the prior holds its mass and comes back to confirm detections; \
             its area under the POS curve is larger by {al} s than the lawnmower's and by {ae} s than the expanding square's.",
            r = refname,
            sr = share(&refname),
            sl = share("lawnmower"),
            se = share("expanding-square"),
            dl = e0(&pl.time_all_found_diff),
            rl = e2(&pl.time_all_found_ratio),
            de = e0(&pe.time_all_found_diff),
            re = e2(&pe.time_all_found_ratio),
            d = exp.duration,
            al = e0(&pl.pos_auc_diff),
            ae = e0(&pe.pos_auc_diff),
            verdict = if pl.time_all_found_ratio.hi < 0.7 {
                format!("{refname} finds every target at least 30% sooner than the lawnmower: the whole interval of the ratio lies below 0.7.")
            } else if pl.time_all_found_ratio.mean < 0.7 {
                format!("The mean ratio is below 0.7 (30% sooner than the lawnmower), but its interval reaches {:.2}: more runs would settle it.", pl.time_all_found_ratio.hi)
            } else {
                format!("{refname} does not reach the 30% margin over the lawnmower here (ratio {:.2}).", pl.time_all_found_ratio.mean)
            },
        ),
    });

    // The GA against the exact solver.
    let ga = get("ga");
    let gap = ga.summary.ga_gap_mean.unwrap_or(Estimate {
        mean: f64::NAN,
        lo: f64::NAN,
        hi: f64::NAN,
    });
    let pg = pair("ga", &refname);
    let ga_out = ExperimentOutput {
        variants: vec![get(&refname).clone(), ga.clone()],
        paired: Vec::new(),
        ..exp.clone()
    };
    let gap_svg = plot::bars(
        &Axes {
            title: "Mean relative gap of the GA's plans to the exact optimum (95% interval)",
            x: "",
            y: "gap (%)",
        },
        &[Bar {
            name: "ga".into(),
            mean: 100.0 * gap.mean,
            lo: 100.0 * gap.lo,
            hi: 100.0 * gap.hi,
        }],
    )?;
    sections.push(Section {
        id: "ga",
        title: "The genetic algorithm against the exact solver".into(),
        figures: vec![
            (gap_svg, "At every decision of the GA runs the exact optimum was also computed; the gap is (optimum - GA) / optimum.".into()),
            (
                experiment_svg(&ga_out, "uncertainty")?,
                format!("Mean uncertainty with the exact solver ({refname}) and the GA, 95% bands."),
            ),
        ],
        reading: format!(
            "The GA's plans are worth {} % less than the optimum on average. On the search itself the difference, seed by seed, is {} s in the area under the uncertainty curve, {} s in the time to find every target and {} in targets found (GA minus exact). {}",
            format_args!("{:.1} [{:.1}, {:.1}]", 100.0 * gap.mean, 100.0 * gap.lo, 100.0 * gap.hi),
            e0(&pg.uncertainty_auc_diff),
            e0(&pg.time_all_found_diff),
            e2(&pg.targets_found_diff),
            {
                let worse: Vec<&str> = [
                    ("the uncertainty", &pg.uncertainty_auc_diff, true),
                    ("the time to find every target", &pg.time_all_found_diff, true),
                    ("the targets found", &pg.targets_found_diff, false),
                ]
                .iter()
                .filter(|(_, e, higher_is_worse)| if *higher_is_worse { e.lo > 0.0 } else { e.hi < 0.0 })
                .map(|(n, _, _)| *n)
                .collect();
                if worse.is_empty() {
                    "Every interval contains 0: at this number of runs the GA's suboptimal plans do not change the search measurably.".to_string()
                } else {
                    format!(
                        "The GA is measurably worse in {}: its small per-decision losses add up over a mission. The exact solver is fast enough here (see the decision times), so the mission default stays exact.",
                        worse.join(" and ")
                    )
                }
            },
        ),
    });

    Ok(page(spec, &exp, &sections))
}

fn page(spec: &ReportSpec, exp: &ExperimentOutput, sections: &[Section]) -> String {
    let mut h = String::new();
    let title = format!("uavsearch report: {}", spec.mission.name);
    let _ = write!(
        h,
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{t}</title><style>\
         body{{font:16px/1.5 system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;color:#222}}\
         h1{{font-size:1.6rem}}h2{{font-size:1.25rem;margin-top:2.5rem;border-bottom:1px solid #ccc}}\
         figure{{margin:1rem 0}}figure svg{{max-width:100%;height:auto;border:1px solid #eee}}\
         figcaption{{font-size:.9rem;color:#555}}table{{border-collapse:collapse;font-size:.9rem}}\
         td,th{{border:1px solid #ccc;padding:.2rem .5rem;text-align:right}}th:first-child,td:first-child{{text-align:left}}\
         nav a{{margin-right:1rem}}</style></head><body>\n<h1>{t}</h1>\n",
        t = esc(&title)
    );
    let _ = write!(
        h,
        "<p>uavsearch {v}, mission <code>{src}</code>, {runs} runs per variant (seeds {s0}..{s1}), {d} s simulated each. \
         Made with <code>uavsearch report {src} --runs {runs}</code>; every number below comes from those runs. \
         Intervals are 95%: bootstrap for means (seeded, reproducible), Wilson for shares, Student-t for the bands of curves.</p>\n<nav>",
        v = env!("CARGO_PKG_VERSION"),
        src = esc(&spec.source),
        runs = exp.runs,
        s0 = exp.seed_base,
        s1 = exp.seed_base + exp.runs as u64 - 1,
        d = exp.duration,
    );
    for s in sections {
        let _ = write!(h, "<a href=\"#{}\">{}</a>", s.id, esc(&s.title));
    }
    h.push_str("</nav>\n");
    h.push_str("<h2 id=\"summary\">Summary table</h2>\n<table><tr><th>variant</th><th>all found</th><th>time all found (s)</th><th>POS AUC (s)</th><th>uncertainty AUC (s)</th><th>targets found</th></tr>\n");
    for v in &exp.variants {
        let m = &v.summary;
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&v.name),
            e2(&m.all_found_share),
            e0(&m.time_all_found_mean),
            e0(&m.pos_auc_mean),
            e0(&m.uncertainty_auc_mean),
            e2(&m.targets_found_mean)
        );
    }
    h.push_str("</table>\n");
    for s in sections {
        let _ = writeln!(h, "<section id=\"{}\"><h2>{}</h2>", s.id, esc(&s.title));
        for (svg, caption) in &s.figures {
            let _ = writeln!(
                h,
                "<figure>{svg}<figcaption>{}</figcaption></figure>",
                esc(caption)
            );
        }
        let _ = writeln!(h, "<p class=\"reading\">{}</p></section>", esc(&s.reading));
    }
    h.push_str("</body></html>\n");
    h
}
