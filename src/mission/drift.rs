//! A mission's drift (`engine::drift`): a current, an optional gridded
//! velocity field, a random walk, whether the maps predict it, and how old
//! the priors are.

use serde::{Deserialize, Serialize};

use super::limits::{MAX_DRIFT_FIELD_NODES, MAX_DRIFT_WORK, MAX_DURATION, MAX_FLEET};
use super::validate::{Check, at_most, finite, within};
use super::{Mission, MissionError};
use crate::engine::drift::{Drift, VelocityField};
use crate::engine::grid::Grid;

/// Fastest current or field velocity accepted, m/s (a strong tidal
/// stream is 3-4 m/s).
const MAX_DRIFT_SPEED: f64 = 10.0;
/// Largest diffusion accepted, m^2/s.
const MAX_DIFFUSION: f64 = 1_000.0;

fn yes() -> bool {
    true
}

/// `drift` in a mission document.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftSpec {
    /// A uniform current.
    #[serde(default)]
    pub current: Current,
    /// A gridded velocity field added to the current.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<FieldSpec>,
    /// m^2/s.
    #[serde(default)]
    pub diffusion: f64,
    /// The maps predict the drift.
    #[serde(default = "yes")]
    pub believed: bool,
    /// Seconds between the priors' time (the last known position) and the
    /// start.
    #[serde(default)]
    pub prior_age: f64,
}

/// A uniform current.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Current {
    /// m/s.
    #[serde(default)]
    pub speed: f64,
    /// Degrees counterclockwise from east.
    #[serde(default)]
    pub heading: f64,
}

/// Velocities at nodes `spacing` metres apart from the area's south-west
/// corner, row-major from there (`velocities[row * nx + column]`, each
/// `[east, north]` in m/s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    pub spacing: f64,
    pub nx: usize,
    pub ny: usize,
    pub velocities: Vec<[f64; 2]>,
}

impl DriftSpec {
    /// The engine's drift.
    pub fn compile(&self) -> Drift {
        let (s, c) = self.current.heading.to_radians().sin_cos();
        Drift {
            current: (self.current.speed * c, self.current.speed * s),
            field: self.field.as_ref().map(|f| VelocityField {
                spacing: f.spacing,
                nx: f.nx,
                ny: f.ny,
                velocities: f.velocities.iter().map(|v| (v[0], v[1])).collect(),
            }),
            diffusion: self.diffusion,
            believed: self.believed,
            prior_age: self.prior_age,
        }
    }
}

impl Mission {
    pub(super) fn check_drift(&self) -> Check {
        let Some(d) = &self.drift else { return Ok(()) };
        within("drift.current.speed", d.current.speed, 0.0, MAX_DRIFT_SPEED)?;
        finite("drift.current.heading", d.current.heading)?;
        within("drift.diffusion", d.diffusion, 0.0, MAX_DIFFUSION)?;
        within("drift.prior_age", d.prior_age, 0.0, MAX_DURATION)?;
        let mut fastest = d.current.speed;
        if let Some(f) = &d.field {
            let span = self.area.width.max(self.area.height);
            within("drift.field.spacing", f.spacing, self.area.cell, span)?;
            if f.nx < 2 || f.ny < 2 {
                return Err(MissionError::new(
                    "drift.field",
                    "a field needs at least 2 x 2 nodes",
                ));
            }
            at_most(
                "drift.field.nodes",
                f.nx.saturating_mul(f.ny),
                MAX_DRIFT_FIELD_NODES,
            )?;
            let covers = |n: usize, len: f64| (n - 1) as f64 * f.spacing >= len;
            if !covers(f.nx, self.area.width) || !covers(f.ny, self.area.height) {
                return Err(MissionError::new(
                    "drift.field",
                    format!(
                        "{} x {} nodes {} m apart do not cover the {} x {} m area",
                        f.nx, f.ny, f.spacing, self.area.width, self.area.height
                    ),
                ));
            }
            if f.velocities.len() != f.nx * f.ny {
                return Err(MissionError::new(
                    "drift.field.velocities",
                    format!(
                        "{} velocities for {} x {} nodes",
                        f.velocities.len(),
                        f.nx,
                        f.ny
                    ),
                ));
            }
            for (i, v) in f.velocities.iter().enumerate() {
                let field = format!("drift.field.velocities[{i}]");
                finite(&field, v[0])?;
                finite(&field, v[1])?;
                let speed = v[0].hypot(v[1]);
                within(&field, speed, 0.0, MAX_DRIFT_SPEED)?;
                fastest = fastest.max(d.current.speed + speed);
            }
        }
        // What the transport costs over the run: every map (the fleet's and
        // the global one, and POS) each substep of each step, the priors'
        // age included.
        let grid = Grid::new(self.area.width, self.area.height, self.area.cell);
        let (r, dt) = (self.area.cell, self.dt);
        let out = 4.0 * (fastest * dt / r + d.diffusion * dt / (r * r));
        let substeps = (out / 0.5).ceil().max(1.0);
        let steps = self.steps() as f64 + (d.prior_age / dt).round();
        let maps = self.fleet.len().min(MAX_FLEET) as f64 + 2.0;
        let work = steps * substeps * grid.len() as f64 * maps;
        if work > MAX_DRIFT_WORK {
            return Err(MissionError::new(
                "drift",
                format!(
                    "carrying {maps} maps of {} cells over {steps} steps in {substeps} substeps each is {work:.1e} cell updates; the limit is {MAX_DRIFT_WORK:.0e}: use larger cells, a longer dt or a slower drift",
                    grid.len()
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::mission::scenarios::document;
    use crate::mission::{Mission, from_value};

    fn with(patch: serde_json::Value) -> Result<Mission, String> {
        let mut doc = document("sea-drift").unwrap();
        crate::mission::merge_patch(&mut doc, &patch);
        let m = from_value(doc).map_err(|e| e.to_string())?;
        m.validate().map_err(|e| e.to_string())?;
        Ok(m)
    }

    #[test]
    fn bad_drift_is_refused_with_the_field_named() {
        let cases = [
            (
                serde_json::json!({"drift": {"current": {"speed": 30}}}),
                "drift.current.speed",
            ),
            (
                serde_json::json!({"drift": {"diffusion": -1}}),
                "drift.diffusion",
            ),
            (
                serde_json::json!({"drift": {"prior_age": 1e9}}),
                "drift.prior_age",
            ),
            (
                serde_json::json!({"drift": {"field": {"nx": 3}}}),
                "drift.field",
            ),
            (
                serde_json::json!({"drift": {"field": {"spacing": 500}}}),
                "drift.field",
            ),
            (
                serde_json::json!({"drift": {"field": {"velocities": [[0, 0]]}}}),
                "drift.field.velocities",
            ),
            (
                serde_json::json!({"drift": {"field": {"nx": 2, "ny": 2, "spacing": 8000, "velocities": [[0, 0], [0, 0], [0, 0], [20, 0]]}}}),
                "drift.field.velocities[3]",
            ),
            // Strong diffusion on fine cells: too many substeps to carry.
            (
                serde_json::json!({"area": {"cell": 10}, "drift": {"diffusion": 500}}),
                "drift",
            ),
            (serde_json::json!({"drift": {"speed": 1}}), "unknown field"),
        ];
        for (patch, field) in cases {
            let e = with(patch.clone()).expect_err(&patch.to_string());
            assert!(e.contains(field), "{patch}: {e}");
        }
        assert!(with(serde_json::json!({})).is_ok());
    }
}
