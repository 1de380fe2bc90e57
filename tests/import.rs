//! Missions from map files (issue 12, item 4): GeoJSON through the
//! library, the real `uavsearch import` binary and the real server.

mod common;

use proptest::prelude::*;
use serde_json::{Value, json};

use common::*;
use uavsearch::engine::grid::Grid;
use uavsearch::mission::import::{Format, import};
use uavsearch::mission::{Mission, Targets, scenarios};

const LAKE: &str = include_str!("fixtures/lake.geojson");

fn base() -> Mission {
    scenarios::scenario("paper-homogeneous").unwrap()
}

fn refused(text: &str) -> (String, String) {
    refused_as(Format::GeoJson, text)
}

/// The field and message of a refused file.
fn refused_as(format: Format, text: &str) -> (String, String) {
    match import(text, format, &base()) {
        Err(e) => (e.field, e.message),
        Ok(_) => panic!("accepted: {text}"),
    }
}

/// The fixture with feature `i` replaced.
fn with_feature(i: usize, f: Value) -> String {
    let mut doc: Value = serde_json::from_str(LAKE).unwrap();
    doc["features"][i] = f;
    doc.to_string()
}

#[test]
fn a_feature_collection_becomes_a_complete_mission() {
    let m = import(LAKE, Format::GeoJson, &base()).unwrap();
    assert_eq!(m.name, "lake test");
    // 0.03 degrees of longitude at 46 N is 2.32 km, 0.02 of latitude 2.22.
    assert!((m.area.width - 2_324.0).abs() < 5.0, "{}", m.area.width);
    assert!((m.area.height - 2_223.0).abs() < 5.0, "{}", m.area.height);
    let b = m.area.boundary.as_ref().unwrap();
    assert_eq!(b.hole_ceilings, vec![Some(150.0)]);
    let outline = m.outline().unwrap();
    assert_eq!(outline.parts.len(), 1);
    assert_eq!(outline.parts[0].holes.len(), 1);
    // From the base: the cell, the vehicle types, the sensing.
    assert_eq!(m.area.cell, base().area.cell);
    assert_eq!(m.vehicle_types, base().vehicle_types);
    assert!(m.variants.is_empty());
    // The two starts, projected: 0.001 degrees of longitude apart (77 m
    // at 46 N), 111 m north of the area's southern edge.
    assert_eq!(m.fleet.len(), 2);
    assert!((m.fleet[1].x - m.fleet[0].x - 77.4).abs() < 0.5);
    assert!((m.fleet[0].y - 111.0).abs() < 1.0 && m.fleet[0].heading == 90.0);
    assert_eq!(m.denied_areas.len(), 2);
    assert_eq!(m.denied_areas[1].ceiling, Some(100.0));
    assert_eq!(m.priors.len(), 1);
    assert_eq!(m.segments.len(), 1);
    assert_eq!(m.segments[0].poa, 0.5);
    match &m.targets {
        Targets::Explicit { positions } => assert_eq!(positions.len(), 1),
        other => panic!("{other:?}"),
    }
    // It runs, and nobody leaves the area.
    let grid = Grid::new(m.area.width, m.area.height, m.area.cell);
    let mut sim = m.simulation(4).unwrap();
    for _ in 0..60 {
        let r = sim.step().record;
        for u in &r.uavs {
            assert!(
                outline.flies(&grid, u.x, u.y, 40.0),
                "{} at ({}, {})",
                u.id,
                u.x,
                u.y
            );
        }
    }
    // The imported document is a mission document: it parses back.
    let again = Mission::from_json(&serde_json::to_string(&m).unwrap()).unwrap();
    assert_eq!(again, m);
}

