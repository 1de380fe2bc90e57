//! The WebSocket stream's frames (service spec "WebSocket") and how a step
//! becomes one, live or from storage.
//!
//! A `step` frame carries the step's record (time, global metrics, every
//! UAV's state), the links that delivered, the targets confirmed at that
//! step, its events, the denied areas where they are, and the global-map
//! cells whose *quantised* values changed since the previous step. Maps are
//! quantised to a byte per value (`round(v * 255)` for `p` and `chi`), and a
//! cell is sent only when its byte changes, so a client that applies every
//! frame in order holds exactly the server's quantised maps. Step 0 carries
//! every cell.
//!
//! The runner stores what a frame needs beyond the step records (links,
//! areas, cells: table `frames`), and [`StepFrame::from_stored`] rebuilds
//! the frame a live client saw, field for field. The frame's wire form
//! is [`crate::protocol::frames`]'s; this module builds it.

use crate::engine::metrics::{Event, EventKind};
use crate::engine::sim::{Simulation, StepReport};
use crate::engine::threat::Geometry;
use crate::protocol::TimedRecord;
pub use crate::protocol::frames::{AreaState, Cells, StepFrame};
use crate::store::{FrameRow, StoreError};

/// One byte per value.
pub fn quantise(v: f64) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The quantised global maps a stream's clients hold.
#[derive(Clone, Debug, PartialEq)]
pub struct Maps {
    pub p: Vec<u8>,
    pub u: Vec<u8>,
}

impl Maps {
    /// Maps of `n` cells, all zero (what a client holds before step 0).
    pub fn zero(n: usize) -> Maps {
        Maps {
            p: vec![0; n],
            u: vec![0; n],
        }
    }

    /// The simulation's global maps now, quantised.
    pub fn of(sim: &Simulation) -> Maps {
        let g = sim.global();
        let model = sim.sensor_model();
        Maps {
            p: (0..g.len())
                .map(|i| quantise(g.probability(model, i)))
                .collect(),
            u: (0..g.len()).map(|k| quantise(g.chi(k))).collect(),
        }
    }

    /// Applies a frame's cells (indices beyond the maps are ignored).
    pub fn apply(&mut self, c: &Cells) {
        for k in 0..c.index.len() {
            let i = c.index[k] as usize;
            if i < self.p.len() {
                self.p[i] = c.p[k];
                self.u[i] = c.u[k];
            }
        }
    }

    /// Every cell.
    pub fn all(&self) -> Cells {
        Cells {
            index: (0..self.p.len() as u32).collect(),
            p: self.p.clone(),
            u: self.u.clone(),
        }
    }

    /// Updates the maps from the simulation's values at `candidates` and
    /// returns the cells whose bytes changed, in ascending order.
    fn update(&mut self, sim: &Simulation, candidates: &[u32]) -> Cells {
        let g = sim.global();
        let model = sim.sensor_model();
        let mut idx: Vec<u32> = candidates.to_vec();
        idx.sort_unstable();
        idx.dedup();
        let mut out = Cells::default();
        for i in idx {
            let k = i as usize;
            let (p, u) = (quantise(g.probability(model, k)), quantise(g.chi(k)));
            if p != self.p[k] || u != self.u[k] {
                self.p[k] = p;
                self.u[k] = u;
                out.index.push(i);
                out.p.push(p);
                out.u.push(u);
            }
        }
        out
    }
}

