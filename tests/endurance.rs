//! Endurance (issue "vehicles that must come home"): vehicles on batteries
//! turn home in time around the denied areas they know, land, swap and
//! fly again; none is ever in the air with less than nothing left.

mod common;

use serde_json::json;
use uavsearch::engine::baseline::Planner;
use uavsearch::engine::metrics::{EventKind, FlightState};
use uavsearch::engine::sim::RunOutput;
use uavsearch::mission::Mission;

/// Every battery rule on one run: no violation, never less than nothing
/// in the air, returns and landings alternate and match the totals, a
/// landed vehicle stays put within its landing radius of home and takes
/// off again after its turnaround.
fn check_batteries(m: &Mission, out: &RunOutput, label: &str) {
    assert_eq!(
        out.summary.constraint_violations, 0,
        "{label}: {:?}",
        out.events
    );
    let dt = m.dt;
    for r in &out.series {
        for u in &r.uavs {
            let f = u.flight.expect("every vehicle here has a battery");
            if f.state != FlightState::Landed {
                assert!(
                    f.endurance >= 0.0,
                    "{label}: UAV {} at step {}: {f:?}",
                    u.id,
                    r.step
                );
            }
        }
    }
    for (k, e) in m.fleet.iter().enumerate() {
        let id = k as u32 + 1;
        let launch = e.launch.map_or((e.x, e.y), |p| (p.x, p.y));
        let turnaround = e.turnaround.unwrap_or(60.0);
        // Its battery events in order: return, landing, relaunch, ...
        let mine: Vec<_> = out
            .events
            .iter()
            .filter(|ev| match &ev.kind {
                EventKind::ReturnStarted { uav, .. }
                | EventKind::Landed { uav, .. }
                | EventKind::Relaunched { uav } => *uav == id,
                _ => false,
            })
            .collect();
        let mut expect = 0;
        let mut landed_at = None;
        for ev in &mine {
            let order = match ev.kind {
                EventKind::ReturnStarted { .. } => 0,
                EventKind::Landed { .. } => 1,
                _ => 2,
            };
            assert_eq!(
                order, expect,
                "{label}: UAV {id}'s events out of order: {mine:?}"
            );
            match &ev.kind {
                EventKind::Landed {
                    x,
                    y,
                    endurance,
                    emergency,
                    ..
                } => {
                    assert!(*endurance >= 0.0);
                    assert!(!emergency, "{label}: UAV {id} landed away from home");
                    // Within the landing radius of home: its launch point
                    // or a landing site.
                    let d = std::iter::once(launch)
                        .chain(m.landing_sites.iter().map(|p| (p.x, p.y)))
                        .map(|h| (x - h.0).hypot(y - h.1))
                        .fold(f64::INFINITY, f64::min);
                    let radius = landing_radius(m, &e.vehicle_type);
                    assert!(
                        d <= radius + 1e-9,
                        "{label}: landed {d} m from home, radius {radius}"
                    );
                    landed_at = Some(ev.t);
                }
                EventKind::Relaunched { .. } => {
                    let waited = ev.t - landed_at.expect("landed first");
                    assert!(waited + 1e-9 >= turnaround, "{label}: waited {waited}");
                    // Longer only while another vehicle was in the air
                    // close by (the near-miss distance and a step at full
                    // speed) or a denied area near: at every step of the
                    // extra wait, the record shows which.
                    let first = ((landed_at.unwrap() + turnaround) / dt).ceil() as usize;
                    for step in first..ev.step as usize {
                        let r = &out.series[step];
                        let me = &r.uavs[k];
                        let busy = r.uavs.iter().enumerate().any(|(j, o)| {
                            j != k
                                && o.active
                                && o.flight.is_none_or(|f| f.state != FlightState::Landed)
                                && (o.x - me.x).hypot(o.y - me.y) <= sky_room(m, &e.vehicle_type)
                        });
                        // (Moving areas near the pad keep it down too;
                        // where the vehicle knew them the record does not
                        // say, so with moving areas the wait is not
                        // checked.)
                        let areas_move = m.denied_areas.iter().any(|d| d.motion.is_some());
                        assert!(
                            busy || areas_move,
                            "{label}: UAV {id} waited {waited} s, at step {step} with nobody near"
                        );
                    }
                }
                _ => {}
            }
            expect = (expect + 1) % 3;
        }
        let totals = out
            .summary
            .flights
            .iter()
            .find(|f| f.uav == id)
            .expect("a battery's totals");
        let count = |o: usize| {
            mine.iter()
                .filter(|ev| {
                    matches!(
                        (&ev.kind, o),
                        (EventKind::ReturnStarted { .. }, 0)
                            | (EventKind::Landed { .. }, 1)
                            | (EventKind::Relaunched { .. }, 2)
                    )
                })
                .count() as u32
        };
        assert_eq!(totals.returns, count(0), "{label}");
        assert_eq!(totals.landings, count(1), "{label}");
        assert_eq!(totals.relaunches, count(2), "{label}");
        // While landed it stays where it landed.
        let mut at: Option<(f64, f64)> = None;
        for r in &out.series {
            let u = &r.uavs[k];
            if u.flight.unwrap().state == FlightState::Landed {
                if let Some(p) = at {
                    assert_eq!(p, (u.x, u.y), "{label}: UAV {id} moved on the ground");
                }
                at = Some((u.x, u.y));
            } else {
                at = None;
            }
        }
    }
}

