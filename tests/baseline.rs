//! The baseline planners (lawnmower, expanding square) on the real engine,
//! and the probability of success against hand-computed values.

use serde_json::{Value, json};

mod common;

use uavsearch::engine::belief::{Pos, log_odds, prior_probability};
use uavsearch::engine::metrics::EventKind;
use uavsearch::engine::sim::Simulation;
use uavsearch::mission::Command;
use uavsearch::mission::{Mission, from_value, scenarios::scenario};

/// A 400 x 200 m area, cell 4 m, two rotors with 40 x 40 m footprints
/// starting at the west edge, ideal communication, no targets.
fn small(planner: &str, duration: f64) -> Value {
    json!({
        "name": "small",
        "area": {"width": 400, "height": 200, "cell": 4},
        "duration": duration,
        "planner": planner,
        "vehicle_types": {"rotor": {
            "role": "rotor", "altitude": 40, "speed_min": 0, "speed_max": 35, "accel_max": 10,
            "sensor": {"width": 40, "length": 40, "forward": 0},
            "comm_range": 500, "perception_range": 300
        }},
        "fleet": [
            {"type": "rotor", "x": 20, "y": 20, "heading": 90},
            {"type": "rotor", "x": 380, "y": 20, "heading": 90}
        ],
        "comms": {"mode": "ideal"}
    })
}

fn mission(doc: Value) -> Mission {
    from_value(doc).expect("a valid mission")
}

/// Share of the cells with centres in `x0..x1` that the fleet looked at.
fn strip_coverage(sim: &Simulation, x0: f64, x1: f64) -> f64 {
    let g = sim.grid();
    let looks = sim.global().looks();
    let (mut seen, mut all) = (0, 0);
    for (i, k) in looks.enumerate() {
        let (x, _) = g.centre_of_index(i);
        if x >= x0 && x < x1 {
            all += 1;
            seen += (k > 0) as usize;
        }
    }
    seen as f64 / all as f64
}

#[test]
fn each_lawnmower_rotor_sweeps_its_own_strip() {
    let mut sim = mission(small("lawnmower", 300.0)).simulation(0).unwrap();
    let mut max_x_of_uav1 = 0.0f64;
    let mut min_x_of_uav2 = f64::INFINITY;
    // Five lanes of 160 m at up to 32 m/s, with turns: well within 150 s.
    for _ in 0..150 {
        let r = sim.step();
        max_x_of_uav1 = max_x_of_uav1.max(r.record.uavs[0].x);
        min_x_of_uav2 = min_x_of_uav2.min(r.record.uavs[1].x);
    }
    // Strips of 200 m; each rotor stays in its own (a turn may bulge out
    // by a few cells).
    assert!(max_x_of_uav1 < 216.0, "UAV 1 reached x = {max_x_of_uav1}");
    assert!(min_x_of_uav2 > 184.0, "UAV 2 reached x = {min_x_of_uav2}");
    // Both strips are covered, edge to edge, but for a few corner cells
    // that turns cut (1.5%, 37 of the 2,500 cells).
    for (x0, x1) in [(0.0, 200.0), (200.0, 400.0)] {
        let c = strip_coverage(&sim, x0, x1);
        assert!(c >= 0.985, "strip {x0}..{x1}: {c}");
    }
}

#[test]
fn route_followers_keep_the_vehicle_limits() {
    for planner in ["lawnmower", "expanding_square"] {
        let out = mission(small(planner, 300.0)).simulation(3).unwrap().run();
        // Rotors' speed limit: j <= 8 at 35 m/s on 4 m cells.
        common::assert_legal_moves(&out.series, 4.0, 8, planner);
        assert_eq!(out.summary.constraint_violations, 0, "{planner}");
    }
}

