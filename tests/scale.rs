//! Fleets of a hundred (issue 14): the largest missions validate and step,
//! and the bucket grid that finds links and near misses finds exactly the
//! pairs an all-pairs loop finds. The full-length runs are `bench-scale`'s.

use std::collections::BTreeSet;

use serde_json::json;
use uavsearch::engine::metrics::EventKind;
use uavsearch::experiment::scale::{self, Size};
use uavsearch::mission::Mission;

#[test]
fn a_hundred_rotors_on_a_million_cells_validate_and_step() {
    let m = scale::mission(Size::ISSUE[2], 3600.0, 0, "mpc").expect("valid");
    assert_eq!(m.fleet.len(), 100);
    let mut sim = m.simulation(0).expect("builds");
    assert_eq!(sim.grid().len(), 1_000_000);
    // 13 bytes a cell a map: 101 maps of 1M cells in 1.3 GB.
    assert_eq!(sim.global().bytes_per_cell(), 13);
    for _ in 0..3 {
        let r = sim.step();
        assert_eq!(r.record.uavs.len(), 100);
        assert!(r.record.uavs.iter().all(|u| u.active));
    }
    let s = sim.summary();
    assert_eq!(s.constraint_violations, 0);
    assert!(s.final_coverage > 0.0, "the fleet looked");
}

#[test]
fn new_missions_default_planner_steps_a_hundred_rotors_on_a_million_cells() {
    // The guided MPC: every rotor solves its potential (125 x 125 blocks)
    // at the first step and again from its map's changed blocks 5 s on.
    let m = scale::mission(Size::ISSUE[2], 3600.0, 0, "guided_mpc").expect("valid");
    let mut sim = m.simulation(0).expect("builds");
    for _ in 0..6 {
        let r = sim.step();
        assert!(r.record.uavs.iter().all(|u| u.active));
    }
    assert_eq!(sim.summary().constraint_violations, 0);
    // An unknown planner is refused with its field.
    let e = scale::mission(Size::ISSUE[0], 60.0, 0, "simplex").unwrap_err();
    assert!(e.to_string().contains("planner"), "{e}");
}

/// 40 rotors packed into 400 m x 400 m: links and near misses galore.
fn crowd(packet_loss: f64) -> Mission {
    let fleet: Vec<_> = (0..40)
        .map(|i| json!({"type": "rotor", "x": 20 + (i % 8) * 50, "y": 40 + (i / 8) * 80, "heading": (i * 45) % 360}))
        .collect();
    Mission::from_json(
        &json!({
            "name": "crowd",
            "area": {"width": 400, "height": 400, "cell": 4},
            "duration": 40,
            "priors": [{"x": 200, "y": 200, "c": 0.3, "v": 60}],
            "targets": {"kind": "from_priors"},
            "comms": {"mode": "range", "packet_loss": packet_loss},
            "vehicle_types": {"rotor": {
                "role": "rotor", "altitude": 40, "speed_min": 0, "speed_max": 15, "accel_max": 10,
                "sensor": {"width": 20, "length": 20, "forward": 0},
                "comm_range": 90, "perception_range": 100
            }},
            "fleet": fleet
        })
        .to_string(),
    )
    .expect("valid")
}

#[test]
fn links_and_near_misses_are_exactly_the_pairs_in_range() {
    let mut sim = crowd(0.0).simulation(3).expect("builds");
    let (mut near_before, mut misses) = (BTreeSet::new(), 0);
    while !sim.is_finished() {
        let r = sim.step();
        // Positions at the exchange are the record's (flight comes first).
        let at: Vec<(f64, f64)> = r.record.uavs.iter().map(|u| (u.x, u.y)).collect();
        let ids: Vec<u32> = r.record.uavs.iter().map(|u| u.id).collect();
        let dist = |a: usize, b: usize| (at[a].0 - at[b].0).hypot(at[a].1 - at[b].1);
        let mut want = Vec::new();
        for rcv in 0..at.len() {
            for snd in 0..at.len() {
                if rcv != snd && dist(rcv, snd) <= 90.0 {
                    want.push((ids[snd], ids[rcv]));
                }
            }
        }
        assert_eq!(r.links, want, "step {}", r.record.step);
        let mut near_now = BTreeSet::new();
        for a in 0..at.len() {
            for b in a + 1..at.len() {
                if dist(a, b) < 10.0 {
                    near_now.insert((ids[a], ids[b]));
                }
            }
        }
        let got: Vec<(u32, u32)> = r
            .events
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::NearMiss { a, b, .. } => Some((a, b)),
                _ => None,
            })
            .collect();
        let fresh: Vec<(u32, u32)> = near_now.difference(&near_before).copied().collect();
        assert_eq!(got, fresh, "step {}", r.record.step);
        misses += got.len();
        near_before = near_now;
    }
    assert!(misses > 0, "the crowd has near misses to find");
}

#[test]
fn lossy_links_are_a_subset_drawn_in_all_pairs_order() {
    // The same seed twice gives the same links (the draws' order is fixed),
    // and every link is a pair in range.
    let run = |seed| {
        let mut sim = crowd(0.3).simulation(seed).expect("builds");
        let mut all = Vec::new();
        for _ in 0..10 {
            all.push(sim.step().links);
        }
        all
    };
    let (a, b) = (run(5), run(5));
    assert_eq!(a, b);
    let lossless = {
        let mut sim = crowd(0.0).simulation(5).expect("builds");
        sim.step().links
    };
    assert!(a[0].len() < lossless.len() && a[0].iter().all(|l| lossless.contains(l)));
}