#[test]
fn rotors_come_home_round_the_wall_swap_and_fly_again() {
    // The default planner (the guided MPC, whose potential must not pull
    // a returning rotor off its way home) and the paper's MPC.
    let guided = common::walled(220.0, 700.0);
    assert_eq!(guided.planner, Planner::GuidedMpc);
    let mut mpc = guided.clone();
    mpc.planner = Planner::Mpc;
    for (m, seed) in [&guided, &mpc]
        .into_iter()
        .flat_map(|m| [1, 2, 3].map(|s| (m, s)))
    {
        let out = m.simulation(seed).unwrap().run();
        let label = format!("walled {:?} seed {seed}", m.planner);
        check_batteries(m, &out, &label);
        let f = &out.summary.flights;
        assert_eq!(f.len(), 4);
        // 700 s on 220 s batteries: the relaunching rotors return at least
        // twice, the third lands once for good.
        assert!(f[0].returns >= 2 && f[1].returns >= 2, "{label}: {f:?}");
        assert_eq!(
            (f[2].returns, f[2].landings, f[2].relaunches),
            (1, 1, 0),
            "{label}"
        );
        assert!(f[3].landings >= 1, "{label}: the relay lands too: {f:?}");
        // The third rotor is landed from its landing to the end.
        let last = out.series.last().unwrap();
        assert_eq!(last.uavs[2].flight.unwrap().state, FlightState::Landed);
        assert!(last.uavs[2].active);
        // The way home went round the wall: some return started east of
        // it and every landing is west of it.
        let east = out.events.iter().any(|e| match e.kind {
            EventKind::ReturnStarted { uav, .. } => {
                out.series[e.step as usize].uavs[uav as usize - 1].x > 700.0
            }
            _ => false,
        });
        assert!(east, "{label}: no return from beyond the wall");
    }
}

/// The smallest and largest usable jumps of vehicle type `name`.
fn jumps(m: &Mission, name: &str) -> (i32, i32) {
    let t = &m.vehicle_types[name];
    uavsearch::engine::motion::usable_jumps(
        t.speed_min,
        t.speed_max,
        t.accel_max,
        m.area.cell,
        m.dt,
    )
    .unwrap()
}

/// The landing radius of vehicle type `name`: `(lo + 1) r sqrt 2`, `lo`
/// its smallest jump.
fn landing_radius(m: &Mission, name: &str) -> f64 {
    (jumps(m, name).0 as f64 + 1.0) * m.area.cell * 2f64.sqrt()
}

/// How far another vehicle in the air keeps one of type `name` on the
/// ground: the near-miss distance and one step at its largest `j`.
fn sky_room(m: &Mission, name: &str) -> f64 {
    m.safety.near_miss + jumps(m, name).1 as f64 * m.area.cell * 2f64.sqrt()
}

/// Each landing of UAV `id`: where, and whether an emergency.
fn landings(out: &RunOutput, id: u32) -> Vec<((f64, f64), bool)> {
    out.events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Landed {
                uav,
                x,
                y,
                emergency,
                ..
            } if uav == id => Some(((x, y), emergency)),
            _ => None,
        })
        .collect()
}