#[test]
fn lawnmower_detours_around_a_known_denied_area() {
    // A circle on UAV 1's lanes, known from the start (within perception).
    let mut doc = small("lawnmower", 300.0);
    doc["denied_areas"] = json!([{"shape": {"kind": "circle", "x": 100, "y": 100, "radius": 30}}]);
    let m = mission(doc);
    let out = m.simulation(1).unwrap().run();
    assert_eq!(out.summary.constraint_violations, 0);
    assert_eq!(out.summary.no_feasible_plan, 0);
    // It went around, on both sides, and covered what lies beyond: the
    // cells of its strip away from the circle (farther than its 20 m
    // margin and half a footprint), all but a few where turns cut corners.
    let mut sim = m.simulation(1).unwrap();
    for _ in 0..300 {
        sim.step();
    }
    let g = sim.grid();
    let looks = sim.global().looks();
    let (mut missed, mut all) = (0, 0);
    for (i, k) in looks.enumerate() {
        let (x, y) = g.centre_of_index(i);
        let d = (x - 100.0).hypot(y - 100.0);
        if x < 200.0 && d > 30.0 + 20.0 + 20.0 {
            all += 1;
            missed += (k == 0) as usize;
        }
    }
    assert!(
        (missed as f64) < 0.01 * all as f64,
        "{missed} of {all} cells of the strip away from the circle never seen"
    );
    // Flown past the circle north and south of it.
    let passed = |north: bool| {
        out.series.iter().any(|r| {
            let u = &r.uavs[0];
            (u.x - 100.0).abs() < 20.0 && if north { u.y > 140.0 } else { u.y < 60.0 }
        })
    };
    assert!(passed(true) && passed(false));
}

#[test]
fn the_others_take_over_a_lost_rotors_strip() {
    let mut doc = small("lawnmower", 400.0);
    doc["fleet"][1]["lost_at"] = json!(20.0);
    let m = mission(doc);
    let mut sim = m.simulation(0).unwrap();
    let mut lost_at = None;
    for _ in 0..400 {
        let r = sim.step();
        if r.events
            .iter()
            .any(|e| matches!(e.kind, EventKind::UavLost { uav: 2, .. }))
        {
            lost_at = Some(r.record.t);
            // At the loss UAV 2 had covered only part of its strip.
            assert!(strip_coverage(&sim, 200.0, 400.0) < 0.5);
        }
    }
    assert_eq!(lost_at, Some(20.0));
    // UAV 1 swept its own strip and then UAV 2's.
    assert!(strip_coverage(&sim, 0.0, 200.0) > 0.99);
    assert!(
        strip_coverage(&sim, 200.0, 400.0) > 0.99,
        "{}",
        strip_coverage(&sim, 200.0, 400.0)
    );

    // The same with a command instead of a schedule.
    let m = mission(small("expanding_square", 400.0));
    let mut sim = m.simulation(0).unwrap();
    for _ in 0..10 {
        sim.step();
    }
    m.apply(&mut sim, &Command::LoseUav { uav: 1 }).unwrap();
    for _ in 0..390 {
        sim.step();
    }
    // One rotor flies both arms of the spiral (clamped into a 2:1 area, so
    // the edges take several passes).
    let all = strip_coverage(&sim, 0.0, 400.0);
    assert!(all > 0.9, "{all}");
}

#[test]
fn expanding_square_starts_at_the_highest_prior_peak() {
    let mut doc = small("expanding_square", 60.0);
    doc["priors"] = json!([
        {"x": 100, "y": 60, "c": 0.2, "v": 30},
        {"x": 300, "y": 140, "c": 0.5, "v": 30}
    ]);
    let out = (mission(doc)).simulation(0).unwrap().run();
    // Both arms start about the 0.5 peak: arm k's first corner is
    // (k + 1/2) track spacings (36 m) from it on either axis.
    for (k, within) in [(0, 30.0), (1, 80.0)] {
        let near = out.series.iter().take(30).any(|r| {
            let u = &r.uavs[k];
            (u.x - 300.0).hypot(u.y - 140.0) < within
        });
        assert!(near, "UAV {} never came near the peak", k + 1);
    }
}

#[test]
fn scenario_baselines_are_s1_with_another_planner() {
    for name in ["paper-homogeneous", "paper-dynamic"] {
        let m = scenario(name).unwrap();
        let s1 = m.with_variant("S1").unwrap();
        for (v, planner) in [
            ("lawnmower", "lawnmower"),
            ("expanding-square", "expanding_square"),
            ("guided", "guided_mpc"),
            ("hedac", "hedac"),
        ] {
            let b = m.with_variant(v).unwrap();
            let mut as_s1 = serde_json::to_value(&b).unwrap();
            assert_eq!(as_s1["planner"], json!(planner));
            // S1 names the paper's MPC (documents always carry their planner).
            as_s1["planner"] = json!("mpc");
            assert_eq!(as_s1, serde_json::to_value(&s1).unwrap(), "{name} {v}");
        }
    }
}

