//! Drift (issue "targets that drift"): the maps predict, late records are
//! carried forward, and a drifting mission runs clean.

mod common;

use uavsearch::mission::CommsMode;

/// `sea-drift` made small enough to step in a test: 2 x 1 km at 20 m,
/// three rotors close together, the person near them.
fn small(mode: CommsMode) -> uavsearch::mission::Mission {
    let mut m = common::scenario_mission("sea-drift", 240.0);
    m.area.width = 2000.0;
    m.area.height = 1000.0;
    m.priors[0].x = 900.0;
    m.priors[0].y = 400.0;
    m.drift.as_mut().unwrap().field = None;
    m.drift.as_mut().unwrap().prior_age = 600.0;
    m.fleet.truncate(3);
    for (k, f) in m.fleet.iter_mut().enumerate() {
        f.x = 700.0;
        f.y = 300.0 + 150.0 * k as f64;
    }
    m.comms.mode = mode;
    m
}

#[test]
fn under_ideal_links_every_predicting_map_is_the_global_map_bit_for_bit() {
    let m = small(CommsMode::Ideal);
    let mut sim = m.simulation(3).unwrap();
    for _ in 0..40 {
        sim.step();
        assert!(sim.uavs().iter().all(|u| u.belief.is_predicting()));
        common::assert_maps_are_global(&sim);
    }
}

#[test]
fn under_range_links_records_heard_at_once_give_the_global_map() {
    // While the rotors are within their 1 km radios of each other, every
    // record arrives at the step it was made: through packages and replay
    // (carried by zero cells) the maps are the global map.
    let m = small(CommsMode::Range);
    let mut sim = m.simulation(3).unwrap();
    let mut checked = 0;
    for _ in 0..40 {
        sim.step();
        let p: Vec<(f64, f64)> = sim
            .uavs()
            .iter()
            .map(|u| sim.grid().centre(u.pose.cx, u.pose.cy))
            .collect();
        let close = p
            .iter()
            .all(|a| p.iter().all(|b| (a.0 - b.0).hypot(a.1 - b.1) < 900.0));
        if !close {
            break;
        }
        checked += 1;
        assert!(sim.uavs().iter().all(|u| u.active));
        common::assert_maps_are_global(&sim);
    }
    assert!(checked >= 5, "{checked}");
}

#[test]
fn a_drifting_mission_runs_clean_and_static_belief_never_predicts() {
    let m = small(CommsMode::Range);
    let out = m.simulation(5).unwrap().run();
    assert_eq!(out.summary.constraint_violations, 0);
    assert!(out.summary.pos_auc > 0.0);
    let mut frozen = small(CommsMode::Range);
    frozen.drift.as_mut().unwrap().believed = false;
    let mut sim = frozen.simulation(5).unwrap();
    for _ in 0..20 {
        sim.step();
    }
    assert!(sim.uavs().iter().all(|u| !u.belief.is_predicting()));
    assert!(!sim.global().is_predicting());
    // The same truth: both runs' person starts at the same place.
    assert_eq!(m.true_targets(5).unwrap(), frozen.true_targets(5).unwrap());
}

/// Drift on an area of any shape: the small sea with an island (a hole)
/// and its east edge cut off. The person never drifts into the island or
/// out of the area, the maps hold no probability there, and a boundary
/// equal to the rectangle drifts exactly as the rectangle does.
#[test]
fn drift_on_an_area_with_an_island() {
    use serde_json::json;
    use uavsearch::mission::Mission;
    let mut doc = serde_json::to_value(small(CommsMode::Ideal)).unwrap();
    let ring = |pts: &[[f64; 2]]| {
        let mut r: Vec<_> = pts.iter().map(|p| json!(p)).collect();
        r.push(json!(pts[0]));
        r
    };
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| ring(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]]);
    let same = {
        let mut d = doc.clone();
        d["area"]["boundary"] = json!({"units": "metres",
            "geometry": {"type": "Polygon", "coordinates": [rect(0.0, 0.0, 2000.0, 1000.0)]}});
        d
    };
    let (a, b) = (
        Mission::from_json(&doc.to_string()).unwrap(),
        Mission::from_json(&same.to_string()).unwrap(),
    );
    let (ra, rb) = (
        a.simulation(5).unwrap().run(),
        b.simulation(5).unwrap().run(),
    );
    assert_eq!(ra.series, rb.series, "a boundary equal to the rectangle");
    doc["area"]["boundary"] = json!({"units": "metres", "geometry": {"type": "Polygon",
        "coordinates": [rect(0.0, 0.0, 1700.0, 1000.0), rect(1000.0, 350.0, 1200.0, 550.0)]}});
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let outline = m.outline().unwrap();
    let grid = uavsearch::engine::grid::Grid::new(2000.0, 1000.0, m.area.cell);
    let mut sim = m.simulation(5).unwrap();
    for _ in 0..m.steps() {
        sim.step();
        for t in &sim.world().targets {
            assert!(outline.searches(&grid, t.x, t.y), "the person at {t:?}");
        }
    }
    let g = sim.global();
    let model = *sim.sensor_model();
    for i in 0..g.len() {
        // (A predicting map keeps its probabilities above the smallest
        // positive float.)
        if !sim.searched(i) {
            assert!(g.probability(&model, i) < 1e-300, "cell {i}");
        }
    }
    assert_eq!(sim.summary().constraint_violations, 0);
}