#[test]
fn a_landing_site_beyond_the_wall_takes_the_returns_from_beyond_it() {
    // The walled mission's rotors search east of the wall and land west
    // of it; a landing site east of it is the quicker place from there.
    let mut m = common::walled(220.0, 700.0);
    let site = (1000.0, 400.0);
    m.landing_sites = vec![uavsearch::mission::Point {
        x: site.0,
        y: site.1,
    }];
    m.validate().unwrap();
    let radius = landing_radius(&m, "rotor");
    let mut at_site = 0;
    for seed in [1, 2, 3] {
        let out = m.simulation(seed).unwrap().run();
        let label = format!("seed {seed}");
        check_batteries(&m, &out, &label);
        for (k, e) in out.events.iter().enumerate() {
            let EventKind::ReturnStarted { uav, .. } = e.kind else {
                continue;
            };
            let from = &out.series[e.step as usize].uavs[uav as usize - 1];
            if from.x <= 760.0 {
                continue;
            }
            // A return from beyond the wall lands at the site.
            let landed = out.events[k..].iter().find_map(|l| match l.kind {
                EventKind::Landed { uav: u, x, y, .. } if u == uav => Some((x, y)),
                _ => None,
            });
            if let Some((x, y)) = landed {
                let d = (x - site.0).hypot(y - site.1);
                assert!(
                    d <= radius + 1e-9,
                    "{label}: UAV {uav} turned home at ({}, {}) and landed at ({x}, {y}), {d} m from the site",
                    from.x,
                    from.y
                );
                at_site += 1;
            }
        }
        // A vehicle that landed at the site takes off from there.
        for (k, e) in out.events.iter().enumerate() {
            let EventKind::Relaunched { uav } = e.kind else {
                continue;
            };
            let before = &out.series[e.step as usize - 1].uavs[uav as usize - 1];
            let landed_at = out.events[..k]
                .iter()
                .rev()
                .find_map(|l| match l.kind {
                    EventKind::Landed { uav: u, x, y, .. } if u == uav => Some((x, y)),
                    _ => None,
                })
                .expect("landed before it took off");
            assert_eq!((before.x, before.y), landed_at, "{label}: UAV {uav}");
        }
    }
    assert!(at_site >= 3, "only {at_site} landings at the site");
}

#[test]
fn a_rotor_whose_home_an_area_stands_over_lands_at_a_landing_site() {
    // The third rotor's launch point under a standing area it knows from
    // the start: without somewhere else to land it runs its battery down
    // beside it; with a landing site it lands there.
    let mut m = common::walled(160.0, 400.0);
    m.fleet[2].launch = Some(uavsearch::mission::Point { x: 300.0, y: 400.0 });
    m.denied_areas.push(
        serde_json::from_value(
            json!({"shape": {"kind": "circle", "x": 300, "y": 400, "radius": 40}}),
        )
        .unwrap(),
    );
    m.validate().unwrap();
    let without = m.simulation(1).unwrap().run();
    let l = landings(&without, 3);
    assert!(
        !l.is_empty() && l.iter().all(|(_, emergency)| *emergency),
        "{l:?}"
    );
    let site = (300.0, 200.0);
    m.landing_sites = vec![uavsearch::mission::Point {
        x: site.0,
        y: site.1,
    }];
    m.validate().unwrap();
    let out = m.simulation(1).unwrap().run();
    assert_eq!(out.summary.constraint_violations, 0, "{:?}", out.events);
    let l = landings(&out, 3);
    assert_eq!(l.len(), 1, "{l:?}");
    let ((x, y), emergency) = l[0];
    assert!(!emergency);
    assert!(
        (x - site.0).hypot(y - site.1) <= landing_radius(&m, "rotor") + 1e-9,
        "{l:?}"
    );
}

#[test]
fn the_time_home_estimate_covers_the_flight_home() {
    // Each return's estimate against the time the flight home took.
    let m = common::walled(220.0, 700.0);
    let mut worst = f64::INFINITY;
    for seed in [4, 5] {
        let out = m.simulation(seed).unwrap().run();
        check_batteries(&m, &out, &format!("seed {seed}"));
        for (k, e) in out.events.iter().enumerate() {
            let EventKind::ReturnStarted { uav, needed, .. } = e.kind else {
                continue;
            };
            let landed = out.events[k..]
                .iter()
                .find(|l| matches!(l.kind, EventKind::Landed { uav: u, .. } if u == uav));
            if let Some(l) = landed {
                worst = worst.min(needed - (l.t - e.t));
            }
        }
    }
    assert!(worst.is_finite(), "no return landed");
    assert!(
        worst >= 0.0,
        "a flight home took {} s longer than estimated",
        -worst
    );
}