#[test]
fn the_mpc_finds_every_target_sooner_than_the_lawnmower() {
    // The mark (30% sooner), on a few seeds of the homogeneous
    // scenario; the full figures come from `experiment --runs 20`.
    let m = scenario("paper-homogeneous").unwrap();
    let time = |variant: &str, seed: u64| {
        let out = (m.with_variant(variant).unwrap())
            .simulation(seed)
            .unwrap()
            .run();
        out.summary.time_all_found.unwrap_or(out.summary.duration)
    };
    let (mut mpc, mut lawn) = (0.0, 0.0);
    for seed in 0..3 {
        mpc += time("S1", seed);
        lawn += time("lawnmower", seed);
    }
    assert!(mpc <= 0.7 * lawn, "MPC {mpc} s against lawnmower {lawn} s");
}

#[test]
fn pos_by_hand() {
    // Three cells with priors 0.5, 0.25, 0.25 and P_D = 0.8. Looks: cell 0
    // twice, cell 1 once. POS = (0.5 (1 - 0.2^2) + 0.25 (1 - 0.2)) / 1
    // = 0.48 + 0.2 = 0.68.
    let prior: Vec<f64> = [0.5, 0.25, 0.25].iter().map(|&p| log_odds(p)).collect();
    let mut pos = Pos::new(&prior, 0.8);
    assert_eq!(pos.value(), 0.0);
    pos.look(0, 0);
    assert!((pos.value() - 0.4).abs() < 1e-12);
    pos.look(0, 1);
    pos.look(1, 0);
    assert!((pos.value() - 0.68).abs() < 1e-12, "{}", pos.value());
    // A new prior is recomputed from the looks: 1, 0 and 0 -> with priors
    // 0.25, 0.25, 0.5: (0.25 * 0.96 + 0.25 * 0.8) / 1 = 0.44.
    let new: Vec<f64> = [0.25, 0.25, 0.5].iter().map(|&p| log_odds(p)).collect();
    pos.reset(&new, [2, 1, 0]);
    assert!((pos.value() - 0.44).abs() < 1e-12, "{}", pos.value());
}

#[test]
fn pos_in_a_run_matches_the_definition() {
    let m = scenario("paper-homogeneous")
        .unwrap()
        .with_variant("S1")
        .unwrap();
    let mut sim = m.simulation(2).unwrap();
    let mut last = 0.0;
    for _ in 0..120 {
        let r = sim.step();
        // Never decreases, stays in [0, 1].
        assert!(r.record.pos >= last && r.record.pos <= 1.0);
        last = r.record.pos;
    }
    let g = sim.grid();
    let (mut num, mut den) = (0.0, 0.0);
    for (i, k) in sim.global().looks().enumerate() {
        let (x, y) = g.centre_of_index(i);
        let p0 = prior_probability(&m.priors, x, y, m.p_floor).min(1.0 - 1e-6);
        num += p0 * (1.0 - 0.2f64.powi(k as i32));
        den += p0;
    }
    let want = num / den;
    assert!(
        (sim.last_record().pos - want).abs() < 1e-9,
        "{} against {want}",
        sim.last_record().pos
    );
    assert!(want > 0.1);
    // The summary's AUC is the trapezoid of the curve.
    let out = m.simulation(2).unwrap().run();
    let auc: f64 = out
        .series
        .windows(2)
        .map(|w| 0.5 * (w[0].pos + w[1].pos) * (w[1].t - w[0].t))
        .sum();
    assert!((out.summary.pos_auc - auc).abs() < 1e-6);
    assert_eq!(out.summary.final_pos, out.series.last().unwrap().pos);
}

#[test]
fn baselines_keep_out_of_moving_denied_areas() {
    // paper-dynamic's areas move at 4 m/s; these seeds once drove a slow
    // route follower into one (a one-step horizon while looking again at a
    // contact).
    let m = scenario("paper-dynamic").unwrap();
    for (variant, seed) in [
        ("lawnmower", 15),
        ("lawnmower", 18),
        ("expanding-square", 3),
    ] {
        let out = (m.with_variant(variant).unwrap())
            .simulation(seed)
            .unwrap()
            .run();
        assert_eq!(
            out.summary.constraint_violations, 0,
            "{variant} seed {seed}"
        );
    }
}
