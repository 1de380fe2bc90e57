//! The exact solver: depth-first search over all `3^m` action sequences.
//!
//! Each step's coverage is applied on the way down and undone on the way
//! back ([`Problem::advance`] / [`Problem::retreat`]), so a node costs only
//! the cells its step adds. A subtree is cut when even the best conceivable
//! remaining steps ([`Problem::step_bound`]) cannot beat the best sequence
//! found so far; the search starts from a warm incumbent (the previous
//! plan shifted by one step, and straight flight), which makes that cut
//! bite early. Infeasible steps cut their whole subtree (every sequence
//! through them is infeasible). Ties keep the first sequence found in the
//! order `0, -1, +1`.

use super::Solution;
use crate::engine::objective::{Coverage, Node, Problem};

const ORDER: [i8; 3] = [0, -1, 1];

struct Search<'p, 'a> {
    problem: &'p Problem<'a>,
    /// `bound[d]`: most that steps `d+1 ..= m` can still add.
    bound: Vec<f64>,
    seq: [i8; 12],
    best: Option<Solution>,
    nodes: u64,
}

impl Search<'_, '_> {
    fn dfs(&mut self, cov: &mut Coverage, depth: usize, node: Node, acc: f64) {
        let m = self.problem.m;
        if depth == m {
            if self.best.as_ref().is_none_or(|b| acc > b.value) {
                self.best = Some(Solution {
                    actions: self.seq[..m].to_vec(),
                    value: acc,
                    work: 0,
                });
            }
            return;
        }
        if let Some(b) = &self.best {
            if acc + self.bound[depth] <= b.value {
                return;
            }
        }
        for u in ORDER {
            let next = self.problem.child(node, u);
            self.nodes += 1;
            if let Some(gain) = self.problem.advance(cov, depth + 1, node, u, next) {
                self.seq[depth] = u;
                self.dfs(cov, depth + 1, next, acc + gain);
                self.problem.retreat(cov, depth + 1, node, u, next);
            }
        }
    }
}

/// The optimal sequence, or `None` when every sequence is infeasible.
///
/// `warm` sequences (for example the previous plan shifted) are evaluated
/// first as incumbents.
pub fn solve(problem: &Problem, cov: &mut Coverage, warm: &[Vec<i8>]) -> Option<Solution> {
    let m = problem.m;
    assert!((1..=12).contains(&m), "horizon {m} outside 1..=12");
    let bound = problem.bounds();
    problem.begin(cov);
    let mut s = Search {
        problem,
        bound,
        seq: [0; 12],
        best: None,
        nodes: 0,
    };
    for w in warm.iter().filter(|w| w.len() == m) {
        if let Some(v) = problem.evaluate(cov, w) {
            if s.best.as_ref().is_none_or(|b| v > b.value) {
                s.best = Some(Solution {
                    actions: w.clone(),
                    value: v,
                    work: 0,
                });
            }
        }
    }
    let root = problem.root();
    s.dfs(cov, 0, root, 0.0);
    problem.end(cov);
    let nodes = s.nodes;
    s.best.map(|b| Solution { work: nodes, ..b })
}