#[test]
fn vehicles_without_an_endurance_keep_todays_records() {
    // No battery fields in the records or the summary of a mission
    // without endurance (the golden hashes hold them too).
    let m = common::scenario_mission("paper-homogeneous", 20.0);
    let out = m.simulation(1).unwrap().run();
    assert!(out.summary.flights.is_empty());
    assert!(
        out.series
            .iter()
            .all(|r| r.uavs.iter().all(|u| u.flight.is_none()))
    );
    let text = serde_json::to_string(&out.series[1]).unwrap();
    assert!(!text.contains("flight"));
}

#[test]
fn paper_dynamic_on_batteries_returns_and_relaunches_without_violation() {
    let m = common::resolved("paper-dynamic", Some("endurance"), 500.0);
    let out = m.simulation(11).unwrap().run();
    check_batteries_rotors(&m, &out);
    // With the two pads: the same, and some rotors land on them.
    let m = common::resolved("paper-dynamic", Some("endurance-sites"), 500.0);
    assert_eq!(m.landing_sites.len(), 2);
    let out = m.simulation(11).unwrap().run();
    check_batteries_rotors(&m, &out);
    let radius = landing_radius(&m, "rotor");
    let on_pads = (1..=5)
        .flat_map(|id| landings(&out, id))
        .filter(|((x, y), _)| {
            m.landing_sites
                .iter()
                .any(|p| (x - p.x).hypot(y - p.y) <= radius + 1e-9)
        })
        .count();
    assert!(on_pads >= 2, "{on_pads} landings on the pads");
}

/// Rotors that land on one pad take off one after another: on seeds 404
/// and 408, where before 2026-12-22 two took off from a pad together (a
/// near miss at 0-10 m there), every near miss lies away from the pads,
/// and two rotors were on one pad at once at least once.
#[test]
fn rotors_sharing_a_pad_take_off_one_after_another() {
    let m = common::resolved("paper-dynamic", Some("endurance-sites"), 300.0);
    let radius = landing_radius(&m, "rotor");
    let pad = |x: f64, y: f64| {
        m.landing_sites
            .iter()
            .position(|p| (x - p.x).hypot(y - p.y) <= radius + 1e-9)
    };
    let mut shared = 0;
    for seed in [404, 408] {
        let out = m.simulation(seed).unwrap().run();
        check_batteries_rotors(&m, &out);
        for e in &out.events {
            if let EventKind::NearMiss { a, b, distance } = e.kind {
                let u = &out.series[e.step as usize].uavs[a as usize - 1];
                assert!(
                    pad(u.x, u.y).is_none(),
                    "seed {seed}: UAVs {a} and {b} {distance} m apart at a pad, step {}",
                    e.step
                );
            }
        }
        // On the ground together on one pad: some record has two landed
        // rotors within the landing radius of it.
        shared += out
            .series
            .iter()
            .filter(|r| {
                let on: Vec<usize> = r
                    .uavs
                    .iter()
                    .filter(|u| u.flight.is_some_and(|f| f.state == FlightState::Landed))
                    .filter_map(|u| pad(u.x, u.y))
                    .collect();
                (0..m.landing_sites.len()).any(|k| on.iter().filter(|&&p| p == k).count() >= 2)
            })
            .count();
    }
    assert!(shared > 0, "no two rotors were ever on one pad together");
}

/// Moving areas over and near home: a returning rotor flies its way home
/// and lands once home is clear. Until 2026-12-21 seed 418's UAV 2 waited,
/// flying its mission, while an area stood within about 108 m of home,
/// and ran out of battery away from home at 300 s; seed 406's UAV 3 was
/// led straight through an area by a way the areas' reach had blocked,
/// and ran out too. (Seed 401's UAV 5 still does: pushed 360 m south by
/// the area moving off its home; see the README's "Endurance".)
#[test]
fn moving_areas_near_home_do_not_keep_a_returning_rotor_from_landing() {
    let m = common::resolved("paper-dynamic", Some("endurance"), 320.0);
    for (seed, id) in [(406, 3), (418, 2)] {
        let out = m.simulation(seed).unwrap().run();
        assert_eq!(out.summary.constraint_violations, 0, "{:?}", out.events);
        let landings: Vec<bool> = out
            .events
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::Landed { uav, emergency, .. } if uav == id => Some(emergency),
                _ => None,
            })
            .collect();
        assert!(!landings.is_empty(), "seed {seed}: UAV {id} never landed");
        assert!(
            landings.iter().all(|e| !e),
            "seed {seed}: UAV {id} landed away from home"
        );
    }
}

