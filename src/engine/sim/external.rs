//! Sessions whose world is outside the engine: real vehicles (or an
//! emulator) report where they flew and what their sensors saw, and the
//! engine applies the reports where a simulation would draw from its
//! truth.
//!
//! A step of such a session takes a [`StepInput`]: the vehicles marked
//! lost for silence before the step, and the reports received for it. A
//! reporting vehicle's pose is its report's (the planned pose when the
//! report is in the planned cell with the planned heading, so a vehicle
//! that follows its plan flies exactly the plan); its detections are
//! applied to its own map and the global one exactly as sensing would
//! (eq. 5 and the halving of `chi`), and reach the others through the
//! communication model as in simulation. A vehicle without a report is
//! taken to have flown its plan and sensed nothing. Nothing here knows
//! the truth: no targets, so no targets found and no false confirmations.
//!
//! The step is a pure function of the mission, the seed and the inputs, so
//! a session re-planned offline from its stored inputs gives the same
//! plans. This module never draws from the sensing stream except in
//! [`Simulation::true_detections`], which is what an emulator of the
//! world uses.

use serde::{Deserialize, Serialize};

use super::{Event, EventKind, Pose, Simulation, Source, StepReport};
use crate::engine::config::{Config, ConfigError};
use crate::engine::grid::Grid;
use crate::engine::motion::{normalize_heading, ring_from_heading};
use crate::engine::world::World;

/// What one vehicle reported for one step, in the engine's terms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    /// 1-based UAV id.
    pub uav: u32,
    /// Local position, metres (x east, y north).
    pub x: f64,
    pub y: f64,
    /// Heading, degrees counterclockwise from east (the engine's).
    pub heading: f64,
    /// Grid cells (row-major indices) in which the sensor detected
    /// something; cells of the footprint not listed saw nothing.
    pub detections: Vec<u32>,
    /// Battery left, a share of a full one: replaces the engine's count
    /// for a vehicle type with an endurance (ignored for others).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery: Option<f64>,
}

/// The inputs of one step of an external-world session.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepInput {
    /// UAVs marked lost for silence before this step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lost: Vec<u32>,
    /// At most one report per UAV.
    #[serde(default)]
    pub reports: Vec<Observation>,
}

/// [`Simulation::step_external`] on a simulation, whose observations come
/// from its truth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("not an external-world session: its observations come from its simulated truth")]
pub struct NotExternal;

/// The external world's state kept by the simulation.
#[derive(Clone, Debug)]
pub(super) struct External {
    /// By UAV index: the report for the step being taken.
    reports: Vec<Option<Observation>>,
    /// By UAV index: lost for silence (a report brings it back).
    silent: Vec<bool>,
    /// Reported detections outside the reporting vehicle's footprint
    /// (ignored), so far.
    ignored: u64,
}

impl Simulation {
    /// A session of `mission` whose world is outside the engine: no truth,
    /// steps taken by [`Simulation::step_external`]. `seed` drives what
    /// the engine itself draws (packet loss, the genetic solver).
    pub fn external(config: &Config, seed: u64) -> Result<Simulation, ConfigError> {
        let grid = Grid::new(config.width, config.height, config.cell);
        let mut world = World::new(config, &grid, seed);
        world.targets.clear();
        let init = super::initial_prior(config, &grid);
        let n = config.fleet.len();
        let external = External {
            reports: vec![None; n],
            silent: vec![false; n],
            ignored: 0,
        };
        Simulation::with_source(
            config,
            seed,
            grid,
            world,
            Source::External(Box::new(external)),
            init,
        )
    }

    /// True for a session built by [`Simulation::external`].
    pub fn is_external(&self) -> bool {
        matches!(self.source, Source::External(_))
    }

    fn ext(&self) -> Option<&External> {
        match &self.source {
            Source::External(e) => Some(e),
            Source::Truth(_) => None,
        }
    }

    /// True when UAV `id` is lost for silence (and may rejoin).
    pub fn is_silent(&self, id: u32) -> bool {
        let i = id.wrapping_sub(1) as usize;
        self.ext()
            .is_some_and(|e| e.silent.get(i).copied().unwrap_or(false))
    }

