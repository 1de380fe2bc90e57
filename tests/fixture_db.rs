//! A database written by an earlier version (tests/fixtures/v0.db, made by
//! tests/fixtures/make-v0.sh with the version before the restructuring:
//! two finished batch runs, a finished external session, an interrupted
//! live run with commands, an experiment) opens with this version,
//! migrates if it must, and answers every read endpoint and every stored
//! stream as that version did (tests/fixtures/v0/*.json). One deliberate
//! change: the twelve GeoJSON track and `.plan` answers were re-recorded
//! when exports moved from an equirectangular sphere to the area's
//! transverse Mercator (`mission::geo`); every field but the coordinates
//! was checked equal, and the coordinates moved by at most 5.9e-5 degrees
//! (the sphere's scale error, 0.3-0.6 %, over the areas' 1.6 km). And one
//! addition: hello frames of geographic missions now also carry the
//! projection's `lon_lat` lattice (for the dashboard's cursor); it is
//! left out of the comparison, every other field compared as before.
//! And one migration: the mission documents the earlier version stored
//! without `planner` (its default, the paper's MPC) now name it, `"planner":
//! "mpc"`, since documents without it default to the guided MPC; the
//! expected answers and frames get the field where they hold such a
//! document, so that a missing or different planner fails the comparison.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::{connect, next_json, request, spawn_app_on};
use serde_json::Value;

#[derive(serde::Deserialize)]
struct Answer {
    status: u16,
    body: String,
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// The earlier version's answer as this one gives it: every mission
/// document in it (an object with `vehicle_types` and `fleet`) without a
/// `planner` names the paper's MPC, as the migration wrote it.
fn planner_named(v: &mut Value) {
    match v {
        Value::Object(o) => {
            if o.contains_key("vehicle_types") && o.contains_key("fleet") {
                o.entry("planner").or_insert_with(|| "mpc".into());
            }
            o.values_mut().for_each(planner_named);
        }
        Value::Array(a) => a.iter_mut().for_each(planner_named),
        _ => {}
    }
}

/// JSON bodies compare as values (key order aside, missions' planners
/// named); anything else (CSV, SVG) byte for byte.
fn same_body(want: &str, got: &[u8]) -> bool {
    match serde_json::from_str::<Value>(want) {
        Ok(mut w) => {
            planner_named(&mut w);
            serde_json::from_slice::<Value>(got).is_ok_and(|g| g == w)
        }
        Err(_) => want.as_bytes() == got,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_database_of_the_previous_version_answers_as_it_did() {
    let dir = std::env::temp_dir().join(format!(
        "uavsearch-fixture-{}-{}",
        std::process::id(),
        common::rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("v0.db");
    std::fs::copy(fixture("v0.db"), &db).unwrap();
    let mut app = spawn_app_on(None, Some(db.display().to_string())).await;

    let answers: BTreeMap<String, Answer> =
        serde_json::from_str(&std::fs::read_to_string(fixture("v0/answers.json")).unwrap())
            .unwrap();
    assert!(answers.len() > 50);
    let mut differ = Vec::new();
    for (path, want) in &answers {
        let (status, _, body) = request(&app, "GET", path, &[], b"").await;
        if status != want.status || !same_body(&want.body, &body) {
            differ.push(format!(
                "{path}: {} {} ...\n  was {} {} ...",
                status,
                String::from_utf8_lossy(&body)
                    .chars()
                    .take(200)
                    .collect::<String>(),
                want.status,
                want.body.chars().take(200).collect::<String>()
            ));
        }
    }
    assert!(differ.is_empty(), "answers changed:\n{}", differ.join("\n"));

    let streams: BTreeMap<String, Vec<String>> =
        serde_json::from_str(&std::fs::read_to_string(fixture("v0/streams.json")).unwrap())
            .unwrap();
    assert_eq!(streams.len(), 8);
    for (path, want) in &streams {
        let mut ws = connect(&app, path, None).await;
        let mut got = Vec::new();
        while let Some(mut f) = next_json(&mut ws).await {
            if f["type"] == "hello"
                && let Some(o) = f.as_object_mut()
            {
                o.remove("lon_lat");
            }
            let done = f["type"] == "done";
            got.push(f);
            if done {
                break;
            }
        }
        let want: Vec<Value> = want
            .iter()
            .map(|f| {
                let mut f = serde_json::from_str(f).unwrap();
                planner_named(&mut f);
                f
            })
            .collect();
        assert_eq!(got.len(), want.len(), "{path}: frame count");
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_eq!(g, w, "{path}: frame {k}");
        }
    }
    app.stop().await;
}