/// [`check_batteries`] for missions where only some vehicles have one.
fn check_batteries_rotors(m: &Mission, out: &RunOutput) {
    assert_eq!(out.summary.constraint_violations, 0, "{:?}", out.events);
    let rotors: Vec<u32> = m
        .fleet
        .iter()
        .enumerate()
        .filter(|(_, e)| e.vehicle_type == "rotor")
        .map(|(k, _)| k as u32 + 1)
        .collect();
    assert_eq!(out.summary.flights.len(), rotors.len());
    for r in &out.series {
        for u in &r.uavs {
            match u.flight {
                Some(f) if f.state != FlightState::Landed => assert!(f.endurance >= 0.0),
                Some(_) => {}
                None => assert!(!rotors.contains(&u.id)),
            }
        }
    }
    let returns: u32 = out.summary.flights.iter().map(|f| f.returns).sum();
    let relaunches: u32 = out.summary.flights.iter().map(|f| f.relaunches).sum();
    assert!(returns >= 4 && relaunches >= 3, "{:?}", out.summary.flights);
}

#[test]
fn bad_batteries_are_refused_with_the_field_named() {
    let base = common::walled(220.0, 100.0);
    let doc = serde_json::to_value(&base).unwrap();
    let cases = [
        (
            json!({"vehicle_types": {"rotor": {"endurance": null, "reserve": null}}}),
            "fleet[0].relaunch",
        ),
        (
            json!({"vehicle_types": {"rotor": {"endurance": null, "reserve": 20}}}),
            "vehicle_types.rotor.reserve",
        ),
        (
            json!({"vehicle_types": {"rotor": {"reserve": 220}}}),
            "vehicle_types.rotor.reserve",
        ),
        (
            json!({"vehicle_types": {"rotor": {"reserve": 300}}}),
            "vehicle_types.rotor.reserve",
        ),
        (
            json!({"vehicle_types": {"rotor": {"reserve": -1}}}),
            "vehicle_types.rotor.reserve",
        ),
        (
            json!({"vehicle_types": {"rotor": {"endurance": 0}}}),
            "vehicle_types.rotor.endurance",
        ),
        (
            json!({"vehicle_types": {"rotor": {"endurance": "long"}}}),
            "vehicle_types.rotor.endurance",
        ),
    ];
    for (patch, field) in cases {
        let mut v = doc.clone();
        merge(&mut v, &patch);
        assert_refused(&v, &patch, field);
    }
    // Fleet entries: a launch out of reach, out of the area, a negative
    // turnaround (landing fields on a type without an endurance: above).
    let fleet_cases = [
        (json!({"launch": {"x": 1590, "y": 790}}), "fleet[2].launch"),
        (json!({"launch": {"x": 2000, "y": 400}}), "fleet[2].launch"),
        (json!({"turnaround": -5}), "fleet[2].turnaround"),
    ];
    for (patch, field) in fleet_cases {
        let mut v = doc.clone();
        // 60 s batteries (40 s above the reserve: 800 m at 20 m/s).
        v["vehicle_types"]["rotor"]["endurance"] = json!(60);
        merge(&mut v["fleet"][2], &patch);
        assert_refused(&v, &patch, field);
    }
    // Landing sites: out of the area, not numbers, too many, or where
    // nothing lands.
    let many: Vec<_> = (0..33).map(|k| json!({"x": 10 + k, "y": 10})).collect();
    let site_cases = [
        (
            json!({"landing_sites": [{"x": 100, "y": 100}, {"x": 1700, "y": 100}]}),
            "landing_sites[1]",
        ),
        (json!({"landing_sites": [{"x": 100}]}), "landing_sites[0]"),
        (json!({"landing_sites": many}), "landing_sites"),
        (
            json!({
                "landing_sites": [{"x": 100, "y": 100}],
                "vehicle_types": {
                    "rotor": {"endurance": null, "reserve": null},
                    "relay": {"endurance": null, "reserve": null}
                },
                "fleet": [
                    {"type": "rotor", "x": 100, "y": 350},
                    {"type": "relay", "x": 150, "y": 300}
                ]
            }),
            "landing_sites",
        ),
    ];
    for (patch, field) in site_cases {
        let mut v = doc.clone();
        merge(&mut v, &patch);
        assert_refused(&v, &patch, field);
    }
}

