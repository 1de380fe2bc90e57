//! The report's sections, one function each, in the order of the page:
//! individual against global state, the strategies, decision time, the
//! baselines and the GA. Each draws its figures and writes its reading
//! from the numbers of a [`Study`].

use rayon::prelude::*;

use super::page::{Section, e0, e2};
use super::plot::{self, Axes, Bar, Line, colour};
use super::{HEDAC, PLANNERS, ReportError, ReportSpec, experiment_svg, planner_variants};
use crate::engine::sim::RunOutput;
use crate::experiment::{
    self, Estimate, ExperimentOutput, Paired, VariantResult, bench, bench::BenchOutput,
};
use crate::mission::{Mission, MissionError};

/// The report's experiment and what the sections read from it.
pub(super) struct Study<'a> {
    pub spec: &'a ReportSpec,
    /// The mission with the report's variants added.
    pub mission: Mission,
    /// The strategies (`S1`..`S3`, else the reference).
    pub strategies: Vec<String>,
    /// The variant the comparisons start from.
    pub refname: String,
    pub exp: ExperimentOutput,
}

impl Study<'_> {
    fn variant(&self, name: &str) -> &VariantResult {
        self.exp
            .variants
            .iter()
            .find(|v| v.name == name)
            .expect("run above")
    }

    fn pair(&self, a: &str, b: &str) -> &Paired {
        self.exp
            .paired
            .iter()
            .find(|p| p.a == a && p.b == b)
            .expect("paired above")
    }

    /// The experiment with only these variants and no pairs (for its plots).
    fn only<S: AsRef<str>>(&self, names: &[S]) -> ExperimentOutput {
        ExperimentOutput {
            variants: names
                .iter()
                .map(|v| self.variant(v.as_ref()).clone())
                .collect(),
            paired: Vec::new(),
            ..self.exp.clone()
        }
    }
}

/// One run of each variant at the report's first seed, in parallel.
fn single_runs(s: &Study, variants: &[String]) -> Result<Vec<(String, RunOutput)>, ReportError> {
    let spec = s.spec;
    Ok(variants
        .par_iter()
        .map(|v| {
            let m = experiment::resolve(&s.mission, Some(v), spec.duration)?;
            Ok((v.clone(), m.simulation(spec.seed_base)?.run()))
        })
        .collect::<Result<_, MissionError>>()?)
}

