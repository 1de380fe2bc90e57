//! What a run records (model spec section 9): per step the global state
//! (as an observer with every message would see it) and every UAV's own,
//! events, and per run a summary.
//!
//! Everything here is read from counters the engine keeps incrementally; no
//! map is rescanned to produce a step's record.

use serde::{Deserialize, Serialize};

/// One UAV at one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UavStep {
    pub id: u32,
    #[serde(rename = "type")]
    pub vehicle_type: String,
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub j: i32,
    pub m: usize,
    pub kw: [f64; 3],
    pub active: bool,
    /// Mean `chi` of its own map.
    pub uncertainty: f64,
    /// Residual probability of its own map.
    pub residual_probability: f64,
    /// Cumulative counts.
    pub messages_sent: u64,
    pub messages_received: u64,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    /// Value of the chosen sequence; `None` when no sequence was feasible.
    pub plan_value: Option<f64>,
    /// Its battery, for a vehicle type with an endurance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flight: Option<FlightStep>,
}

/// Where a vehicle with an endurance is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightState {
    /// In the air on its mission.
    Flying,
    /// In the air, flying home to land.
    Returning,
    /// On the ground at its launch point.
    Landed,
}

impl FlightState {
    /// The name in records and the store.
    pub fn as_str(self) -> &'static str {
        match self {
            FlightState::Flying => "flying",
            FlightState::Returning => "returning",
            FlightState::Landed => "landed",
        }
    }

    /// From [`FlightState::as_str`].
    pub fn parse(s: &str) -> Option<FlightState> {
        [
            FlightState::Flying,
            FlightState::Returning,
            FlightState::Landed,
        ]
        .into_iter()
        .find(|f| f.as_str() == s)
    }
}

/// A battery at one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightStep {
    pub state: FlightState,
    /// Seconds of flight left on the battery in use.
    pub endurance: f64,
    /// Seconds in the air so far, over every battery.
    pub flight_time: f64,
    /// Returns started so far.
    pub returns: u32,
}

/// A vehicle's flights over a run (vehicle types with an endurance).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightTotals {
    pub uav: u32,
    /// Seconds in the air.
    pub flight_time: f64,
    pub returns: u32,
    pub landings: u32,
    /// Landings away from home, the battery too low for another step.
    pub emergency_landings: u32,
    pub relaunches: u32,
    /// The least endurance left at a landing, s (`None`: never landed).
    pub least_endurance_landed: Option<f64>,
}

/// The record of one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    pub step: u32,
    pub t: f64,
    /// Mean `chi` of the global map.
    pub uncertainty: f64,
    /// `sum (1 - zeta) p` of the global map over its value at t = 0.
    pub residual_probability: f64,
    /// Probability of success: the share of the prior's target mass the
    /// fleet's looks have detected ([`crate::engine::belief::Pos`]).
    pub pos: f64,
    /// True targets whose cell some UAV has confirmed.
    pub targets_found: u32,
    /// Confirmations in the global map away from every true target
    /// (cumulative).
    pub false_confirmations: u32,
    /// Share of cells looked at at least once.
    pub coverage: f64,
    /// Looks at cells looked at before (cumulative).
    pub repeated_looks: u64,
    /// Messages delivered (cumulative).
    pub messages: u64,
    /// Bytes broadcast (cumulative).
    pub bytes_sent: u64,
    pub uavs: Vec<UavStep>,
}

/// Something that happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    UavLost {
        uav: u32,
        reason: String,
    },
    /// A UAV lost for silence reported again (external-world sessions).
    UavRejoined {
        uav: u32,
    },
    /// A UAV entered a denied area or left the area.
    ConstraintViolation {
        uav: u32,
        what: String,
    },
    /// Two UAVs of one altitude band came closer than the safety distance.
    NearMiss {
        a: u32,
        b: u32,
        distance: f64,
    },
    TargetFound {
        target: u32,
        uav: u32,
        x: f64,
        y: f64,
    },
    FalseConfirmation {
        x: f64,
        y: f64,
    },
    /// No feasible sequence even at the smallest `j`: the UAV took the
    /// action with the largest clearance.
    NoFeasiblePlan {
        uav: u32,
    },
    /// A vehicle turned home: what its battery had left, and the time
    /// home it estimated (both s).
    ReturnStarted {
        uav: u32,
        endurance: f64,
        needed: f64,
    },
    /// A returning vehicle landed, with `endurance` s left; `emergency`:
    /// away from home, because another step would have emptied its
    /// battery in the air (it stays down).
    Landed {
        uav: u32,
        x: f64,
        y: f64,
        endurance: f64,
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        emergency: bool,
    },
    /// A landed vehicle took off again on a fresh battery.
    Relaunched {
        uav: u32,
    },
    Command {
        command: serde_json::Value,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub step: u32,
    pub t: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// Totals of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub steps: u32,
    pub duration: f64,
    pub targets_total: u32,
    pub targets_found: u32,
    pub time_first_found: Option<f64>,
    /// `None` unless every target was found.
    pub time_all_found: Option<f64>,
    pub final_uncertainty: f64,
    pub final_residual_probability: f64,
    pub final_coverage: f64,
    /// Trapezoidal area under the uncertainty curve, seconds.
    pub uncertainty_auc: f64,
    /// Probability of success at the end.
    #[serde(default)]
    pub final_pos: f64,
    /// Trapezoidal area under the POS curve, seconds (larger is better).
    #[serde(default)]
    pub pos_auc: f64,
    pub messages: u64,
    pub bytes_sent: u64,
    pub constraint_violations: u32,
    pub near_misses: u32,
    pub false_confirmations: u32,
    pub no_feasible_plan: u32,
    pub repeated_looks: u64,
    /// Mean relative gap of the GA to the exact optimum, when measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ga_gap_mean: Option<f64>,
    /// By vehicle with an endurance, in fleet order: its flights.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub flights: Vec<FlightTotals>,
}