/// The document `v` (patched by `patch`) is refused at `field`.
fn assert_refused(v: &serde_json::Value, patch: &serde_json::Value, field: &str) {
    let e = Mission::from_json(&v.to_string()).unwrap_err();
    assert_eq!(e.field, field, "{patch}: {}", e.message);
}

fn merge(v: &mut serde_json::Value, patch: &serde_json::Value) {
    match (v, patch) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            for (k, p) in b {
                if p.is_null() {
                    a.remove(k);
                } else {
                    merge(a.entry(k.clone()).or_insert(serde_json::Value::Null), p);
                }
            }
        }
        (slot, p) => *slot = p.clone(),
    }
}

#[test]
fn an_external_session_plans_the_return_from_the_reported_battery() {
    use uavsearch::engine::sim::{Observation, StepInput};
    let m = common::walled(220.0, 100.0);
    let step_with = |battery: Option<f64>| {
        let mut session = m.external_session(1).unwrap();
        let grid = session.grid().clone();
        let reports = (0..m.fleet.len())
            .map(|i| {
                let p = session.next_pose(i);
                let (x, y) = grid.centre(p.cx, p.cy);
                Observation {
                    uav: i as u32 + 1,
                    x,
                    y,
                    heading: p.heading,
                    detections: Vec::new(),
                    battery: if i == 0 { battery } else { None },
                }
            })
            .collect();
        session
            .step_external(&StepInput {
                lost: Vec::new(),
                reports,
            })
            .unwrap()
    };
    // Counted by the engine: a step flown, 219 s left, no return.
    let r = step_with(None);
    assert_eq!(r.record.uavs[0].flight.unwrap().endurance, 219.0);
    assert!(
        !r.events
            .iter()
            .any(|e| matches!(e.kind, EventKind::ReturnStarted { .. }))
    );
    // Reported at a tenth: 22 s left, below the 20 s reserve plus the
    // time home and a step: it turns home at once.
    let r = step_with(Some(0.1));
    let f = r.record.uavs[0].flight.unwrap();
    assert!((f.endurance - 22.0).abs() < 1e-9, "{f:?}");
    assert_eq!(f.state, FlightState::Returning);
    assert!(
        r.events
            .iter()
            .any(|e| matches!(e.kind, EventKind::ReturnStarted { uav: 1, .. }))
    );
    // The others keep the engine's count.
    assert_eq!(r.record.uavs[1].flight.unwrap().endurance, 219.0);
}

#[test]
fn an_operators_command_leaves_a_landed_vehicle_on_the_ground() {
    // UAV 3 lands for good; a prior added while it is down re-plans the
    // others, not it: no plan, the same place, still landed.
    let m = common::walled(220.0, 400.0);
    let mut sim = m.simulation(1).unwrap();
    let landed = |sim: &uavsearch::engine::sim::Simulation| {
        sim.last_record().uavs[2].flight.unwrap().state == FlightState::Landed
    };
    while !landed(&sim) {
        assert!(!sim.is_finished(), "UAV 3 never landed");
        sim.step();
    }
    let before = sim.uavs()[2].pose;
    let c: uavsearch::mission::Command = serde_json::from_value(
        json!({"kind": "add_prior", "prior": {"x": 300, "y": 400, "c": 0.5, "v": 60}}),
    )
    .unwrap();
    m.apply(&mut sim, &c).unwrap();
    assert!(sim.uavs()[2].plan.is_empty());
    assert_eq!(sim.uavs()[2].pose, before);
    while !sim.is_finished() {
        let r = sim.step();
        assert_eq!(r.record.uavs[2].flight.unwrap().state, FlightState::Landed);
        assert_eq!(
            (r.record.uavs[2].x, r.record.uavs[2].y),
            sim.grid().centre(before.cx, before.cy)
        );
    }
    assert_eq!(sim.summary().constraint_violations, 0);
}

