//! Operator commands between steps: the engine's side (the mission
//! checks a command by the document's rules first, `mission::Mission::apply`).

use rand::Rng;

use super::*;

/// An operator's command, applied between steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// The UAV stops deciding, sensing and sending.
    LoseUav { uav: u32 },
    /// A new denied area appears (UAVs learn of it by perception).
    AddDeniedArea { area: DeniedAreaSpec },
    /// Denied area `id` jumps so that its anchor (circle centre, polygon
    /// bounding-box centre) is at `(x, y)`, optionally with a new motion.
    MoveDeniedArea {
        id: u32,
        x: f64,
        y: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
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
    /// Applies an operator's command between steps; returns the event that
    /// records it, whose `step` is the next step (the first it affects) and
    /// whose `t` is now.
    pub fn apply(&mut self, command: &Command) -> Result<Event, CommandError> {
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
                if self.world.areas.len() >= crate::mission::limits::MAX_DENIED_AREAS {
                    return Err(command_error("area", "too many denied areas"));
                }
                let mut probe = self.mission.clone();
                probe.denied_areas = vec![area.clone()];
                probe.validate().map_err(|e| {
                    command_error(&e.field.replace("denied_areas[0]", "area"), e.message)
                })?;
                let id = self.world.areas.len() as u32;
                let velocity = self.velocity(area.motion, id);
                let (w, h) = (self.mission.area.width, self.mission.area.height);
                self.world.areas.push(
                    MovingArea::new(id, geometry(&area.shape), self.time(), velocity, w, h)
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
                if !(x.is_finite() && y.is_finite() && self.grid.inside(*x, *y)) {
                    return Err(command_error(
                        "x",
                        "the new position must lie inside the area",
                    ));
                }
                let now = area.geometry_at(t);
                let (c, _) = now.anchor();
                let moved = now.translated(x - c.0, y - c.1);
                let velocity = match motion {
                    Some(m) => {
                        if !(m.speed.is_finite() && (0.0..=100.0).contains(&m.speed)) {
                            return Err(command_error("motion.speed", "must lie in [0, 100]"));
                        }
                        self.velocity(Some(*m), *id)
                    }
                    None => area.state_at(t).1,
                };
                let (w, h) = (self.mission.area.width, self.mission.area.height);
                self.world.areas[*id as usize] =
                    MovingArea::new(*id, moved, t, velocity, w, h).with_ceiling(Some(area.ceiling));
            }
            Command::AddPrior { prior } => {
                if self.priors.len() >= crate::mission::limits::MAX_PRIORS {
                    return Err(command_error("prior", "too many priors"));
                }
                let ok = prior.x.is_finite()
                    && prior.y.is_finite()
                    && self.grid.inside(prior.x, prior.y)
                    && (0.0..=1.0).contains(&prior.c)
                    && prior.v.is_finite()
                    && prior.v > 0.0;
                if !ok {
                    return Err(command_error(
                        "prior",
                        "needs x, y inside the area, c in [0, 1] and v > 0",
                    ));
                }
                self.priors.push(*prior);
                let map = prior_map(&self.grid, &self.priors, self.mission.p_floor);
                let step = self.step;
                for u in &mut self.uavs {
                    for (idx, c) in u.belief.set_prior(&self.model, map.clone()) {
                        note_target(&mut u.know, &self.grid, idx, c, step);
                    }
                }
                self.pos.reset(&map, self.global.looks());
                for (idx, c) in self.global.set_prior(&self.model, map) {
                    self.note_global(idx, c);
                }
                for i in 0..self.grid.len() {
                    if !self.changed_mark[i] {
                        self.changed_mark[i] = true;
                        self.changed.push(i as u32);
                    }
                }
            }
        }
        self.hand_over();
        for i in 0..self.uavs.len() {
            if self.uavs[i].active {
                self.decide(i);
            }
        }
        // Recorded at the first step it affects: a replay applies it just
        // before stepping to `event.step`.
        let event = Event {
            step: self.step + 1,
            t: self.time(),
            kind: EventKind::Command {
                command: serde_json::to_value(command).expect("commands serialise"),
            },
        };
        Ok(event)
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
