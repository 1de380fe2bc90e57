//! `bench-scale`: how the engine holds up as fleets and areas grow (issue
//! 14, fleets of a hundred). Each size is a square area at 4 m cells with
//! that many rotors spread evenly over it, priors scattered over it (one
//! blob per five rotors, at least five), targets drawn from the priors,
//! range-limited links with the paper's store and forward, no denied
//! areas. A run is stepped on the calling thread, the engine's only one;
//! the figures are its wall time, steps per second, the process's peak
//! resident memory during it and the maps' bytes per cell per vehicle.

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::engine::rng::{Purpose, stream};
use crate::mission::{Mission, MissionError};
use rand::Rng;

/// Cell side of every size, metres.
pub const CELL: f64 = 4.0;

/// One size to measure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Size {
    pub uavs: usize,
    /// Cells of the area (rounded to a square).
    pub cells: usize,
}

impl Size {
    /// The issue's three sizes.
    pub const ISSUE: [Size; 3] = [
        Size {
            uavs: 6,
            cells: 80_000,
        },
        Size {
            uavs: 32,
            cells: 250_000,
        },
        Size {
            uavs: 100,
            cells: 1_000_000,
        },
    ];

    /// Side of the square area, metres (a whole number of cells).
    pub fn side(&self) -> f64 {
        (self.cells as f64).sqrt().round().max(1.0) * CELL
    }
}

impl std::str::FromStr for Size {
    type Err = String;

    /// `UAVSxCELLS`, as `100x1000000`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (u, c) = s
            .split_once('x')
            .ok_or_else(|| format!("{s:?}: a size is UAVSxCELLS, as 100x1000000"))?;
        let num = |v: &str, what: &str| {
            v.trim()
                .replace('_', "")
                .parse::<usize>()
                .map_err(|_| format!("{s:?}: {what} {v:?} is not a whole number"))
        };
        Ok(Size {
            uavs: num(u, "UAVs")?,
            cells: num(c, "cells")?,
        })
    }
}

/// The mission of one size: `duration` seconds, priors and starts from
/// `seed`, flown by `planner` (`mpc`, `guided_mpc`, `hedac`, ...; the
/// mission is a plain document, validated as any other, so an unknown
/// planner is refused with its field).
pub fn mission(
    size: Size,
    duration: f64,
    seed: u64,
    planner: &str,
) -> Result<Mission, MissionError> {
    let side = size.side();
    let k = (size.uavs as f64).sqrt().ceil().max(1.0) as usize;
    let spacing = side / k as f64;
    let fleet: Vec<_> = (0..size.uavs)
        .map(|i| {
            json!({
                "type": "rotor",
                "x": (i % k) as f64 * spacing + spacing / 2.0,
                "y": (i / k) as f64 * spacing + spacing / 2.0,
                "heading": if (i / k).is_multiple_of(2) { 0.0 } else { 180.0 },
            })
        })
        .collect();
    let mut rng = stream(seed, Purpose::Targets, 0, 1);
    let priors: Vec<_> = (0..(size.uavs / 5).max(5))
        .map(|_| {
            json!({
                "x": rng.random_range(0.1..0.9) * side,
                "y": rng.random_range(0.1..0.9) * side,
                "c": 0.3,
                "v": (side / 30.0).max(20.0),
            })
        })
        .collect();
    let doc = json!({
        "name": format!("scale-{}x{}", size.uavs, size.cells),
        "description": format!(
            "bench-scale: {} rotors on {side} m x {side} m at {CELL} m cells, range links",
            size.uavs
        ),
        "duration": duration,
        "planner": planner,
        "area": {"width": side, "height": side, "cell": CELL},
        "comms": {"mode": "range", "history": 100},
        "vehicle_types": {"rotor": {
            "role": "rotor", "speed_min": 0, "speed_max": 35, "accel_max": 10,
            "altitude": 40, "comm_range": 160, "perception_range": 300,
            "sensor": {"forward": 0, "length": 40, "width": 40}
        }},
        "fleet": fleet,
        "priors": priors,
        "targets": {"kind": "from_priors"},
    });
    let m = Mission::from_json(&doc.to_string())?;
    m.validate()?;
    Ok(m)
}

/// One measured size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaleRow {
    pub uavs: usize,
    pub cells: usize,
    /// Simulated seconds.
    pub duration: f64,
    pub steps: u32,
    /// Wall time of the run (setup included), seconds.
    pub wall_s: f64,
    pub steps_per_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// The process's peak resident memory during the run, bytes (`None`
    /// where `/proc` does not tell).
    pub peak_bytes: Option<u64>,
    /// What one vehicle's maps keep per cell, bytes.
    pub map_bytes_per_cell: usize,
    pub targets_found: u32,
    pub targets_total: u32,
    pub messages: u64,
    pub constraint_violations: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaleOutput {
    pub seed: u64,
    pub rows: Vec<ScaleRow>,
}

/// The process's peak resident memory so far, bytes (Linux `VmHWM`).
fn peak_resident() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Restarts the peak (`clear_refs` 5, Linux 4.0 on); false when it cannot.
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Measures each size in turn; `progress(size index, step, steps)` as a
/// run goes.
pub fn run(
    sizes: &[Size],
    duration: f64,
    seed: u64,
    planner: &str,
    progress: &dyn Fn(usize, u32, u32),
) -> Result<ScaleOutput, MissionError> {
    let mut rows = Vec::new();
    for (k, &size) in sizes.iter().enumerate() {
        let mission = mission(size, duration, seed, planner)?;
        let reset = reset_peak();
        let start = std::time::Instant::now();
        let mut sim = mission.simulation(seed)?;
        let map_bytes_per_cell = sim.global().bytes_per_cell();
        let total = sim.steps_total();
        while !sim.is_finished() {
            sim.step();
            progress(k, sim.step_index(), total);
        }
        let wall_s = start.elapsed().as_secs_f64();
        let s = sim.summary();
        rows.push(ScaleRow {
            uavs: size.uavs,
            cells: sim.grid().len(),
            duration,
            steps: s.steps,
            wall_s,
            steps_per_s: s.steps as f64 / wall_s,
            real_time_factor: s.duration / wall_s,
            // Without a reset the peak is the process's, not this run's.
            peak_bytes: peak_resident().filter(|_| reset),
            map_bytes_per_cell,
            targets_found: s.targets_found,
            targets_total: s.targets_total,
            messages: s.messages,
            constraint_violations: s.constraint_violations,
        });
    }
    Ok(ScaleOutput { seed, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_name_what_is_wrong() {
        assert_eq!(
            "100x1000000".parse::<Size>(),
            Ok(Size {
                uavs: 100,
                cells: 1_000_000
            })
        );
        assert_eq!("6x80_000".parse::<Size>().unwrap().cells, 80_000);
        assert!("100".parse::<Size>().unwrap_err().contains("UAVSxCELLS"));
        assert!("ax10".parse::<Size>().unwrap_err().contains("UAVs"));
        assert_eq!(Size::ISSUE[2].side(), 4_000.0);
    }
}
