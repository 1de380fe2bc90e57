//! The planners that read a long-range potential (`engine::potential`):
//! HEDAC and the guided MPC, on the real engine.

use serde_json::{Value, json};

use uavsearch::mission::{Mission, from_value, merge_patch, scenarios::scenario};

mod common;

/// `paper-homogeneous`'s `S1-offset` (or another variant) with a patch.
fn patched(variant: &str, patch: Value, duration: f64) -> Mission {
    let m = scenario("paper-homogeneous").unwrap();
    let mut v = serde_json::to_value(m.with_variant(variant).unwrap()).unwrap();
    merge_patch(&mut v, &patch);
    v["duration"] = json!(duration);
    let m = from_value(v).expect("a mission");
    m.validate().expect("valid");
    m
}

/// With the guided term off and the whole environment weight kept, the
/// guided MPC is the paper's MPC bit for bit.
#[test]
fn the_guided_term_at_zero_weight_is_the_papers_mpc() {
    let mpc = patched("S2-offset", json!({}), 200.0);
    let zero = patched(
        "S2-offset",
        json!({"planner": "guided_mpc", "guided": {"weight": 0.0, "environment": 1.0}}),
        200.0,
    );
    let guided = patched("S2-offset", json!({"planner": "guided_mpc"}), 200.0);
    let (a, b, c) = (
        mpc.simulation(4).unwrap().run(),
        zero.simulation(4).unwrap().run(),
        guided.simulation(4).unwrap().run(),
    );
    assert_eq!(a.series, b.series);
    assert_eq!(a.summary, b.summary);
    // The term does change the plans.
    assert_ne!(a.series, c.series);
    // `environment` scales eq. 13's w2 for the searchers (all rotors
    // here) and nothing else: at weight 0 an eighth of it is the MPC with
    // w2 = 0.04 / 8.
    let eighth = patched(
        "S2-offset",
        json!({"planner": "guided_mpc", "guided": {"weight": 0.0, "environment": 0.125}}),
        200.0,
    );
    let low = patched("S2-offset", json!({"weights": {"w2": 0.005}}), 200.0);
    let (d, e) = (
        eighth.simulation(4).unwrap().run(),
        low.simulation(4).unwrap().run(),
    );
    assert_eq!(d.series, e.series);
    assert_ne!(d.series, a.series);
}

/// `bench-decision --as-mpc` times the paper's MPC on the guided MPC's
/// states: a copy taken by `as_paper_mpc` decides as the MPC does on the
/// same maps and positions (one rotor, so no other plan differs).
#[test]
fn a_guided_state_turned_into_the_papers_mpc_decides_as_the_mpc() {
    let one = |planner: &str| {
        let m = patched("S1-offset", json!({"planner": planner}), 150.0);
        let mut v = serde_json::to_value(&m).unwrap();
        v["fleet"] = json!([v["fleet"][0].clone()]);
        from_value(v).expect("a mission")
    };
    let (mpc, guided) = (one("mpc"), one("guided_mpc"));
    let (own, guided) = (mpc.simulation(2).unwrap(), guided.simulation(2).unwrap());
    let turned = guided.as_paper_mpc();
    let exact = uavsearch::engine::config::Solver::Exact;
    for (j, m) in [(4, 6), (8, 8)] {
        let value =
            |s: &uavsearch::engine::sim::Simulation| s.study_decision(0, j, m, &exact).value;
        assert_eq!(value(&turned), value(&own), "j {j}, m {m}");
        assert!(value(&turned).is_some());
        assert_ne!(value(&guided), value(&own), "j {j}, m {m}");
    }
}

#[test]
fn every_planner_keeps_the_vehicle_limits_and_the_constraints() {
    let m = scenario("paper-dynamic").unwrap();
    for variant in ["S1", "guided", "hedac"] {
        for seed in [3, 15] {
            let mut v = serde_json::to_value(m.with_variant(variant).unwrap()).unwrap();
            v["duration"] = json!(300);
            let out = from_value(v).unwrap().simulation(seed).unwrap().run();
            let label = format!("{variant} seed {seed}");
            common::assert_legal_moves(&out.series, 4.0, 8, &label);
            assert_eq!(out.summary.constraint_violations, 0, "{label}");
        }
    }
}

