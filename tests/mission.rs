//! The mission document: parsing, validation with field paths, limits.

use proptest::prelude::*;
use serde_json::{Value, json};

use uavsearch::mission::{Mission, limits, merge_patch, scenarios};

fn base() -> Value {
    let mut doc = scenarios::document("paper-homogeneous").unwrap();
    doc["sensing"] = json!({"p_d": 0.8, "p_f": 1e-4});
    doc["solver"] = json!({"kind": "exact"});
    doc["vehicle_types"]["rotor"]["expert"] = json!({"kind": "paper"});
    doc
}

fn error_of(doc: &Value) -> (String, String) {
    let e = match Mission::from_json(&doc.to_string()) {
        Err(e) => e,
        Ok(_) => panic!("accepted: {doc}"),
    };
    (e.field, e.message)
}

fn with(mut doc: Value, pointer: &str, v: Value) -> Value {
    *doc.pointer_mut(pointer)
        .unwrap_or_else(|| panic!("{pointer}")) = v;
    doc
}

#[test]
fn the_built_in_document_parses() {
    let m = Mission::from_json(&base().to_string()).unwrap();
    assert_eq!(m.name, "paper-homogeneous");
}

#[test]
fn errors_name_the_field() {
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            with(base(), "/area/width", json!("wide")),
            "area.width",
            "invalid type",
        ),
        (
            with(base(), "/area/width", json!(-5)),
            "area.width",
            "must lie in",
        ),
        (
            with(base(), "/area/cell", json!(0.5)),
            "area",
            "exceeds the limit",
        ),
        (
            with(base(), "/fleet/0/x", json!(5000)),
            "fleet[0]",
            "outside",
        ),
        (
            with(base(), "/fleet/1/type", json!("balloon")),
            "fleet[1].type",
            "unknown vehicle type",
        ),
        (
            with(base(), "/duration", json!(1e9)),
            "duration",
            "must lie in",
        ),
        (
            with(base(), "/sensing/p_f", json!(0.9)),
            "sensing.p_f",
            "must lie in",
        ),
        (
            with(base(), "/sensing/p_d", json!(1.0)),
            "sensing.p_d",
            "must lie in",
        ),
        (
            with(base(), "/priors/0/v", json!(0)),
            "priors[0].v",
            "must be > 0",
        ),
        (
            with(base(), "/targets/positions/2/y", json!(-1)),
            "targets.positions[2]",
            "outside",
        ),
        (
            with(base(), "/denied_areas/0/shape/radius", json!(-3)),
            "denied_areas[0].shape.radius",
            "must lie in",
        ),
        (
            with(base(), "/comms/history", json!(0)),
            "comms.history",
            "must lie in",
        ),
        (
            with(base(), "/comms/mode", json!("telepathy")),
            "comms.mode",
            "unknown variant",
        ),
        (
            with(base(), "/vehicle_types/rotor/speed_max", json!(3)),
            "vehicle_types.rotor",
            "eq. 20",
        ),
        (
            with(base(), "/vehicle_types/rotor/accel_max", json!(0.5)),
            "vehicle_types.rotor",
            "eq. 17",
        ),
        (
            with(
                base(),
                "/vehicle_types/rotor/expert",
                json!({"kind": "fixed", "j": 4, "m": 13}),
            ),
            "vehicle_types.rotor.expert.m",
            "horizon",
        ),
        (
            with(
                base(),
                "/vehicle_types/rotor/expert",
                json!({"kind": "fixed", "j": 20, "m": 4}),
            ),
            "vehicle_types.rotor.expert.j",
            "17, 20",
        ),
        (
            with(base(), "/solver", json!({"kind": "ga", "population": 1})),
            "solver.population",
            "must lie in",
        ),
    ];
    for (doc, field, message) in cases {
        let (f, m) = error_of(&doc);
        assert_eq!(f, field, "{m}");
        assert!(m.contains(message), "{field}: {m}");
    }
}

