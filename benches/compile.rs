//! Compiling a geographic mission (issue 12's speed goal): a lon/lat
//! boundary with a hole on about a million cells, 50 segment priors in
//! lon/lat and a GeoTIFF raster prior, from its JSON text to the engine's
//! configuration, and on to a simulation at step 0 (the prior map, the
//! area's mask and clearances). `cargo bench --bench compile`.

use criterion::{Criterion, criterion_group, criterion_main};
use serde_json::json;

use uavsearch::mission::Mission;
use uavsearch::mission::scenarios::document;

/// `lake-search` in 3.8 m cells (995,877 cells) with 50 segments and
/// the raster variant's GeoTIFF.
fn mission_text() -> String {
    let mut doc = document("lake-search").unwrap();
    let raster = doc["variants"]["raster"]["raster"].clone();
    doc["variants"] = json!({});
    doc["area"]["cell"] = json!(3.8);
    doc["raster"] = raster;
    // 50 quadrilaterals, 5 x 10 over the western woods (clear of the
    // lake: a segment must hold a searched cell).
    let segments: Vec<_> = (0..50)
        .map(|k| {
            let (lon, lat) = (
                14.0672 + 0.0021 * (k % 5) as f64,
                46.3478 + 0.0027 * (k / 5) as f64,
            );
            json!({"lon_lat": [[lon, lat], [lon + 0.0018, lat + 0.0002], [lon + 0.0017, lat + 0.0022], [lon - 0.0001, lat + 0.0020]],
                   "poa": 0.01 + 0.01 * (k % 7) as f64})
        })
        .collect();
    doc["segments"] = json!(segments);
    doc.to_string()
}

fn compile(c: &mut Criterion) {
    let text = mission_text();
    let m = Mission::from_json(&text).unwrap();
    let cells = (m.area.width / m.area.cell).ceil() * (m.area.height / m.area.cell).ceil();
    eprintln!("{cells} cells, {} segments", m.segments.len());
    let mut g = c.benchmark_group("geographic mission");
    g.sample_size(10);
    g.bench_function("parse, validate, compile", |b| {
        b.iter(|| Mission::from_json(&text).unwrap().compile().unwrap())
    });
    g.bench_function("parse, validate, compile, start a simulation", |b| {
        b.iter(|| Mission::from_json(&text).unwrap().simulation(1).unwrap())
    });
    g.finish();
}

criterion_group!(benches, compile);
criterion_main!(benches);
