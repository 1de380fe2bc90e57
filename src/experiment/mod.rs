//! Monte Carlo experiments over seeds and variants (the paper's Figs.
//! 21-22), and the decision-time study (Fig. 23, [`bench`]).
//!
//! Runs are independent and each is deterministic from its seed; they run
//! in parallel on a rayon pool and are aggregated in seed order, so the
//! numbers do not depend on the number of threads.
//!
//! Summary figures carry seeded percentile-bootstrap 95% intervals (shares:
//! Wilson); the mean curves carry Student-t 95% bands, which cost one pass
//! per step where a bootstrap would cost thousands. A paired comparison of
//! two variants takes the per-seed differences of runs on the same seeds
//! and bootstraps their mean (and the ratio of the means, resampling seeds
//! jointly).

pub mod bench;
pub mod scale;
pub mod stats;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::sim::RunOutput;
use crate::mission::limits::{
    MAX_EXPERIMENT_RUNS, MAX_SERVICE_EXPERIMENT_RUNS, MAX_SERVICE_EXPERIMENT_STEPS,
    MAX_SERVICE_EXPERIMENT_VARIANTS,
};
use crate::mission::{Mission, MissionError};
pub use stats::Estimate;
use stats::{bootstrap, bootstrap_mean, key, mean_interval, share_interval};

/// One step of a variant's mean curves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanStep {
    pub t: f64,
    pub uncertainty: Estimate,
    pub residual_probability: Estimate,
    pub targets_found: Estimate,
    pub pos: Estimate,
}

/// Aggregates of a variant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantSummary {
    pub all_found_share: Estimate,
    pub all_found_within_300s_share: Estimate,
    /// A run that did not find every target counts as the full duration.
    pub time_all_found_mean: Estimate,
    pub uncertainty_auc_mean: Estimate,
    pub targets_found_mean: Estimate,
    pub final_uncertainty_mean: Estimate,
    /// Area under the POS curve, seconds.
    pub pos_auc_mean: Estimate,
    pub final_pos_mean: Estimate,
    pub constraint_violations_total: u64,
    /// Mean relative gap of the GA to the exact optimum, over the runs
    /// that measured it (a GA solver with `measure_gap`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ga_gap_mean: Option<Estimate>,
}

/// One run's headline figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunBrief {
    pub seed: u64,
    pub targets_found: u32,
    pub time_all_found: Option<f64>,
    pub final_uncertainty: f64,
    pub uncertainty_auc: f64,
    pub pos_auc: f64,
    pub constraint_violations: u32,
}

/// Variant `a` against variant `b` on the same seeds: means of the
/// per-seed differences `a - b`, and the ratio of `a`'s mean time to find
/// every target to `b`'s (below 1: `a` is faster).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    pub a: String,
    pub b: String,
    /// A run that did not find every target counts as the full duration.
    pub time_all_found_diff: Estimate,
    pub time_all_found_ratio: Estimate,
    pub pos_auc_diff: Estimate,
    pub uncertainty_auc_diff: Estimate,
    pub targets_found_diff: Estimate,
}

/// A variant's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantResult {
    pub name: String,
    pub runs: usize,
    pub mean_series: Vec<MeanStep>,
    pub summary: VariantSummary,
    pub per_run: Vec<RunBrief>,
}

/// An experiment's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentOutput {
    pub mission: String,
    pub runs: usize,
    pub seed_base: u64,
    pub duration: f64,
    pub variants: Vec<VariantResult>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paired: Vec<Paired>,
}

/// What to run.
#[derive(Clone, Debug)]
pub struct ExperimentSpec {
    pub mission: Mission,
    /// Variant names; empty runs the mission as it is (named "base").
    pub variants: Vec<String>,
    pub runs: usize,
    pub seed_base: u64,
    pub duration: Option<f64>,
    /// Pairs `(a, b)` of variants to compare seed by seed.
    pub paired: Vec<(String, String)>,
}

/// The mission of a variant (`"base"` or empty for the mission itself),
/// with an optional duration override.
pub fn resolve(
    mission: &Mission,
    variant: Option<&str>,
    duration: Option<f64>,
) -> Result<Mission, MissionError> {
    let mut m = match variant {
        None | Some("base") | Some("") => {
            let mut m = mission.clone();
            m.variants.clear();
            m
        }
        Some(v) => mission.with_variant(v)?,
    };
    if let Some(d) = duration {
        m.duration = d;
    }
    m.validate()?;
    Ok(m)
}

