//! One replay for every run: a run is deterministic from its mission and
//! seed, its operators' engine commands (each before the step it
//! precedes) and, for an external session, the input stored for each
//! step. The runner replays an interrupted run to its last stored step
//! before carrying on; the tests replay a session offline.

use crate::engine::metrics::EventKind;
use crate::engine::sim::{Simulation, StepInput};
use crate::mission::{Command, CommandError, Mission, MissionError};
use crate::protocol::World;
use crate::store::{Store, StoreError};

/// What a replay re-applies.
#[derive(Clone, Debug, Default)]
pub struct Stored {
    /// Engine commands with the step each precedes, in the order applied.
    pub commands: Vec<(u32, Command)>,
    /// External sessions: the input of each step, in step order.
    pub inputs: Vec<(u32, StepInput)>,
}

impl Stored {
    /// What run `id` stored for its steps up to `until`: the engine
    /// commands before step `until + 1` and the external inputs.
    pub async fn load(store: &Store, id: i64, until: u32) -> Result<Stored, StoreError> {
        let mut stored = Stored::default();
        for e in store.commands(id).await? {
            if let (EventKind::Command { command }, true) = (&e.kind, e.step <= until + 1)
                && let Ok(c) = serde_json::from_value::<Command>(command.clone())
            {
                stored.commands.push((e.step, c));
            }
        }
        stored.inputs = store
            .inputs(id)
            .await?
            .into_iter()
            .map(|i| (i.step, i.input))
            .collect();
        Ok(stored)
    }
}

/// A replayed run and the stored commands that no longer applied.
pub struct Replayed {
    pub sim: Simulation,
    pub refused: Vec<(u32, CommandError)>,
}

/// Re-simulates `mission` from `seed` in `world` up to step `until` (or
/// its end), applying the stored commands before the steps they precede
/// and stepping an external session on its stored inputs (a step with
/// none stored had no reports).
pub fn replay(
    mission: &Mission,
    seed: u64,
    world: World,
    stored: &Stored,
    until: u32,
) -> Result<Replayed, MissionError> {
    let mut sim = match world {
        World::Simulated => mission.simulation(seed)?,
        World::External => mission.external_session(seed)?,
    };
    let (commands, inputs) = (&stored.commands, &stored.inputs);
    let mut refused = Vec::new();
    let (mut c, mut k) = (0, 0);
    let empty = StepInput::default();
    loop {
        while c < commands.len() && commands[c].0 <= sim.step_index() + 1 {
            if let Err(e) = mission.apply(&mut sim, &commands[c].1) {
                refused.push((commands[c].0, e));
            }
            c += 1;
        }
        if sim.step_index() >= until || sim.is_finished() {
            break;
        }
        match world {
            World::Simulated => {
                sim.step();
            }
            World::External => {
                while k < inputs.len() && inputs[k].0 <= sim.step_index() {
                    k += 1;
                }
                let input = match inputs.get(k) {
                    Some((s, i)) if *s == sim.step_index() + 1 => i,
                    _ => &empty,
                };
                sim.step_external(input)
                    .map_err(|e| MissionError::new("world", e.to_string()))?;
            }
        }
    }
    Ok(Replayed { sim, refused })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replay_with_nothing_stored_is_the_plain_run() {
        let mut m = crate::mission::scenarios::scenario("paper-homogeneous").unwrap();
        m.duration = 20.0;
        let out = m.simulation(5).unwrap().run();
        let r = replay(&m, 5, World::Simulated, &Stored::default(), 12).unwrap();
        assert_eq!(r.sim.step_index(), 12);
        assert_eq!(r.sim.last_record(), &out.series[12]);
        assert!(r.refused.is_empty());
        let all = replay(&m, 5, World::Simulated, &Stored::default(), u32::MAX).unwrap();
        assert_eq!(all.sim.last_record(), out.series.last().unwrap());
    }
}
