//! The HTTP service on a real port with a real SQLite file.

mod common;

use std::time::Duration;

use serde_json::{Value, json};

use common::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_scenarios_and_missions() {
    let app = spawn_app(None).await;
    let (s, v) = get_json(&app, "/api/health").await;
    assert_eq!((s, v["status"].as_str()), (200, Some("ok")));
    let (s, v) = get_json(&app, "/api/scenarios").await;
    assert_eq!(s, 200);
    assert_eq!(v[0]["name"], "paper-homogeneous");
    assert!(
        v[0]["variants"]
            .as_array()
            .unwrap()
            .iter()
            .any(|x| x == "S3")
    );
    let (s, doc) = get_json(&app, "/api/scenarios/paper-dynamic").await;
    assert_eq!(s, 200);
    let (s, created) = post_json(&app, "/api/missions", &doc.to_string()).await;
    assert_eq!(s, 201, "{created}");
    let id = created["id"].as_i64().unwrap();
    let (s, got) = get_json(&app, &format!("/api/missions/{id}")).await;
    assert_eq!(s, 200);
    assert_eq!(got["mission"]["name"], "paper-dynamic");
    let (s, list) = get_json(&app, "/api/missions?limit=10").await;
    assert_eq!((s, list.as_array().unwrap().len()), (200, 1));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_stores_the_same_series_as_the_engine() {
    let app = spawn_app(None).await;
    let (s, v) = post_json(
        &app,
        "/api/runs",
        r#"{"scenario": "paper-homogeneous", "variant": "S3", "seed": 3, "duration": 120}"#,
    )
    .await;
    assert_eq!((s, v["status"].as_str()), (202, Some("queued")), "{v}");
    let id = v["id"].as_i64().unwrap();
    let mut run = Value::Null;
    for _ in 0..600 {
        let (_, r) = get_json(&app, &format!("/api/runs/{id}")).await;
        if r["status"] == "done" || r["status"] == "failed" {
            run = r;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(run["status"], "done", "{run}");
    assert_eq!(run["progress"], 1.0);
    let (s, m) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    assert_eq!(s, 200);
    let mission = resolved("paper-homogeneous", Some("S3"), 120.0);
    let expected = mission.simulation(3).unwrap().run();
    assert_eq!(m["series"].as_array().unwrap().len(), 121);
    // A window of steps, and the global metrics without the UAVs' rows.
    let (s, w) = get_json(
        &app,
        &format!("/api/runs/{id}/metrics?from=10&to=20&uavs=false"),
    )
    .await;
    assert_eq!(s, 200);
    let w = w["series"].as_array().unwrap().clone();
    assert_eq!(w.len(), 10);
    assert_eq!(w[0]["step"], 10);
    assert!(w.iter().all(|r| r["uavs"].as_array().unwrap().is_empty()));
    assert_eq!(w[3]["uncertainty"], m["series"][13]["uncertainty"]);
    // An empty window is an empty series, not an error.
    for q in ["from=20&to=10", "from=10&to=10", "from=4000"] {
        let (s, e) = get_json(&app, &format!("/api/runs/{id}/metrics?{q}")).await;
        assert_eq!(s, 200, "{q}: {e}");
        assert_eq!(e["series"].as_array().map(Vec::len), Some(0), "{q}: {e}");
    }
    let (got, want) = (
        without_timing(m["series"].clone()),
        without_timing(serde_json::to_value(&expected.series).unwrap()),
    );
    for (k, (g, w)) in got
        .as_array()
        .unwrap()
        .iter()
        .zip(want.as_array().unwrap())
        .enumerate()
    {
        if g != w {
            for (key, wv) in w.as_object().unwrap() {
                if g.get(key) != Some(wv) && key != "uavs" {
                    panic!("step {k} {key}: stored {:?} engine {wv}", g.get(key));
                }
            }
            for (gu, wu) in g["uavs"]
                .as_array()
                .unwrap()
                .iter()
                .zip(w["uavs"].as_array().unwrap())
            {
                for (key, wv) in wu.as_object().unwrap() {
                    if gu.get(key) != Some(wv) {
                        panic!(
                            "step {k} uav {} {key}: stored {:?} engine {wv}",
                            wu["id"],
                            gu.get(key)
                        );
                    }
                }
            }
        }
    }
    assert_eq!(
        without_timing(m["series"].clone()),
        without_timing(serde_json::to_value(&expected.series).unwrap())
    );
    assert_eq!(
        without_timing(run["summary"].clone()),
        without_timing(serde_json::to_value(&expected.summary).unwrap())
    );
    let (s, _, csv) = request(
        &app,
        "GET",
        &format!("/api/runs/{id}/metrics"),
        &[("Accept", "text/csv")],
        b"",
    )
    .await;
    assert_eq!(s, 200);
    assert_eq!(String::from_utf8(csv).unwrap().lines().count(), 122);
    let (s, events) = get_json(&app, &format!("/api/runs/{id}/events")).await;
    assert_eq!(s, 200);
    assert_eq!(events.as_array().unwrap().len(), expected.events.len());
    // Tracks: one LineString per UAV in lon/lat, starting where it started.
    let (s, head, body) = request(&app, "GET", &format!("/api/runs/{id}/tracks"), &[], b"").await;
    assert_eq!(s, 200);
    assert!(head.contains("application/geo+json"));
    let geo: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(geo["type"], "FeatureCollection");
    let features = geo["features"].as_array().unwrap();
    assert_eq!(features.len(), 5);
    let first = &features[0]["geometry"]["coordinates"][0];
    let start = mission.frame().lon_lat(202.0, 102.0);
    assert_eq!(
        (first[0].as_f64().unwrap(), first[1].as_f64().unwrap()),
        (start[0], start[1])
    );
    // UAV 4 is lost at 100 s: 100 points (t = 0 .. 99).
    assert_eq!(
        features[3]["geometry"]["coordinates"]
            .as_array()
            .unwrap()
            .len(),
        100
    );
    let (s, runs) = get_json(&app, "/api/runs?status=done").await;
    assert_eq!((s, runs.as_array().unwrap().len()), (200, 1));
    // The database is a real SQLite file with the rows, or a PostgreSQL
    // database that says which backend it is.
    let (_, health) = get_json(&app, "/api/health").await;
    if uavsearch::store::is_postgres(&app.db) {
        assert_eq!(health["backend"], "postgres");
    } else {
        assert_eq!(health["backend"], "sqlite");
        assert!(std::fs::metadata(&app.db).unwrap().len() > 0);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_gets_4xx_json_and_harms_nothing() {
    let app = spawn_app(None).await;
    let (_, doc) = get_json(&app, "/api/scenarios/paper-homogeneous").await;
    let (s, _) = post_json(&app, "/api/missions", &doc.to_string()).await;
    assert_eq!(s, 201);
    let mut unknown = doc.clone();
    unknown["area"]["colour"] = json!("red");
    let mut wrong_type = doc.clone();
    wrong_type["fleet"][0]["x"] = json!("west");
    let mut absurd = doc.clone();
    absurd["area"]["cell"] = json!(0.1);
    let cases: Vec<(&str, &str, String, u16, Option<&str>)> = vec![
        ("POST", "/api/missions", "{".into(), 400, None),
        ("POST", "/api/missions", "[1, 2]".into(), 422, None),
        (
            "POST",
            "/api/missions",
            unknown.to_string(),
            422,
            Some("area.colour"),
        ),
        (
            "POST",
            "/api/missions",
            wrong_type.to_string(),
            422,
            Some("fleet[0].x"),
        ),
        (
            "POST",
            "/api/missions",
            absurd.to_string(),
            422,
            Some("area"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"scenario": "nowhere"}"#.into(),
            422,
            Some("scenario"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"scenario": "paper-dynamic", "variant": "S9"}"#.into(),
            422,
            Some("variant"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"scenario": "paper-dynamic", "seed": -1}"#.into(),
            422,
            Some("seed"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"scenario": "paper-dynamic", "duration": 1e12}"#.into(),
            422,
            Some("duration"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"scenario": "paper-dynamic", "colour": 1}"#.into(),
            422,
            Some("colour"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"mission_id": 999}"#.into(),
            404,
            Some("mission_id"),
        ),
        (
            "POST",
            "/api/runs",
            r#"{"scenario": "paper-dynamic", "mode": "live", "speed": 5e-324}"#.into(),
            422,
            Some("speed"),
        ),
        (
            "GET",
            "/api/runs?mission_id=0",
            String::new(),
            400,
            Some("mission_id"),
        ),
        (
            "POST",
            "/api/runs/1/commands",
            r#"{"kind": "pause"}"#.into(),
            404,
            None,
        ),
        ("POST", "/api/runs", r#"{}"#.into(), 422, None),
        ("GET", "/api/missions/999", String::new(), 404, None),
        ("GET", "/api/missions/abc", String::new(), 404, None),
        ("GET", "/api/runs/0", String::new(), 404, None),
        (
            "GET",
            "/api/runs/18446744073709551616/metrics",
            String::new(),
            404,
            None,
        ),
        (
            "GET",
            "/api/runs?limit=0",
            String::new(),
            400,
            Some("limit"),
        ),
        ("GET", "/api/runs?limit=x", String::new(), 400, None),
        (
            "GET",
            "/api/runs?status=sleeping",
            String::new(),
            400,
            Some("status"),
        ),
        ("GET", "/api/scenarios/nowhere", String::new(), 404, None),
        ("GET", "/api/nothing", String::new(), 404, None),
    ];
    for (method, path, body, status, field) in cases {
        let (s, _, b) = request(
            &app,
            method,
            path,
            &[("Content-Type", "application/json")],
            body.as_bytes(),
        )
        .await;
        let v: Value = serde_json::from_slice(&b).unwrap_or_else(|_| {
            panic!("{method} {path}: not JSON: {}", String::from_utf8_lossy(&b))
        });
        assert_eq!(s, status, "{method} {path} {body}: {v}");
        assert!(v["error"].is_string(), "{method} {path}: {v}");
        if let Some(f) = field {
            assert_eq!(v["field"], f, "{method} {path}: {v}");
        }
    }
    // A body that is not UTF-8.
    let (s, _, b) = request(
        &app,
        "POST",
        "/api/missions",
        &[("Content-Type", "application/json")],
        b"\xff\xfe{",
    )
    .await;
    let v: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!((s, v["error"].is_string()), (400, true), "{v}");
    // A body over the limit.
    let big = format!("{{\"name\": \"{}\"}}", "x".repeat(3 << 20));
    let (s, _, _) = request(
        &app,
        "POST",
        "/api/missions",
        &[("Content-Type", "application/json")],
        big.as_bytes(),
    )
    .await;
    assert_eq!(s, 413);
    // Nothing stored was harmed.
    let (_, list) = get_json(&app, "/api/missions").await;
    assert_eq!(list.as_array().unwrap().len(), 1);
    let (_, runs) = get_json(&app, "/api/runs").await;
    assert_eq!(runs.as_array().unwrap().len(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_api_route_needs_the_token() {
    let app = spawn_app(Some("s3cret")).await;
    let routes = api_routes();
    assert!(routes.len() >= 19);
    for (p, m) in &routes {
        let (m, p) = (m.to_uppercase(), concrete(p));
        for auth in [
            None,
            Some("Bearer wrong"),
            Some("s3cret"),
            Some("Bearer s3cre"),
        ] {
            let h: Vec<(&str, &str)> = auth.map(|a| ("Authorization", a)).into_iter().collect();
            let (s, _, _) = request(&app, &m, &p, &h, b"{}").await;
            assert_eq!(s, 401, "{m} {p} {auth:?}");
        }
        // The query token is for the stream only.
        if !p.ends_with("/stream") {
            let (s, _, _) = request(&app, &m, &format!("{p}?token=s3cret"), &[], b"{}").await;
            assert_eq!(s, 401, "{m} {p}?token=");
        }
    }
    let (s, _, _) = request(
        &app,
        "GET",
        "/api/health",
        &[("Authorization", "Bearer s3cret")],
        b"",
    )
    .await;
    assert_eq!(s, 200);
    let (s, _, _) = request(&app, "GET", "/openapi.yaml", &[], b"").await;
    assert_eq!(s, 200);
}

/// Every route of the router is in `openapi.yaml` with the same methods,
/// and every documented path answers on the real server.
/// `(path, method)` of every `/api` route, read from the router's source.
fn api_routes() -> std::collections::BTreeSet<(String, String)> {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/src/server/routes/mod.rs"
    ))
    .unwrap();
    let body = src
        .split("pub fn routes()")
        .nth(1)
        .and_then(|b| b.split("\n}\n").next())
        .unwrap();
    let flat: String = body.split_whitespace().collect();
    let mut routed = std::collections::BTreeSet::new();
    for call in flat.split(".route(").skip(1) {
        let path = call.split('"').nth(1).unwrap();
        for m in ["get", "post", "put", "delete", "patch"] {
            if call.contains(&format!("{m}(")) {
                routed.insert((format!("/api{path}"), m.to_string()));
            }
        }
    }
    routed
}

fn concrete(path: &str) -> String {
    path.replace("{name}", "paper-dynamic")
        .replace("{id}", "1")
        .replace("{uav}", "1")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn openapi_matches_the_router() {
    let mut routed = api_routes();
    routed.insert(("/openapi.yaml".into(), "get".into()));
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let mut documented = std::collections::BTreeSet::new();
    let mut in_paths = false;
    let mut current = String::new();
    for line in doc.lines() {
        if line == "paths:" {
            in_paths = true;
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(p) = line.strip_prefix("  /") {
            current = format!("/{}", p.trim_end_matches(':'));
        } else if let Some(m) = line.strip_prefix("    ") {
            let m = m.trim_end_matches(':');
            if ["get", "post", "put", "delete", "patch"].contains(&m) {
                documented.insert((current.clone(), m.to_string()));
            }
        }
    }
    assert_eq!(routed, documented);
    let app = spawn_app(None).await;
    for (path, method) in &documented {
        let concrete = concrete(path);
        let (s, _, b) = request(
            &app,
            &method.to_uppercase(),
            &concrete,
            &[("Content-Type", "application/json")],
            b"{}",
        )
        .await;
        let body = String::from_utf8_lossy(&b);
        assert!(
            s != 405 && !body.contains("no such route"),
            "{method} {path}: {s} {body}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_run_stops_and_keeps_its_steps() {
    let app = spawn_app(None).await;
    // A long run of the larger scenario, so that it is still going.
    let (s, v) = post_json(
        &app,
        "/api/runs",
        r#"{"scenario": "paper-dynamic", "seed": 1, "duration": 7200}"#,
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let id = v["id"].as_i64().unwrap();
    let (s, v) = post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
    assert_eq!(s, 202, "{v}");
    let mut run = Value::Null;
    for _ in 0..400 {
        let (_, r) = get_json(&app, &format!("/api/runs/{id}")).await;
        if r["status"] == "cancelled" {
            run = r;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(run["status"], "cancelled", "{run}");
    assert!(run["steps_done"].as_i64().unwrap() < 7200);
    let (s, v) = post_json(&app, &format!("/api/runs/{id}/cancel"), "").await;
    assert_eq!((s, v["error"].is_string()), (409, true));
    let (s, _) = post_json(&app, "/api/runs/77/cancel", "").await;
    assert_eq!(s, 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_experiment_over_rest_equals_the_library() {
    let app = spawn_app(None).await;
    let body = r#"{"scenario": "paper-homogeneous", "variants": ["S1", "S2"], "runs": 2, "seed_base": 5, "duration": 40, "paired": [{"a": "S1", "b": "S2"}]}"#;
    let (s, v) = post_json(&app, "/api/experiments", body).await;
    assert_eq!(s, 202, "{v}");
    let id = v["id"].as_i64().unwrap();
    let mut exp = Value::Null;
    for _ in 0..600 {
        let (_, e) = get_json(&app, &format!("/api/experiments/{id}")).await;
        if e["status"] == "done" || e["status"] == "failed" {
            exp = e;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(exp["status"], "done", "{exp}");
    let spec = uavsearch::experiment::ExperimentSpec {
        mission: uavsearch::mission::scenarios::scenario("paper-homogeneous").unwrap(),
        variants: vec!["S1".into(), "S2".into()],
        runs: 2,
        seed_base: 5,
        duration: Some(40.0),
        paired: vec![("S1".into(), "S2".into())],
    };
    let local = uavsearch::experiment::run(&spec, &|| {}).unwrap();
    assert_eq!(exp["result"], serde_json::to_value(&local).unwrap());
    assert_eq!(exp["result"]["paired"][0]["a"], "S1");
    // Its plots, as SVG.
    for metric in ["pos", "time_all_found", "uncertainty"] {
        let (s, head, body) = request(
            &app,
            "GET",
            &format!("/api/experiments/{id}/plot.svg?metric={metric}"),
            &[],
            b"",
        )
        .await;
        let svg = String::from_utf8(body).unwrap();
        assert_eq!(s, 200, "{svg}");
        assert!(
            head.to_ascii_lowercase()
                .contains("content-type: image/svg+xml")
        );
        assert!(svg.starts_with("<svg") && svg.contains("S1") && svg.contains("S2"));
    }
    let (s, v) = get_json(
        &app,
        &format!("/api/experiments/{id}/plot.svg?metric=speed"),
    )
    .await;
    assert_eq!((s, v["field"].as_str()), (400, Some("metric")), "{v}");
    let (s, _) = get_json(&app, "/api/experiments/999/plot.svg").await;
    assert_eq!(s, 404);
    // A pair must name the experiment's variants.
    let (s, v) = post_json(
        &app,
        "/api/experiments",
        r#"{"scenario": "paper-homogeneous", "variants": ["S1"], "runs": 2, "paired": [{"a": "S1", "b": "S9"}]}"#,
    )
    .await;
    assert_eq!((s, v["field"].as_str()), (422, Some("paired[0].b")), "{v}");
    assert_eq!(
        (exp["runs_done"].as_i64(), exp["runs_total"].as_i64()),
        (Some(4), Some(4))
    );
    let (s, list) = get_json(&app, "/api/experiments").await;
    assert_eq!((s, list[0]["id"].as_i64()), (200, Some(id)));
    // Too much work for one request.
    let (s, v) = post_json(
        &app,
        "/api/experiments",
        r#"{"scenario": "paper-dynamic", "runs": 100, "duration": 1000}"#,
    )
    .await;
    assert_eq!((s, v["field"].as_str()), (422, Some("runs")), "{v}");
    let (s, v) = post_json(
        &app,
        "/api/experiments",
        r#"{"scenario": "paper-homogeneous", "runs": 1000}"#,
    )
    .await;
    assert_eq!((s, v["field"].as_str()), (422, Some("runs")));
    let (s, v) = post_json(
        &app,
        "/api/experiments",
        r#"{"scenario": "paper-homogeneous", "variants": ["S9"]}"#,
    )
    .await;
    assert_eq!((s, v["field"].as_str()), (422, Some("variant")));
    let (s, _) = get_json(&app, "/api/experiments/99").await;
    assert_eq!(s, 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tracks_with_footprints_and_a_qgroundcontrol_plan() {
    let app = spawn_app(None).await;
    let (s, v) = post_json(
        &app,
        "/api/runs",
        r#"{"scenario": "paper-dynamic", "seed": 1, "duration": 30}"#,
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(wait_run(&app, id).await["status"], "done");
    let (_, m) = get_json(&app, &format!("/api/runs/{id}/metrics")).await;
    let first = &m["series"][0]["uavs"][0];
    let (x, y, h) = (
        first["x"].as_f64().unwrap(),
        first["y"].as_f64().unwrap(),
        first["heading"].as_f64().unwrap(),
    );
    // Local metres to lon/lat by the mission's projection (about 0 N 0 E,
    // the documented default).
    let frame = uavsearch::mission::scenarios::scenario("paper-dynamic")
        .unwrap()
        .frame();

    let (s, t) = get_json(&app, &format!("/api/runs/{id}/tracks?footprints=true")).await;
    assert_eq!(s, 200);
    let features = t["features"].as_array().unwrap();
    let prints: Vec<&Value> = features
        .iter()
        .filter(|f| f["properties"]["kind"] == "footprints")
        .collect();
    assert_eq!(prints.len(), 5, "the five rotors carry sensors");
    let ring = prints[0]["geometry"]["coordinates"][0][0]
        .as_array()
        .unwrap();
    assert_eq!(ring.len(), 5);
    assert_eq!(ring[0], ring[4]);
    // The footprint's centre is 40 m ahead of the UAV.
    let (cx, cy) = ring[..4].iter().fold((0.0, 0.0), |(a, b), p| {
        (
            a + p[0].as_f64().unwrap() / 4.0,
            b + p[1].as_f64().unwrap() / 4.0,
        )
    });
    let (ex, ey) = (
        x + 40.0 * h.to_radians().cos(),
        y + 40.0 * h.to_radians().sin(),
    );
    // (The mean of the projected corners is the projected centre within
    // the projection's curvature over 40 m: under a millimetre.)
    let [elon, elat] = frame.lon_lat(ex, ey);
    assert!((cx - elon).abs() < 1e-8 && (cy - elat).abs() < 1e-8);
    let (_, plain) = get_json(&app, &format!("/api/runs/{id}/tracks")).await;
    assert_eq!(plain["features"].as_array().unwrap().len(), 6);
    let (s, _) = get_json(&app, &format!("/api/runs/{id}/tracks?footprints=maybe")).await;
    assert_eq!(s, 400);

    let (s, plan) = get_json(&app, &format!("/api/runs/{id}/uavs/1/plan")).await;
    assert_eq!(s, 200, "{plan}");
    assert_eq!(plan["fileType"], "Plan");
    let items = plan["mission"]["items"].as_array().unwrap();
    assert_eq!(items.len(), 31);
    let p = &items[0];
    assert_eq!(
        (p["command"].as_u64(), p["frame"].as_u64()),
        (Some(16), Some(3))
    );
    let params = p["params"].as_array().unwrap();
    let [lon, lat] = frame.lon_lat(x, y);
    assert_eq!(params[4].as_f64(), Some(lat), "lat first");
    assert_eq!(params[5].as_f64(), Some(lon));
    assert_eq!(params[6], 40.0, "the rotors' altitude");
    let fence = &plan["geoFence"];
    let polygons = fence["polygons"].as_array().unwrap();
    assert_eq!(polygons[0]["inclusion"], true);
    assert_eq!(polygons[0]["polygon"].as_array().unwrap().len(), 4);
    let exclusions = polygons.len() - 1 + fence["circles"].as_array().unwrap().len();
    assert_eq!(exclusions, 8);
    assert_eq!(plan["mission"]["vehicleType"], 2);
    let (_, fw) = get_json(&app, &format!("/api/runs/{id}/uavs/6/plan")).await;
    assert_eq!(fw["mission"]["vehicleType"], 1);
    for bad in ["99", "0", "x"] {
        let (s, e) = get_json(&app, &format!("/api/runs/{id}/uavs/{bad}/plan")).await;
        assert_eq!(s, 404, "{bad}: {e}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_is_off_unless_asked_for() {
    let preflight = [
        ("Origin", "https://ops.example.org"),
        ("Access-Control-Request-Method", "POST"),
    ];
    let off = spawn_app(None).await;
    let (_, head, _) = request(&off, "OPTIONS", "/api/runs", &preflight, b"").await;
    assert!(
        !head
            .to_ascii_lowercase()
            .contains("access-control-allow-origin"),
        "{head}"
    );
    let on = spawn_app_with(None, None, &["https://ops.example.org"]).await;
    let (_, head, _) = request(&on, "OPTIONS", "/api/runs", &preflight, b"").await;
    assert!(
        head.to_ascii_lowercase()
            .contains("access-control-allow-origin: https://ops.example.org"),
        "{head}"
    );
    let other = [("Origin", "https://elsewhere.example")];
    let (_, head, _) = request(&on, "GET", "/api/health", &other, b"").await;
    assert!(
        !head
            .to_ascii_lowercase()
            .contains("access-control-allow-origin"),
        "{head}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_finishes_its_headers_is_dropped() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let app = spawn_app(None).await;
    let mut s = tokio::net::TcpStream::connect(app.addr).await.unwrap();
    s.write_all(b"GET /api/health HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    let mut buf = Vec::new();
    // The server's timer is 10 s; allow it plenty.
    let read = tokio::time::timeout(Duration::from_secs(60), s.read_to_end(&mut buf)).await;
    assert!(read.is_ok(), "the connection stayed open");
    assert!(!String::from_utf8_lossy(&buf).contains("200 OK"));
}