#[test]
fn unknown_fields_are_refused_where_they_stand() {
    let mut doc = base();
    doc["area"]["colour"] = json!("blue");
    let (f, m) = error_of(&doc);
    assert_eq!(f, "area.colour");
    assert!(m.contains("unknown field `colour`"), "{m}");
    let mut doc = base();
    doc["fleet"][2]["speed"] = json!(3);
    assert_eq!(error_of(&doc).0, "fleet[2].speed");
}

#[test]
fn malformed_json_is_refused() {
    for text in ["", "{", "[]", "{\"area\": }", "null", "{} trailing"] {
        assert!(Mission::from_json(text).is_err(), "{text:?}");
    }
    let big = format!(
        "{{\"name\": \"{}\"}}",
        "x".repeat(limits::MAX_DOCUMENT_BYTES)
    );
    assert!(
        Mission::from_json(&big)
            .unwrap_err()
            .message
            .contains("larger")
    );
}

#[test]
fn work_beyond_the_limits_is_refused() {
    // 32 UAVs at horizon 12 for two hours: far beyond the search budget.
    let mut doc = base();
    let uav = doc["fleet"][0].clone();
    doc["fleet"] = Value::Array(vec![uav; 32]);
    doc["duration"] = json!(7200);
    doc["vehicle_types"]["rotor"]["expert"] = json!({"kind": "published"});
    let (f, m) = error_of(&doc);
    assert_eq!(f, "duration");
    assert!(m.contains("nodes"), "{m}");
    let mut doc = base();
    let uav = doc["fleet"][0].clone();
    doc["fleet"] = Value::Array(vec![uav.clone(); limits::MAX_FLEET + 1]);
    assert_eq!(error_of(&doc).0, "fleet");
    // 128 UAVs on a million cells fit (13 bytes a cell a map: 1.68 GB) ...
    let mut doc = base();
    doc["fleet"] = Value::Array(vec![uav; limits::MAX_FLEET]);
    doc["area"] = json!({"width": 4000, "height": 4000, "cell": 4});
    doc["duration"] = json!(60);
    Mission::from_json(&doc.to_string()).expect("128 UAVs on 1M cells");
    // ... but not when every map predicts a drift (41 bytes a cell).
    doc["drift"] = json!({"current": {"speed": 0.1}});
    let (f, m) = error_of(&doc);
    assert_eq!(f, "fleet");
    assert!(m.contains("GB of maps"), "{m}");
    doc["drift"]["believed"] = json!(false);
    Mission::from_json(&doc.to_string()).expect("frozen maps stay small");
}

#[test]
fn variants_are_merge_patches_and_are_validated() {
    let m = scenarios::scenario("paper-homogeneous").unwrap();
    let s1 = m.with_variant("S1").unwrap();
    assert_eq!(s1.fleet, m.fleet);
    assert!(s1.variants.is_empty());
    assert!(
        m.with_variant("S9")
            .unwrap_err()
            .message
            .contains("unknown variant")
    );
    let mut doc = base();
    doc["variants"]["bad"] = json!({"area": {"width": -1}});
    let m = Mission::from_json(&doc.to_string()).unwrap();
    let e = m.with_variant("bad").unwrap_err();
    assert!(e.field.starts_with("variants.bad"), "{}", e.field);
}

/// Replaces the value at a random path of `doc` with `v`.
fn mutate(doc: &mut Value, path: &[usize], v: Value) {
    *doc.pointer_mut(&pointer_at(doc, path)).unwrap() = v;
}

/// The JSON pointer a path of indices leads to: at each level the key or
/// element the index picks (modulo the length), down to a leaf.
fn pointer_at(doc: &Value, path: &[usize]) -> String {
    let mut pointer = String::new();
    let mut cur = doc;
    for &k in path {
        let (seg, next) = match cur {
            Value::Object(o) if !o.is_empty() => {
                let (key, val) = o.iter().nth(k % o.len()).unwrap();
                (key.replace('~', "~0").replace('/', "~1"), val)
            }
            Value::Array(a) if !a.is_empty() => ((k % a.len()).to_string(), &a[k % a.len()]),
            _ => break,
        };
        pointer.push('/');
        pointer.push_str(&seg);
        cur = next;
    }
    pointer
}

