//! The paper's genetic algorithm (section V.B, Fig. 8) with the authors'
//! published defaults (model spec 11): genome = the action sequence `U`,
//! population `N_g = 100`, at most 50 generations, stop when the best value
//! changes by less than `eps = 0.2` between generations; tournament
//! selection, one-point crossover, one-gene mutation and elitism (the
//! "champion" survives); the first population is seeded with "straight,
//! then turn" sequences and filled at random.
//!
//! Randomness comes only from the generator passed in, so a decision is
//! reproducible from the run's seed.

use std::collections::HashMap;

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::Solution;
use crate::engine::objective::{Coverage, Problem};

/// Parameters of the genetic algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaParams {
    #[serde(default = "d::population")]
    pub population: usize,
    #[serde(default = "d::generations")]
    pub generations: usize,
    /// Probability that a child is a crossover of its two parents.
    #[serde(default = "d::half")]
    pub crossover: f64,
    /// Probability that a child has one gene changed.
    #[serde(default = "d::half")]
    pub mutation: f64,
    /// Stop when the best value changes by less than this.
    #[serde(default = "d::eps")]
    pub eps: f64,
    /// Best genomes copied unchanged into the next generation.
    #[serde(default = "d::elite")]
    pub elite: usize,
    /// Also solve exactly at every decision and record the GA's gap.
    #[serde(default)]
    pub measure_gap: bool,
}

mod d {
    pub fn population() -> usize {
        100
    }
    pub fn generations() -> usize {
        50
    }
    pub fn half() -> f64 {
        0.5
    }
    pub fn eps() -> f64 {
        0.2
    }
    pub fn elite() -> usize {
        1
    }
}

impl Default for GaParams {
    fn default() -> Self {
        GaParams {
            population: d::population(),
            generations: d::generations(),
            crossover: d::half(),
            mutation: d::half(),
            eps: d::eps(),
            elite: d::elite(),
            measure_gap: false,
        }
    }
}

fn code(seq: &[i8]) -> u32 {
    seq.iter().fold(0u32, |c, &u| c * 3 + (u + 1) as u32)
}

struct Evaluator<'p, 'a, 'c> {
    problem: &'p Problem<'a>,
    cov: &'c mut Coverage,
    memo: HashMap<u32, f64>,
}

impl Evaluator<'_, '_, '_> {
    fn fitness(&mut self, seq: &[i8]) -> f64 {
        let key = code(seq);
        if let Some(&f) = self.memo.get(&key) {
            return f;
        }
        let f = self
            .problem
            .evaluate(self.cov, seq)
            .unwrap_or(f64::NEG_INFINITY);
        self.memo.insert(key, f);
        f
    }
}

fn tournament<R: Rng>(rng: &mut R, fit: &[f64]) -> usize {
    let a = rng.random_range(0..fit.len());
    let b = rng.random_range(0..fit.len());
    if fit[b] > fit[a] { b } else { a }
}

/// Seed genomes: straight for `k` steps, then a steady turn either way.
fn seeds(m: usize) -> Vec<Vec<i8>> {
    let mut out = vec![vec![0; m]];
    for k in 0..m {
        for turn in [-1i8, 1] {
            let mut s = vec![0; m];
            s[k..].fill(turn);
            out.push(s);
        }
    }
    out
}

/// Best sequence the GA finds, `None` when it finds no feasible one.
pub fn solve<R: Rng>(
    problem: &Problem,
    cov: &mut Coverage,
    params: &GaParams,
    rng: &mut R,
) -> Option<Solution> {
    let m = problem.m;
    let n = params.population.max(2);
    problem.begin(cov);
    let mut ev = Evaluator {
        problem,
        cov,
        memo: HashMap::new(),
    };
    let mut pop = seeds(m);
    pop.truncate(n);
    while pop.len() < n {
        pop.push((0..m).map(|_| rng.random_range(-1i8..=1)).collect());
    }
    let mut fit: Vec<f64> = pop.iter().map(|g| ev.fitness(g)).collect();
    let best_of = |fit: &[f64]| (0..fit.len()).fold(0, |b, i| if fit[i] > fit[b] { i } else { b });
    let mut best = fit[best_of(&fit)];
    for _ in 0..params.generations {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| fit[b].total_cmp(&fit[a]).then(a.cmp(&b)));
        let mut next: Vec<Vec<i8>> = order
            .iter()
            .take(params.elite.min(n))
            .map(|&i| pop[i].clone())
            .collect();
        while next.len() < n {
            let p1 = tournament(rng, &fit);
            let p2 = tournament(rng, &fit);
            let mut child = pop[p1].clone();
            if m > 1 && rng.random::<f64>() < params.crossover {
                let cut = rng.random_range(1..m);
                child[cut..].copy_from_slice(&pop[p2][cut..]);
            }
            if rng.random::<f64>() < params.mutation {
                let i = rng.random_range(0..m);
                let shift = rng.random_range(1..=2i8);
                child[i] = (child[i] + 1 + shift).rem_euclid(3) - 1;
            }
            next.push(child);
        }
        pop = next;
        fit = pop.iter().map(|g| ev.fitness(g)).collect();
        let now = fit[best_of(&fit)];
        let change = now - best;
        best = best.max(now);
        if best.is_finite() && change.abs() < params.eps {
            break;
        }
    }
    let evaluations = ev.memo.len() as u64;
    let i = best_of(&fit);
    problem.end(ev.cov);
    fit[i].is_finite().then(|| Solution {
        actions: pop[i].clone(),
        value: fit[i],
        work: evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_straight_then_turn() {
        let s = seeds(3);
        assert_eq!(s.len(), 7);
        assert!(s.contains(&vec![0, 0, 1]) && s.contains(&vec![-1, -1, -1]));
    }

    #[test]
    fn genome_codes_are_distinct() {
        let mut all = std::collections::HashSet::new();
        for a in -1..=1 {
            for b in -1..=1 {
                assert!(all.insert(code(&[a, b])));
            }
        }
    }
}