    /// One step of an external-world session. Reports for unknown UAVs,
    /// and for UAVs lost otherwise than for silence, are ignored (the
    /// service refuses them before they get here). A simulation (whose
    /// observations come from its truth) takes no reports: [`NotExternal`].
    pub fn step_external(&mut self, input: &StepInput) -> Result<StepReport, NotExternal> {
        let n = self.uavs.len();
        let mut before = Vec::new();
        {
            let Source::External(ext) = &mut self.source else {
                return Err(NotExternal);
            };
            for &id in &input.lost {
                let i = id.wrapping_sub(1) as usize;
                if i < n && self.uavs[i].active {
                    self.uavs[i].active = false;
                    ext.silent[i] = true;
                    before.push(EventKind::UavLost {
                        uav: id,
                        reason: "silent".into(),
                    });
                }
            }
            for r in &input.reports {
                let i = r.uav.wrapping_sub(1) as usize;
                if i >= n {
                    continue;
                }
                if !self.uavs[i].active {
                    if !ext.silent[i] {
                        continue;
                    }
                    ext.silent[i] = false;
                    self.uavs[i].active = true;
                    before.push(EventKind::UavRejoined { uav: r.uav });
                }
                let mut r = r.clone();
                r.detections.sort_unstable();
                r.detections.dedup();
                ext.reports[i] = Some(r);
            }
        }
        for i in 0..n {
            self.keep_footprint(i);
        }
        let mut report = self.step();
        let mut events = Vec::with_capacity(before.len() + report.events.len());
        for kind in before {
            self.observer.tally.event(&kind);
            events.push(Event {
                step: self.step,
                t: self.time(),
                kind,
            });
        }
        events.append(&mut report.events);
        report.events = events;
        if let Source::External(ext) = &mut self.source {
            ext.reports.iter_mut().for_each(|r| *r = None);
        }
        Ok(report)
    }

    /// The battery level UAV `i` reported for the step being taken.
    pub(super) fn reported_battery(&self, i: usize) -> Option<f64> {
        self.ext()?.reports.get(i)?.as_ref()?.battery
    }

    /// Reported detections outside the reporting vehicle's footprint so
    /// far (the engine ignores them).
    pub fn ignored_detections(&self) -> u64 {
        self.ext().map_or(0, |e| e.ignored)
    }

    /// Drops (and counts) the detections of UAV `i`'s report outside the
    /// footprint it flies to: a sensor reports only what it looks at.
    fn keep_footprint(&mut self, i: usize) {
        if self.silent(i) {
            return;
        }
        let pose = self.flown(i);
        let mut inside: Vec<u32> = self
            .footprint(i, pose)
            .into_iter()
            .map(|(dx, dy)| (pose.cx + dx, pose.cy + dy))
            .filter(|&(x, y)| self.searchable(x, y))
            .map(|(x, y)| self.grid.index(x, y) as u32)
            .collect();
        inside.sort_unstable();
        let Source::External(ext) = &mut self.source else {
            return;
        };
        let Some(r) = ext.reports[i].as_mut() else {
            return;
        };
        let before = r.detections.len();
        r.detections.retain(|c| inside.binary_search(c).is_ok());
        ext.ignored += (before - r.detections.len()) as u64;
    }

    /// What the truth shows UAV `i` (0-based) at `pose` at `step`: the
    /// detections a simulation from this seed draws there (sorted cell
    /// indices). An emulator flying the vehicles of a session from the
    /// same seed reports exactly what the batch simulation senses.
    pub fn true_detections(&self, i: usize, pose: Pose, step: u32) -> Vec<u32> {
        let cells = self.footprint(i, pose);
        self.draw(i, pose, step, &cells)
    }

    /// Where UAV `i`'s plan takes it at the next step.
    pub fn next_pose(&self, i: usize) -> Pose {
        self.uavs[i].next
    }

    /// UAV `i`'s planned poses, the next one first (its whole horizon).
    pub fn planned_poses(&self, i: usize) -> Vec<Pose> {
        let u = &self.uavs[i];
        let mut p = u.pose;
        u.plan
            .iter()
            .map(|&a| {
                p = p.step(a);
                p
            })
            .collect()
    }

    /// The global map's confirmed cells (row-major indices).
    pub fn confirmed_cells(&self) -> Vec<u32> {
        (0..self.observer.global.len())
            .filter(|&c| self.observer.global.is_confirmed(c))
            .map(|c| c as u32)
            .collect()
    }

    /// The pose UAV `i` flies to this step: its report's, else its plan's.
    pub(super) fn flown(&self, i: usize) -> Pose {
        let next = self.uavs[i].next;
        let Some(o) = self.ext().and_then(|e| e.reports[i].as_ref()) else {
            return next;
        };
        let (cx, cy) = self.grid.cell_of(o.x, o.y);
        let heading = normalize_heading(o.heading);
        let on_plan = (cx, cy) == (next.cx, next.cy)
            && (heading == next.heading || ring_from_heading(next.j, heading) == next.n);
        if on_plan {
            next
        } else {
            Pose::new(cx, cy, heading, next.j)
        }
    }

    /// True when the world is external and UAV `i` did not report this
    /// step: it senses nothing.
    pub(super) fn silent(&self, i: usize) -> bool {
        self.ext().is_some_and(|e| e.reports[i].is_none())
    }

    /// UAV `i`'s reported detections this step, when the world is external.
    pub(super) fn reported_detections(&self, i: usize) -> Option<Vec<u32>> {
        self.ext()
            .and_then(|e| e.reports[i].as_ref())
            .map(|o| o.detections.clone())
    }
}
