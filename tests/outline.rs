//! Areas of any shape (issue 12, items 1-2): a boundary polygon with
//! holes, in metres or lon/lat. Cells outside it or in a hole are not
//! part of the search, and no vehicle is ever placed where it may not fly.

use serde_json::{Value, json};

use uavsearch::engine::area::Outline;
use uavsearch::engine::grid::Grid;
use uavsearch::engine::metrics::{EventKind, StepRecord};
use uavsearch::mission::{Mission, scenarios};

/// paper-homogeneous, its rotors only (4), for `duration` s.
fn rotors(duration: f64) -> Value {
    let mut doc = scenarios::document("paper-homogeneous").unwrap();
    doc["duration"] = json!(duration);
    doc["variants"] = json!({});
    doc
}

fn run(doc: &Value, seed: u64) -> Vec<StepRecord> {
    let m = Mission::from_json(&doc.to_string()).unwrap_or_else(|e| panic!("{e:?}"));
    let mut sim = m.simulation(seed).unwrap();
    (0..m.steps()).map(|_| sim.step().record).collect()
}

fn error_of(doc: &Value) -> (String, String) {
    match Mission::from_json(&doc.to_string()) {
        Err(e) => (e.field, e.message),
        Ok(_) => panic!("accepted: {doc}"),
    }
}

