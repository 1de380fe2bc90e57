//! The `plan` frame of an external-world session: what the vehicles fly
//! next, after each step and each command.

use crate::engine::grid::Grid;
use crate::engine::motion::Pose;
use crate::engine::sim::Simulation;
use crate::mission::Mission;
use crate::mission::geo::Frame;
use crate::protocol::frames::{
    ConfirmedCell, MissionItem, NextPoint, Plan, PlanPoint, PlanUav, Route,
};
use crate::protocol::rest::UavStatus;

/// A point of a plan: local, WGS84, and the vehicle type's altitude.
fn point(grid: &Grid, o: &Frame, pose: Pose, alt: f64) -> PlanPoint {
    let (x, y) = grid.centre(pose.cx, pose.cy);
    let [lon, lat] = o.lon_lat(x, y);
    PlanPoint {
        x,
        y,
        lat,
        lon,
        alt,
        heading: pose.heading,
    }
}

/// The `plan` frame after `sim`'s latest step of `mission` (the mission
/// the run was built from): every vehicle's next search point (local and
/// lat/lon, with the exact jump-grid pose), its planned sequence, and the
/// next point as a one-item QGroundControl mission item, for bridges that
/// forward it over MAVLink.
pub fn plan_frame(run: i64, mission: &Mission, o: &Frame, sim: &Simulation) -> Plan {
    let grid = sim.grid();
    let step = sim.step_index();
    let uavs = sim
        .uavs()
        .iter()
        .enumerate()
        .map(|(i, u)| {
            let ty = &mission.fleet[i].vehicle_type;
            let alt = mission.vehicle_types[ty].altitude;
            let status = if u.active {
                UavStatus::Active
            } else if sim.is_silent(u.id) {
                UavStatus::Silent
            } else {
                UavStatus::Lost
            };
            let route = u.active.then(|| {
                let next = sim.next_pose(i);
                let n = point(grid, o, next, alt);
                Route {
                    next: NextPoint {
                        point: n,
                        step: step + 1,
                        pose: next.into(),
                    },
                    sequence: sim
                        .planned_poses(i)
                        .into_iter()
                        .map(|p| point(grid, o, p, alt))
                        .collect(),
                    mission_item: MissionItem::waypoint(n.lat, n.lon, alt),
                }
            });
            PlanUav {
                uav: u.id,
                r#type: ty.clone(),
                status,
                route,
            }
        })
        .collect();
    let confirmed = sim
        .confirmed_cells()
        .into_iter()
        .map(|c| {
            let (x, y) = grid.centre_of_index(c as usize);
            let [lon, lat] = o.lon_lat(x, y);
            ConfirmedCell {
                cell: c,
                x,
                y,
                lat,
                lon,
            }
        })
        .collect();
    Plan {
        run,
        step,
        t: sim.time(),
        uavs,
        confirmed,
    }
}
