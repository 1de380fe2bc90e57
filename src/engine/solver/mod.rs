//! Solvers of the decision problem (model spec 5.3): they search; the
//! [`Problem`](super::objective::Problem) says what a sequence is worth.
//!
//! - [`exact`]: depth-first search over all `3^m` sequences with
//!   incremental coverage and branch-and-bound pruning: the true optimum.
//! - [`ga`]: the paper's genetic algorithm, reproducible from an injected
//!   random generator.

pub mod exact;
pub mod ga;

/// The best sequence a solver found.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub actions: Vec<i8>,
    pub value: f64,
    /// Search-tree nodes (exact) or evaluations (GA) it took.
    pub work: u64,
}
