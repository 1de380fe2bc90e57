//! Decision time of both solvers on a mid-mission state of
//! paper-homogeneous (S1, 120 s in), expert systems off, as in the paper's
//! Fig. 23. `cargo bench --bench decision`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

use uavsearch::engine::config::Solver;
use uavsearch::engine::sim::Simulation;
use uavsearch::mission::scenarios::scenario;

fn mid_mission() -> Simulation {
    let m = scenario("paper-homogeneous")
        .unwrap()
        .with_variant("S1")
        .unwrap();
    let mut sim = m.simulation(0).unwrap();
    while sim.step_index() < 120 {
        sim.step();
    }
    sim
}

fn decisions(c: &mut Criterion) {
    let sim = mid_mission();
    let mut g = c.benchmark_group("exact");
    for (m, j) in [(4, 2), (8, 2), (8, 4), (8, 8), (12, 2), (12, 8)] {
        g.bench_with_input(
            BenchmarkId::new(format!("m{m}"), format!("j{j}")),
            &(m, j),
            |b, &(m, j)| b.iter(|| sim.study_decision(0, j, m, &Solver::Exact)),
        );
    }
    g.finish();
    let mut g = c.benchmark_group("ga");
    let ga = Solver::Ga(Default::default());
    for (m, j) in [(4, 2), (8, 2), (8, 8)] {
        g.bench_with_input(
            BenchmarkId::new(format!("m{m}"), format!("j{j}")),
            &(m, j),
            |b, &(m, j)| b.iter(|| sim.study_decision(0, j, m, &ga)),
        );
    }
    g.finish();
}

criterion_group!(benches, decisions);
criterion_main!(benches);