/// How much one experiment may ask for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Runs per variant.
    pub runs: usize,
    pub variants: usize,
    pub pairs: usize,
    /// Simulated steps in all (runs x variants x steps).
    pub steps: u64,
}

impl Limits {
    /// The command line's: the user's own machine and time.
    pub const LOCAL: Limits = Limits {
        runs: MAX_EXPERIMENT_RUNS,
        variants: usize::MAX,
        pairs: usize::MAX,
        steps: u64::MAX,
    };
    /// The service's: one request must not hold a worker for hours.
    pub const SERVICE: Limits = Limits {
        runs: MAX_SERVICE_EXPERIMENT_RUNS,
        variants: MAX_SERVICE_EXPERIMENT_VARIANTS,
        pairs: MAX_SERVICE_EXPERIMENT_VARIANTS,
        steps: MAX_SERVICE_EXPERIMENT_STEPS,
    };
}

/// An experiment checked against its limits, ready to run.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Variant names (`base` for the mission itself).
    pub names: Vec<String>,
    /// Each variant's mission.
    pub missions: Vec<Mission>,
    /// `paired` as indices into `names`.
    pub pairs: Vec<(usize, usize)>,
    /// Simulated steps in all.
    pub steps: u64,
}

impl Plan {
    /// Runs in all.
    pub fn runs_total(&self, spec: &ExperimentSpec) -> usize {
        spec.runs * self.names.len()
    }
}

/// Checks `spec` against `limits`: the run count, every variant's mission,
/// the pairs (each side one of the variants), the steps in all.
pub fn plan(spec: &ExperimentSpec, limits: &Limits) -> Result<Plan, MissionError> {
    if !(1..=limits.runs).contains(&spec.runs) {
        return Err(MissionError::new(
            "runs",
            format!("must lie in 1..={}", limits.runs),
        ));
    }
    let names: Vec<String> = if spec.variants.is_empty() {
        vec!["base".to_string()]
    } else {
        spec.variants.clone()
    };
    if names.len() > limits.variants {
        return Err(MissionError::new(
            "variants",
            format!("at most {} variants", limits.variants),
        ));
    }
    if spec.paired.len() > limits.pairs {
        return Err(MissionError::new(
            "paired",
            format!("at most {} pairs", limits.pairs),
        ));
    }
    let pairs = spec
        .paired
        .iter()
        .enumerate()
        .map(|(k, (a, b))| {
            let find = |v: &str, side: &str| {
                names.iter().position(|n| n == v).ok_or_else(|| {
                    MissionError::new(
                        format!("paired[{k}].{side}"),
                        format!("{v:?} is not one of the experiment's variants"),
                    )
                })
            };
            Ok((find(a, "a")?, find(b, "b")?))
        })
        .collect::<Result<Vec<_>, MissionError>>()?;
    let missions = names
        .iter()
        .map(|n| resolve(&spec.mission, Some(n), spec.duration))
        .collect::<Result<Vec<_>, _>>()?;
    let steps: u64 = missions
        .iter()
        .map(|m| u64::from(m.steps()) * spec.runs as u64)
        .sum();
    if steps > limits.steps {
        return Err(MissionError::new(
            "runs",
            format!(
                "the experiment would simulate {steps} steps (runs x variants x steps); at most {}",
                limits.steps
            ),
        ));
    }
    Ok(Plan {
        names,
        missions,
        pairs,
        steps,
    })
}

/// Runs every (variant, seed) of `spec` within the command line's limits;
/// `progress` is called once per finished run (from worker threads).
pub fn run(
    spec: &ExperimentSpec,
    progress: &(dyn Fn() + Sync),
) -> Result<ExperimentOutput, MissionError> {
    run_plan(spec, &plan(spec, &Limits::LOCAL)?, progress)
}

/// Runs a checked plan of `spec`: every job ([`jobs`]) on the rayon pool
/// ([`run_job`]), then the figures ([`assemble`]).
pub fn run_plan(
    spec: &ExperimentSpec,
    plan: &Plan,
    progress: &(dyn Fn() + Sync),
) -> Result<ExperimentOutput, MissionError> {
    let jobs = jobs(spec, plan);
    let outputs: Vec<RunOutput> = jobs
        .par_iter()
        .map(|&job| {
            let out = run_job(plan, job)?;
            progress();
            Ok(out)
        })
        .collect::<Result<_, MissionError>>()?;
    Ok(assemble(spec, plan, &outputs))
}

