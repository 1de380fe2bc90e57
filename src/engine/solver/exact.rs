//! The exact solver: depth-first search over all `3^m` action sequences.
//!
//! Each step's coverage is applied on the way down and undone on the way
//! back ([`Problem::advance`] / [`Problem::retreat`]), so a node costs only
//! the cells its step adds.
//!
//! **Bounds.** Different sequences often reach the same state — the same
//! cell and ring heading at the same step — because a position is a sum of
//! ring offsets: at `m = 8` the `9,840` tree nodes are about `1,000` distinct
//! states, at `m = 12` the `797,160` nodes 4,000 to 13,000. Before the search,
//! a backward dynamic programme over those states solves the *relaxed*
//! problem in which a step is paid for every cell it adds relative to the
//! previous footprint, covered earlier in the sequence or not (step 1
//! exactly). Each step's relaxed revenue can only exceed the true one, so
//! the relaxed value-to-go of a state bounds every branch through it; the
//! search visits children best bound first and cuts a branch as soon as its
//! value so far plus that bound cannot beat the best sequence found. The
//! bound is exact whenever a sequence does not loop back over its own
//! earlier footprints, which at `j >= 2` is nearly always, so the search
//! usually follows one branch to the optimum and cuts everything else.
//! Infeasible steps cut their whole subtree. Warm incumbents (the previous
//! plan shifted, straight flight) are tried first; ties keep the first
//! sequence found.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use super::Solution;
use crate::engine::objective::{Coverage, Node, Problem};

const ORDER: [i8; 3] = [0, -1, 1];
const NONE: u32 = u32::MAX;