fn ring(points: &[[f64; 2]]) -> Value {
    let mut r: Vec<Value> = points.iter().map(|p| json!(p)).collect();
    r.push(json!(points[0]));
    Value::Array(r)
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn metres(rings: &[Vec<[f64; 2]>]) -> Value {
    json!({
        "geometry": {"type": "Polygon", "coordinates": rings.iter().map(|r| ring(r)).collect::<Vec<_>>()},
        "units": "metres",
    })
}

#[test]
fn a_boundary_equal_to_the_rectangle_runs_the_rectangle_bit_for_bit() {
    let plain = rotors(120.0);
    let mut outlined = plain.clone();
    outlined["area"]["boundary"] = metres(&[rect(0.0, 0.0, 1600.0, 800.0)]);
    let (a, b) = (run(&plain, 7), run(&outlined, 7));
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn the_left_half_as_a_boundary_searches_as_the_half_sized_rectangle() {
    // Four rotors and targets in the left half (x < 800): a boundary that
    // is that half of 1600 x 800 and an 800 x 800 rectangle must give the
    // same flights, and metrics over the same cells.
    let mut half = rotors(150.0);
    half["area"]["width"] = json!(800.0);
    half["denied_areas"] = json!([]);
    half["priors"] = json!([
        {"x": 300.0, "y": 600.0, "c": 0.3, "v": 50.0},
        {"x": 600.0, "y": 200.0, "c": 0.3, "v": 50.0}
    ]);
    half["targets"] = json!({"kind": "explicit", "positions": [{"x": 310.0, "y": 590.0}, {"x": 590.0, "y": 230.0}]});
    half["fleet"] = json!([
        {"type": "rotor", "x": 100.0, "y": 100.0, "heading": 0.0},
        {"type": "rotor", "x": 100.0, "y": 700.0, "heading": 0.0},
        {"type": "rotor", "x": 700.0, "y": 400.0, "heading": 180.0},
    ]);
    let mut outlined = half.clone();
    outlined["area"]["width"] = json!(1600.0);
    outlined["area"]["boundary"] = metres(&[rect(0.0, 0.0, 800.0, 800.0)]);
    let (a, b) = (run(&half, 3), run(&outlined, 3));
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(1.0);
    for (ra, rb) in a.iter().zip(&b) {
        let t = ra.t;
        for (ua, ub) in ra.uavs.iter().zip(&rb.uavs) {
            assert_eq!(
                (ua.x, ua.y, ua.heading, ua.j),
                (ub.x, ub.y, ub.heading, ub.j),
                "t {t}"
            );
        }
        assert_eq!(ra.targets_found, rb.targets_found, "t {t}");
        assert_eq!(ra.coverage, rb.coverage, "t {t}");
        assert_eq!(ra.uncertainty, rb.uncertainty, "t {t}");
        assert!(
            close(ra.residual_probability, rb.residual_probability),
            "t {t}"
        );
        assert!(close(ra.pos, rb.pos), "t {t}: {} {}", ra.pos, rb.pos);
    }
    // Something was searched.
    assert!(a.last().unwrap().coverage > 0.05);
}

/// A U-shaped 1600 x 800 area (a notch from the north between x 600 and
/// 1100, down to y 350), a lake the fixed-wing may cross (ceiling 100 m)
/// and a town no vehicle may.
fn u_shaped() -> Value {
    let mut doc = scenarios::document("paper-homogeneous").unwrap();
    doc["duration"] = json!(200.0);
    let patch = doc["variants"]["S3"].clone();
    uavsearch::mission::merge_patch(&mut doc, &patch);
    doc["variants"] = json!({});
    let shell = vec![
        [0.0, 0.0],
        [1600.0, 0.0],
        [1600.0, 800.0],
        [1100.0, 800.0],
        [1100.0, 350.0],
        [600.0, 350.0],
        [600.0, 800.0],
        [0.0, 800.0],
    ];
    let mut b = metres(&[
        shell,
        rect(300.0, 450.0, 450.0, 600.0),
        rect(1250.0, 100.0, 1400.0, 250.0),
    ]);
    b["hole_ceilings"] = json!([100.0, null]);
    doc["area"]["boundary"] = b;
    // Two targets are in the notch: moved out of it.
    doc["targets"]["positions"][0] = json!({"x": 1300.0, "y": 600.0});
    doc["targets"]["positions"][3] = json!({"x": 870.0, "y": 300.0});
    doc
}

#[test]
fn on_a_concave_area_with_holes_no_vehicle_is_ever_where_it_may_not_fly() {
    stays_where_it_may_fly(u_shaped());
}

/// HEDAC on the same area: its potential has zero flux at the edges and
/// the holes (`engine::potential`), and its vehicles keep out as well.
#[test]
fn hedac_on_a_concave_area_with_holes_stays_where_it_may_fly() {
    let mut doc = u_shaped();
    doc["planner"] = json!("hedac");
    stays_where_it_may_fly(doc);
}

fn stays_where_it_may_fly(doc: Value) {
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let outline: Outline = m.outline().unwrap();
    let grid = Grid::new(1600.0, 800.0, 4.0);
    let altitude = |kind: &str| m.vehicle_types[kind].altitude;
    let records = run(&doc, 11);
    let mut over_lake = 0;
    for r in &records {
        for u in r.uavs.iter().filter(|u| u.active) {
            assert!(
                outline.flies(&grid, u.x, u.y, altitude(&u.vehicle_type)),
                "t {}: UAV {} ({}) at ({}, {})",
                r.t,
                u.id,
                u.vehicle_type,
                u.x,
                u.y
            );
            if (300.0..450.0).contains(&u.x) && (450.0..600.0).contains(&u.y) {
                over_lake += 1;
            }
        }
        assert!((0.0..=1.0).contains(&r.coverage) && (0.0..=1.0).contains(&r.uncertainty));
    }
    // Only the fixed-wing, above the lake's ceiling, may have crossed it.
    let fixed_wing_only = records.iter().all(|r| {
        r.uavs.iter().all(|u| {
            u.vehicle_type == "fixed_wing"
                || !((300.0..450.0).contains(&u.x) && (450.0..600.0).contains(&u.y))
        })
    });
    assert!(fixed_wing_only, "a rotor over the lake ({over_lake} fixes)");
    let last = records.last().unwrap();
    assert!(last.coverage > 0.02, "{}", last.coverage);
    assert_eq!(records[0].targets_found, 0);
}

#[test]
fn metrics_count_only_the_searched_cells() {
    // Cells by centre (4 m cells, centres at 4 c + 2): 400 x 200, less the
    // notch (x in [600, 1100): 125 columns; y >= 350: rows 87..=199, 113)
    // and each hole (37 columns by 38 rows, or 38 by 37): 80,000 - 14,125
    // - 2 x 1,406 = 63,063. Before any look the uncertainty is 1 and the
    // coverage 0 over them.
    let doc = u_shaped();
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let grid = Grid::new(1600.0, 800.0, 4.0);
    let mask = uavsearch::engine::area::AreaMask::new(&grid, &m.outline().unwrap());
    assert_eq!(mask.searched_cells(), 80_000 - 125 * 113 - 2 * 37 * 38);
    let mut sim = m.simulation(1).unwrap();
    let r = sim.last_record();
    assert_eq!((r.uncertainty, r.coverage), (1.0, 0.0));
    // After a while: no look ever fell on a cell that is not searched, and
    // the coverage is the share of searched cells looked at.
    for _ in 0..60 {
        sim.step();
    }
    let looks: Vec<u32> = sim.global().looks().collect();
    let mut seen = 0;
    for (i, &l) in looks.iter().enumerate() {
        if mask.searched(i) {
            assert!(l < u16::MAX as u32, "{i}");
            seen += (l > 0) as usize;
        } else {
            assert_eq!(l, u16::MAX as u32, "cell {i} was looked at");
        }
    }
    assert!(seen > 0);
    let c = sim.last_record().coverage;
    assert_eq!(c, seen as f64 / mask.searched_cells() as f64);
}

/// About 3.9 x 3.3 km near 46 N, concave, with a square lake.
fn lon_lat_doc() -> Value {
    let mut doc = rotors(60.0);
    doc["vehicle_types"]
        .as_object_mut()
        .unwrap()
        .remove("fixed_wing");
    doc["denied_areas"] = json!([]);
    doc["targets"] = json!({"kind": "from_priors"});
    doc["area"] = json!({
        "cell": 10.0,
        "boundary": {"geometry": {"type": "Polygon", "coordinates": [
            [[10.0, 46.0], [10.05, 46.0], [10.05, 46.03], [10.02, 46.012], [10.0, 46.03], [10.0, 46.0]],
            [[10.01, 46.005], [10.015, 46.005], [10.015, 46.01], [10.01, 46.01], [10.01, 46.005]]
        ]}}
    });
    doc["priors"] = json!([{"x": 2000.0, "y": 600.0, "c": 0.3, "v": 100.0}]);
    doc["fleet"] = json!([
        {"type": "rotor", "x": 2000.0, "y": 300.0, "heading": 0.0},
        {"type": "rotor", "x": 3000.0, "y": 900.0, "heading": 90.0}
    ]);
    doc
}

#[test]
fn a_lon_lat_boundary_sets_the_rectangle_and_round_trips() {
    let doc = lon_lat_doc();
    let m = Mission::from_json(&doc.to_string()).unwrap_or_else(|e| panic!("{e:?}"));
    let (w, h) = (m.area.width, m.area.height);
    // 0.05 degrees of longitude at 46 N: 111.32 km cos 46 x 0.05 = 3.87 km;
    // 0.03 of latitude: 3.34 km (the ellipsoid's meridian arc).
    assert!((w - 3_870.0).abs() < 15.0, "{w}");
    assert!((h - 3_335.0).abs() < 15.0, "{h}");
    let o = m.area.origin.unwrap();
    assert!(
        (o.lon - 10.0).abs() < 1e-3 && (o.lat - 46.0).abs() < 1e-4,
        "{o:?}"
    );
    // Every vertex projects into the rectangle; the frame maps it back.
    let outline = m.outline().unwrap();
    let f = m.frame();
    for p in outline.parts[0]
        .shell
        .iter()
        .chain(&outline.parts[0].holes[0].ring)
    {
        assert!(
            p[0] > -1.0 && p[1] > -1.0 && p[0] < w + 1.0 && p[1] < h + 1.0,
            "{p:?}"
        );
        let [lon, lat] = f.lon_lat(p[0], p[1]);
        let (x, y) = f.local(lat, lon).unwrap();
        assert!((x - p[0]).abs() < 1e-6 && (y - p[1]).abs() < 1e-6);
    }
    // The resolved document parses to the same mission.
    let again = Mission::from_json(&serde_json::to_string(&m).unwrap()).unwrap();
    assert_eq!(again, m);
    // It runs.
    let mut sim = m.simulation(2).unwrap();
    for _ in 0..20 {
        sim.step();
    }
}

#[test]
fn bad_boundaries_are_refused_naming_the_field() {
    let with_boundary = |b: Value| {
        let mut doc = rotors(60.0);
        doc["area"]["boundary"] = b;
        doc
    };
    let bowtie = metres(&[vec![[0.0, 0.0], [800.0, 800.0], [800.0, 0.0], [0.0, 800.0]]]);
    let (f, msg) = error_of(&with_boundary(bowtie));
    assert_eq!(f, "area.boundary.geometry.coordinates");
    assert!(
        msg.contains("self-intersect") || msg.contains("intersect"),
        "{msg}"
    );

    let hole_out = metres(&[
        rect(0.0, 0.0, 800.0, 800.0),
        rect(900.0, 100.0, 1000.0, 200.0),
    ]);
    let (f, msg) = error_of(&with_boundary(hole_out));
    assert_eq!(f, "area.boundary.geometry.coordinates");
    assert!(
        msg.contains("interior") || msg.contains("exterior"),
        "{msg}"
    );

    let open = json!({"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [800, 0], [800, 800], [0, 800]]]}, "units": "metres"});
    let (f, msg) = error_of(&with_boundary(open));
    assert_eq!(f, "area.boundary.geometry.coordinates[0]");
    assert!(msg.contains("closed"), "{msg}");

    let mut far = rotors(60.0);
    far["area"] = json!({"cell": 10, "boundary": {"geometry": {"type": "Polygon", "coordinates": [
        [[10.0, 46.0], [200.0, 46.0], [10.05, 46.03], [10.0, 46.0]]]}}});
    let (f, msg) = error_of(&far);
    assert_eq!(f, "area.boundary.geometry.coordinates[0][1][0]");
    assert!(msg.contains("longitude 200"), "{msg}");

    let outside = metres(&[rect(0.0, 0.0, 1700.0, 800.0)]);
    let (f, _) = error_of(&with_boundary(outside));
    assert_eq!(f, "area.boundary.geometry.coordinates[0][1]");

    // A start in the notch of the U.
    let mut doc = u_shaped();
    doc["fleet"][0]["x"] = json!(800.0);
    doc["fleet"][0]["y"] = json!(600.0);
    let (f, msg) = error_of(&doc);
    assert_eq!(f, "fleet[0]");
    assert!(msg.contains("outside the area's boundary"), "{msg}");

    // A rotor may not start on the lake (ceiling 100 m, it flies at 40).
    let mut doc = u_shaped();
    doc["fleet"][0]["x"] = json!(400.0);
    doc["fleet"][0]["y"] = json!(500.0);
    assert_eq!(error_of(&doc).0, "fleet[0]");

    let mut doc = u_shaped();
    doc["survey_angle"] = json!(400.0);
    assert_eq!(error_of(&doc).0, "survey_angle");

    let mut doc = u_shaped();
    doc["area"]["boundary"]["hole_ceilings"] = json!([1.0, 2.0, 3.0]);
    assert_eq!(error_of(&doc).0, "area.boundary.hole_ceilings");
}

#[test]
fn the_plan_export_fences_the_boundary_and_excludes_its_holes() {
    let m = Mission::from_json(&lon_lat_doc().to_string()).unwrap();
    let plan = uavsearch::server::export::plan(&m, &[], 1).unwrap();
    let polygons = plan["geoFence"]["polygons"].as_array().unwrap();
    let ring = |k: usize| -> Vec<[f64; 2]> {
        serde_json::from_value(polygons[k]["polygon"].clone()).unwrap()
    };
    assert_eq!(polygons[0]["inclusion"], json!(true));
    assert_eq!(polygons[1]["inclusion"], json!(false));
    // `[lat, lon]`, the input's vertices back to a micro-degree.
    let shell = ring(0);
    let given = [
        [46.0, 10.0],
        [46.0, 10.05],
        [46.03, 10.05],
        [46.012, 10.02],
        [46.03, 10.0],
    ];
    assert_eq!(shell.len(), given.len());
    for (a, b) in shell.iter().zip(&given) {
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "{a:?} {b:?}"
        );
    }
    let lake = ring(1);
    assert!((lake[0][0] - 46.005).abs() < 1e-9 && (lake[0][1] - 10.01).abs() < 1e-9);
    // The mission's denied areas follow (none here).
    assert_eq!(polygons.len(), 2);
}

/// The global map's `p` at `(x, y)`.
fn p_at(sim: &uavsearch::engine::sim::Simulation, x: f64, y: f64) -> f64 {
    let g = sim.grid();
    let (cx, cy) = g.cell_of(x, y);
    sim.global()
        .probability(sim.sensor_model(), g.index(cx, cy))
}

#[test]
fn segments_spread_their_poa_over_their_cells_and_overlaps_add() {
    // A: [100, 164]^2, 16 x 16 = 256 cells (centres 4 c + 2, c = 25..=40),
    // POA 0.4: 0.4 / 256 = 0.0015625 a cell. B: [132, 164]^2, 8 x 8 = 64
    // cells inside A's corner, POA 0.1: 0.0015625 a cell. The overlap is
    // the densest (0.003125) and gets segment_peak 0.3; A alone 0.15;
    // elsewhere the floor 0.01.
    let mut doc = rotors(60.0);
    doc["priors"] = json!([]);
    doc["targets"] = json!({"kind": "explicit", "positions": [{"x": 1000.0, "y": 600.0}]});
    doc["segments"] = json!([
        {"points": rect(100.0, 100.0, 164.0, 164.0), "poa": 0.4},
        {"points": rect(132.0, 132.0, 164.0, 164.0), "poa": 0.1}
    ]);
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let sim = m.simulation(0).unwrap();
    let p = |x: f64, y: f64| p_at(&sim, x, y);
    assert!(
        (p(102.0, 102.0) - 0.15).abs() < 1e-12,
        "{}",
        p(102.0, 102.0)
    );
    assert!((p(130.0, 162.0) - 0.15).abs() < 1e-12);
    assert!((p(134.0, 134.0) - 0.3).abs() < 1e-12, "{}", p(134.0, 134.0));
    assert!((p(162.0, 162.0) - 0.3).abs() < 1e-12);
    assert!((p(98.0, 102.0) - 0.01).abs() < 1e-12);
    assert!((p(166.0, 150.0) - 0.01).abs() < 1e-12);

    // On the U: a segment across the notch's edge spreads its POA over its
    // searched cells only; the notch's cells keep p = 0.
    let mut doc = u_shaped();
    doc["priors"] = json!([]);
    doc["segments"] = json!([{"points": rect(500.0, 300.0, 700.0, 500.0), "poa": 0.5}]);
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let sim = m.simulation(0).unwrap();
    let p = |x: f64, y: f64| p_at(&sim, x, y);
    assert!((p(502.0, 302.0) - 0.3).abs() < 1e-12);
    assert!((p(598.0, 498.0) - 0.3).abs() < 1e-12);
    assert_eq!(p(650.0, 450.0), 0.0);
    assert!((p(650.0, 310.0) - 0.3).abs() < 1e-12);
}

#[test]
fn bad_segments_are_refused_naming_the_field() {
    let with = |seg: Value| {
        let mut doc = u_shaped();
        doc["segments"] = json!([seg]);
        doc
    };
    let square = rect(100.0, 100.0, 200.0, 200.0);
    assert_eq!(
        error_of(&with(json!({"points": square, "poa": 1.5}))).0,
        "segments[0].poa"
    );
    assert_eq!(
        error_of(&with(
            json!({"points": square, "lon_lat": square, "poa": 0.5})
        ))
        .0,
        "segments[0]"
    );
    assert_eq!(
        error_of(&with(json!({"points": [[0, 0], [10, 10]], "poa": 0.5}))).0,
        "segments[0].points"
    );
    let (f, msg) = error_of(&with(
        json!({"points": [[100, 100], [200, 200], [200, 100], [100, 200]], "poa": 0.5}),
    ));
    assert_eq!(f, "segments[0]");
    assert!(msg.contains("valid polygon"), "{msg}");
    let (f, msg) = error_of(&with(
        json!({"points": rect(700.0, 500.0, 900.0, 700.0), "poa": 0.5}),
    ));
    assert_eq!(f, "segments[0]");
    assert!(msg.contains("no searched cell"), "{msg}");
    assert_eq!(
        error_of(&with(
            json!({"lon_lat": [[10, 46], [10.1, 46], [10, 46.1]], "poa": 0.5})
        ))
        .0,
        "segments[0].lon_lat"
    );
}

#[test]
fn positions_may_be_given_in_lon_lat_and_are_projected_into_the_frame() {
    let mut doc = lon_lat_doc();
    doc["fleet"] = json!([
        {"type": "rotor", "lon": 10.025, "lat": 46.003, "heading": 0.0},
        {"type": "rotor", "x": 3000.0, "y": 900.0, "heading": 90.0}
    ]);
    doc["priors"] = json!([{"lon": 10.03, "lat": 46.006, "c": 0.3, "v": 100.0}]);
    doc["targets"] = json!({"kind": "explicit", "positions": [{"lon": 10.031, "lat": 46.0065}]});
    doc["denied_areas"] = json!([
        {"shape": {"kind": "circle", "lon": 10.04, "lat": 46.004, "radius": 50.0}},
        {"shape": {"kind": "polygon", "lon_lat": [[10.042, 46.008], [10.044, 46.008], [10.044, 46.009]]}, "ceiling": 100.0}
    ]);
    let m = Mission::from_json(&doc.to_string()).unwrap_or_else(|e| panic!("{e:?}"));
    let f = m.frame();
    let at = |lon: f64, lat: f64| f.local(lat, lon).unwrap();
    let (x, y) = at(10.025, 46.003);
    assert_eq!((m.fleet[0].x, m.fleet[0].y), (x, y));
    assert_eq!((m.fleet[1].x, m.fleet[1].y), (3000.0, 900.0));
    assert_eq!((m.priors[0].x, m.priors[0].y), at(10.03, 46.006));
    // The document written back is in metres and parses to the same.
    let back = serde_json::to_value(&m).unwrap();
    assert!(back["fleet"][0].get("lon").is_none() && back["fleet"][0]["x"].is_number());
    assert_eq!(Mission::from_json(&back.to_string()).unwrap(), m);
    // A variant may move things in lon/lat too.
    let mut doc2 = doc.clone();
    doc2["variants"] = json!({"east": {"fleet": [{"type": "rotor", "lon": 10.035, "lat": 46.003, "heading": 0.0}]}});
    let v = Mission::from_json(&doc2.to_string())
        .unwrap()
        .with_variant("east")
        .unwrap();
    assert_eq!((v.fleet[0].x, v.fleet[0].y), at(10.035, 46.003));
    // Landing sites too (for a type with an endurance); one outside the
    // boundary, in its notch, is refused by name.
    let mut sites = doc.clone();
    sites["vehicle_types"]["rotor"]["endurance"] = json!(900);
    sites["landing_sites"] = json!([{"x": 100.0, "y": 100.0}, {"lon": 10.026, "lat": 46.002}]);
    let m = Mission::from_json(&sites.to_string()).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(
        (m.landing_sites[1].x, m.landing_sites[1].y),
        at(10.026, 46.002)
    );
    sites["landing_sites"][0] = json!({"lon": 10.02, "lat": 46.025});
    let (f, msg) = error_of(&sites);
    assert_eq!(f, "landing_sites[0]");
    assert!(msg.contains("boundary"), "{msg}");

    let mut both = doc.clone();
    both["fleet"][0]["x"] = json!(10.0);
    assert_eq!(error_of(&both).0, "fleet[0]");
    let mut far = doc.clone();
    far["priors"][0]["lat"] = json!(95.0);
    let (f, msg) = error_of(&far);
    assert_eq!(f, "priors[0]");
    assert!(msg.contains("lat 95"), "{msg}");
    // A rectangle without an origin has no lon/lat.
    let mut plain = rotors(60.0);
    plain["fleet"][0] = json!({"type": "rotor", "lon": 10.0, "lat": 46.0, "heading": 0.0});
    let (f, msg) = error_of(&plain);
    assert_eq!(f, "fleet[0]");
    assert!(msg.contains("origin"), "{msg}");
    // An unknown field is still named as before.
    let mut typo = rotors(60.0);
    typo["fleet"][0]["altitude"] = json!(3);
    assert_eq!(error_of(&typo).0, "fleet[0].altitude");
}

/// A concave area (a notch from the north, a slanted east edge) with two
/// holes no vehicle may fly over, four rotors, no denied areas.
fn concave_with_two_holes(planner: &str, duration: f64) -> Value {
    let mut doc = rotors(duration);
    doc["planner"] = json!(planner);
    doc["denied_areas"] = json!([]);
    doc["targets"] = json!({"kind": "explicit", "positions": []});
    doc["fleet"] = json!([
        {"type": "rotor", "x": 100.0, "y": 100.0, "heading": 0.0},
        {"type": "rotor", "x": 140.0, "y": 100.0, "heading": 0.0},
        {"type": "rotor", "x": 180.0, "y": 100.0, "heading": 0.0},
        {"type": "rotor", "x": 220.0, "y": 100.0, "heading": 0.0},
    ]);
    let shell = vec![
        [0.0, 0.0],
        [1300.0, 0.0],
        [1600.0, 800.0],
        [1000.0, 800.0],
        [800.0, 380.0],
        [600.0, 800.0],
        [0.0, 800.0],
    ];
    let b = metres(&[
        shell,
        rect(250.0, 400.0, 420.0, 560.0),
        vec![[1100.0, 200.0], [1300.0, 260.0], [1150.0, 400.0]],
    ]);
    doc["area"]["boundary"] = b;
    doc
}

/// The lawnmower laid out on the area (issue 12, item 5): tracks across
/// its narrowest width, cut by the holes, shared among the rotors; at
/// least 98 % of the searched cells seen, no track point and no rotor
/// where it may not fly.
#[test]
fn the_lawnmower_covers_a_concave_area_with_two_holes() {
    let doc = concave_with_two_holes("lawnmower", 1500.0);
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let outline = m.outline().unwrap();
    let grid = Grid::new(1600.0, 800.0, 4.0);
    let mut sim = m.simulation(2).unwrap();
    let routes: Vec<Vec<(f64, f64)>> = (0..4).map(|i| sim.route(i).unwrap().own.clone()).collect();
    for (i, r) in routes.iter().enumerate() {
        assert!(r.len() >= 6, "rotor {i}: {} waypoints", r.len());
        for p in r {
            assert!(
                outline.flies(&grid, p.0, p.1, 40.0),
                "rotor {i}: waypoint {p:?}"
            );
        }
    }
    // Shared by length: each rotor's tracks within a fifth of the mean.
    let len = |r: &Vec<(f64, f64)>| -> f64 {
        r.chunks(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum()
    };
    let mean = routes.iter().map(len).sum::<f64>() / 4.0;
    for r in &routes {
        assert!((len(r) - mean).abs() < 0.2 * mean, "{} vs {mean}", len(r));
    }
    let mut coverage = 0.0;
    for _ in 0..m.steps() {
        let r = sim.step().record;
        for u in r.uavs.iter().filter(|u| u.active) {
            assert!(
                outline.flies(&grid, u.x, u.y, 40.0),
                "t {}: UAV {} at ({}, {})",
                r.t,
                u.id,
                u.x,
                u.y
            );
        }
        coverage = r.coverage;
    }
    eprintln!("lawnmower coverage of the concave area with two holes: {coverage:.4}");
    assert!(coverage >= 0.98, "coverage {coverage}");
}

/// The expanding square cut to the area: every waypoint where the rotors
/// may fly, nobody ever elsewhere.
#[test]
fn the_expanding_square_is_cut_to_the_area() {
    let doc = concave_with_two_holes("expanding_square", 300.0);
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let outline = m.outline().unwrap();
    let grid = Grid::new(1600.0, 800.0, 4.0);
    let mut sim = m.simulation(2).unwrap();
    for i in 0..4 {
        let r = &sim.route(i).unwrap().own;
        assert!(r.len() > 10);
        assert!(r.iter().all(|p| outline.flies(&grid, p.0, p.1, 40.0)));
    }
    for _ in 0..m.steps() {
        let r = sim.step().record;
        assert!(
            r.uavs
                .iter()
                .filter(|u| u.active)
                .all(|u| outline.flies(&grid, u.x, u.y, 40.0))
        );
    }
    assert!(sim.last_record().coverage > 0.1);
}

/// `targets: drawn` draws from the whole prior map: with one segment
/// over the floor (p 0.3 against 1e-9 on 20,000 times as many cells),
/// every hiker of every seed is in the segment; the same seed draws the
/// same hikers, another seed others.
#[test]
fn drawn_targets_come_from_the_prior_map() {
    let mut doc = rotors(30.0);
    doc["priors"] = json!([]);
    doc["p_floor"] = json!(1e-9);
    doc["targets"] = json!({"kind": "drawn", "count": 4});
    doc["segments"] = json!([{"points": rect(1000.0, 100.0, 1100.0, 200.0), "poa": 0.5}]);
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let mut all = Vec::new();
    for seed in 0..20 {
        let t = m.true_targets(seed).unwrap();
        assert_eq!(t.len(), 4);
        for p in &t {
            assert!(
                (1000.0..1100.0).contains(&p.x) && (100.0..200.0).contains(&p.y),
                "seed {seed}: {p:?}"
            );
        }
        // Four different cells.
        let mut cells: Vec<usize> = t.iter().map(|p| p.cell).collect();
        cells.dedup();
        assert_eq!(cells.len(), 4);
        assert_eq!(t, m.true_targets(seed).unwrap());
        all.push(t);
    }
    assert_ne!(all[0], all[1]);
    let mut doc = rotors(30.0);
    doc["targets"] = json!({"kind": "drawn", "count": 0});
    assert_eq!(error_of(&doc).0, "targets.count");
}

/// Right of way: two rotors starting in one cell with one heading (as an
/// import that places a fleet 10 m apart on 10 m cells can) part company;
/// without it they plan alike and fly as one for the whole run (on
/// `lake-search` two rotors did, all 1800 steps).
#[test]
fn two_rotors_in_one_cell_part_company() {
    let mut doc = rotors(120.0);
    doc["fleet"] = json!([
        {"type": "rotor", "x": 200.0, "y": 100.0, "heading": 0.0},
        {"type": "rotor", "x": 201.0, "y": 101.0, "heading": 0.0},
    ]);
    let records = run(&doc, 3);
    let together: Vec<u32> = records
        .iter()
        .enumerate()
        .filter(|(_, r)| {
            let (a, b) = (&r.uavs[0], &r.uavs[1]);
            (a.x - b.x).hypot(a.y - b.y) < 1.0
        })
        .map(|(k, _)| k as u32)
        .collect();
    // At j = 8 the jump grid turns them apart only slowly: they part
    // within 20 steps (16 here) and never meet in one cell again.
    assert!(
        together.iter().all(|&k| k < 20),
        "together at steps {together:?} of {}",
        records.len()
    );
}

/// The published expert table's border rule (a longer horizon and no
/// `kw3` term near the area's edge) holds at a hole's edge too: a rotor
/// 50 m from a hole, far from the rectangle's edges, is near a border;
/// one in the open is not.
#[test]
fn a_hole_is_a_border_for_the_expert_system() {
    let mut doc = u_shaped();
    doc["duration"] = json!(4.0);
    doc["vehicle_types"]["rotor"]["expert"] = json!({"kind": "published"});
    let rotor = doc["fleet"][0].clone();
    let at = |x: f64, y: f64| {
        let mut r = rotor.clone();
        r["x"] = json!(x);
        r["y"] = json!(y);
        r["heading"] = json!(90.0);
        r.as_object_mut().unwrap().remove("lost_at");
        r
    };
    doc["fleet"] = json!([at(1200.0, 175.0), at(300.0, 200.0)]);
    let records = run(&doc, 3);
    let first = &records[1].uavs;
    assert_eq!((first[0].m, first[0].kw[2]), (10, 0.0), "{:?}", first[0]);
    assert_ne!((first[1].m, first[1].kw[2]), (10, 0.0), "{:?}", first[1]);
}

/// Rotors on batteries on the U-shaped area, two of them searching its
/// east arm with their launch points in the west arm: the straight line
/// home crosses the notch (outside the area), the way round its foot is
/// about a third longer. Every flight home must take no longer than its
/// estimate, and none may end in an emergency landing (until 2026-12-22
/// the way home did not know the outline and both happened).
#[test]
fn rotors_on_batteries_come_home_round_the_notch_within_their_estimate() {
    let mut doc = u_shaped();
    doc["duration"] = json!(600.0);
    doc["vehicle_types"]["rotor"]["endurance"] = json!(180.0);
    doc["vehicle_types"]["rotor"]["reserve"] = json!(20.0);
    doc["fleet"] = json!([
        {"type": "rotor", "x": 200, "y": 100, "relaunch": true, "turnaround": 30},
        {"type": "rotor", "x": 1300, "y": 700, "heading": 180, "launch": {"x": 300, "y": 700}, "relaunch": true, "turnaround": 30},
        {"type": "rotor", "x": 1450, "y": 600, "heading": 180, "launch": {"x": 250, "y": 650}, "relaunch": true, "turnaround": 30}
    ]);
    let m = Mission::from_json(&doc.to_string()).unwrap_or_else(|e| panic!("{e:?}"));
    let mut from_east = 0;
    for seed in [1, 2] {
        let out = m.simulation(seed).unwrap().run();
        assert_eq!(out.summary.constraint_violations, 0, "seed {seed}");
        for (k, e) in out.events.iter().enumerate() {
            let EventKind::ReturnStarted { uav, needed, .. } = e.kind else {
                continue;
            };
            let Some((t, emergency)) = out.events[k..].iter().find_map(|l| match l.kind {
                EventKind::Landed {
                    uav: u, emergency, ..
                } if u == uav => Some((l.t, emergency)),
                _ => None,
            }) else {
                continue;
            };
            let from = &out.series[e.step as usize].uavs[uav as usize - 1];
            from_east += (from.x > 1100.0 && from.y > 350.0) as u32;
            assert!(!emergency, "seed {seed}: UAV {uav} landed away from home");
            assert!(
                t - e.t <= needed,
                "seed {seed}: UAV {uav} from ({}, {}) flew home in {} s, estimated {needed} s",
                from.x,
                from.y,
                t - e.t
            );
        }
    }
    assert!(
        from_east >= 2,
        "only {from_east} returns from the east arm's north"
    );
}