/// The runs of an experiment, in the order [`assemble`] takes their
/// outputs: (variant index, seed), variant by variant, seeds in order.
pub fn jobs(spec: &ExperimentSpec, plan: &Plan) -> Vec<(usize, u64)> {
    (0..plan.missions.len())
        .flat_map(|v| (0..spec.runs as u64).map(move |k| (v, spec.seed_base + k)))
        .collect()
}

/// One run of an experiment: variant `job.0` with seed `job.1`.
pub fn run_job(plan: &Plan, job: (usize, u64)) -> Result<RunOutput, MissionError> {
    let (v, seed) = job;
    let mission = plan
        .missions
        .get(v)
        .ok_or_else(|| MissionError::new("variants", format!("no variant {v}")))?;
    Ok(mission.simulation(seed)?.run())
}

/// What [`assemble`] reads of a run's output, and nothing else: the
/// summary and the global metrics of each step (no UAV rows, events or
/// timings). An experiment's runs are stored this way while it is
/// distributed over workers; assembling them gives the same figures.
pub fn trimmed(mut out: RunOutput) -> RunOutput {
    for s in &mut out.series {
        s.uavs = Vec::new();
    }
    out.events = Vec::new();
    out.timing = Default::default();
    out
}

/// The experiment's figures from its runs' outputs, in [`jobs`] order.
pub fn assemble(spec: &ExperimentSpec, plan: &Plan, outputs: &[RunOutput]) -> ExperimentOutput {
    let (names, missions) = (&plan.names, &plan.missions);
    let jobs = jobs(spec, plan);
    let runs_of = |v: usize| -> Vec<(u64, &RunOutput)> {
        jobs.iter()
            .zip(outputs)
            .filter(|((vi, _), _)| *vi == v)
            .map(|((_, s), o)| (*s, o))
            .collect()
    };
    let variants = names
        .iter()
        .enumerate()
        .map(|(v, name)| {
            let stream = key(&[spec.seed_base, v as u64]);
            aggregate(name, &runs_of(v), missions[v].duration, stream)
        })
        .collect();
    let paired = plan
        .pairs
        .iter()
        .enumerate()
        .map(|(k, &(a, b))| {
            let runs = |v: usize| runs_of(v).into_iter().map(|(_, o)| o).collect::<Vec<_>>();
            let sides = [
                (&names[a], runs(a), missions[a].duration),
                (&names[b], runs(b), missions[b].duration),
            ];
            compare(&sides, |metric| {
                key(&[spec.seed_base, 1_000 + k as u64, metric])
            })
        })
        .collect();
    ExperimentOutput {
        mission: spec.mission.name.clone(),
        runs: spec.runs,
        seed_base: spec.seed_base,
        duration: missions[0].duration,
        variants,
        paired,
    }
}

/// Variant `a` against `b` on the same seeds, each given as its name, its
/// runs in seed order and its duration; `stream(metric)` names the
/// bootstrap stream of each figure.
fn compare(sides: &[(&String, Vec<&RunOutput>, f64); 2], stream: impl Fn(u64) -> u64) -> Paired {
    let [(na, ra, da), (nb, rb, db)] = sides;
    let time = |r: &RunOutput, d: f64| r.summary.time_all_found.unwrap_or(d);
    let diff = |metric: u64, f: &dyn Fn(&RunOutput, f64) -> f64| {
        let xs: Vec<f64> = ra
            .iter()
            .zip(rb)
            .map(|(x, y)| f(x, *da) - f(y, *db))
            .collect();
        bootstrap_mean(&xs, stream(metric))
    };
    let ta: Vec<f64> = ra.iter().map(|r| time(r, *da)).collect();
    let tb: Vec<f64> = rb.iter().map(|r| time(r, *db)).collect();
    Paired {
        a: (*na).clone(),
        b: (*nb).clone(),
        time_all_found_diff: diff(0, &time),
        time_all_found_ratio: bootstrap(ta.len(), stream(1), |idx| {
            let sa: f64 = idx.iter().map(|&i| ta[i]).sum();
            let sb: f64 = idx.iter().map(|&i| tb[i]).sum();
            sa / sb
        }),
        pos_auc_diff: diff(2, &|r, _| r.summary.pos_auc),
        uncertainty_auc_diff: diff(3, &|r, _| r.summary.uncertainty_auc),
        targets_found_diff: diff(4, &|r, _| r.summary.targets_found as f64),
    }
}

