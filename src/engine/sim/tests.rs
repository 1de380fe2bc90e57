//! The stepper on configurations built by hand (no mission document):
//! the phases in their order, the observation source, commands.

use super::*;
use crate::engine::config::{
    Collision, Comms, Expert, FleetEntry, Guidance, Safety, Sensing, Targets, VehicleType,
};
use crate::engine::potential::PotentialParams;

/// A 200 x 120 m area of 4 m cells, one rotor at (20, 60) heading east
/// with a 40 x 40 m footprint, one target at (60, 60), ideal links.
fn config() -> Config {
    Config {
        width: 200.0,
        height: 120.0,
        cell: 4.0,
        outline: None,
        segments: Default::default(),
        raster: None,
        survey_angle: None,
        dt: 1.0,
        steps: 30,
        priors: vec![Prior {
            x: 60.0,
            y: 60.0,
            c: 0.3,
            v: 30.0,
        }],
        p_floor: 0.01,
        sensing: Sensing {
            p_d: 0.95,
            p_f: 1e-4,
            delta_p: 0.9,
            confirm_detections: 1,
            tentative_weight: 1.0,
        },
        targets: Targets::Explicit(vec![(60.0, 60.0)]),
        denied_areas: Vec::new(),
        drift: None,
        landing_sites: Vec::new(),
        vehicle_types: vec![VehicleType {
            name: "rotor".into(),
            role: Role::Rotor,
            altitude: 40.0,
            speed_min: 0.0,
            speed_max: 20.0,
            accel_max: 10.0,
            sensor: Some(Footprint {
                width: 40.0,
                length: 40.0,
                forward: 0.0,
            }),
            scored: Some(Footprint {
                width: 40.0,
                length: 40.0,
                forward: 0.0,
            }),
            comm_range: 100.0,
            perception_range: 100.0,
            objective: Objective::Search,
            expert: Expert::Fixed { j: 2, m: 3 },
            endurance: None,
        }],
        fleet: vec![FleetEntry {
            kind: 0,
            x: 20.0,
            y: 60.0,
            heading: 0.0,
            lost_at: Some(20.0),
            launch: (20.0, 60.0),
            relaunch: false,
            turnaround: 0.0,
        }],
        comms: Comms {
            ideal: true,
            history: 10,
            packet_loss: 0.0,
            forward_all: true,
        },
        solver: Solver::Exact,
        planner: Planner::Mpc,
        weights: [1.0, 1.0, 1.0],
        guidance: Guidance {
            hedac: PotentialParams {
                alpha: 5625.0,
                beta: 1.0,
                cell: 16.0,
                every: 5.0,
            },
            guided: PotentialParams {
                alpha: 90_000.0,
                beta: 1.0,
                cell: 16.0,
                every: 5.0,
            },
            weight: 8.0,
            environment: 1.0,
        },
        collision: Collision {
            k: 1.0,
            mu: 1.0,
            d_max: 50.0,
            altitude_band: 50.0,
        },
        safety: Safety {
            border_cells: 1,
            denied_margin: 5.0,
            near_miss: 10.0,
        },
    }
}

#[test]
fn a_configuration_alone_runs_and_the_same_seed_gives_the_same_records() {
    let a = Simulation::new(&config(), 1).unwrap().run();
    let b = Simulation::new(&config(), 1).unwrap().run();
    assert_eq!(a.series.len(), 31);
    assert_eq!(
        (&a.series, &a.events, &a.summary),
        (&b.series, &b.events, &b.summary)
    );
    assert_eq!(a.timing.decision_ms.len(), 31);
    assert_eq!(a.timing.decision_ms[5].len(), 1);
}

#[test]
fn the_target_in_reach_is_found_and_recorded_once() {
    let out = Simulation::new(&config(), 2).unwrap().run();
    let found: Vec<_> = out
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::TargetFound { .. }))
        .collect();
    assert_eq!(found.len(), 1, "{:?}", out.events);
    let at = found[0].t;
    assert_eq!(out.summary.time_first_found, Some(at));
    assert_eq!(out.summary.time_all_found, Some(at));
    assert_eq!(out.series.last().unwrap().targets_found, 1);
}

#[test]
fn a_scheduled_loss_stops_the_uav_at_its_step() {
    let mut sim = Simulation::new(&config(), 3).unwrap();
    let mut lost_at = None;
    while !sim.is_finished() {
        let r = sim.step();
        if r.events
            .iter()
            .any(|e| matches!(e.kind, EventKind::UavLost { uav: 1, .. }))
        {
            lost_at = Some(r.record.step);
        }
    }
    assert_eq!(lost_at, Some(20));
    assert!(!sim.uavs()[0].active);
    // Once lost it no longer looks: the global map stops changing.
    assert!(!sim.last_record().uavs[0].active);
}

#[test]
fn a_simulation_takes_no_reports_and_a_session_no_truth() {
    let mut sim = Simulation::new(&config(), 4).unwrap();
    assert_eq!(sim.step_external(&StepInput::default()), Err(NotExternal));
    assert_eq!(sim.step_index(), 0, "a refused step takes no step");
    let mut session = Simulation::external(&config(), 4).unwrap();
    assert!(session.world().targets.is_empty());
    // A step in which nobody reported: every vehicle flies its plan and
    // looks at nothing.
    let planned = session.next_pose(0);
    let r = session.step();
    assert_eq!(session.uavs()[0].pose, planned);
    assert_eq!(r.record.coverage, 0.0);
    assert_eq!(r.record.targets_found, 0);
}

#[test]
fn commands_name_what_the_run_does_not_have() {
    let mut sim = Simulation::new(&config(), 5).unwrap();
    let e = sim.apply(&Command::LoseUav { uav: 9 }).unwrap_err();
    assert_eq!(e.field, "uav");
    let e = sim
        .apply(&Command::MoveDeniedArea {
            id: 0,
            x: 10.0,
            y: 10.0,
            motion: None,
        })
        .unwrap_err();
    assert_eq!(e.field, "id");
    sim.apply(&Command::LoseUav { uav: 1 }).unwrap();
    let e = sim.apply(&Command::LoseUav { uav: 1 }).unwrap_err();
    assert!(e.message.contains("already lost"), "{e}");
}

#[test]
fn an_added_prior_changes_every_cell_and_marks_them_for_the_next_frame() {
    let mut sim = Simulation::new(&config(), 6).unwrap();
    sim.apply(&Command::AddPrior {
        prior: Prior {
            x: 150.0,
            y: 30.0,
            c: 0.5,
            v: 20.0,
        },
    })
    .unwrap();
    assert_eq!(sim.priors().len(), 2);
    let r = sim.step();
    assert_eq!(r.changed_cells.len(), sim.grid().len());
}
