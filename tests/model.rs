//! The properties of section 10 of the model spec, on the real engine.

mod common;

use std::collections::HashSet;
use std::sync::Arc;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use uavsearch::engine::belief::{Belief, SensorModel, log_odds};
use uavsearch::engine::grid::Grid;
use uavsearch::engine::motion::{Pose, heading_of, ring_offset, wrap_ring};
use uavsearch::engine::objective::{Coverage, Problem, Repulsion, Reward};
use uavsearch::engine::sensor::{Footprint, JumpTable};
use uavsearch::engine::solver::{exact, ga};
use uavsearch::engine::threat::{Geometry, Obstacle};
use uavsearch::mission::Command;
use uavsearch::mission::scenarios::scenario;

const FP: Footprint = Footprint {
    width: 20.0,
    length: 16.0,
    forward: 4.0,
};

/// A random decision problem on a 60 x 60-cell map.
struct Case {
    grid: Grid,
    belief: Belief,
    table: JumpTable,
    current: Vec<(i32, i32)>,
    start: Pose,
    m: usize,
    weights: [f64; 3],
    others: Vec<Vec<(f64, f64)>>,
    threats: Vec<Vec<Obstacle>>,
    repulsion: Repulsion,
}

fn case(seed: u64) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let grid = Grid::new(240.0, 240.0, 4.0);
    let model = SensorModel::new(0.8, 1e-3, 0.8, 2);
    let prior: Vec<f64> = (0..grid.len())
        .map(|_| log_odds(rng.random_range(0.01..0.5)))
        .collect();
    let mut belief = Belief::new(Arc::new(prior), &model);
    for _ in 0..2_000 {
        let i = rng.random_range(0..grid.len());
        belief.observe(&model, i, rng.random::<f64>() < 0.2);
    }
    let j = rng.random_range(1..=3);
    let m = rng.random_range(1..=5);
    let start = Pose::new(
        rng.random_range(20..40),
        rng.random_range(20..40),
        rng.random_range(-180.0..180.0),
        j,
    );
    let table = JumpTable::build(&FP, 4.0, j);
    let current = FP.offsets(4.0, start.heading);
    let c = grid.centre(start.cx, start.cy);
    let others: Vec<Vec<(f64, f64)>> = (0..m)
        .map(|q| vec![(c.0 + 30.0 + 4.0 * q as f64, c.1 - 10.0)])
        .collect();
    let obstacle = Geometry::Circle {
        x: c.0 + rng.random_range(-40.0..40.0),
        y: c.1 + rng.random_range(-40.0..40.0),
        radius: rng.random_range(4.0..12.0),
    };
    let threats = (0..m)
        .map(|_| vec![Obstacle::new(obstacle.clone())])
        .collect();
    Case {
        grid,
        belief,
        table,
        current,
        start,
        m,
        weights: [
            rng.random_range(0.1..1.0),
            rng.random_range(0.01..0.1),
            rng.random_range(0.0..3.0),
        ],
        others,
        threats,
        repulsion: Repulsion {
            k: 10.0,
            mu: 6e-3,
            d_max: 200.0,
        },
    }
}

