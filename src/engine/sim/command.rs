//! Operator commands between steps: the engine's side (the mission
//! checks a command by the document's rules first, `mission::Mission::apply`).

use rand::Rng;

use super::*;
use crate::engine::config::{DeniedArea, Motion};

/// An operator's command as the engine applies it. The mission checks
/// the wire form by the document's rules and compiles it to this
/// (`mission::Mission::apply`); the engine checks only what needs the
/// run's state (the UAV or denied area exists).
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// The UAV stops deciding, sensing and sending.
    LoseUav { uav: u32 },
    /// A new denied area appears (UAVs learn of it by perception).
    AddDeniedArea { area: DeniedArea },
    /// Denied area `id` jumps so that its anchor (circle centre, polygon
    /// bounding-box centre) is at `(x, y)`, optionally with a new motion.
    MoveDeniedArea {
        id: u32,
        x: f64,
        y: f64,
        motion: Option<Motion>,
    },
    /// New prior knowledge, shared with every UAV.
    AddPrior { prior: Prior },
}

/// Why a command was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct CommandError {
    pub field: String,
    pub message: String,
}

pub(super) fn command_error(field: &str, message: impl Into<String>) -> CommandError {
    CommandError {
        field: field.into(),
        message: message.into(),
    }
}

impl Simulation {
    /// Applies an operator's command between steps (it affects the next
    /// step on), and every active UAV decides again.
    pub fn apply(&mut self, command: &Command) -> Result<(), CommandError> {
        match command {
            Command::LoseUav { uav } => {
                let u = self
                    .uavs
                    .iter_mut()
                    .find(|u| u.id == *uav)
                    .ok_or_else(|| command_error("uav", format!("no UAV {uav}")))?;
                if !u.active {
                    return Err(command_error("uav", format!("UAV {uav} is already lost")));
                }
                u.active = false;
            }
            Command::AddDeniedArea { area } => {
                let id = self.world.areas.len() as u32;
                let velocity = self.velocity(area.motion, id);
                let (w, h) = (self.config.width, self.config.height);
                self.world.areas.push(
                    MovingArea::new(id, area.geometry.clone(), self.time(), velocity, w, h)
                        .with_ceiling(area.ceiling),
                );
            }
            Command::MoveDeniedArea { id, x, y, motion } => {
                let t = self.time();
                let area = self
                    .world
                    .areas
                    .get(*id as usize)
                    .ok_or_else(|| command_error("id", format!("no denied area {id}")))?;
                let now = area.geometry_at(t);
                let (c, _) = now.anchor();
                let moved = now.translated(x - c.0, y - c.1);
                let velocity = match motion {
                    Some(m) => self.velocity(Some(*m), *id),
                    None => area.state_at(t).1,
                };
                let (w, h) = (self.config.width, self.config.height);
                self.world.areas[*id as usize] =
                    MovingArea::new(*id, moved, t, velocity, w, h).with_ceiling(Some(area.ceiling));
            }
            Command::AddPrior { prior } => {
                self.priors.push(*prior);
                let step = self.step;
                // The potentials are of the old maps: solved again at once.
                self.fields.iter_mut().for_each(|f| *f = None);
                let changed = if self.drifting.is_some() {
                    // The maps have moved on from the priors: the new
                    // knowledge (where the target is now) is added to them.
                    let extra: Vec<f64> = (0..self.grid.len())
                        .map(|i| {
                            let (x, y) = self.grid.centre_of_index(i);
                            prior_probability(std::slice::from_ref(prior), x, y, 0.0)
                        })
                        .collect();
                    for u in &mut self.uavs {
                        for (idx, c) in u.belief.add_probability(&self.model, &extra) {
                            note_target(&mut u.know, &self.grid, idx, c, step);
                        }
                    }
                    self.observer.pos.add(&extra);
                    self.observer.global.add_probability(&self.model, &extra)
                } else {
                    let map = prior_map(
                        &self.grid,
                        &self.priors,
                        self.config.p_floor,
                        self.area.as_deref(),
                        self.segments.as_deref().map(|s| s.as_slice()),
                    );
                    for u in &mut self.uavs {
                        for (idx, c) in u.belief.set_prior(&self.model, map.clone()) {
                            note_target(&mut u.know, &self.grid, idx, c, step);
                        }
                    }
                    self.observer.pos.reset(&map, self.observer.global.looks());
                    self.observer.global.set_prior(&self.model, map)
                };
                for (idx, c) in changed {
                    self.note_global(idx, c);
                }
                self.observer.mark_all_changed();
            }
        }
        self.hand_over();
        for i in 0..self.uavs.len() {
            // A landed vehicle has nothing to plan until it takes off.
            if self.uavs[i].active && !self.landed(i) {
                self.decide(i);
            }
        }
        Ok(())
    }

    /// Denied areas in the world (the mission's and the operators').
    pub fn denied_area_count(&self) -> usize {
        self.world.areas.len()
    }

    /// Priors in force (the mission's and the operators').
    pub fn priors(&self) -> &[Prior] {
        &self.priors
    }

    pub(super) fn velocity(&self, motion: Option<Motion>, id: u32) -> (f64, f64) {
        motion.map_or((0.0, 0.0), |m| {
            let heading = m.heading.unwrap_or_else(|| {
                stream(
                    self.seed,
                    Purpose::DeniedAreas,
                    id as u64 + 1,
                    self.step as u64,
                )
                .random_range(-180.0..180.0)
            });
            let (s, c) = heading.to_radians().sin_cos();
            (m.speed * c, m.speed * s)
        })
    }
}
