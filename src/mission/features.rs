//! A mission as the map's features (issue 12, item 8): the GeoJSON
//! FeatureCollection that [`super::import`] reads, in WGS84 lon/lat by the
//! area's projection. The dashboard's mission editor edits these and
//! saves them back through the import with the mission as its base, so
//! what the features do not say (vehicle types, sensing, comms, solver,
//! planner, drift, a raster prior) is the mission's own.
//!
//! | feature | from |
//! |---|---|
//! | `area` | each polygon's outer ring (the rectangle's corners when there is no boundary) |
//! | `hole` | each inner ring, with its `ceiling` |
//! | `denied` | each denied area at t = 0: a Polygon, or a Point with `radius`; `speed`, `heading`, `ceiling` |
//! | `prior` | each blob as a Point with `c`, `v`; each segment as a Polygon with `poa` |
//! | `start` | each fleet entry: `type`, `heading`, and when given `launch` (`[lon, lat]`), `relaunch`, `turnaround`, `lost_at` |
//! | `landing` | each landing site |
//! | `target` | each explicit true target |
//!
//! The collection's `name` is the mission's, and `targets` (a foreign
//! member the import reads) keeps targets drawn from the prior map
//! (`{"kind": "drawn", "count": n}`); targets drawn from the blobs come
//! back from the blobs. What the features do not carry: the variants
//! (the import clears them).

use serde_json::{Value, json};

use super::outline::{BoundaryGeometry, BoundaryUnits};
use super::{Mission, Shape, Targets};