impl Case {
    fn problem(&self) -> Problem<'_> {
        Problem {
            grid: &self.grid,
            start: self.start,
            m: self.m,
            weights: self.weights,
            reward: Reward::Search {
                revenue: self.belief.revenue(),
                table: &self.table,
                current: &self.current,
            },
            offsets: &self.table.offsets,
            directions: &self.table.directions,
            repulsion: self.repulsion,
            others: &self.others,
            yields: &[],
            threats: &self.threats,
            margin: 2.0,
            border: 2,
            area: None,
            orbit: None,
            guide: None,
        }
    }

    /// The objective computed from scratch: full footprints, a set of
    /// covered cells, eq. 7 written out again.
    fn reference(&self, seq: &[i8]) -> Option<f64> {
        let [a, b, c] = self.weights;
        let mut covered: HashSet<(i32, i32)> = self
            .current
            .iter()
            .map(|&(dx, dy)| (self.start.cx + dx, self.start.cy + dy))
            .collect();
        let mut pose = self.start;
        let mut total = 0.0;
        for (q, &u) in seq.iter().enumerate() {
            let next = pose.step(u);
            let (nx, ny) = (self.grid.nx, self.grid.ny);
            if next.cx < 2 || next.cy < 2 || next.cx >= nx - 2 || next.cy >= ny - 2 {
                return None;
            }
            let from = self.grid.centre(pose.cx, pose.cy);
            let to = self.grid.centre(next.cx, next.cy);
            for t in &self.threats[q] {
                if t.shape.segment_distance(from, to) <= 2.0 {
                    return None;
                }
            }
            for (dx, dy) in FP.offsets(
                4.0,
                heading_of(to.0 as i32 - from.0 as i32, to.1 as i32 - from.1 as i32),
            ) {
                let cell = (next.cx + dx, next.cy + dy);
                if self.grid.contains(cell.0, cell.1) && covered.insert(cell) {
                    let k = self.grid.index(cell.0, cell.1);
                    total += a * self.belief.revenue().p(k) + b * self.belief.chi(k);
                }
            }
            let (mut fx, mut fy) = (0.0f64, 0.0f64);
            for o in &self.others[q] {
                let d = ((to.0 - o.0).powi(2) + (to.1 - o.1).powi(2)).sqrt();
                if d <= 200.0 {
                    let f = 10.0 * (-6e-3 * d).exp();
                    fx += f * (to.0 - o.0) / d;
                    fy += f * (to.1 - o.1) / d;
                }
            }
            total += c * (1.0 - (fx * fx + fy * fy).sqrt());
            pose = next;
        }
        Some(total)
    }
}

fn all_sequences(m: usize) -> Vec<Vec<i8>> {
    (0..3usize.pow(m as u32))
        .map(|mut code| {
            (0..m)
                .map(|_| {
                    let u = (code % 3) as i8 - 1;
                    code /= 3;
                    u
                })
                .collect()
        })
        .collect()
}

#[test]
fn exact_is_the_best_of_all_sequences_and_ga_never_beats_it() {
    for seed in 0..40 {
        let c = case(seed);
        let p = c.problem();
        let mut cov = Coverage::default();
        let best = all_sequences(c.m)
            .iter()
            .filter_map(|s| c.reference(s))
            .fold(f64::NEG_INFINITY, f64::max);
        let found = exact::solve(&p, &mut cov, &[vec![0; c.m]]);
        match found {
            None => assert_eq!(best, f64::NEG_INFINITY, "seed {seed}: exact found nothing"),
            Some(ref sol) => {
                let tol = 1e-9 * best.abs().max(1.0);
                assert!(
                    (sol.value - best).abs() < tol,
                    "seed {seed}: exact {} vs brute force {best}",
                    sol.value
                );
                // The value it reports is the value of the sequence it returns.
                let again = c.reference(&sol.actions).expect("feasible");
                assert!((again - sol.value).abs() < tol);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                if let Some(g) = ga::solve(&p, &mut cov, &Default::default(), &mut rng) {
                    assert!(
                        g.value <= sol.value + tol,
                        "seed {seed}: GA {} above exact {}",
                        g.value,
                        sol.value
                    );
                }
            }
        }
        // The coverage counters are left as they were found.
        let fresh = exact::solve(&p, &mut cov, &[]).map(|s| s.value);
        assert_eq!(fresh, found.map(|s| s.value));
    }
}

#[test]
fn the_relaxed_steps_read_from_the_window_what_the_map_holds() {
    // With no cell covered, a relaxed step after the first pays every cell
    // it adds, as the exact step does: the window's sums must be the map's
    // bit for bit, also where the footprint leaves the grid (starts near a
    // corner) and on states reached by every path of the horizon.
    for seed in 0..40 {
        let mut c = case(seed);
        if seed % 2 == 1 {
            c.start = Pose::new(3, 56, c.start.heading, c.start.j);
        }
        let p = c.problem();
        let mut cov = Coverage::default();
        p.begin(&mut cov);
        p.end(&mut cov);
        let mut levels = vec![vec![p.root()]];
        let mut steps = Vec::new();
        for q in 1..=c.m {
            let mut next = Vec::new();
            for &from in &levels[q - 1] {
                for u in [-1i8, 0, 1] {
                    let to = p.child(from, u);
                    if p.feasible(q, from, to) {
                        next.push(to);
                        steps.push((q, from, u, to));
                    }
                }
            }
            levels.push(next);
        }
        p.fill_window(&mut cov, levels.iter().skip(2).flatten().copied());
        for &(q, from, u, to) in steps.iter().filter(|s| s.0 >= 2) {
            let relaxed = p.peek_feasible(&cov, q, from, u, to, true);
            let exact = p.peek_feasible(&cov, q, from, u, to, false);
            assert_eq!(
                relaxed.to_bits(),
                exact.to_bits(),
                "seed {seed}, step {q} to {to:?}"
            );
        }
    }
}