/// The walled mission's area cut in two (no wall): part A, x in [0, 700],
/// where the rotors 1 and 2 and the relay start, and part B, x in [900,
/// 1600], where rotor 3 does; a landing site in B by A's east edge, 300
/// m from where A's rotors search and 600 m from their launch points.
fn two_parts() -> serde_json::Value {
    let mut doc = serde_json::to_value(common::walled(220.0, 500.0)).unwrap();
    let rect = |x0: f64, x1: f64| {
        serde_json::json!([[[x0, 0.0], [x1, 0.0], [x1, 800.0], [x0, 800.0], [x0, 0.0]]])
    };
    doc["area"]["boundary"] = serde_json::json!({
        "geometry": {"type": "MultiPolygon", "coordinates": [rect(0.0, 700.0), rect(900.0, 1600.0)]},
        "units": "metres"
    });
    doc["denied_areas"] = serde_json::json!([]);
    doc["priors"] = serde_json::json!([{"x": 600, "y": 400, "c": 0.5, "v": 80}, {"x": 1300, "y": 250, "c": 0.5, "v": 80}]);
    doc["targets"] = serde_json::json!({"kind": "explicit", "positions": [{"x": 610, "y": 420}, {"x": 1320, "y": 240}]});
    doc["fleet"][2] = serde_json::json!({"type": "rotor", "x": 1500, "y": 400, "relaunch": true, "turnaround": 30});
    doc["landing_sites"] = serde_json::json!([{"x": 950, "y": 400}]);
    doc
}

#[test]
fn a_landing_site_in_another_part_of_the_area_is_never_chosen_from_this_one() {
    let m = Mission::from_json(&two_parts().to_string()).unwrap_or_else(|e| panic!("{e:?}"));
    let mut from_a = 0;
    for seed in [1, 2] {
        let out = m.simulation(seed).unwrap().run();
        let label = format!("seed {seed}");
        check_batteries(&m, &out, &label);
        // Rotors 1 and 2 and the relay land in their own part, at home.
        for id in [1, 2, 4] {
            for ((x, y), emergency) in landings(&out, id) {
                assert!(
                    !emergency && x < 700.0,
                    "{label}: UAV {id} landed at ({x}, {y})"
                );
                from_a += 1;
            }
        }
    }
    assert!(from_a >= 4, "only {from_a} landings from part A");
}

#[test]
fn places_to_land_out_of_reach_on_an_outlined_area_are_refused() {
    let refused = |doc: &serde_json::Value| {
        let e = Mission::from_json(&doc.to_string()).unwrap_err();
        (e.field, e.message)
    };
    // No vehicle on a battery starts in part B: the site there is out of
    // every one's reach.
    let mut doc = two_parts();
    doc["fleet"][2] = serde_json::json!({"type": "rotor", "x": 120, "y": 400, "relaunch": true});
    let (f, msg) = refused(&doc);
    assert_eq!(f, "landing_sites[0]", "{msg}");
    assert!(msg.contains("out of reach"), "{msg}");
    // A launch point in the other part than the start.
    let mut doc = two_parts();
    doc["fleet"][0]["launch"] = serde_json::json!({"x": 1000, "y": 400});
    let (f, msg) = refused(&doc);
    assert_eq!(f, "fleet[0].launch", "{msg}");
    assert!(msg.contains("another part"), "{msg}");
    // A site inside the area but at its very edge, four border cells
    // kept, the rotors alone: the nearest cell a rotor may fly in has its
    // centre at (36, 404), 35.2 m from (1, 400), beyond the 22.6 m a rotor
    // lands within. From (16, 400) it is 20.4 m.
    let mut doc = two_parts();
    doc["safety"]["border_cells"] = serde_json::json!(4);
    doc["fleet"].as_array_mut().unwrap().truncate(3);
    doc["landing_sites"] = serde_json::json!([{"x": 1, "y": 400}]);
    let (f, msg) = refused(&doc);
    assert_eq!(f, "landing_sites[0]", "{msg}");
    doc["landing_sites"] = serde_json::json!([{"x": 16, "y": 400}]);
    Mission::from_json(&doc.to_string()).unwrap_or_else(|e| panic!("{e:?}"));
}