#[test]
fn bad_files_name_the_feature() {
    let (f, _) = refused("{not json");
    assert_eq!(f, "");
    let (f, _) = refused(r#"{"type": "Point", "coordinates": [10, 46]}"#);
    assert_eq!(f, "type");
    let point = |role: &str, lon: f64, lat: f64| json!({"type": "Feature", "properties": {"role": role}, "geometry": {"type": "Point", "coordinates": [lon, lat]}});
    let (f, msg) = refused(&with_feature(4, point("lighthouse", 10.01, 46.01)));
    assert_eq!(f, "features[4].properties.role");
    assert!(msg.contains("lighthouse"), "{msg}");
    // A start in the notch of the area (between its two northern lobes).
    let mut start = point("start", 10.015, 46.015);
    start["properties"]["type"] = json!("rotor");
    let (f, msg) = refused(&with_feature(6, start));
    assert_eq!(f, "features[6].geometry");
    assert!(msg.contains("outside the area"), "{msg}");
    // A start of a type the base does not have.
    let mut start = point("start", 10.015, 46.001);
    start["properties"]["type"] = json!("blimp");
    assert_eq!(
        refused(&with_feature(6, start)).0,
        "features[6].properties.type"
    );
    let (f, msg) = refused(&with_feature(0, point("target", 10.02, 46.01)));
    assert_eq!(f, "features");
    assert!(msg.contains("no feature with role area"), "{msg}");
    let area = |ring: Value| json!({"type": "Feature", "properties": {"role": "area"}, "geometry": {"type": "Polygon", "coordinates": [ring]}});
    let bowtie = json!([
        [10.0, 46.0],
        [10.03, 46.02],
        [10.03, 46.0],
        [10.0, 46.02],
        [10.0, 46.0]
    ]);
    let (f, msg) = refused(&with_feature(0, area(bowtie)));
    assert_eq!(f, "features[0].geometry");
    assert!(msg.contains("intersect"), "{msg}");
    let far = json!([[10.0, 46.0], [200.0, 46.0], [10.03, 46.02], [10.0, 46.0]]);
    let (f, msg) = refused(&with_feature(0, area(far)));
    assert_eq!(f, "features[0].geometry");
    assert!(msg.contains("longitude 200"), "{msg}");
    let lake_away = json!({"type": "Feature", "properties": {"role": "hole"}, "geometry": {"type": "Polygon",
        "coordinates": [[[11.0, 47.0], [11.01, 47.0], [11.01, 47.01], [11.0, 47.0]]]}});
    let (f, msg) = refused(&with_feature(1, lake_away));
    assert_eq!(f, "features[1].geometry");
    assert!(msg.contains("outside every area"), "{msg}");
    let no_radius = point("denied", 10.02, 46.004);
    assert_eq!(
        refused(&with_feature(2, no_radius)).0,
        "features[2].properties.radius"
    );
    assert!(import(LAKE, Format::Kml, &base()).is_err());
}

/// A base whose rotors fly on batteries.
fn on_batteries() -> Mission {
    scenarios::scenario("paper-dynamic")
        .unwrap()
        .with_variant("endurance-sites")
        .unwrap()
}

/// The fixture with `f` added at the end (feature 9).
fn with_added(f: Value) -> String {
    let mut doc: Value = serde_json::from_str(LAKE).unwrap();
    doc["features"].as_array_mut().unwrap().push(f);
    doc.to_string()
}

#[test]
fn starts_carry_their_batteries_and_landing_features_are_the_landing_sites() {
    let base = on_batteries();
    let mut doc: Value = serde_json::from_str(LAKE).unwrap();
    let props = &mut doc["features"][6]["properties"];
    props["launch"] = json!([10.017, 46.001]);
    props["relaunch"] = json!(true);
    props["turnaround"] = json!(30);
    doc["features"].as_array_mut().unwrap().push(json!({"type": "Feature",
        "properties": {"role": "landing"}, "geometry": {"type": "Point", "coordinates": [10.025, 46.005]}}));
    let m = import(doc.to_string(), Format::GeoJson, &base).unwrap();
    let e = &m.fleet[0];
    assert_eq!((e.relaunch, e.turnaround), (Some(true), Some(30.0)));
    // 0.002 degrees of longitude east of the start (155 m at 46 N).
    let launch = e.launch.unwrap();
    assert!(
        (launch.x - e.x - 154.8).abs() < 0.5 && (launch.y - e.y).abs() < 0.5,
        "{launch:?}"
    );
    assert_eq!(m.fleet[1].launch, None);
    assert_eq!(m.landing_sites.len(), 1);
    // 0.025 degrees east of the area's west edge, 0.005 north of its south.
    let site = m.landing_sites[0];
    assert!(
        (site.x - 1935.0).abs() < 3.0 && (site.y - 556.0).abs() < 3.0,
        "{site:?}"
    );
    // Not the base's two pads, which lay in the base's own frame.
    assert!(!base.landing_sites.is_empty());
    m.simulation(1).unwrap();
}

#[test]
fn bad_batteries_and_landing_sites_name_the_feature_and_property() {
    let base = on_batteries();
    let refused_on = |text: String| match import(&text, Format::GeoJson, &base) {
        Err(e) => (e.field, e.message),
        Ok(_) => panic!("accepted: {text}"),
    };
    let start = |extra: Value| {
        let mut f = json!({"type": "Feature", "properties": {"role": "start", "type": "rotor"},
            "geometry": {"type": "Point", "coordinates": [10.015, 46.001]}});
        for (k, v) in extra.as_object().unwrap() {
            f["properties"][k] = v.clone();
        }
        with_feature(6, f)
    };
    let landing = |lon: f64, lat: f64| {
        json!({"type": "Feature", "properties": {"role": "landing"},
        "geometry": {"type": "Point", "coordinates": [lon, lat]}})
    };
    for (extra, property) in [
        (json!({"launch": [10.017]}), "launch"),
        (json!({"launch": "somewhere"}), "launch"),
        (json!({"launch": [300.0, 46.0]}), "launch"),
        (json!({"relaunch": "yes"}), "relaunch"),
        (json!({"turnaround": "long"}), "turnaround"),
        // The mission's own checks, named back at the property: a launch
        // in the notch, a turnaround below zero.
        (json!({"launch": [10.015, 46.015]}), "launch"),
        (json!({"turnaround": -5}), "turnaround"),
    ] {
        let (f, msg) = refused_on(start(extra.clone()));
        assert_eq!(
            f,
            format!("features[6].properties.{property}"),
            "{extra}: {msg}"
        );
    }
    // KML gives the launch and the flag as text.
    let m = import(
        start(json!({"launch": "10.017, 46.001", "relaunch": "true"})),
        Format::GeoJson,
        &base,
    )
    .unwrap();
    assert!(m.fleet[0].launch.is_some() && m.fleet[0].relaunch == Some(true));
    // A landing site in the notch, or of a line.
    let (f, msg) = refused_on(with_added(landing(10.015, 46.015)));
    assert_eq!(f, "features[9].geometry", "{msg}");
    let line = json!({"type": "Feature", "properties": {"role": "landing"},
        "geometry": {"type": "LineString", "coordinates": [[10.01, 46.001], [10.02, 46.001]]}});
    let (f, msg) = refused_on(with_added(line));
    assert_eq!(f, "features[9].geometry");
    assert!(msg.contains("Point"), "{msg}");
    // On a base whose vehicles have no battery a landing site means
    // nothing, and a relaunch nothing either.
    let (f, msg) = refused(&with_added(landing(10.025, 46.005)));
    assert_eq!(f, "features[9].geometry");
    assert!(msg.contains("endurance"), "{msg}");
    let mut doc: Value = serde_json::from_str(LAKE).unwrap();
    doc["features"][6]["properties"]["relaunch"] = json!(true);
    let (f, msg) = refused(&doc.to_string());
    assert_eq!(f, "features[6].properties.relaunch", "{msg}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// No file makes the importer panic: arbitrary text, and the fixture
    /// with bytes cut out or numbers changed.
    #[test]
    fn no_file_panics_the_importer(
        junk in "\\PC{0,200}",
        cut in 0usize..1800,
        len in 0usize..40,
        number in prop::num::f64::ANY,
    ) {
        let _ = import(&junk, Format::GeoJson, &base());
        let at = cut.min(LAKE.len());
        let end = (at + len).min(LAKE.len());
        if LAKE.is_char_boundary(at) && LAKE.is_char_boundary(end) {
            let mut cut_text = LAKE.to_string();
            cut_text.replace_range(at..end, "");
            let _ = import(&cut_text, Format::GeoJson, &base());
        }
        let shown = if number.is_finite() { format!("{number}") } else { "1e400".into() };
        let swapped = LAKE.replacen("10.03", &shown, 1 + cut % 3);
        let _ = import(&swapped, Format::GeoJson, &base());
    }
}

#[test]
fn the_import_command_prints_a_valid_mission() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args([
            "import",
            concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/lake.geojson"),
        ])
        .args(["--base", "paper-dynamic"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = Mission::from_json(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
    assert_eq!(m.name, "lake test");
    assert_eq!(
        m.area.cell,
        scenarios::scenario("paper-dynamic").unwrap().area.cell
    );
    let bad = std::env::temp_dir().join(format!("uavsearch-bad-{}.geojson", std::process::id()));
    std::fs::write(
        &bad,
        with_feature(
            0,
            json!({"type": "Feature", "properties": {"role": "area"}, "geometry": null}),
        ),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .arg("import")
        .arg(&bad)
        .output()
        .unwrap();
    std::fs::remove_file(&bad).ok();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("features[0].geometry"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_server_stores_an_import_and_refuses_a_bad_file_storing_nothing() {
    let app = spawn_app(None).await;
    let (s, _, b) = request(
        &app,
        "POST",
        "/api/missions/import?base=paper-homogeneous",
        &[("Content-Type", "application/geo+json")],
        LAKE.as_bytes(),
    )
    .await;
    let created: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(s, 201, "{created}");
    assert_eq!(created["name"], "lake test");
    let id = created["id"].as_i64().unwrap();
    let (s, got) = get_json(&app, &format!("/api/missions/{id}")).await;
    assert_eq!(s, 200);
    assert!(got["mission"]["area"]["boundary"].is_object());
    // A stored mission is a base too.
    let (s, _, _) = request(
        &app,
        "POST",
        &format!("/api/missions/import?format=geojson&base={id}"),
        &[],
        LAKE.as_bytes(),
    )
    .await;
    assert_eq!(s, 201);
    let bad = with_feature(
        3,
        json!({"type": "Feature", "properties": {"role": "moat"}, "geometry": null}),
    );
    let (s, _, b) = request(&app, "POST", "/api/missions/import", &[], bad.as_bytes()).await;
    let e: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(s, 422, "{e}");
    assert_eq!(e["field"], "features[3].properties.role", "{e}");
    for query in ["format=kml", "format=shapefile", "base=nowhere", "base=999"] {
        let (s, _, b) = request(
            &app,
            "POST",
            &format!("/api/missions/import?{query}"),
            &[],
            LAKE.as_bytes(),
        )
        .await;
        assert_eq!(s, 422, "{query}: {}", String::from_utf8_lossy(&b));
    }
    let (_, list) = get_json(&app, "/api/missions?limit=100").await;
    assert_eq!(list.as_array().unwrap().len(), 2);

    // A run of it, and its area as flown: the boundary back in lon/lat
    // (the file's vertices to 1e-9 degrees), the lake as an inner ring
    // with its ceiling, the two denied areas.
    let (s, run) = post_json(
        &app,
        "/api/runs",
        &json!({"mission_id": id, "seed": 1, "duration": 20}).to_string(),
    )
    .await;
    assert_eq!(s, 202, "{run}");
    let (s, _, b) = request(
        &app,
        "GET",
        &format!("/api/runs/{}/area.geojson", run["id"]),
        &[],
        b"",
    )
    .await;
    assert_eq!(s, 200);
    let fc: Value = serde_json::from_slice(&b).unwrap();
    let given: Value = serde_json::from_str(LAKE).unwrap();
    let area = &fc["features"][0];
    assert_eq!(area["properties"]["role"], "area");
    assert_eq!(area["properties"]["hole_ceilings"], json!([150.0]));
    let rings = area["geometry"]["coordinates"].as_array().unwrap();
    assert_eq!(rings.len(), 2);
    for (got, want) in [
        (
            &rings[0],
            &given["features"][0]["geometry"]["coordinates"][0],
        ),
        (
            &rings[1],
            &given["features"][1]["geometry"]["coordinates"][0],
        ),
    ] {
        let (got, want) = (got.as_array().unwrap(), want.as_array().unwrap());
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(want) {
            for k in 0..2 {
                assert!(
                    (a[k].as_f64().unwrap() - b[k].as_f64().unwrap()).abs() < 1e-9,
                    "{a} {b}"
                );
            }
        }
    }
    let denied: Vec<&Value> = fc["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["properties"]["role"] == "denied")
        .collect();
    assert_eq!(denied.len(), 2);
    assert_eq!(denied[0]["properties"]["radius"], 60.0);
    assert_eq!(denied[1]["properties"]["ceiling"], 100.0);
}

const PLAN: &str = include_str!("fixtures/search.plan");

fn plan_refused(text: &str) -> (String, String) {
    refused_as(Format::Plan, text)
}

#[test]
fn a_qgroundcontrol_plan_gives_the_area_the_denied_areas_and_the_start() {
    let m = import(PLAN, Format::Plan, &base()).unwrap();
    // 0.03 degrees of longitude at 47 N over the prime vertical's N cos 47
    // = 4,357,686 m: 2,281.7 m; 0.02 of latitude over the meridian's
    // M = 6,369,623 m: 2,223.4 m (the projection's bounding box of the
    // fence, which is a lon/lat rectangle: within a metre).
    assert!((m.area.width - 2_281.7).abs() < 1.0, "{}", m.area.width);
    assert!((m.area.height - 2_223.4).abs() < 1.0, "{}", m.area.height);
    assert_eq!(m.denied_areas.len(), 2);
    assert_eq!(m.denied_areas[1].shape.geometry(), {
        let uavsearch::engine::threat::Geometry::Circle { x, y, .. } =
            m.denied_areas[1].shape.geometry()
        else {
            panic!("a circle")
        };
        uavsearch::engine::threat::Geometry::Circle { x, y, radius: 80.0 }
    });
    // The base's four rotors at home, 10 m apart eastwards, 111 m north of
    // the fence's southern edge.
    assert_eq!(m.fleet.len(), base().fleet.len());
    for (k, e) in m.fleet.iter().enumerate() {
        // 10 m by the sphere's degree: 10.02 m on the ellipsoid.
        assert!(
            (e.x - m.fleet[0].x - 10.0 * k as f64).abs() < 0.1 * k as f64 + 1e-9,
            "{k}: {}",
            e.x
        );
        assert!((e.y - 111.2).abs() < 0.5, "{}", e.y);
        assert_eq!(e.vehicle_type, base().fleet[k].vehicle_type);
    }
    let mut sim = m.simulation(2).unwrap();
    for _ in 0..30 {
        sim.step();
    }
    // Without a fence, the first Survey item's polygon is the area.
    let mut doc: Value = serde_json::from_str(PLAN).unwrap();
    let fence = doc["geoFence"]["polygons"][0]["polygon"].clone();
    doc["geoFence"] = json!({"version": 2, "polygons": [], "circles": []});
    doc["mission"]["items"] = json!([{"type": "SimpleItem"}, {"type": "ComplexItem", "complexItemType": "survey", "polygon": fence}]);
    let survey = import(doc.to_string(), Format::Plan, &base()).unwrap();
    assert_eq!(survey.area.width, m.area.width);
    // On a base on batteries the entries keep relaunch and turnaround
    // (not a launch point, which lay in the base's frame).
    let batteries = on_batteries();
    let m = import(PLAN, Format::Plan, &batteries).unwrap();
    for (e, b) in m.fleet.iter().zip(&batteries.fleet) {
        assert_eq!(
            (e.relaunch, e.turnaround, e.launch),
            (b.relaunch, b.turnaround, None)
        );
    }
    assert!(m.fleet.iter().any(|e| e.relaunch == Some(true)));
}

#[test]
fn our_own_plan_export_imports_back_to_its_area() {
    // The lake mission's .plan (the fence: the boundary, the lake as an
    // exclusion polygon) comes back with the same boundary vertices.
    let lake = import(LAKE, Format::GeoJson, &base()).unwrap();
    let exported = uavsearch::server::export::plan(&lake, &[], 1).unwrap();
    let back = import(exported.to_string(), Format::Plan, &base()).unwrap();
    let given = lake.outline().unwrap().parts[0].shell.clone();
    let got = back.outline().unwrap().parts[0].shell.clone();
    assert_eq!(given.len(), got.len());
    let (f1, f2) = (lake.frame(), back.frame());
    for (a, b) in given.iter().zip(&got) {
        let (a, b) = (f1.lon_lat(a[0], a[1]), f2.lon_lat(b[0], b[1]));
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "{a:?} {b:?}"
        );
    }
    // The lake and the two denied areas are exclusions: three denied areas.
    assert_eq!(back.denied_areas.len(), 3);
}

#[test]
fn bad_plans_name_the_field() {
    assert_eq!(plan_refused("[]").0, "");
    let with = |pointer: &str, v: Value| {
        let mut doc: Value = serde_json::from_str(PLAN).unwrap();
        *doc.pointer_mut(pointer).unwrap() = v;
        doc.to_string()
    };
    assert_eq!(
        plan_refused(&with("/fileType", json!("Fence"))).0,
        "fileType"
    );
    let (f, msg) = plan_refused(&with("/geoFence/polygons/0/polygon/2", json!([95.0, 8.03])));
    assert_eq!(f, "geoFence.polygons[0].polygon[2]");
    assert!(msg.contains("latitude 95"), "{msg}");
    let (f, msg) = plan_refused(&with(
        "/mission/plannedHomePosition",
        json!([46.9, 8.015, 400]),
    ));
    assert_eq!(f, "mission.plannedHomePosition");
    assert!(msg.contains("outside the"), "{msg}");
    let (f, _) = plan_refused(&with("/geoFence/polygons", json!([])));
    assert_eq!(f, "geoFence.polygons");
    let (f, _) = plan_refused(&with("/geoFence/polygons/0/inclusion", json!("yes")));
    assert_eq!(f, "geoFence.polygons[0].inclusion");
    let bowtie = json!([[47.0, 8.0], [47.02, 8.03], [47.0, 8.03], [47.02, 8.0]]);
    let (f, msg) = plan_refused(&with("/geoFence/polygons/0/polygon", bowtie));
    assert_eq!(f, "geoFence.polygons[0].polygon");
    assert!(msg.contains("intersect"), "{msg}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// No plan file makes the importer panic.
    #[test]
    fn no_plan_panics_the_importer(cut in 0usize..1200, len in 0usize..40, junk in "\\PC{0,120}") {
        let _ = import(&junk, Format::Plan, &base());
        let at = cut.min(PLAN.len());
        let end = (at + len).min(PLAN.len());
        if PLAN.is_char_boundary(at) && PLAN.is_char_boundary(end) {
            let mut text = PLAN.to_string();
            text.replace_range(at..end, "");
            let _ = import(&text, Format::Plan, &base());
        }
    }
}

const KML: &str = include_str!("fixtures/lake.kml");

fn kml_refused(text: &str) -> (String, String) {
    refused_as(Format::Kml, text)
}

/// The KML fixture says what the GeoJSON one says (roles from names and
/// from ExtendedData, a folder, properties as ExtendedData): the same
/// mission.
#[test]
fn a_kml_document_gives_the_geojson_files_mission() {
    let mut k = import(KML, Format::Kml, &base()).unwrap();
    let g = import(LAKE, Format::GeoJson, &base()).unwrap();
    assert_eq!(k.description, "imported from KML onto paper-homogeneous");
    k.description = g.description.clone();
    assert_eq!(k, g);
}

/// A KML Polygon's inner boundaries are holes of the area (no vehicle
/// flies over them: KML has no ceiling per ring).
#[test]
fn kml_inner_boundaries_are_holes() {
    let lake = "<innerBoundaryIs><LinearRing><coordinates>10.004,46.003 10.008,46.003 \
                10.008,46.006 10.004,46.006</coordinates></LinearRing></innerBoundaryIs>";
    let text: String = KML
        .lines()
        .filter(|l| !l.contains("Hole: the lake"))
        .map(|l| {
            if l.contains("Search area") {
                l.replace("</outerBoundaryIs>", &format!("</outerBoundaryIs>{lake}"))
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let m = import(&text, Format::Kml, &base()).unwrap();
    let b = m.area.boundary.as_ref().unwrap();
    match &b.geometry {
        uavsearch::mission::outline::BoundaryGeometry::Polygon { coordinates } => {
            assert_eq!(coordinates.len(), 2);
            // The open ring was closed.
            assert_eq!(coordinates[1].len(), 5);
            assert_eq!(coordinates[1][0], coordinates[1][4]);
        }
        other => panic!("{other:?}"),
    }
    assert!(b.hole_ceilings.iter().all(Option::is_none));
}

#[test]
fn bad_kml_names_the_placemark() {
    let line = |i: usize| {
        KML.lines()
            .filter(|l| l.contains("<Placemark>"))
            .nth(i)
            .unwrap()
    };
    let cases = [
        (
            KML.replace(line(0), "<Placemark><name>Search area</name><LineString><coordinates>10,46 10.01,46</coordinates></LineString></Placemark>"),
            "placemarks[0].geometry",
            "LineString",
        ),
        (
            KML.replace("<name>Target</name>", "<name>Lighthouse</name>"),
            "placemarks[8].properties.role",
            "\"Lighthouse\"",
        ),
        (
            KML.replace("<value>denied</value>", "<value>moat</value>"),
            "placemarks[2].properties.role",
            "unknown role \"moat\"",
        ),
        (
            KML.replace("10.03,46.02,0 10.015", "10.0,46.01,0 10.03,46.01,0 10.015"),
            "placemarks[0].geometry",
            "",
        ),
        (
            KML.replace("10.016,46.001", "10.016,95.0"),
            "placemarks[7].geometry",
            "latitude 95",
        ),
        (
            KML.replace(line(0), ""),
            "placemarks",
            "no placemark with role area",
        ),
        ("<kml><Document><Placemark>".into(), "", "not KML"),
        (
            format!("<kml>{}</kml>", "<Folder>".repeat(100)),
            "",
            "nest deeper",
        ),
    ];
    for (text, field, says) in cases {
        let (f, m) = kml_refused(&text);
        assert_eq!(f, field, "{m}");
        assert!(m.contains(says), "{f}: {m}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kml_imports_by_content_type_and_by_extension() {
    let app = spawn_app(None).await;
    let (s, _, b) = request(
        &app,
        "POST",
        "/api/missions/import",
        &[("Content-Type", "application/vnd.google-earth.kml+xml")],
        KML.as_bytes(),
    )
    .await;
    let created: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(s, 201, "{created}");
    assert_eq!(created["name"], "lake test");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .args([
            "import",
            concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/lake.kml"),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = Mission::from_json(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
    assert!(m.area.boundary.is_some());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// No document panics the KML importer: junk, and the fixture cut
    /// or with a run of junk put in.
    #[test]
    fn no_kml_panics_the_importer(cut in 0usize..3000, len in 0usize..60, junk in "\\PC{0,120}") {
        let _ = import(&junk, Format::Kml, &base());
        let at = cut.min(KML.len());
        let end = (at + len).min(KML.len());
        if KML.is_char_boundary(at) && KML.is_char_boundary(end) {
            let mut text = KML.to_string();
            text.replace_range(at..end, &junk);
            let _ = import(&text, Format::Kml, &base());
        }
    }

    /// Nor does a well-formed document of odd KML: empty and misplaced
    /// elements of every kind the reader knows, put in between tags (the
    /// reader loops on the wrong shapes unless checked first).
    #[test]
    fn no_well_formed_kml_hangs_or_panics_the_importer(
        at in 0usize..40,
        parts in proptest::collection::vec(0usize..16, 1..6),
    ) {
        const SNIPPETS: [&str; 16] = [
            "<Point/>", "<Point></Point>", "<Polygon></Polygon>", "<outerBoundaryIs/>",
            "<LinearRing></LinearRing>", "<coordinates/>", "<coordinates>1,2</coordinates>",
            "<name/>", "<ExtendedData><Data/></ExtendedData>", "<MultiGeometry></MultiGeometry>",
            "<Folder/>", "<Document></Document>", "<Placemark/>", "<Placemark></Placemark>",
            "<innerBoundaryIs><LinearRing/></innerBoundaryIs>", "<LineString><coordinates>x</coordinates></LineString>",
        ];
        let ends: Vec<usize> = KML.match_indices('>').map(|(k, _)| k + 1).collect();
        let k = ends[at % ends.len()];
        let snippet: String = parts.iter().map(|&p| SNIPPETS[p]).collect();
        let text = format!("{}{snippet}{}", &KML[..k], &KML[k..]);
        let _ = import(&text, Format::Kml, &base());
    }
}

/// The map editor's round trip through the server: a scenario's and a
/// stored mission's features (`.../features.geojson`), imported back
/// onto the mission, give the same features; an unknown scenario or
/// mission is a 404; the health tells the editor the base map.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn features_go_to_the_editor_and_come_back() {
    let app = spawn_app(None).await;
    let (s, head, b) = request(
        &app,
        "GET",
        "/api/scenarios/lake-search/features.geojson",
        &[],
        b"",
    )
    .await;
    assert_eq!(s, 200);
    assert!(
        head.to_ascii_lowercase()
            .contains("content-type: application/geo+json"),
        "{head}"
    );
    let fc: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(fc["type"], "FeatureCollection");
    assert_eq!(fc["targets"], json!({"kind": "drawn", "count": 3}));
    let (s, _, b) = request(
        &app,
        "POST",
        "/api/missions/import?base=lake-search",
        &[("Content-Type", "application/geo+json")],
        fc.to_string().as_bytes(),
    )
    .await;
    let created: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(s, 201, "{created}");
    let id = created["id"].as_i64().unwrap();
    let (s, back) = get_json(&app, &format!("/api/missions/{id}/features.geojson")).await;
    assert_eq!(s, 200);
    let (a, b) = (
        fc["features"].as_array().unwrap(),
        back["features"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for (f, g) in a.iter().zip(b) {
        assert_eq!(f["properties"], g["properties"]);
        let flat = |v: &Value| -> Vec<f64> {
            let mut out = Vec::new();
            fn walk(v: &Value, out: &mut Vec<f64>) {
                match v {
                    Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
                    Value::Number(n) => out.push(n.as_f64().unwrap()),
                    _ => {}
                }
            }
            walk(&v["geometry"]["coordinates"], &mut out);
            out
        };
        let (p, q) = (flat(f), flat(g));
        assert_eq!(p.len(), q.len());
        assert!(
            p.iter().zip(&q).all(|(x, y)| (x - y).abs() < 1e-9),
            "{f} {g}"
        );
    }
    // The stored mission keeps what the features do not carry (the
    // vehicle types and comms of its base).
    let (_, m) = get_json(&app, &format!("/api/missions/{id}")).await;
    assert_eq!(m["mission"]["comms"]["mode"], "range");
    assert_eq!(
        m["mission"]["targets"],
        json!({"kind": "drawn", "count": 3})
    );
    for path in [
        "/api/scenarios/nowhere/features.geojson",
        "/api/missions/999/features.geojson",
    ] {
        let (s, _) = get_json(&app, path).await;
        assert_eq!(s, 404, "{path}");
    }
    let (s, v) = get_json(&app, "/api/health").await;
    assert_eq!((s, &v["tiles"]), (200, &Value::Null));
    // A collection's targets member is checked.
    let mut bad = fc.clone();
    bad["targets"] = json!({"kind": "drawn", "count": 0});
    let (s, _, b) = request(
        &app,
        "POST",
        "/api/missions/import?base=lake-search",
        &[],
        bad.to_string().as_bytes(),
    )
    .await;
    let e: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!((s, e["field"].as_str()), (422, Some("targets")), "{e}");
}