/// The features of a validated mission.
pub fn collection(m: &Mission) -> Value {
    let frame = m.frame();
    let ll = |x: f64, y: f64| frame.lon_lat(x, y);
    let closed = |ring: Vec<[f64; 2]>| -> Vec<[f64; 2]> {
        let mut r = ring;
        if let (Some(&a), Some(&b)) = (r.first(), r.last())
            && a != b
        {
            r.push(a);
        }
        r
    };
    let local_ring = |points: &[[f64; 2]]| closed(points.iter().map(|p| ll(p[0], p[1])).collect());
    let polygon = |ring: Vec<[f64; 2]>| json!({"type": "Polygon", "coordinates": [ring]});
    let point = |q: [f64; 2]| json!({"type": "Point", "coordinates": q});
    let feature = |props: Value, geometry: Value| json!({"type": "Feature", "properties": props, "geometry": geometry});

    // The area: the boundary's own lon/lat rings when it gives them (an
    // exact round trip), else its local rings or the rectangle projected.
    let mut features = Vec::new();
    let (w, h) = (m.area.width, m.area.height);
    let polygons: Vec<Vec<Vec<[f64; 2]>>> = match &m.area.boundary {
        None => vec![vec![local_ring(&[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])]],
        Some(b) => {
            let rings = match &b.geometry {
                BoundaryGeometry::Polygon { coordinates } => vec![coordinates.clone()],
                BoundaryGeometry::MultiPolygon { coordinates } => coordinates.clone(),
            };
            rings
                .into_iter()
                .map(|p| {
                    p.into_iter()
                        .map(|r| {
                            let pts = r.iter().map(|q| [q[0], q[1]]);
                            match b.units {
                                BoundaryUnits::Lonlat => closed(pts.collect()),
                                BoundaryUnits::Metres => local_ring(&pts.collect::<Vec<_>>()),
                            }
                        })
                        .collect()
                })
                .collect()
        }
    };
    let ceilings = m
        .area
        .boundary
        .as_ref()
        .map(|b| b.hole_ceilings.clone())
        .unwrap_or_default();
    let mut hole = 0;
    let mut holes = Vec::new();
    for mut rings in polygons {
        let shell = rings.remove(0);
        features.push(feature(json!({"role": "area"}), polygon(shell)));
        for ring in rings {
            let mut props = json!({"role": "hole"});
            if let Some(Some(c)) = ceilings.get(hole) {
                props["ceiling"] = json!(c);
            }
            hole += 1;
            holes.push(feature(props, polygon(ring)));
        }
    }
    features.extend(holes);

    for d in &m.denied_areas {
        let mut props = json!({"role": "denied"});
        let geometry = match &d.shape {
            Shape::Circle { x, y, radius } => {
                props["radius"] = json!(radius);
                point(ll(*x, *y))
            }
            Shape::Polygon { points } => polygon(local_ring(points)),
        };
        if let Some(motion) = d.motion {
            props["speed"] = json!(motion.speed);
            if let Some(hd) = motion.heading {
                props["heading"] = json!(hd);
            }
        }
        if let Some(c) = d.ceiling {
            props["ceiling"] = json!(c);
        }
        features.push(feature(props, geometry));
    }
    for p in &m.priors {
        features.push(feature(
            json!({"role": "prior", "c": p.c, "v": p.v}),
            point(ll(p.x, p.y)),
        ));
    }
    for s in &m.segments {
        let ring = match (&s.lon_lat, &s.points) {
            (Some(l), _) => closed(l.clone()),
            (None, Some(p)) => local_ring(p),
            (None, None) => Vec::new(),
        };
        features.push(feature(
            json!({"role": "prior", "poa": s.poa}),
            polygon(ring),
        ));
    }
    for e in &m.fleet {
        let mut props = json!({"role": "start", "type": e.vehicle_type, "heading": e.heading});
        if let Some(l) = e.launch {
            props["launch"] = json!(ll(l.x, l.y));
        }
        if let Some(r) = e.relaunch {
            props["relaunch"] = json!(r);
        }
        if let Some(t) = e.turnaround {
            props["turnaround"] = json!(t);
        }
        if let Some(t) = e.lost_at {
            props["lost_at"] = json!(t);
        }
        features.push(feature(props, point(ll(e.x, e.y))));
    }
    for q in &m.landing_sites {
        features.push(feature(json!({"role": "landing"}), point(ll(q.x, q.y))));
    }
    let mut collection = json!({"type": "FeatureCollection", "name": m.name});
    match &m.targets {
        Targets::Explicit { positions } => {
            for t in positions {
                features.push(feature(json!({"role": "target"}), point(ll(t.x, t.y))));
            }
        }
        Targets::Drawn { count } => {
            collection["targets"] = json!({"kind": "drawn", "count": count})
        }
        Targets::FromPriors => {}
    }
    collection["features"] = Value::Array(features);
    collection
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::import::{Format, import};
    use crate::mission::scenarios::scenario;

    fn near(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// Imported back onto itself, a mission is itself: the same area,
    /// priors, segments, denied areas, fleet and targets (to a micrometre
    /// where a position went through the projection and back).
    fn round_trip(name: &str) {
        round_trip_of(name, &scenario(name).unwrap());
    }

    fn round_trip_of(name: &str, m: &Mission) {
        let m = m.clone();
        let fc = collection(&m);
        let text = serde_json::to_string(&fc).unwrap();
        let back = import(&text, Format::GeoJson, &m).unwrap();
        assert_eq!(back.name, m.name);
        match (&m.targets, &back.targets) {
            (Targets::Explicit { positions: a }, Targets::Explicit { positions: b }) => {
                assert_eq!(a.len(), b.len());
                for (p, q) in a.iter().zip(b) {
                    assert!(
                        near(p.x, q.x, 1e-6) && near(p.y, q.y, 1e-6),
                        "{name}: {p:?} {q:?}"
                    );
                }
            }
            (a, b) => assert_eq!(a, b, "{name}: targets"),
        }
        assert_eq!(back.vehicle_types, m.vehicle_types);
        let (a, b) = (&m.area, &back.area);
        assert!(
            near(a.width, b.width, 1e-6) && near(a.height, b.height, 1e-6),
            "{name}: {a:?} {b:?}"
        );
        assert_eq!(back.priors.len(), m.priors.len());
        for (p, q) in m.priors.iter().zip(&back.priors) {
            assert!(near(p.x, q.x, 1e-6) && near(p.y, q.y, 1e-6) && p.c == q.c && p.v == q.v);
        }
        assert_eq!(back.fleet.len(), m.fleet.len());
        for (p, q) in m.fleet.iter().zip(&back.fleet) {
            assert!(
                near(p.x, q.x, 1e-6) && near(p.y, q.y, 1e-6),
                "{name}: {p:?} {q:?}"
            );
            assert_eq!(
                (
                    &p.vehicle_type,
                    p.heading,
                    p.relaunch,
                    p.turnaround,
                    p.lost_at
                ),
                (
                    &q.vehicle_type,
                    q.heading,
                    q.relaunch,
                    q.turnaround,
                    q.lost_at
                )
            );
            match (p.launch, q.launch) {
                (Some(a), Some(b)) => assert!(near(a.x, b.x, 1e-6) && near(a.y, b.y, 1e-6)),
                (a, b) => assert_eq!(a, b, "{name}: launch"),
            }
        }
        assert_eq!(back.landing_sites.len(), m.landing_sites.len());
        for (p, q) in m.landing_sites.iter().zip(&back.landing_sites) {
            assert!(
                near(p.x, q.x, 1e-6) && near(p.y, q.y, 1e-6),
                "{name}: {p:?} {q:?}"
            );
        }
        assert_eq!(back.denied_areas.len(), m.denied_areas.len());
        for (p, q) in m.denied_areas.iter().zip(&back.denied_areas) {
            assert_eq!((p.motion, p.ceiling), (q.motion, q.ceiling));
            match (&p.shape, &q.shape) {
                (
                    Shape::Circle { x, y, radius },
                    Shape::Circle {
                        x: x2,
                        y: y2,
                        radius: r2,
                    },
                ) => {
                    assert!(near(*x, *x2, 1e-6) && near(*y, *y2, 1e-6) && radius == r2)
                }
                (Shape::Polygon { points }, Shape::Polygon { points: p2 }) => {
                    assert_eq!(points.len(), p2.len());
                    for (u, v) in points.iter().zip(p2) {
                        assert!(near(u[0], v[0], 1e-6) && near(u[1], v[1], 1e-6));
                    }
                }
                other => panic!("{name}: shapes differ: {other:?}"),
            }
        }
        assert_eq!(m.segment_rings().len(), back.segment_rings().len());
        for ((r, poa), (r2, poa2)) in m.segment_rings().iter().zip(back.segment_rings()) {
            assert_eq!(*poa, poa2);
            assert_eq!(r.len(), r2.len(), "{name}: segment ring");
            for (u, v) in r.iter().zip(&r2) {
                assert!(near(u[0], v[0], 1e-6) && near(u[1], v[1], 1e-6));
            }
        }
        match (m.outline(), back.outline()) {
            (Some(o), Some(o2)) => assert_eq!(o, o2, "{name}: the outline"),
            (None, Some(o2)) => {
                // A rectangle comes back as a boundary on its corners.
                assert_eq!(o2.parts.len(), 1);
                assert!(o2.parts[0].holes.is_empty());
            }
            other => panic!("{name}: outlines {other:?}"),
        }
    }

    #[test]
    fn a_geographic_mission_imports_back_to_itself() {
        round_trip("lake-search");
    }

    #[test]
    fn a_rectangle_imports_back_on_its_corners() {
        round_trip("paper-homogeneous");
        round_trip("paper-dynamic");
    }

    /// Batteries survive the map: the launch points, relaunch, turnaround
    /// and scheduled losses ride on the starts, the pads are `landing`
    /// features.
    #[test]
    fn a_fleet_on_batteries_and_its_landing_sites_import_back() {
        let mut m = scenario("paper-dynamic")
            .unwrap()
            .with_variant("endurance-sites")
            .unwrap();
        m.fleet[0].launch = Some(crate::mission::Point { x: 150.0, y: 120.0 });
        m.fleet[1].lost_at = Some(200.0);
        m.fleet[2].turnaround = Some(45.0);
        assert!(m.fleet.iter().any(|e| e.relaunch == Some(true)));
        m.validate().unwrap();
        round_trip_of("endurance-sites", &m);
        let fc = collection(&m);
        let f = fc["features"].as_array().unwrap();
        let landing: Vec<&Value> = f
            .iter()
            .filter(|x| x["properties"]["role"] == "landing")
            .collect();
        assert_eq!(landing.len(), 2);
        assert_eq!(landing[0]["geometry"]["type"], "Point");
        let start = f
            .iter()
            .find(|x| x["properties"]["role"] == "start")
            .unwrap();
        assert!(start["properties"]["launch"].is_array());
        // A collection with no landing feature keeps none of the base's
        // (they would lie in the base's frame).
        let mut fc2 = fc.clone();
        fc2["features"]
            .as_array_mut()
            .unwrap()
            .retain(|x| x["properties"]["role"] != "landing");
        let back = import(fc2.to_string(), Format::GeoJson, &m).unwrap();
        assert!(back.landing_sites.is_empty());
    }

    #[test]
    fn features_by_hand() {
        let m = scenario("lake-search").unwrap();
        let fc = collection(&m);
        let f = fc["features"].as_array().unwrap();
        let roles: Vec<&str> = f
            .iter()
            .map(|x| x["properties"]["role"].as_str().unwrap())
            .collect();
        // One area, the lake, the town, four segments, five starts.
        assert_eq!(
            roles,
            [
                "area", "hole", "denied", "prior", "prior", "prior", "prior", "start", "start",
                "start", "start", "start"
            ]
        );
        assert_eq!(f[1]["properties"]["ceiling"], json!(100.0));
        assert_eq!(f[3]["properties"]["poa"], json!(0.4));
        assert_eq!(
            f[0]["geometry"]["coordinates"][0][1],
            json!([14.100, 46.347])
        );
        assert_eq!(fc["targets"], json!({"kind": "drawn", "count": 3}));
        let start = f[7]["geometry"]["coordinates"].as_array().unwrap();
        assert!(
            near(start[0].as_f64().unwrap(), 14.07, 1e-9)
                && near(start[1].as_f64().unwrap(), 46.3495, 1e-9)
        );
    }
}