/// The walled mission with its wall a hole in the area (a lake from
/// x = 600 to 700 m, y = 200 to 780 m: no way across, the 20 m by the
/// north edge too narrow to fly keeping two border cells) and the
/// targets and launch points in the north, so that the straight line
/// home (1,200 m from where the rotors search) crosses the lake and the
/// way round its foot is some 30 % longer.
fn lake() -> Mission {
    let mut doc = serde_json::to_value(common::walled(220.0, 700.0)).unwrap();
    doc["area"]["boundary"] = json!({
        "geometry": {"type": "Polygon", "coordinates": [
            [[0.0, 0.0], [1600.0, 0.0], [1600.0, 800.0], [0.0, 800.0], [0.0, 0.0]],
            [[600.0, 200.0], [700.0, 200.0], [700.0, 780.0], [600.0, 780.0], [600.0, 200.0]]
        ]},
        "units": "metres"
    });
    doc["denied_areas"] = json!([]);
    doc["priors"] =
        json!([{"x": 1300, "y": 650, "c": 0.5, "v": 80}, {"x": 1250, "y": 500, "c": 0.5, "v": 80}]);
    doc["targets"] =
        json!({"kind": "explicit", "positions": [{"x": 1320, "y": 640}, {"x": 1230, "y": 510}]});
    for (k, (x, y)) in [(100, 700), (100, 600), (120, 650), (150, 550)]
        .into_iter()
        .enumerate()
    {
        doc["fleet"][k]["x"] = json!(x);
        doc["fleet"][k]["y"] = json!(y);
    }
    doc["fleet"][2]["launch"] = json!({"x": 100, "y": 650});
    Mission::from_json(&doc.to_string()).unwrap_or_else(|e| panic!("{e:?}"))
}

/// The shortest way from `a` to `b` keeping out of the lake of [`lake`]
/// by its foot, each leg measured along its longer axis (as the time home
/// flies it): the straight line, or through the foot's corners.
fn round_the_lake(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (c1, c2) = ((700.0, 200.0), (600.0, 200.0));
    let dry = |p: (f64, f64), q: (f64, f64)| {
        (0..=1000).all(|k| {
            let t = k as f64 / 1000.0;
            let (x, y) = (p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1));
            !(x > 600.0 + 1e-6 && x < 700.0 - 1e-6 && y > 200.0 + 1e-6)
        })
    };
    // A step at `j` reaches the square ring of `j` cells: a leg takes
    // the larger of its two axes' lengths at the axis speed.
    let d = |p: (f64, f64), q: (f64, f64)| (p.0 - q.0).abs().max((p.1 - q.1).abs());
    [
        vec![a, b],
        vec![a, c2, b],
        vec![a, c1, b],
        vec![a, c1, c2, b],
    ]
    .into_iter()
    .filter(|w| w.windows(2).all(|s| dry(s[0], s[1])))
    .map(|w| w.windows(2).map(|s| d(s[0], s[1])).sum::<f64>())
    .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_way_home_goes_round_a_hole_in_the_area_and_its_time_covers_the_flight() {
    // Until 2026-12-22 the way home knew the denied areas, not the
    // outline: the time home was the straight line's across the lake,
    // and the rotors came home late or not at all.
    let m = lake();
    let mut east = 0;
    let mut worst = f64::INFINITY;
    for seed in [1, 2, 7] {
        let out = m.simulation(seed).unwrap().run();
        let label = format!("lake seed {seed}");
        check_batteries(&m, &out, &label);
        for (k, e) in out.events.iter().enumerate() {
            let EventKind::ReturnStarted { uav, needed, .. } = e.kind else {
                continue;
            };
            let from = &out.series[e.step as usize].uavs[uav as usize - 1];
            if from.x <= 700.0 {
                continue;
            }
            east += 1;
            // Round the lake's foot from where it turned, by hand: the
            // shortest of the lines through none, one or both of the
            // foot's corners (no margin) that keep out of the lake, at
            // the rotor's speed along an axis.
            let entry = &m.fleet[uav as usize - 1];
            let launch = entry.launch.map_or((entry.x, entry.y), |p| (p.x, p.y));
            let round = round_the_lake((from.x, from.y), launch);
            let (_, hi) = jumps(&m, &m.fleet[uav as usize - 1].vehicle_type);
            let speed = hi as f64 * m.area.cell / m.dt;
            assert!(
                needed >= round / speed,
                "{label}: UAV {uav} from ({}, {}) needs {needed} s, round the lake {} s",
                from.x,
                from.y,
                round / speed
            );
            let landed = out.events[k..]
                .iter()
                .find(|l| matches!(l.kind, EventKind::Landed { uav: u, .. } if u == uav));
            if let Some(l) = landed {
                worst = worst.min(needed - (l.t - e.t));
            }
        }
    }
    assert!(east >= 2, "only {east} returns from beyond the lake");
    assert!(worst.is_finite(), "no return from beyond the lake landed");
    assert!(
        worst >= 0.0,
        "a flight home took {} s longer than estimated",
        -worst
    );
}