/// Figs. 14, 18, 20: one run per strategy, every UAV's own map against
/// the global one.
pub(super) fn individual(s: &Study) -> Result<Section, ReportError> {
    let spec = s.spec;
    let singles = single_runs(s, &s.strategies)?;
    let mut figures = Vec::new();
    let mut spreads = Vec::new();
    for (v, out) in &singles {
        figures.push(individual_figure(v, out, spec.seed_base)?);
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
    Ok(Section {
        id: "individual",
        title: "Individual and global state of one run (paper Figs. 14, 18, 20)".into(),
        figures,
        reading: format!(
            "Each UAV keeps its own maps and knows only what it sensed or was told. The global map is what an observer with every message would hold. \
             The closer the thin lines stay to the black one, the more of the fleet's knowledge reaches each UAV. At the end of the run: {}. \
             A UAV that is lost stops learning, so its line levels off.",
            spreads.join("; ")
        ),
    })
}

/// One run's individual (thin) and global (black) uncertainty.
fn individual_figure(v: &str, out: &RunOutput, seed: u64) -> Result<(String, String), ReportError> {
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
    let title = format!("{v}: uncertainty of each UAV's own map and the global map (seed {seed})");
    Ok((
        plot::lines(
            &Axes {
                title: &title,
                x: "t (s)",
                y: "mean uncertainty chi",
            },
            &lines,
        )?,
        format!("{v}, seed {seed}: individual (thin) and global (black) uncertainty."),
    ))
}

/// Figs. 21-22: the strategies' mean curves.
pub(super) fn strategies(s: &Study) -> Result<Section, ReportError> {
    let (spec, exp) = (s.spec, &s.exp);
    let strat = s.only(&s.strategies);
    let mut ranked: Vec<(&String, f64, &Estimate)> = s
        .strategies
        .iter()
        .map(|v| {
            (
                v,
                s.variant(v).summary.uncertainty_auc_mean.mean,
                &s.variant(v).summary.time_all_found_mean,
            )
        })
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok(Section {
        id: "strategies",
        title: "The strategies over seeds (paper Figs. 21-22)".into(),
        figures: vec![
            (
                experiment_svg(&strat, "uncertainty")?,
                format!("Mean uncertainty over {} seeds with 95% bands.", spec.runs),
            ),
            (
                experiment_svg(&strat, "targets_found")?,
                format!(
                    "Mean number of targets found over {} seeds with 95% bands.",
                    spec.runs
                ),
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
    })
}

/// Fig. 23: decision time by m and j, measured on the reference variant.
pub(super) fn decision_time(s: &Study) -> Result<Section, ReportError> {
    let bench_mission = experiment::resolve(&s.mission, Some(&s.refname), None)?;
    let steps = bench_mission.steps();
    let table = bench::run(
        &bench::BenchSpec {
            mission: bench_mission,
            seed: s.spec.seed_base,
            // As `bench-decision` measures it.
            snapshots: [60, 120, 180, 240]
                .into_iter()
                .filter(|s| *s < steps)
                .collect(),
            horizons: vec![4, 6, 8, 10, 12],
            jumps: vec![2, 4, 8, 12],
            repeats: 3,
            ga: Default::default(),
            as_paper_mpc: false,
            solvers: vec!["exact".into(), "ga".into()],
        },
        &|_, _| {},
    )?;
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
    Ok(Section {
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
        reading: decision_time_reading(&table),
    })
}

/// What the decision-time table shows: the slowest cells, the growth with
/// the horizon and the GA's worst gap.
fn decision_time_reading(table: &BenchOutput) -> String {
    let slowest = |solver: &str| {
        table
            .rows
            .iter()
            .filter(|r| r.solver == solver)
            .max_by(|a, b| a.median_ms.total_cmp(&b.median_ms))
            .map(|r| format!("{:.2} ms (m = {}, j = {})", r.median_ms, r.m, r.j))
            .unwrap_or_default()
    };
    // The slowest j's median at horizon m.
    let at = |solver: &str, m: usize| {
        table
            .rows
            .iter()
            .filter(|r| r.solver == solver && r.m == m)
            .map(|r| r.median_ms)
            .fold(0.0f64, f64::max)
    };
    let gap = table
        .rows
        .iter()
        .filter(|r| r.solver == "ga")
        .map(|r| r.gap)
        .fold(0.0f64, f64::max);
    let growth = |solver: &str| at(solver, 12) / at(solver, 4).max(1e-9);
    format!(
        "The exact solver's slowest median is {} and the GA's {}; at m = 8 the slowest j takes {:.2} ms exact and {:.2} ms GA. \
         From m = 4 to m = 12 the sequences grow 3^8 = 6,561 times; the exact solver's slowest time grows {:.0} times and the GA's {:.1} times. \
         The exact search grows far slower than the tree because distinct states are far fewer than sequences and its bound cuts most branches. \
         The GA evaluates at most population x generations sequences and stops early once its best value settles, so its time depends on the state as much as on m; \
         its mean gap to the optimum reaches {:.1}% in the worst cell of the grid.",
        slowest("exact"),
        slowest("ga"),
        at("exact", 8),
        at("ga", 8),
        growth("exact"),
        growth("ga"),
        100.0 * gap
    )
}

/// The MPC against the survey patterns.
pub(super) fn baselines(s: &Study) -> Result<Section, ReportError> {
    let (spec, exp, refname) = (s.spec, &s.exp, s.refname.as_str());
    let base_out = s.only(&[refname, "lawnmower", "expanding-square"]);
    let (pl, pe) = (
        s.pair(refname, "lawnmower"),
        s.pair(refname, "expanding-square"),
    );
    let share = |v: &str| s.variant(v).summary.all_found_share.mean * 100.0;
    Ok(Section {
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
            sr = share(refname),
            sl = share("lawnmower"),
            se = share("expanding-square"),
            dl = e0(&pl.time_all_found_diff),
            rl = e2(&pl.time_all_found_ratio),
            de = e0(&pe.time_all_found_diff),
            re = e2(&pe.time_all_found_ratio),
            d = exp.duration,
            al = e0(&pl.pos_auc_diff),
            ae = e0(&pe.pos_auc_diff),
            verdict = lawnmower_verdict(refname, pl),
        ),
    })
}

/// Whether the reference reaches the 30% margin over the lawnmower.
fn lawnmower_verdict(refname: &str, pl: &Paired) -> String {
    if pl.time_all_found_ratio.hi < 0.7 {
        format!(
            "{refname} finds every target at least 30% sooner than the lawnmower: the whole interval of the ratio lies below 0.7."
        )
    } else if pl.time_all_found_ratio.mean < 0.7 {
        format!(
            "The mean ratio is below 0.7 (30% sooner than the lawnmower), but its interval reaches {:.2}: more runs would settle it.",
            pl.time_all_found_ratio.hi
        )
    } else {
        format!(
            "{refname} does not reach the 30% margin over the lawnmower here (ratio {:.2}).",
            pl.time_all_found_ratio.mean
        )
    }
}

/// The GA against the exact solver.
pub(super) fn ga(s: &Study) -> Result<Section, ReportError> {
    let refname = s.refname.as_str();
    let ga = s.variant("ga");
    let gap = ga.summary.ga_gap_mean.unwrap_or(Estimate {
        mean: f64::NAN,
        lo: f64::NAN,
        hi: f64::NAN,
    });
    let pg = s.pair("ga", refname);
    let ga_out = s.only(&[refname, "ga"]);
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
    Ok(Section {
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
            ga_verdict(pg),
        ),
    })
}

/// Where the GA is measurably worse than the exact solver, if anywhere.
fn ga_verdict(pg: &Paired) -> String {
    let worse: Vec<&str> = [
        ("the uncertainty", &pg.uncertainty_auc_diff, true),
        (
            "the time to find every target",
            &pg.time_all_found_diff,
            true,
        ),
        ("the targets found", &pg.targets_found_diff, false),
    ]
    .iter()
    .filter(|(_, e, higher_is_worse)| {
        if *higher_is_worse {
            e.lo > 0.0
        } else {
            e.hi < 0.0
        }
    })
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
}

/// The planners: the paper's MPC, the guided MPC, HEDAC and the survey
/// patterns on each set of priors in `bases`, with where each flew.
pub(super) fn planners(s: &Study, bases: &[String]) -> Result<Section, ReportError> {
    let (spec, refname) = (s.spec, s.refname.as_str());
    let mut figures = Vec::new();
    let mut readings = Vec::new();
    for base in bases {
        let v = planner_variants(base, refname);
        let out = s.only(&v);
        figures.push((
            experiment_svg(&out, "time_all_found")?,
            format!("{base} priors: mean time to find every target by planner over {} seeds (censored at {} s).", spec.runs, s.exp.duration),
        ));
        figures.push((
            experiment_svg(&out, "pos_auc")?,
            format!("{base} priors: mean area under the POS curve by planner."),
        ));
        figures.push((
            experiment_svg(&out, "pos")?,
            format!("{base} priors: mean probability of success over time, 95% bands."),
        ));
        let row = |k: usize| {
            let name = PLANNERS[k].1;
            let r = s.variant(&v[k]).summary.clone();
            let mut t = format!(
                "{name}: all found {} s, POS AUC {} s",
                e0(&r.time_all_found_mean),
                e0(&r.pos_auc_mean)
            );
            if k != 0 {
                let p = s.pair(&v[k], &v[0]);
                t += &format!(", time ratio to mpc {}", e2(&p.time_all_found_ratio));
            }
            if k != HEDAC {
                let p = s.pair(&v[k], &v[HEDAC]);
                t += &format!(", {name} to hedac {}", e2(&p.time_all_found_ratio));
            }
            t
        };
        let rows: Vec<String> = (0..v.len()).map(row).collect();
        readings.push(format!("On the {base} priors: {}.", rows.join("; ")));
    }
    // Where each planner flew: one run of the reference's priors.
    let v = planner_variants(refname, refname);
    let tracks = single_runs(s, &v)?;
    for ((name, out), (_, planner)) in tracks.iter().zip(PLANNERS) {
        figures.push(track_figure(name, planner, out, spec.seed_base)?);
    }
    Ok(Section {
        id: "planners",
        title: "The planners: the paper's MPC, the guided MPC, HEDAC and the survey patterns"
            .into(),
        figures,
        reading: format!(
            "Paired on the same seeds (ratios of mean times, a run that does not find everything counting as the whole duration): {} \
             HEDAC climbs a smoothed map of the probability not yet explained; the guided MPC is the paper's MPC with the value of a smoothed map of its search terms where each sequence ends; \
             the survey patterns ignore the priors. The track plots show the difference: the MPC and HEDAC stay where the prior's mass is, the patterns sweep.",
            readings.join(" ")
        ),
    })
}

/// One run's tracks: every UAV's path over the area.
fn track_figure(
    variant: &str,
    planner: &str,
    out: &RunOutput,
    seed: u64,
) -> Result<(String, String), ReportError> {
    let n = out.series[0].uavs.len();
    let lines: Vec<Line> = (0..n)
        .map(|u| {
            Line::new(
                format!("UAV {}", u + 1),
                colour(u),
                out.series
                    .iter()
                    .filter(|r| r.uavs[u].active)
                    .map(|r| (r.uavs[u].x, r.uavs[u].y))
                    .collect(),
            )
            .with_width(1)
        })
        .collect();
    let title = format!("{planner}: where each UAV flew ({variant}, seed {seed})");
    Ok((
        plot::lines(
            &Axes {
                title: &title,
                x: "x (m)",
                y: "y (m)",
            },
            &lines,
        )?,
        format!("{planner}, seed {seed}: the tracks of one run, x east and y north in metres."),
    ))
}