/// HEDAC on `paper-dynamic` seeds 3 and 510 drives a rotor to the area's
/// edge where a moving denied area corners it (at 628 s and 528 s): no
/// sequence is feasible there. When the fallback tried only steady turns,
/// the safest of them flew it out of the area (7 steps on seed 510; a
/// shorter horizon planned for revenue left it for 2 on seed 3); a rotor now
/// searches every sequence for the safest, a turn and then straight on,
/// and stays in. Every step is still a legal move.
///
/// Seeds 503 and 559 cornered it harder: on 503 a wide polygon moving
/// south at 4 m/s pressed a rotor against the south edge, and the
/// fallback, trading the border cells against the denied margin, left the
/// area for 8 steps; on 559 three denied areas closed on a rotor in the
/// open and the 4-step horizon could not see a way out. The fallback now
/// ranks a sequence without violation above any margin and looks 8 steps
/// ahead, trying the fastest `j` first.
#[test]
fn a_cornered_rotor_finds_the_safest_way_out_and_stays_in_the_area() {
    let m = scenario("paper-dynamic").unwrap();
    for seed in [3, 510, 503, 559] {
        let out = m
            .with_variant("hedac")
            .unwrap()
            .simulation(seed)
            .unwrap()
            .run();
        let label = format!("hedac seed {seed}");
        common::assert_legal_moves(&out.series, 4.0, 8, &label);
        assert_eq!(out.summary.constraint_violations, 0, "{label}");
    }
}

#[test]
fn hedac_flies_to_the_mass_it_has_not_seen() {
    // One rotor at the west edge of an empty 700 x 400 m area, heading
    // north, one prior blob 400 m east: beyond HEDAC's horizon (4 steps,
    // 128 m) and five length scales away, the potential still slopes
    // towards it; the rotor turns (slowly: more than 30 degrees off the
    // gradient it flies the surveys' turning j) and gets there, then stays
    // on the blob while its mass lasts.
    let doc = json!({
        "name": "one blob",
        "area": {"width": 700, "height": 400, "cell": 4},
        "duration": 40,
        "planner": "hedac",
        "priors": [{"x": 460, "y": 200, "c": 0.5, "v": 40}],
        "p_floor": 0.001,
        "targets": {"kind": "explicit", "positions": []},
        "vehicle_types": {"rotor": {
            "role": "rotor", "altitude": 40, "speed_min": 0, "speed_max": 35, "accel_max": 10,
            "sensor": {"width": 40, "length": 40, "forward": 0},
            "comm_range": 500, "perception_range": 300
        }},
        "fleet": [{"type": "rotor", "x": 60, "y": 200, "heading": 90}],
        "comms": {"mode": "ideal"}
    });
    let m = from_value(doc).unwrap();
    m.validate().unwrap();
    let out = m.simulation(0).unwrap().run();
    let dist = |k: usize| {
        let u = &out.series[k].uavs[0];
        (u.x - 460.0).hypot(u.y - 200.0)
    };
    // 400 m at up to 32 m/s after the turn: there within 20 s.
    let arrived = (0..out.series.len()).find(|&k| dist(k) < 40.0);
    assert!(arrived.is_some_and(|k| k <= 20), "arrived at {arrived:?}");
    // Closing in all the way: never farther than 10 s before.
    for k in 10..=arrived.unwrap() {
        assert!(
            dist(k) < dist(k - 10),
            "t = {k}: {} -> {}",
            dist(k - 10),
            dist(k)
        );
    }
    // Then it searches the blob: every position after is within 100 m.
    for k in arrived.unwrap()..out.series.len() {
        assert!(dist(k) < 100.0, "t = {k}: {} m away", dist(k));
    }
}

#[test]
fn potential_parameters_are_validated() {
    for (patch, field) in [
        (json!({"hedac": {"alpha": -1.0}}), "hedac.alpha"),
        (json!({"hedac": {"cell": 1.0}}), "hedac.cell"),
        (json!({"guided": {"weight": -0.5}}), "guided.weight"),
        (
            json!({"guided": {"environment": 1.5}}),
            "guided.environment",
        ),
        (json!({"guided": {"every": 0.0}}), "guided.every"),
        // 1600 m in 4 m blocks: 400 a side, beyond the dense transform's
        // limit.
        (json!({"guided": {"cell": 4.0}}), "guided.cell"),
    ] {
        let m = scenario("paper-homogeneous").unwrap();
        let mut v = serde_json::to_value(m.with_variant("S1").unwrap()).unwrap();
        merge_patch(&mut v, &patch);
        let e = from_value(v).unwrap().validate().expect_err("refused");
        assert_eq!(e.field, field, "{patch}");
    }
}

#[test]
fn documents_without_the_new_fields_read_and_write_as_before() {
    // The potentials' blocks are left out when at their defaults, so the
    // paper scenarios serialise as before but for `planner`, which every
    // document now names (the default became the guided MPC).
    let m = scenario("paper-homogeneous").unwrap();
    let v = serde_json::to_value(&m).unwrap();
    assert!(v.get("hedac").is_none() && v.get("guided").is_none());
    assert_eq!(v["planner"], "mpc");
}