/// Multiply-shift hashing of packed state keys (the std SipHash costs more
/// than the search it serves here).
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, _: &[u8]) {
        unreachable!("only u64 keys are hashed")
    }
    fn write_u64(&mut self, k: u64) {
        self.0 = (k ^ (k >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

fn key(n: Node) -> u64 {
    ((n.cx as u32 as u64) << 40) ^ ((n.cy as u32 as u64) << 16) ^ (n.n as u16 as u64)
}

/// The distinct states of one depth and their transitions.
#[derive(Default)]
struct Level {
    nodes: Vec<Node>,
    /// Child state at the next depth per action of `ORDER` (`NONE`:
    /// infeasible).
    child: Vec<[u32; 3]>,
    /// Relaxed revenue of each transition (left 0 where the horizon cannot
    /// be reached through it).
    gain: Vec<[f64; 3]>,
    /// Relaxed value-to-go from each state.
    to_go: Vec<f64>,
}

/// Builds the state graph forwards from feasibility alone, then the relaxed
/// values backwards, pricing only the transitions into states from which
/// the horizon is reachable: a decision whose `j` turns out infeasible
/// (threat avoidance then tries a smaller one) prices nothing, and dead
/// ends near the border or a denied area are never priced. Every priced
/// gain is the same pure function of the step as when all were priced, so
/// the values, the search and its work are unchanged.
fn relaxed_values(problem: &Problem, cov: &mut Coverage) -> Vec<Level> {
    let m = problem.m;
    let mut levels: Vec<Level> = (0..=m).map(|_| Level::default()).collect();
    levels[0].nodes.push(problem.root());
    let mut index: HashMap<u64, u32, BuildHasherDefault<KeyHasher>> = HashMap::default();
    for q in 1..=m {
        index.clear();
        let (before, after) = levels.split_at_mut(q);
        let (here, next) = (&mut before[q - 1], &mut after[0]);
        here.child = vec![[NONE; 3]; here.nodes.len()];
        for (i, &from) in here.nodes.iter().enumerate() {
            for (a, &u) in ORDER.iter().enumerate() {
                let to = problem.child(from, u);
                if problem.feasible(q, from, to) {
                    let id = *index.entry(key(to)).or_insert_with(|| {
                        next.nodes.push(to);
                        (next.nodes.len() - 1) as u32
                    });
                    here.child[i][a] = id;
                }
            }
        }
    }
    // Steps after the first read the window; they end at depths 2..=m.
    // When no state reaches the horizon nothing is priced, so none is made.
    if !levels[m].nodes.is_empty() {
        problem.fill_window(
            cov,
            levels.iter().skip(2).flat_map(|l| l.nodes.iter().copied()),
        );
    }
    let cov = &*cov;
    levels[m].to_go = vec![0.0; levels[m].nodes.len()];
    for q in (0..m).rev() {
        let (before, after) = levels.split_at_mut(q + 1);
        let (here, next) = (&mut before[q], &after[0]);
        here.gain = vec![[0.0; 3]; here.nodes.len()];
        here.to_go = vec![f64::NEG_INFINITY; here.nodes.len()];
        for i in 0..here.nodes.len() {
            let from = here.nodes[i];
            for (a, &u) in ORDER.iter().enumerate() {
                let c = here.child[i][a];
                if c == NONE || next.to_go[c as usize] == f64::NEG_INFINITY {
                    continue;
                }
                let to = next.nodes[c as usize];
                let g = problem.peek_feasible(cov, q + 1, from, u, to, true);
                here.gain[i][a] = g;
                here.to_go[i] = here.to_go[i].max(g + next.to_go[c as usize]);
            }
        }
    }
    levels
}

/// Rounding allowance of a bound: the bound and the value are sums of the
/// same terms in different orders, so a branch is cut only when it is worse
/// by more than that.
fn slack(best: f64) -> f64 {
    1e-12 * best.abs().max(1.0)
}

struct Search<'p, 'a> {
    problem: &'p Problem<'a>,
    levels: Vec<Level>,
    seq: [i8; 12],
    best: Option<Solution>,
    nodes: u64,
}

impl Search<'_, '_> {
    fn dfs(&mut self, cov: &mut Coverage, depth: usize, node: Node, state: usize, acc: f64) {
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
        let level = &self.levels[depth];
        let to_go = level.to_go[state];
        if to_go == f64::NEG_INFINITY {
            return;
        }
        if let Some(b) = &self.best
            && acc + to_go < b.value - slack(b.value)
        {
            return;
        }
        // Children by relaxed value, best first.
        let next_to_go = &self.levels[depth + 1].to_go;
        let mut order = [(f64::NEG_INFINITY, 0usize); 3];
        for (a, slot) in order.iter_mut().enumerate() {
            let c = level.child[state][a];
            if c != NONE {
                *slot = (level.gain[state][a] + next_to_go[c as usize], a);
            }
        }
        order.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        for (bound, a) in order {
            if bound == f64::NEG_INFINITY {
                break;
            }
            if let Some(b) = &self.best
                && acc + bound < b.value - slack(b.value)
            {
                break;
            }
            let u = ORDER[a];
            let child_state = self.levels[depth].child[state][a] as usize;
            let next = self.problem.child(node, u);
            self.nodes += 1;
            if let Some(gain) = self.problem.advance(cov, depth + 1, node, u, next) {
                self.seq[depth] = u;
                self.dfs(cov, depth + 1, next, child_state, acc + gain);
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
    problem.begin(cov);
    let levels = relaxed_values(problem, cov);
    if levels[0].to_go[0] == f64::NEG_INFINITY {
        problem.end(cov);
        return None;
    }
    let states: usize = levels.iter().map(|l| l.nodes.len()).sum();
    let mut s = Search {
        problem,
        levels,
        seq: [0; 12],
        best: None,
        nodes: 0,
    };
    for w in warm.iter().filter(|w| w.len() == m) {
        if let Some(v) = problem.evaluate(cov, w)
            && s.best.as_ref().is_none_or(|b| v > b.value)
        {
            s.best = Some(Solution {
                actions: w.clone(),
                value: v,
                work: 0,
            });
        }
    }
    let root = problem.root();
    s.dfs(cov, 0, root, 0, 0.0);
    problem.end(cov);
    let work = s.nodes + states as u64;
    s.best.map(|b| Solution { work, ..b })
}