fn aggregate(name: &str, runs: &[(u64, &RunOutput)], duration: f64, stream: u64) -> VariantResult {
    let n = runs.len();
    let steps = runs.iter().map(|(_, r)| r.series.len()).min().unwrap_or(0);
    let mean_series = (0..steps)
        .map(|k| {
            let col = |f: &dyn Fn(&crate::engine::metrics::StepRecord) -> f64| {
                mean_interval(
                    &runs
                        .iter()
                        .map(|(_, r)| f(&r.series[k]))
                        .collect::<Vec<_>>(),
                )
            };
            MeanStep {
                t: runs[0].1.series[k].t,
                uncertainty: col(&|s| s.uncertainty),
                residual_probability: col(&|s| s.residual_probability),
                targets_found: col(&|s| s.targets_found as f64),
                pos: col(&|s| s.pos),
            }
        })
        .collect();
    let all = runs
        .iter()
        .filter(|(_, r)| r.summary.time_all_found.is_some())
        .count();
    let within = runs
        .iter()
        .filter(|(_, r)| r.summary.time_all_found.is_some_and(|t| t <= 300.0))
        .count();
    let of = |metric: u64, f: &dyn Fn(&RunOutput) -> f64| {
        bootstrap_mean(
            &runs.iter().map(|(_, r)| f(r)).collect::<Vec<_>>(),
            key(&[stream, metric]),
        )
    };
    let summary = VariantSummary {
        all_found_share: share_interval(all, n),
        all_found_within_300s_share: share_interval(within, n),
        time_all_found_mean: of(0, &|r| r.summary.time_all_found.unwrap_or(duration)),
        uncertainty_auc_mean: of(1, &|r| r.summary.uncertainty_auc),
        targets_found_mean: of(2, &|r| r.summary.targets_found as f64),
        final_uncertainty_mean: of(3, &|r| r.summary.final_uncertainty),
        pos_auc_mean: of(4, &|r| r.summary.pos_auc),
        final_pos_mean: of(5, &|r| r.summary.final_pos),
        ga_gap_mean: {
            let gaps: Vec<f64> = runs
                .iter()
                .filter_map(|(_, r)| r.summary.ga_gap_mean)
                .collect();
            (!gaps.is_empty()).then(|| bootstrap_mean(&gaps, key(&[stream, 6])))
        },
        constraint_violations_total: runs
            .iter()
            .map(|(_, r)| r.summary.constraint_violations as u64)
            .sum(),
    };
    VariantResult {
        name: name.to_string(),
        runs: n,
        mean_series,
        summary,
        per_run: runs
            .iter()
            .map(|(seed, r)| RunBrief {
                seed: *seed,
                targets_found: r.summary.targets_found,
                time_all_found: r.summary.time_all_found,
                final_uncertainty: r.summary.final_uncertainty,
                uncertainty_auc: r.summary.uncertainty_auc,
                pos_auc: r.summary.pos_auc,
                constraint_violations: r.summary.constraint_violations,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs stored trimmed, as JSON, and assembled elsewhere (a cluster's
    /// workers) give the experiment one process computes, bit for bit.
    #[test]
    fn trimmed_runs_assemble_into_the_same_experiment() {
        let spec = ExperimentSpec {
            mission: crate::mission::scenarios::scenario("paper-homogeneous").unwrap(),
            variants: vec!["S1".into(), "S2".into()],
            runs: 3,
            seed_base: 7,
            duration: Some(30.0),
            paired: vec![("S1".into(), "S2".into())],
        };
        let plan = plan(&spec, &Limits::LOCAL).unwrap();
        let whole = run_plan(&spec, &plan, &|| {}).unwrap();
        let outputs: Vec<RunOutput> = jobs(&spec, &plan)
            .into_iter()
            .rev()
            .map(|job| {
                let text = serde_json::to_string(&trimmed(run_job(&plan, job).unwrap())).unwrap();
                serde_json::from_str(&text).unwrap()
            })
            .rev()
            .collect();
        assert_eq!(
            serde_json::to_string(&assemble(&spec, &plan, &outputs)).unwrap(),
            serde_json::to_string(&whole).unwrap()
        );
        assert_eq!(jobs(&spec, &plan)[3], (1, 7));
    }
}
