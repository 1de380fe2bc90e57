//! Records as the service shows and stores them: the engine's
//! deterministic [`StepRecord`] and [`Summary`] with the decision wall
//! times beside them. On the wire each UAV of a step carries its
//! `decision_ms`, and a summary its `decision_ms_mean` and
//! `decision_ms_max`, as they always have.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::frames::AreaState;
use crate::engine::metrics::{DecisionTimes, Event, StepRecord, Summary, UavStep};
use crate::engine::sim::RunOutput;

/// A step's record with each UAV's decision wall time (milliseconds, in
/// the order of `record.uavs`) and, for a live run, how late the step was
/// published after it was due.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedRecord {
    pub record: StepRecord,
    pub decision_ms: Vec<f64>,
    /// Live runs: milliseconds from when the step was due to when its
    /// frame went out (0 when on time or early).
    pub late_ms: Option<f64>,
}

impl TimedRecord {
    pub fn new(record: StepRecord, decision_ms: Vec<f64>) -> TimedRecord {
        debug_assert_eq!(record.uavs.len(), decision_ms.len());
        TimedRecord {
            record,
            decision_ms,
            late_ms: None,
        }
    }
}

/// The wire form: the record's own fields, its UAVs with their times.
#[derive(Serialize, Deserialize)]
struct Wire<U> {
    step: u32,
    t: f64,
    uncertainty: f64,
    residual_probability: f64,
    pos: f64,
    targets_found: u32,
    false_confirmations: u32,
    coverage: f64,
    repeated_looks: u64,
    messages: u64,
    bytes_sent: u64,
    uavs: Vec<U>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    late_ms: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct TimedUav<U> {
    #[serde(flatten)]
    uav: U,
    decision_ms: f64,
}

impl Serialize for TimedRecord {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let r = &self.record;
        let times = self.decision_ms.iter().chain(std::iter::repeat(&0.0));
        Wire {
            step: r.step,
            t: r.t,
            uncertainty: r.uncertainty,
            residual_probability: r.residual_probability,
            pos: r.pos,
            targets_found: r.targets_found,
            false_confirmations: r.false_confirmations,
            coverage: r.coverage,
            repeated_looks: r.repeated_looks,
            messages: r.messages,
            bytes_sent: r.bytes_sent,
            uavs: r
                .uavs
                .iter()
                .zip(times)
                .map(|(uav, &decision_ms)| TimedUav { uav, decision_ms })
                .collect(),
            late_ms: self.late_ms,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for TimedRecord {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let w = Wire::<TimedUav<UavStep>>::deserialize(d)?;
        let (uavs, decision_ms) = w.uavs.into_iter().map(|u| (u.uav, u.decision_ms)).unzip();
        Ok(TimedRecord {
            record: StepRecord {
                step: w.step,
                t: w.t,
                uncertainty: w.uncertainty,
                residual_probability: w.residual_probability,
                pos: w.pos,
                targets_found: w.targets_found,
                false_confirmations: w.false_confirmations,
                coverage: w.coverage,
                repeated_looks: w.repeated_looks,
                messages: w.messages,
                bytes_sent: w.bytes_sent,
                uavs,
            },
            decision_ms,
            late_ms: w.late_ms,
        })
    }
}

/// A run's summary with its decision wall times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimedSummary {
    #[serde(flatten)]
    pub summary: Summary,
    #[serde(flatten)]
    pub times: DecisionTimes,
}

/// A whole run as `simulate --out` writes it: summary, series and events,
/// with the decision wall times where they have always been.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunDocument {
    pub summary: TimedSummary,
    pub series: Vec<TimedRecord>,
    pub events: Vec<Event>,
    /// Where the denied areas were at each record of `series` (one list
    /// per record, as the stream's frames give them), when one of them
    /// moves; absent when every area stays where the mission puts it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub areas: Vec<Vec<AreaState>>,
}

impl From<RunOutput> for RunDocument {
    fn from(out: RunOutput) -> RunDocument {
        let times = out.timing.decision_ms.into_iter();
        RunDocument {
            summary: TimedSummary {
                summary: out.summary,
                times: out.timing.times,
            },
            series: out
                .series
                .into_iter()
                .zip(times.chain(std::iter::repeat_with(Vec::new)))
                .map(|(r, ms)| TimedRecord::new(r, ms))
                .collect(),
            events: out.events,
            areas: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uav(id: u32) -> UavStep {
        UavStep {
            id,
            vehicle_type: "rotor".into(),
            x: 2.0,
            y: 6.0,
            heading: 45.0,
            j: 3,
            m: 4,
            kw: [1.0, 1.0, 0.5],
            active: true,
            uncertainty: 0.9,
            residual_probability: 0.8,
            messages_sent: 1,
            messages_received: 2,
            bytes_sent: 30,
            bytes_received: 40,
            plan_value: Some(1.5),
            // One vehicle on a battery: its flight goes out and comes back.
            flight: (id == 2).then_some(crate::engine::metrics::FlightStep {
                state: crate::engine::metrics::FlightState::Returning,
                endurance: 41.5,
                flight_time: 258.5,
                returns: 1,
            }),
        }
    }

    fn record() -> StepRecord {
        StepRecord {
            step: 3,
            t: 3.0,
            uncertainty: 0.7,
            residual_probability: 0.6,
            pos: 0.1,
            targets_found: 1,
            false_confirmations: 0,
            coverage: 0.2,
            repeated_looks: 5,
            messages: 6,
            bytes_sent: 70,
            uavs: vec![uav(1), uav(2)],
        }
    }

    #[test]
    fn each_uav_carries_its_time_and_the_record_reads_back() {
        let t = TimedRecord::new(record(), vec![1.25, 0.5]);
        let v = serde_json::to_value(&t).unwrap();
        assert_eq!(v["uavs"][0]["decision_ms"], 1.25);
        assert_eq!(v["uavs"][1]["decision_ms"], 0.5);
        assert_eq!(v["uavs"][1]["type"], "rotor");
        assert_eq!(v["uavs"][1]["flight"]["state"], "returning");
        assert!(v["uavs"][0].get("flight").is_none());
        assert_eq!(v["step"], 3);
        // The engine's record, with the time in each UAV: today's wire form.
        let mut plain = serde_json::to_value(record()).unwrap();
        plain["uavs"][0]["decision_ms"] = 1.25.into();
        plain["uavs"][1]["decision_ms"] = 0.5.into();
        assert_eq!(v, plain);
        let back: TimedRecord = serde_json::from_value(v).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn a_summary_carries_its_times_beside_it() {
        let summary: Summary = serde_json::from_value(serde_json::json!({
            "steps": 1, "duration": 1.0, "targets_total": 1, "targets_found": 0,
            "time_first_found": null, "time_all_found": null, "final_uncertainty": 1.0,
            "final_residual_probability": 1.0, "final_coverage": 0.0, "uncertainty_auc": 1.0,
            "messages": 0, "bytes_sent": 0, "constraint_violations": 0, "near_misses": 0,
            "false_confirmations": 0, "no_feasible_plan": 0, "repeated_looks": 0
        }))
        .unwrap();
        let t = TimedSummary {
            summary,
            times: DecisionTimes {
                decision_ms_mean: 2.0,
                decision_ms_max: 3.0,
            },
        };
        let v = serde_json::to_value(&t).unwrap();
        assert_eq!(v["decision_ms_mean"], 2.0);
        assert_eq!(v["decision_ms_max"], 3.0);
        assert_eq!(v["steps"], 1);
        assert_eq!(serde_json::from_value::<TimedSummary>(v).unwrap(), t);
    }
}