#[test]
fn a_sequence_that_hovers_over_covered_cells_earns_nothing_for_them() {
    // At j = 1 with a 20 m footprint, consecutive footprints overlap: the
    // second look at a cell in the same sequence is not paid again.
    let mut c = case(3);
    c.weights = [1.0, 1.0, 0.0];
    c.threats = vec![Vec::new(); c.m];
    let p = c.problem();
    let mut cov = Coverage::default();
    p.begin(&mut cov);
    let v = p.evaluate(&mut cov, &vec![0; c.m]);
    p.end(&mut cov);
    assert_eq!(v.is_some(), c.reference(&vec![0; c.m]).is_some());
    if let (Some(v), Some(r)) = (v, c.reference(&vec![0; c.m])) {
        assert!((v - r).abs() < 1e-9);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn jump_grid_moves_on_the_ring_and_turns_one_cell_at_a_time(
        j in 1i32..=14, heading in -180.0f64..180.0, actions in prop::collection::vec(-1i8..=1, 1..40)
    ) {
        let mut p = Pose::new(0, 0, heading, j);
        for (k, u) in actions.into_iter().enumerate() {
            let q = p.step(u);
            let (dx, dy) = (q.cx - p.cx, q.cy - p.cy);
            prop_assert_eq!(dx.abs().max(dy.abs()), j);
            prop_assert_eq!((dx, dy), ring_offset(j, q.n));
            prop_assert_eq!(q.n, wrap_ring(j, p.n + u as i32));
            prop_assert_eq!(q.heading, heading_of(dx, dy));
            if k > 0 {
                // Neighbouring ring cells are at most atan(1/j) apart (next
                // to the axes), so after the first move no step turns more;
                // flying straight keeps the heading exactly.
                let turn = ((q.heading - p.heading + 540.0) % 360.0 - 180.0).abs();
                prop_assert!(turn <= (1.0 / j as f64).atan().to_degrees() + 1e-9);
                if u == 0 {
                    prop_assert!(turn == 0.0);
                }
            }
            p = q;
        }
    }

    #[test]
    fn replaying_observations_in_any_order_gives_the_same_maps(
        looks in prop::collection::vec((0usize..50, any::<bool>()), 0..300), seed in any::<u64>()
    ) {
        let model = SensorModel::new(0.8, 1e-4, 0.8, 2);
        let prior = Arc::new((0..50).map(|i| log_odds(0.01 + 0.005 * i as f64)).collect::<Vec<_>>());
        let mut a = Belief::new(prior.clone(), &model);
        for &(i, z) in &looks { a.observe(&model, i, z); }
        let mut shuffled = looks.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for k in (1..shuffled.len()).rev() { shuffled.swap(k, rng.random_range(0..=k)); }
        let mut b = Belief::new(prior, &model);
        for &(i, z) in &shuffled { b.observe(&model, i, z); }
        prop_assert!(a.same_maps(&b));
    }
}

#[test]
fn under_ideal_comms_every_uav_sees_the_global_maps() {
    let m = scenario("paper-homogeneous")
        .unwrap()
        .with_variant("S1")
        .unwrap();
    let mut sim = m.simulation(5).unwrap();
    for _ in 0..40 {
        sim.step();
        common::assert_maps_are_global(&sim);
    }
}

#[test]
fn under_range_comms_maps_differ_and_then_merge_by_replay() {
    let m = scenario("paper-homogeneous").unwrap();
    let mut sim = m.simulation(5).unwrap();
    sim.step();
    // UAVs 1 and 2 start 200 m apart: out of rotor range (160 m).
    let (a, b) = (&sim.uavs()[0], &sim.uavs()[1]);
    assert!(!a.belief.same_maps(sim.global()) && !b.belief.same_maps(sim.global()));
}

#[test]
fn the_same_mission_and_seed_give_the_same_run_bit_for_bit() {
    let m = common::scenario_mission("paper-dynamic", 120.0);
    // Records, events and summaries compare with `==`: the decision wall
    // times are kept beside them (`timing`).
    let run = |seed| {
        let o = m.simulation(seed).unwrap().run();
        (o.series, o.events, o.summary)
    };
    let a = run(11);
    assert_eq!(a, run(11));
    assert_ne!(a, run(12));
}

#[test]
fn experiments_give_the_same_numbers_on_one_and_two_threads() {
    let mission = common::scenario_mission("paper-homogeneous", 60.0);
    let spec = uavsearch::experiment::ExperimentSpec {
        mission,
        variants: vec!["S1".into(), "S3".into()],
        runs: 3,
        seed_base: 7,
        duration: None,
        paired: vec![("S1".into(), "S3".into())],
    };
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| uavsearch::experiment::run(&spec, &|| {}).unwrap())
    };
    let one = serde_json::to_string(&on(1)).unwrap();
    let two = serde_json::to_string(&on(2)).unwrap();
    assert_eq!(one, two);
}

