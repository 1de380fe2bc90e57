//! Operator commands (service spec "Commands") as clients send them, and
//! how a mission checks one by its own rules before the engine applies it:
//! a new denied area or prior obeys exactly the rules of the document's
//! `denied_areas` and `priors`, a motion the rules of a denied area's
//! `motion` (one place for each rule, `validate.rs`).

use serde::{Deserialize, Serialize};

use super::limits::{MAX_DENIED_AREAS, MAX_PRIORS};
use super::{DeniedAreaSpec, Mission, MissionError, Motion, Prior};
use crate::engine::metrics::{Event, EventKind};
use crate::engine::sim::{self, CommandError, Simulation};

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

fn refused(e: MissionError) -> CommandError {
    CommandError {
        field: e.field,
        message: e.message,
    }
}

fn limit(field: &str, what: &str, n: usize, max: usize) -> Result<(), CommandError> {
    if n < max {
        Ok(())
    } else {
        Err(CommandError {
            field: field.into(),
            message: format!("too many {what} (the limit is {max})"),
        })
    }
}

impl Mission {
    /// Checks `command` by this mission's rules and applies it to `sim` (a
    /// run of this mission) between steps; returns the event that records
    /// it, whose `step` is the next step (the first it affects; a replay
    /// applies it just before stepping there) and whose `t` is now.
    pub fn apply(&self, sim: &mut Simulation, command: &Command) -> Result<Event, CommandError> {
        let engine = match command {
            Command::LoseUav { uav } => sim::Command::LoseUav { uav: *uav },
            Command::AddDeniedArea { area } => {
                limit(
                    "area",
                    "denied areas",
                    sim.denied_area_count(),
                    MAX_DENIED_AREAS,
                )?;
                self.check_denied_area("area", area).map_err(refused)?;
                sim::Command::AddDeniedArea {
                    area: area.compile(),
                }
            }
            Command::MoveDeniedArea { id, x, y, motion } => {
                if *id as usize >= sim.denied_area_count() {
                    return Err(CommandError {
                        field: "id".into(),
                        message: format!("no denied area {id}"),
                    });
                }
                self.inside("", *x, *y).map_err(|e| CommandError {
                    field: "x".into(),
                    message: format!("the new position {}", e.message),
                })?;
                if let Some(m) = motion {
                    self.check_motion("motion", m).map_err(refused)?;
                }
                sim::Command::MoveDeniedArea {
                    id: *id,
                    x: *x,
                    y: *y,
                    motion: motion.map(|m| m.compile()),
                }
            }
            Command::AddPrior { prior } => {
                limit("prior", "priors", sim.priors().len(), MAX_PRIORS)?;
                self.check_prior("prior", prior).map_err(refused)?;
                sim::Command::AddPrior { prior: *prior }
            }
        };
        sim.apply(&engine)?;
        Ok(Event {
            step: sim.step_index() + 1,
            t: sim.time(),
            kind: EventKind::Command {
                command: serde_json::to_value(command).expect("commands serialise"),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::scenarios::scenario;

    fn refused(m: &Mission, sim: &mut Simulation, c: serde_json::Value) -> CommandError {
        let c: Command = serde_json::from_value(c).unwrap();
        m.apply(sim, &c).unwrap_err()
    }

    #[test]
    fn a_command_obeys_the_documents_rules_and_names_the_field() {
        let m = scenario("paper-homogeneous").unwrap();
        let mut sim = m.simulation(0).unwrap();
        let e = refused(
            &m,
            &mut sim,
            serde_json::json!({"kind": "add_denied_area", "area": {"shape": {"kind": "circle", "x": 100, "y": 100, "radius": 0}}}),
        );
        assert_eq!(e.field, "area.shape.radius");
        let e = refused(
            &m,
            &mut sim,
            serde_json::json!({"kind": "add_prior", "prior": {"x": 5000, "y": 100, "c": 0.5, "v": 50}}),
        );
        assert_eq!(e.field, "prior.x");
        let e = refused(
            &m,
            &mut sim,
            serde_json::json!({"kind": "move_denied_area", "id": 0, "x": 100, "y": 100, "motion": {"speed": 200}}),
        );
        assert_eq!(e.field, "motion.speed");
        let e = refused(
            &m,
            &mut sim,
            serde_json::json!({"kind": "move_denied_area", "id": 0, "x": -1, "y": 100}),
        );
        assert_eq!(e.field, "x");
        let e = refused(
            &m,
            &mut sim,
            serde_json::json!({"kind": "move_denied_area", "id": 99, "x": 1, "y": 1}),
        );
        assert_eq!(e.field, "id");
        // The document's rule for priors: a peak just outside the area, as
        // a mission may have, is accepted from an operator too.
        let c: Command = serde_json::from_value(serde_json::json!(
            {"kind": "add_prior", "prior": {"x": -100, "y": 100, "c": 0.5, "v": 50}}
        ))
        .unwrap();
        let event = m.apply(&mut sim, &c).unwrap();
        assert_eq!((event.step, event.t), (1, 0.0));
        assert_eq!(
            event.kind,
            EventKind::Command {
                command: serde_json::to_value(&c).unwrap()
            }
        );
    }

    #[test]
    fn the_limits_of_the_document_hold_for_commands() {
        let m = scenario("paper-homogeneous").unwrap();
        let mut sim = m.simulation(0).unwrap();
        let area = serde_json::json!({"kind": "add_denied_area", "area": {"shape": {"kind": "circle", "x": 100, "y": 100, "radius": 5}}});
        let c: Command = serde_json::from_value(area).unwrap();
        while sim.denied_area_count() < MAX_DENIED_AREAS {
            m.apply(&mut sim, &c).unwrap();
        }
        let e = m.apply(&mut sim, &c).unwrap_err();
        assert_eq!(e.field, "area");
    }
}