/// Centimetres: the areas are drawn, not planned with, from the frames.
fn cm(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// The denied areas where they are now, to the centimetre (the stream's
/// frames and `simulate --out`).
pub fn areas(sim: &Simulation) -> Vec<AreaState> {
    let t = sim.time();
    sim.world()
        .areas
        .iter()
        .map(|a| AreaState {
            id: a.id,
            shape: match a.geometry_at(t) {
                Geometry::Circle { x, y, radius } => Geometry::Circle {
                    x: cm(x),
                    y: cm(y),
                    radius: cm(radius),
                },
                Geometry::Polygon { points } => Geometry::Polygon {
                    points: points.iter().map(|p| [cm(p[0]), cm(p[1])]).collect(),
                },
            },
        })
        .collect()
}

impl StepFrame {
    /// The frame of step 0: the initial record, every cell.
    pub fn initial(sim: &Simulation, maps: &Maps) -> StepFrame {
        StepFrame {
            record: TimedRecord::new(sim.last_record().clone(), sim.decision_ms()),
            links: Vec::new(),
            found: Vec::new(),
            events: Vec::new(),
            areas: areas(sim),
            cells: maps.all(),
            full: false,
        }
    }

    /// The frame of the step `report` describes, with the commands applied
    /// before it (`events` leads with them); updates `maps`.
    pub fn live(
        sim: &Simulation,
        report: StepReport,
        mut events: Vec<Event>,
        maps: &mut Maps,
    ) -> StepFrame {
        let cells = maps.update(sim, &report.changed_cells);
        events.extend(report.events);
        StepFrame {
            record: TimedRecord::new(report.record, report.decision_ms),
            links: report.links,
            found: report.found,
            events,
            areas: areas(sim),
            cells,
            full: false,
        }
    }

    /// What the `frames` table keeps of it.
    pub fn row(&self) -> FrameRow {
        FrameRow {
            step: self.record.record.step,
            links: serde_json::to_string(&self.links).expect("links serialise"),
            areas: serde_json::to_string(&self.areas).expect("areas serialise"),
            cells: self.cells.encode(),
        }
    }

    /// The frame rebuilt from storage: its record, its stored row and the
    /// events of its step.
    pub fn from_stored(
        record: TimedRecord,
        row: &FrameRow,
        events: Vec<Event>,
    ) -> Result<StepFrame, StoreError> {
        let found = events
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::TargetFound { target, .. } => Some(target),
                _ => None,
            })
            .collect();
        let cells = Cells::decode(&row.cells).ok_or_else(|| {
            StoreError::Json(serde::de::Error::custom(format!(
                "frame {} has a cell blob of {} bytes",
                row.step,
                row.cells.len()
            )))
        })?;
        Ok(StepFrame {
            record,
            links: serde_json::from_str(&row.links)?,
            found,
            events,
            areas: serde_json::from_str(&row.areas)?,
            cells,
            full: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_rounds_to_the_nearest_byte() {
        assert_eq!(quantise(0.0), 0);
        assert_eq!(quantise(1.0), 255);
        assert_eq!(quantise(0.5), 128); // 127.5 rounds away from zero
        assert_eq!(quantise(0.2), 51);
        assert_eq!(quantise(-3.0), 0);
        assert_eq!(quantise(f64::NAN), 0);
    }

    #[test]
    fn applying_every_frame_rebuilds_the_quantised_maps() {
        let mission = crate::mission::scenarios::scenario("paper-homogeneous").unwrap();
        let mut sim = mission.simulation(3).unwrap();
        let mut maps = Maps::of(&sim);
        let mut client = Maps::zero(maps.p.len());
        client.apply(&StepFrame::initial(&sim, &maps).cells);
        for step in 0..60 {
            if step == 30 {
                // A command between steps changes cells: the next frame
                // carries them.
                let c: crate::mission::Command = serde_json::from_value(serde_json::json!({
                    "kind": "add_prior", "prior": {"x": 400.0, "y": 400.0, "c": 0.9, "v": 80.0}
                }))
                .unwrap();
                mission.apply(&mut sim, &c).unwrap();
            }
            let r = sim.step();
            let f = StepFrame::live(&sim, r, Vec::new(), &mut maps);
            client.apply(&f.cells);
            assert_eq!(client, Maps::of(&sim), "step {}", f.record.record.step);
            if step == 30 {
                assert!(f.cells.index.len() > 1000, "the new prior's cells");
            }
        }
    }
}