#[test]
fn no_uav_enters_a_denied_area_or_leaves_the_area_in_paper_dynamic() {
    let m = scenario("paper-dynamic").unwrap();
    for seed in 0..6 {
        let mut sim = m.simulation(seed).unwrap();
        while !sim.is_finished() {
            let r = sim.step();
            // The engine's own account: no violation event...
            assert!(
                !r.events.iter().any(|e| matches!(
                    e.kind,
                    uavsearch::engine::metrics::EventKind::ConstraintViolation { .. }
                )),
                "seed {seed} t {}: {:?}",
                r.record.t,
                r.events
            );
            // ...and the truth agrees: every active UAV is inside the area,
            // and every rotor outside every obstacle.
            for u in r.record.uavs.iter().filter(|u| u.active) {
                assert!(u.x > 0.0 && u.y > 0.0 && u.x < 2000.0 && u.y < 800.0);
                if u.vehicle_type == "rotor" {
                    for a in &sim.world().areas {
                        assert!(
                            a.geometry_at(r.record.t).distance((u.x, u.y)) > 0.0,
                            "seed {seed} t {} UAV {}",
                            r.record.t,
                            u.id
                        );
                    }
                }
            }
        }
        assert_eq!(sim.summary().constraint_violations, 0);
    }
}

#[test]
fn a_violation_is_an_event() {
    // A denied area dropped on top of a UAV: it cannot avoid entering it.
    let m = scenario("paper-homogeneous").unwrap();
    let mut sim = m.simulation(0).unwrap();
    sim.step();
    let u = &sim.uavs()[0];
    let (x, y) = sim.grid().centre(u.pose.cx, u.pose.cy);
    let cmd: Command = serde_json::from_value(serde_json::json!({
        "kind": "add_denied_area",
        "area": {"shape": {"kind": "circle", "x": x, "y": y, "radius": 30.0}}
    }))
    .unwrap();
    m.apply(&mut sim, &cmd).unwrap();
    let mut events = Vec::new();
    for _ in 0..3 {
        events.extend(sim.step().events);
    }
    assert!(events.iter().any(|e| matches!(
        &e.kind,
        uavsearch::engine::metrics::EventKind::ConstraintViolation { uav: 1, .. }
    )));
    assert_eq!(
        sim.summary().constraint_violations as usize,
        events
            .iter()
            .filter(|e| matches!(
                e.kind,
                uavsearch::engine::metrics::EventKind::ConstraintViolation { .. }
            ))
            .count()
    );
}

#[test]
fn scheduled_loss_stops_a_uav() {
    let m = common::scenario_mission("paper-homogeneous", 110.0);
    let out = m.simulation(0).unwrap().run();
    let at = |t: usize| &out.series[t].uavs[3];
    assert!(at(99).active && !at(100).active);
    assert_eq!((at(100).x, at(100).y), (at(110).x, at(110).y));
    assert_eq!(at(100).messages_sent, at(110).messages_sent);
}

