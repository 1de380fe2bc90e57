//! External-world sessions in the engine: a session fed the truth's
//! detections by an emulator flies and plans exactly as the batch
//! simulation of the same mission and seed.

mod common;

use common::{comparable, scenario_mission};
use uavsearch::engine::metrics::{EventKind, StepRecord};
use uavsearch::engine::sim::{Observation, Simulation, StepInput};
use uavsearch::mission::{CommsMode, Mission};

/// Every active vehicle's report of the step after `session`'s: it flew
/// its plan, and saw what `truth` draws there.
fn reports(session: &Simulation, truth: &Simulation) -> StepInput {
    let step = session.step_index() + 1;
    let grid = session.grid();
    let reports = session
        .uavs()
        .iter()
        .enumerate()
        .filter(|(_, u)| u.active || session.is_silent(u.id))
        .map(|(i, u)| {
            let p = session.next_pose(i);
            let (x, y) = grid.centre(p.cx, p.cy);
            Observation {
                uav: u.id,
                x,
                y,
                heading: p.heading,
                detections: truth.true_detections(i, p, step),
                battery: None,
            }
        })
        .collect();
    StepInput {
        lost: Vec::new(),
        reports,
    }
}

fn closed_loop(m: &Mission, seed: u64) -> (Vec<StepRecord>, Vec<EventKind>) {
    let truth = m.simulation(seed).unwrap();
    let mut session = m.external_session(seed).unwrap();
    assert!(session.world().targets.is_empty());
    let mut series = vec![session.last_record().clone()];
    let mut events = Vec::new();
    while !session.is_finished() {
        let input = reports(&session, &truth);
        let r = session.step_external(&input).unwrap();
        series.push(r.record);
        events.extend(r.events.into_iter().map(|e| e.kind));
    }
    (series, events)
}

fn assert_same_as_batch(m: &Mission, seed: u64) {
    let batch = m.simulation(seed).unwrap().run();
    let (series, events) = closed_loop(m, seed);
    assert_eq!(series.len(), batch.series.len());
    for (a, b) in series.iter().zip(&batch.series) {
        assert_eq!(comparable(a), comparable(b), "step {}", a.step);
    }
    // The same events, but for those only the truth knows.
    let truthless: Vec<EventKind> = batch
        .events
        .into_iter()
        .map(|e| e.kind)
        .filter(|k| {
            !matches!(
                k,
                EventKind::TargetFound { .. } | EventKind::FalseConfirmation { .. }
            )
        })
        .collect();
    assert_eq!(events, truthless);
    assert!(
        batch.summary.targets_found > 0,
        "the truth mattered: some target was found"
    );
    assert!(series.iter().all(|r| r.targets_found == 0));
}

#[test]
fn an_emulated_session_flies_and_senses_exactly_as_the_batch_simulation() {
    // Four rotors, one lost by the mission's schedule at 100 s.
    assert_same_as_batch(&scenario_mission("paper-homogeneous", 140.0), 3);
}

#[test]
fn an_emulated_session_with_moving_denied_areas_matches_the_batch_simulation() {
    assert_same_as_batch(&scenario_mission("paper-dynamic", 160.0), 5);
}

#[test]
fn a_silent_vehicle_is_lost_senses_nothing_and_rejoins_where_it_reports() {
    // Every package reaches every vehicle: UAV 2's looks shape the others'
    // maps until it goes silent.
    // UAV 2 starts next to UAV 1.
    let mut m = scenario_mission("paper-homogeneous", 120.0);
    m.comms.mode = CommsMode::Ideal;
    m.fleet[1].y = 140.0;
    let truth = m.simulation(1).unwrap();
    let mut quiet = m.external_session(1).unwrap();
    let mut full = m.external_session(1).unwrap();
    let mut differed = false;
    for step in 1..=120u32 {
        let all = reports(&full, &truth);
        full.step_external(&all).unwrap();
        let mut input = reports(&quiet, &truth);
        if (5..60).contains(&step) {
            input.reports.retain(|r| r.uav != 2);
        }
        if step == 8 {
            input.lost.push(2);
        }
        let r = quiet.step_external(&input).unwrap();
        match step {
            8 => {
                assert!(!quiet.uavs()[1].active && quiet.is_silent(2));
                assert!(r.events.iter().any(|e| matches!(
                    &e.kind,
                    EventKind::UavLost { uav: 2, reason } if reason == "silent"
                )));
            }
            60 => {
                assert!(quiet.uavs()[1].active && !quiet.is_silent(2));
                assert!(
                    r.events
                        .iter()
                        .any(|e| e.kind == EventKind::UavRejoined { uav: 2 })
                );
            }
            _ => {}
        }
        // The others' plans change once UAV 2's looks stop reaching them.
        // (before UAV 2 rejoins)
        if step < 60 && quiet.uavs()[0].plan != full.uavs()[0].plan {
            differed = true;
        }
    }
    assert!(differed, "the others re-planned without UAV 2");
    // A vehicle off its plan is where it says it is.
    let mut off = m.external_session(1).unwrap();
    let mut input = reports(&off, &truth);
    input.reports[0].x = 300.0 + 2.0;
    input.reports[0].y = 402.0;
    input.reports[0].heading = 90.0;
    off.step_external(&input).unwrap();
    let rec = off.last_record();
    assert_eq!((rec.uavs[0].x, rec.uavs[0].y), (302.0, 402.0));
    assert_eq!(rec.uavs[0].heading, 90.0);
}

#[test]
fn detections_outside_the_footprint_are_ignored_and_counted() {
    let m = scenario_mission("paper-homogeneous", 20.0);
    let truth = m.simulation(2).unwrap();
    let mut a = m.external_session(2).unwrap();
    let mut b = m.external_session(2).unwrap();
    let input = reports(&a, &truth);
    let mut noisy = input.clone();
    // A cell far from every vehicle, twice (applied at most once anyway).
    noisy.reports[0].detections.push(0);
    noisy.reports[0].detections.push(0);
    let ra = a.step_external(&input).unwrap();
    let rb = b.step_external(&noisy).unwrap();
    assert_eq!(comparable(&ra.record), comparable(&rb.record));
    assert_eq!(b.ignored_detections(), 1);
    assert_eq!(a.ignored_detections(), 0);
}
