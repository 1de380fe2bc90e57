//! One solve of the potential on a rectangle (the cosine-transform path):
//! the guided MPC's 125 x 125 blocks of a 4 km square at 32 m (the
//! hundred-vehicle mission of `bench-scale`) and HEDAC's 500 x 250 blocks
//! of an 8 x 4 km sea at 16 m (`sea-drift`). `cargo bench --bench
//! potential`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

use uavsearch::engine::grid::Grid;
use uavsearch::engine::potential::{Potential, PotentialParams};

fn solves(c: &mut Criterion) {
    let mut g = c.benchmark_group("potential");
    for (width, height, block, alpha) in [
        (4000.0, 4000.0, 32.0, 150.0 * 150.0),
        (8000.0, 4000.0, 16.0, 75.0 * 75.0),
    ] {
        let grid = Grid::new(width, height, 4.0);
        let p = Potential::new(
            &grid,
            PotentialParams {
                alpha,
                beta: 1.0,
                cell: block,
                every: 1.0,
            },
        );
        let (nx, ny, _) = p.shape();
        // An irregular source: every mode carries something.
        let source: Vec<f64> = (0..nx * ny)
            .map(|k| ((k * 7919) % 101) as f64 / 1e4)
            .collect();
        g.bench_with_input(
            BenchmarkId::new("solve", format!("{nx}x{ny}")),
            &source,
            |b, s| b.iter(|| p.solve(s)),
        );
    }
    g.finish();
}

criterion_group!(benches, solves);
criterion_main!(benches);