/// Decision wall times of a run, milliseconds: measurements, kept beside
/// the deterministic [`Summary`] and never inside it, so that summaries
/// (and records) of the same mission and seed compare equal with `==`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DecisionTimes {
    pub decision_ms_mean: f64,
    pub decision_ms_max: f64,
}

/// Keeps the running totals a summary is made of.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    pub time_first_found: Option<f64>,
    pub time_all_found: Option<f64>,
    pub auc: f64,
    last: Option<(f64, f64)>,
    pub pos_auc: f64,
    last_pos: Option<(f64, f64)>,
    pub constraint_violations: u32,
    pub near_misses: u32,
    pub no_feasible_plan: u32,
    pub decisions: u64,
    pub decision_ms_sum: f64,
    pub decision_ms_max: f64,
    pub gap_sum: f64,
    pub gap_count: u64,
}

impl Tally {
    /// Adds a point of the uncertainty curve (trapezoid rule).
    pub fn curve(&mut self, t: f64, u: f64) {
        if let Some((t0, u0)) = self.last {
            self.auc += 0.5 * (u + u0) * (t - t0);
        }
        self.last = Some((t, u));
    }

    /// Adds a point of the POS curve (trapezoid rule).
    pub fn pos_curve(&mut self, t: f64, p: f64) {
        if let Some((t0, p0)) = self.last_pos {
            self.pos_auc += 0.5 * (p + p0) * (t - t0);
        }
        self.last_pos = Some((t, p));
    }

    pub fn decision(&mut self, ms: f64) {
        self.decisions += 1;
        self.decision_ms_sum += ms;
        self.decision_ms_max = self.decision_ms_max.max(ms);
    }

    pub fn event(&mut self, e: &EventKind) {
        match e {
            EventKind::ConstraintViolation { .. } => self.constraint_violations += 1,
            EventKind::NearMiss { .. } => self.near_misses += 1,
            EventKind::NoFeasiblePlan { .. } => self.no_feasible_plan += 1,
            _ => {}
        }
    }

    /// The decision wall times so far.
    pub fn decision_times(&self) -> DecisionTimes {
        DecisionTimes {
            decision_ms_mean: if self.decisions > 0 {
                self.decision_ms_sum / self.decisions as f64
            } else {
                0.0
            },
            decision_ms_max: self.decision_ms_max,
        }
    }

    /// The summary at the end of (or during) a run.
    pub fn summary(&self, last: &StepRecord, targets_total: u32, duration: f64) -> Summary {
        Summary {
            steps: last.step,
            duration,
            targets_total,
            targets_found: last.targets_found,
            time_first_found: self.time_first_found,
            time_all_found: self.time_all_found,
            final_uncertainty: last.uncertainty,
            final_residual_probability: last.residual_probability,
            final_coverage: last.coverage,
            uncertainty_auc: self.auc,
            final_pos: last.pos,
            pos_auc: self.pos_auc,
            messages: last.messages,
            bytes_sent: last.bytes_sent,
            constraint_violations: self.constraint_violations,
            near_misses: self.near_misses,
            false_confirmations: last.false_confirmations,
            no_feasible_plan: self.no_feasible_plan,
            repeated_looks: last.repeated_looks,
            ga_gap_mean: (self.gap_count > 0).then(|| self.gap_sum / self.gap_count as f64),
            flights: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_auc_by_hand() {
        let mut t = Tally::default();
        t.curve(0.0, 1.0);
        t.curve(1.0, 0.5);
        t.curve(3.0, 0.5);
        assert_eq!(t.auc, 0.75 + 1.0);
    }
}
