//! Golden runs: a fixed-seed run of every built-in scenario and variant,
//! one run steered by every engine command, and one external-world
//! session fed with noisy reports, each hashed (series, events, summary:
//! the engine's records, which hold no wall-clock measurement). The hashes are
//! committed in `tests/golden.txt`: a change of behaviour anywhere in the
//! engine changes one of them, and updating the file is then a visible,
//! deliberate act (`UAVSEARCH_BLESS=1 cargo test --test golden` writes
//! the new hashes; review the diff before committing it).
//!
//! The hash is FNV-1a (64 bits) of the canonical JSON text: serde_json
//! writes floats as their shortest round-trip form, so the text, and the
//! hash, are the same on every machine.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::{Value, json};
use uavsearch::engine::sim::{Observation, StepInput};
use uavsearch::mission::Command;
use uavsearch::mission::scenarios::{NAMES, scenario};

const SEED: u64 = 7;

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The hash of a run's records, events and summary: the engine keeps
/// decision wall times beside them, so nothing hashed is a measurement.
fn hash(v: Value) -> String {
    let text = serde_json::to_string(&v).expect("JSON values serialise");
    format!("{:016x}", fnv1a(text.as_bytes()))
}

/// Every scenario, base and variants, run to its end.
fn scenario_runs() -> Vec<(String, String)> {
    let mut cases = Vec::new();
    for name in NAMES {
        let base = scenario(name).expect("built-in scenarios are valid");
        let mut variants = vec![None];
        variants.extend(base.variant_names().into_iter().map(Some));
        for v in variants {
            let m = match &v {
                Some(v) => base.with_variant(v).expect("built-in variants are valid"),
                None => base.clone(),
            };
            cases.push((format!("{name}/{}", v.as_deref().unwrap_or("base")), m));
        }
    }
    let out: Vec<(String, String)> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .iter()
            .map(|(key, m)| {
                s.spawn(move || {
                    let out = m.simulation(SEED).expect("valid").run();
                    let run =
                        json!({"summary": out.summary, "series": out.series, "events": out.events});
                    (key.clone(), hash(run))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a run does not panic"))
            .collect()
    });
    out
}

/// paper-dynamic steered by every engine command at fixed steps.
fn commanded_run() -> String {
    let m = common::scenario_mission("paper-dynamic", 300.0);
    let mut sim = m.simulation(SEED).expect("valid");
    let commands: Vec<(u32, Value)> = vec![
        (20, json!({"kind": "lose_uav", "uav": 2})),
        (
            40,
            json!({"kind": "add_denied_area", "area": {"shape": {"kind": "circle", "x": 900, "y": 400, "radius": 60}, "motion": {"speed": 3}}}),
        ),
        (
            60,
            json!({"kind": "move_denied_area", "id": 0, "x": 300, "y": 500, "motion": {"speed": 2, "heading": 45}}),
        ),
        (
            80,
            json!({"kind": "add_prior", "prior": {"x": 1500, "y": 300, "c": 0.5, "v": 60}}),
        ),
    ];
    let mut series = vec![serde_json::to_value(sim.last_record()).expect("serialises")];
    let mut events = Vec::new();
    let mut next = commands.iter().peekable();
    while !sim.is_finished() {
        while let Some((at, c)) = next.peek() {
            if *at != sim.step_index() {
                break;
            }
            let c: Command = serde_json::from_value(c.clone()).expect("a command");
            events
                .push(serde_json::to_value(m.apply(&mut sim, &c).expect("accepted")).expect("ok"));
            next.next();
        }
        let r = sim.step();
        series.push(serde_json::to_value(&r.record).expect("serialises"));
        events.extend(
            r.events
                .iter()
                .map(|e| serde_json::to_value(e).expect("serialises")),
        );
    }
    hash(json!({"series": series, "events": events, "summary": sim.summary()}))
}

/// A paper-homogeneous external session: every vehicle reports a pose
/// one cell off its plan every fifth step, and detections drawn by the
/// truth of another seed; UAV 3 is silent from step 30 to 60.
fn external_session() -> String {
    let m = common::scenario_mission("paper-homogeneous", 200.0);
    let truth = m.simulation(SEED + 1).expect("valid");
    let mut session = m.external_session(SEED).expect("valid");
    let mut series = vec![serde_json::to_value(session.last_record()).expect("serialises")];
    let mut events = Vec::new();
    while !session.is_finished() {
        let step = session.step_index() + 1;
        let grid = session.grid().clone();
        let mut lost = Vec::new();
        let reports = session
            .uavs()
            .iter()
            .enumerate()
            .filter(|(_, u)| u.active || session.is_silent(u.id))
            .filter_map(|(i, u)| {
                if u.id == 3 && (30..60).contains(&step) {
                    if u.active {
                        lost.push(u.id);
                    }
                    return None;
                }
                let p = session.next_pose(i);
                let (mut x, y) = grid.centre(p.cx, p.cy);
                if step.is_multiple_of(5) {
                    x += grid.cell;
                }
                Some(Observation {
                    uav: u.id,
                    x,
                    y,
                    heading: p.heading,
                    detections: truth.true_detections(i, p, step),
                    battery: None,
                })
            })
            .collect();
        let r = session.step_external(&StepInput { lost, reports }).unwrap();
        series.push(serde_json::to_value(&r.record).expect("serialises"));
        events.extend(
            r.events
                .iter()
                .map(|e| serde_json::to_value(e).expect("serialises")),
        );
    }
    hash(json!({"series": series, "events": events, "summary": session.summary()}))
}

fn golden_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden.txt")
}

#[test]
fn fixed_seed_runs_hash_to_the_committed_values() {
    let mut got: BTreeMap<String, String> = scenario_runs().into_iter().collect();
    got.insert("commands/paper-dynamic".into(), commanded_run());
    got.insert("external/paper-homogeneous".into(), external_session());
    let text: String = got.iter().map(|(k, h)| format!("{k} {h}\n")).collect();
    if std::env::var_os("UAVSEARCH_BLESS").is_some() {
        std::fs::write(golden_file(), &text).expect("tests/golden.txt is writable");
        return;
    }
    let want = std::fs::read_to_string(golden_file()).expect("tests/golden.txt exists");
    let want: BTreeMap<String, String> = want
        .lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(k, h)| (k.to_string(), h.to_string()))
        .collect();
    let mut differ = Vec::new();
    for (k, h) in &got {
        match want.get(k) {
            Some(w) if w == h => {}
            Some(w) => differ.push(format!("{k}: committed {w}, now {h}")),
            None => differ.push(format!("{k}: not committed (now {h})")),
        }
    }
    for k in want.keys().filter(|k| !got.contains_key(*k)) {
        differ.push(format!("{k}: committed but no longer run"));
    }
    assert!(
        differ.is_empty(),
        "behaviour changed:\n{}\nIf deliberate, rerun with UAVSEARCH_BLESS=1 and commit tests/golden.txt",
        differ.join("\n")
    );
}
