//! The decision-time study of the paper's Fig. 23: decision time by horizon
//! `m` and jump value `j`, for both solvers, with the expert systems off,
//! on realistic mid-mission states.
//!
//! States: `paper-homogeneous` (S1, exact solver, expert systems on) is
//! simulated and every active UAV's situation is taken at several moments
//! (by default 60, 120, 180 and 240 s): its own maps, known denied areas
//! and the others' plans. Each (solver, m, j) cell solves every state
//! `repeats` times; the GA's gap is its relative shortfall from the exact
//! optimum on the same state, averaged.

use serde::{Deserialize, Serialize};

use crate::engine::config::Solver;
use crate::mission::{Mission, MissionError};

/// The solvers the study can time, in the order it times them.
pub const SOLVERS: [&str; 2] = ["exact", "ga"];

/// One row of the study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchRow {
    pub solver: String,
    pub m: usize,
    pub j: i32,
    pub median_ms: f64,
    pub max_ms: f64,
    /// Mean relative gap to the exact optimum (0 for `exact`).
    pub gap: f64,
    /// Decisions that ended at a smaller `j` than asked (threat avoidance).
    pub reduced: usize,
    pub samples: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchOutput {
    pub rows: Vec<BenchRow>,
}

/// What the study covers.
#[derive(Clone, Debug)]
pub struct BenchSpec {
    pub mission: Mission,
    pub seed: u64,
    pub snapshots: Vec<u32>,
    pub horizons: Vec<usize>,
    pub jumps: Vec<i32>,
    pub repeats: usize,
    pub ga: crate::engine::solver::ga::GaParams,
    /// Time the paper's MPC on the mission's states instead of the
    /// mission's own planner (the same states, the other planner).
    pub as_paper_mpc: bool,
    /// Which solvers to time (`exact`, `ga`), in this order.
    pub solvers: Vec<String>,
}

impl BenchSpec {
    /// The paper's grid: m = 4, 6, 8 (Table 2) and 10, 12 (the published
    /// preset) by j = 2, 4, 8, 12, on a variant of `paper-homogeneous`
    /// (`S1`, the paper's; `guided`: the guided MPC's decisions on its own
    /// mid-mission states).
    pub fn paper(variant: &str) -> Result<Self, MissionError> {
        let mission =
            crate::mission::scenarios::scenario("paper-homogeneous")?.with_variant(variant)?;
        Ok(BenchSpec {
            mission,
            seed: 0,
            snapshots: vec![60, 120, 180, 240],
            horizons: vec![4, 6, 8, 10, 12],
            jumps: vec![2, 4, 8, 12],
            repeats: 3,
            ga: Default::default(),
            as_paper_mpc: false,
            solvers: SOLVERS.map(String::from).to_vec(),
        })
    }
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// Runs the study; `progress(done, total)` after each row.
pub fn run(spec: &BenchSpec, progress: &dyn Fn(usize, usize)) -> Result<BenchOutput, MissionError> {
    let mut sim = spec.mission.simulation(spec.seed)?;
    let mut states = Vec::new();
    let mut snaps = spec.snapshots.clone();
    snaps.sort_unstable();
    for at in snaps {
        while sim.step_index() < at && !sim.is_finished() {
            sim.step();
        }
        states.push(if spec.as_paper_mpc {
            sim.as_paper_mpc()
        } else {
            sim.clone()
        });
    }
    let solvers: Vec<(&str, Solver)> = [("exact", Solver::Exact), ("ga", Solver::Ga(spec.ga))]
        .into_iter()
        .filter(|(name, _)| spec.solvers.iter().any(|s| s == name))
        .collect();
    let total = solvers.len() * spec.horizons.len() * spec.jumps.len();
    let mut rows = Vec::new();
    for (name, solver) in &solvers {
        for &m in &spec.horizons {
            for &j in &spec.jumps {
                let mut times = Vec::new();
                let mut gaps = Vec::new();
                let mut reduced = 0;
                for s in &states {
                    for i in 0..s.uavs().len() {
                        if !s.uavs()[i].active {
                            continue;
                        }
                        let exact =
                            (*name == "ga").then(|| s.study_decision(i, j, m, &Solver::Exact));
                        for _ in 0..spec.repeats {
                            let d = s.study_decision(i, j, m, solver);
                            times.push(d.ms);
                            if d.j < j {
                                reduced += 1;
                            }
                            if let (Some(e), Some(v)) = (exact.and_then(|e| e.value), d.value) {
                                gaps.push(if e.abs() > 1e-12 {
                                    (e - v) / e.abs()
                                } else {
                                    0.0
                                });
                            }
                        }
                    }
                }
                let samples = times.len();
                let max_ms = times.iter().copied().fold(0.0, f64::max);
                rows.push(BenchRow {
                    solver: name.to_string(),
                    m,
                    j,
                    median_ms: median(&mut times),
                    max_ms,
                    gap: if gaps.is_empty() {
                        0.0
                    } else {
                        gaps.iter().sum::<f64>() / gaps.len() as f64
                    },
                    reduced,
                    samples,
                });
                progress(rows.len(), total);
            }
        }
    }
    Ok(BenchOutput { rows })
}
