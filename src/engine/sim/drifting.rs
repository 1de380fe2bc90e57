//! Drift in the stepper (`engine::drift`): the truth moves, every map
//! predicts, and a record replayed later than it was made is carried to
//! the receiver's present.
//!
//! **The rule for late records.** A look made at step `s0` and replayed at
//! step `s > s0` is applied where the water it looked at is now: its whole
//! footprint (and its detections) shifted by the drift's displacement of
//! the footprint's centre over `(s - s0) dt`, rounded to whole cells. What
//! it leaves out is the spread since: the diffusion (`sqrt(2 D (s - s0)
//! dt)` metres), the field's shear across the footprint, and the rounding
//! (up to half a cell). Records replayed at the step they were made (every
//! record under ideal links) are applied as made, so under ideal links
//! every UAV's map is the global map bit for bit (tested); under range
//! links the maps after a full exchange agree with the global map within
//! the tolerance `tests/drift.rs` states.

use super::*;
use crate::engine::drift::{Drift, Transport};

/// A drifting run's transports and scratch.
#[derive(Clone)]
pub(super) struct Drifting {
    pub drift: Drift,
    /// The maps': open edges with the background outside.
    pub maps: Transport,
    /// The true target's (POS): closed edges, as the truth reflects.
    pub truth: Transport,
    scratch: Vec<f64>,
}

impl Drifting {
    pub fn new(
        drift: &Drift,
        grid: &Grid,
        dt: f64,
        background: f64,
        area: Option<&crate::engine::area::AreaMask>,
    ) -> Drifting {
        let shaped = |t: Transport| match area {
            Some(a) => t.with_mask(|i| a.searched(i)),
            None => t,
        };
        Drifting {
            maps: shaped(Transport::new(grid, drift, dt, Some(background))),
            truth: shaped(Transport::new(grid, drift, dt, None)),
            drift: drift.clone(),
            scratch: Vec::new(),
        }
    }

    /// Steps of the priors' age.
    fn age_steps(&self, dt: f64) -> u32 {
        (self.drift.prior_age / dt).round() as u32
    }

    /// The prior map (probabilities) carried over the priors' age: as the
    /// maps carry it, and as the truth's mass moves (for POS).
    pub fn aged(&mut self, p: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
        let (mut map, mut truth) = (p.to_vec(), p.to_vec());
        for _ in 0..self.age_steps(dt) {
            self.maps.mass(&mut map, &mut self.scratch);
            self.truth.mass(&mut truth, &mut self.scratch);
        }
        (map, truth)
    }
}

/// The truth's targets after the priors' age (each drawn at the last known
/// time, then drifted): what a run starts from. Pre-start steps draw from
/// streams no running step uses (step numbers from 2^32).
pub fn aged_world(config: &Config, grid: &Grid, seed: u64) -> World {
    let drawn = matches!(config.targets, crate::engine::config::Targets::Drawn(_));
    let prior = drawn.then(|| super::initial_prior(config, grid).2);
    aged_world_from(
        config,
        grid,
        seed,
        prior.and_then(|p| super::drawn_from(config, &p)),
    )
}

/// [`aged_world`] with drawn targets drawn from `prior` (the prior
/// probability by cell, for `targets: drawn`).
pub(super) fn aged_world_from(
    config: &Config,
    grid: &Grid,
    seed: u64,
    prior: Option<Vec<f64>>,
) -> World {
    let mut world = World::with_prior(config, grid, seed, prior.as_deref());
    if let Some(d) = &config.drift {
        let steps = (d.prior_age / config.dt).round() as u64;
        let searched = |x: f64, y: f64| {
            config
                .outline
                .as_ref()
                .is_none_or(|o| o.searches(grid, x, y))
        };
        for (k, t) in world.targets.iter_mut().enumerate() {
            let mut p = (t.x, t.y);
            for s in 0..steps {
                p = d.move_target(
                    p,
                    config.dt,
                    (config.width, config.height),
                    seed,
                    k,
                    (1 << 32) + s,
                    &searched,
                );
            }
            *t = TrueTarget::at(grid, p);
        }
    }
    world
}

impl Simulation {
    /// The drift of one step, before anything flies: the true targets
    /// move, POS's undetected mass moves with them, and (when the drift is
    /// believed) every active UAV's map and the global map predict.
    pub(super) fn drift_step(&mut self) {
        let Some(mut d) = self.drifting.take() else {
            return;
        };
        let step = self.step;
        if let Source::Truth(truth) = &mut self.source {
            let (w, h) = (self.config.width, self.config.height);
            for t in &self.world.targets {
                truth.target_cell[t.cell] = false;
            }
            let (grid, area) = (&self.grid, self.area.as_deref());
            let searched = |x: f64, y: f64| {
                area.is_none_or(|a| {
                    let (cx, cy) = grid.cell_of(x, y);
                    grid.contains(cx, cy) && a.searched(grid.index(cx, cy))
                })
            };
            for (k, t) in self.world.targets.iter_mut().enumerate() {
                let p = d.drift.move_target(
                    (t.x, t.y),
                    self.config.dt,
                    (w, h),
                    self.seed,
                    k,
                    step as u64,
                    &searched,
                );
                *t = TrueTarget::at(&self.grid, p);
            }
            for t in &self.world.targets {
                truth.target_cell[t.cell] = true;
            }
        }
        self.observer.pos.drift(&d.truth, &mut d.scratch);
        if d.drift.believed {
            for u in self.uavs.iter_mut().filter(|u| u.active) {
                for (idx, c) in u.belief.predict(&self.model, &d.maps, &mut d.scratch) {
                    note_target(&mut u.know, &self.grid, idx, c, step);
                }
            }
            let changed = self
                .observer
                .global
                .predict(&self.model, &d.maps, &mut d.scratch);
            for (idx, c) in changed {
                self.note_global(idx, c);
            }
            // Every cell may have moved: the frames compare them all and
            // send those whose bytes changed.
            self.observer.mark_all_changed();
        }
        self.drifting = Some(d);
    }

    /// The whole cells by which a record made at `made` is carried to now
    /// (module docs); `(0, 0)` without a believed drift.
    pub(super) fn carried(&self, made: u32, pose: Pose) -> (i32, i32) {
        let Some(d) = &self.drifting else {
            return (0, 0);
        };
        if !d.drift.believed || made >= self.step {
            return (0, 0);
        }
        let seconds = (self.step - made) as f64 * self.config.dt;
        let from = self.grid.centre(pose.cx, pose.cy);
        let to = d.drift.carry(from, seconds, self.config.dt);
        let r = self.grid.cell;
        (
            ((to.0 - from.0) / r).round() as i32,
            ((to.1 - from.1) / r).round() as i32,
        )
    }
}