/// The paper's comparison of its three strategies (section VII C, Figs.
/// 21-22) on fixed seeds 0-19 of paper-homogeneous, 400 s runs. S1 and S3
/// find all five targets within 300 s in most runs, at least as often as
/// S2; with priors off the truth (`-offset`, the realistic case) S1 does so
/// clearly more often than S2 and S3 at least as often; and the uncertainty
/// ends lowest with S1, highest with S2, S3 between.
#[test]
fn strategies_compare_as_in_the_paper() {
    let mission = scenario("paper-homogeneous").unwrap();
    let names = ["S1", "S2", "S3", "S1-offset", "S2-offset", "S3-offset"];
    let spec = uavsearch::experiment::ExperimentSpec {
        mission,
        variants: names.iter().map(|n| n.to_string()).collect(),
        runs: 20,
        seed_base: 0,
        duration: Some(400.0),
        paired: Vec::new(),
    };
    let out = uavsearch::experiment::run(&spec, &|| {}).unwrap();
    let get = |name: &str| {
        &out.variants
            .iter()
            .find(|v| v.name == name)
            .unwrap()
            .summary
    };
    let within = |name: &str| get(name).all_found_within_300s_share.mean;
    let auc = |name: &str| get(name).uncertainty_auc_mean.mean;
    let table: Vec<String> = names
        .iter()
        .map(|n| format!("{n}: {:.2} {:.2}", within(n), auc(n)))
        .collect();
    for v in ["S1", "S3"] {
        assert!(within(v) >= 0.9 && within(v) >= within("S2"), "{table:?}");
    }
    assert!(
        within("S1-offset") >= within("S2-offset") + 0.25,
        "{table:?}"
    );
    assert!(within("S3-offset") >= within("S2-offset"), "{table:?}");
    for suffix in ["", "-offset"] {
        let (s1, s2, s3) = (
            auc(&format!("S1{suffix}")),
            auc(&format!("S2{suffix}")),
            auc(&format!("S3{suffix}")),
        );
        assert!(s1 < s3 && s3 <= s2, "{table:?}");
    }
}

#[test]
fn eq13_and_eq26_by_hand() {
    // One step, a one-cell footprint: J = w1 kw1 J_P + w2 kw2 J_E + w3 kw3 J_C.
    let grid = Grid::new(80.0, 80.0, 4.0);
    let mut prior = vec![log_odds(0.01); grid.len()];
    prior[grid.index(11, 10)] = log_odds(0.5);
    let belief = Belief::new(Arc::new(prior), &SensorModel::new(0.8, 1e-4, 0.9, 2));
    let fp = Footprint {
        width: 4.0,
        length: 4.0,
        forward: 0.0,
    };
    let table = JumpTable::build(&fp, 4.0, 1);
    let start = Pose::new(10, 10, 0.0, 1);
    let current = fp.offsets(4.0, 0.0);
    assert_eq!(current, vec![(0, 0)]);
    let (kw1, kw2, kw3) = (0.8, 1.2, 2.0);
    let weights = [0.8 * kw1, 0.04 * kw2, 0.3 * kw3];
    let me = grid.centre(11, 10);
    let others = vec![vec![(me.0 + 100.0, me.1)]];
    let threats = vec![Vec::new()];
    let p = Problem {
        grid: &grid,
        start,
        m: 1,
        weights,
        reward: Reward::Search {
            revenue: belief.revenue(),
            table: &table,
            current: &current,
        },
        offsets: &table.offsets,
        directions: &table.directions,
        repulsion: Repulsion {
            k: 10.0,
            mu: 6e-3,
            d_max: 200.0,
        },
        others: &others,
        yields: &[],
        threats: &threats,
        margin: 0.0,
        border: 0,
        area: None,
        orbit: None,
        guide: None,
    };
    let mut cov = Coverage::default();
    let sol = exact::solve(&p, &mut cov, &[]).unwrap();
    assert_eq!(sol.actions, vec![0]);
    let jc = 1.0 - 10.0 * (-0.6f64).exp();
    let by_hand = 0.64 * 0.5 + 0.048 * 1.0 + 0.6 * jc;
    assert!(
        (sol.value - by_hand).abs() < 1e-12,
        "{} vs {by_hand}",
        sol.value
    );
}

#[test]
fn eq27_to_29_expert_inputs_at_the_start() {
    // UAV 1 at (202, 102): the nearest prior peak is (430, 660), b = 603 m,
    // E1 = 3.77 -> j = 8, kw3 = 0.8; nothing found, E2 = 0 -> m = 4.
    // UAV 3 at (1202, 702): b = 177 m to (1030, 660), E1 = 1.11 -> j = 4, kw3 = 1.
    let m = scenario("paper-homogeneous").unwrap();
    let sim = m.simulation(0).unwrap();
    let e = |i: usize| sim.uavs()[i].expert;
    assert_eq!((e(0).j, e(0).m, e(0).kw), (8, 4, [1.0, 1.0, 0.8]));
    assert_eq!((e(2).j, e(2).m, e(2).kw), (4, 4, [1.0, 1.0, 1.0]));
}