fn any_json() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        (-1e7f64..1e7).prop_map(Value::from),
        prop_oneof![Just(f64::MAX), Just(1e-300), Just(0.0), Just(-0.0)].prop_map(Value::from),
        "[a-z_]{0,8}".prop_map(Value::from),
        Just(json!([])),
        Just(json!({})),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Whatever is changed, validation answers (never panics), and what it
    /// accepts keeps every stated limit and can be simulated.
    #[test]
    fn validation_never_panics_and_accepted_missions_keep_the_limits(
        path in prop::collection::vec(0usize..16, 1..6), v in any_json()
    ) {
        let mut doc = base();
        mutate(&mut doc, &path, v);
        validated_or_refused(&doc)?;
    }
}

/// What [`Mission::from_json`] makes of `doc`: an error with a message,
/// or a mission within every stated limit whose variants validate or say
/// why not, and whose first step runs.
fn validated_or_refused(doc: &Value) -> Result<(), TestCaseError> {
    match Mission::from_json(&doc.to_string()) {
        Err(e) => prop_assert!(!e.message.is_empty()),
        Ok(m) => {
            let cells = (m.area.width / m.area.cell).ceil() * (m.area.height / m.area.cell).ceil();
            prop_assert!(cells <= limits::MAX_CELLS as f64);
            prop_assert!(m.fleet.len() <= limits::MAX_FLEET);
            prop_assert!(m.duration <= limits::MAX_DURATION);
            prop_assert!(m.steps() <= limits::MAX_STEPS);
            for name in m.variants.keys() {
                if let Err(e) = m.with_variant(name) {
                    prop_assert!(!e.message.is_empty());
                }
            }
            let mut short = m.clone();
            short.duration = short.dt;
            let mut sim = short.simulation(0).unwrap();
            sim.step();
        }
    }
    Ok(())
}

/// One of the other built-in documents, each with what the homogeneous
/// one lacks: 0 moving denied areas and the endurance variant with its
/// landing sites (`endurance-sites`), 1 drift
/// with a field (its prior aged 40 s, not 30 minutes, so that setting up
/// a run stays cheap in a debug build), 2 a lon/lat area with holes,
/// segments and a raster variant.
fn other_base(which: usize) -> Value {
    match which {
        0 => {
            let mut dynamic = scenarios::document("paper-dynamic").unwrap();
            let endurance = dynamic["variants"]["endurance-sites"].clone();
            merge_patch(&mut dynamic, &endurance);
            dynamic
        }
        1 => {
            let mut sea = scenarios::document("sea-drift").unwrap();
            sea["drift"]["prior_age"] = json!(40.0);
            sea
        }
        _ => scenarios::document("lake-search").unwrap(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// The same on the documents with drift, endurance and geography: an
    /// error with a message or a mission within the limits that steps.
    #[test]
    fn validation_never_panics_on_drift_endurance_and_geography(
        which in 0usize..3, path in prop::collection::vec(0usize..16, 1..8), v in any_json(),
        scale in prop_oneof![Just(None), (-3.0f64..30.0).prop_map(Some)]
    ) {
        let mut doc = other_base(which);
        match scale {
            // Scaling the number the path leads to (when it leads to one)
            // keeps most documents valid and moves the engine's inputs.
            Some(f) => {
                let pointer = pointer_at(&doc, &path);
                if let Some(x) = doc.pointer(&pointer).and_then(Value::as_f64) {
                    *doc.pointer_mut(&pointer).unwrap() = json!(x * f);
                }
            }
            None => mutate(&mut doc, &path, v),
        }
        validated_or_refused(&doc)?;
    }
}
