//! Whole runs on one thread: `cargo bench --bench simulate`.

use criterion::{Criterion, criterion_group, criterion_main};

use uavsearch::mission::scenarios::scenario;

fn runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("run");
    g.sample_size(10);
    let dynamic = scenario("paper-dynamic").unwrap();
    g.bench_function("paper-dynamic 900 s", |b| {
        b.iter(|| dynamic.simulation(0).unwrap().run().summary)
    });
    let s1 = scenario("paper-homogeneous")
        .unwrap()
        .with_variant("S1")
        .unwrap();
    g.bench_function("paper-homogeneous S1 900 s", |b| {
        b.iter(|| s1.simulation(0).unwrap().run().summary)
    });
    g.finish();
}

criterion_group!(benches, runs);
criterion_main!(benches);
