//! Exports of a run: the per-step series as CSV (also what `simulate
//! --csv` writes), GeoJSON tracks (RFC 7946) and QGroundControl `.plan`
//! files. Tracks and plans place local metres (x east, y north) on the
//! Earth by the mission's projection ([`Mission::frame`]: from its origin,
//! or from [`GeoOrigin::DEFAULT`](crate::mission::GeoOrigin::DEFAULT) when
//! it has none).

use std::collections::BTreeMap;

use serde_json::{Value, json};

use crate::engine::metrics::StepRecord;
use crate::engine::sensor::Footprint;
use crate::engine::threat::Geometry;
use crate::mission::geo::Frame;
use crate::mission::{Mission, Role};

/// The corners of `footprint` for a UAV at `(x, y)` flying `heading_deg`
/// (0 = east, counter-clockwise), as a closed ring.
pub fn footprint_ring(footprint: &Footprint, x: f64, y: f64, heading_deg: f64) -> Vec<(f64, f64)> {
    let (s, c) = heading_deg.to_radians().sin_cos();
    let (cx, cy) = (x + footprint.forward * c, y + footprint.forward * s);
    let (hl, hw) = (0.5 * footprint.length, 0.5 * footprint.width);
    let corner = |a: f64, b: f64| (cx + a * c - b * s, cy + a * s + b * c);
    vec![
        corner(-hl, -hw),
        corner(hl, -hw),
        corner(hl, hw),
        corner(-hl, hw),
        corner(-hl, -hw),
    ]
}

/// Each UAV's flown track (while active) as a LineString feature; with
/// `footprints`, also each UAV's sensor footprints as a MultiPolygon.
pub fn tracks(mission: &Mission, series: &[StepRecord], footprints: bool) -> Value {
    let o = mission.frame();
    #[derive(Default)]
    struct Track {
        kind: String,
        coords: Vec<[f64; 2]>,
        prints: Vec<Value>,
    }
    let mut tracks: BTreeMap<u32, Track> = BTreeMap::new();
    for step in series {
        for u in step.uavs.iter().filter(|u| u.active) {
            let e = tracks.entry(u.id).or_insert_with(|| Track {
                kind: u.vehicle_type.clone(),
                ..Track::default()
            });
            e.coords.push(o.lon_lat(u.x, u.y));
            if footprints
                && let Some(f) = mission
                    .vehicle_types
                    .get(&u.vehicle_type)
                    .and_then(|t| t.sensor)
            {
                let ring: Vec<[f64; 2]> = footprint_ring(&f, u.x, u.y, u.heading)
                    .into_iter()
                    .map(|(x, y)| o.lon_lat(x, y))
                    .collect();
                e.prints.push(json!([ring]));
            }
        }
    }
    let mut features = Vec::new();
    for (
        uav,
        Track {
            kind,
            coords,
            prints,
        },
    ) in tracks
    {
        features.push(json!({
            "type": "Feature",
            "properties": {"uav": uav, "type": kind, "kind": "track", "points": coords.len()},
            "geometry": {"type": "LineString", "coordinates": coords},
        }));
        if footprints && !prints.is_empty() {
            features.push(json!({
                "type": "Feature",
                "properties": {"uav": uav, "type": kind, "kind": "footprints", "polygons": prints.len()},
                "geometry": {"type": "MultiPolygon", "coordinates": prints},
            }));
        }
    }
    json!({"type": "FeatureCollection", "features": features})
}

/// The area as flown, GeoJSON (RFC 7946, lon/lat by the area's
/// projection): one `area` feature, a Polygon or MultiPolygon (the
/// rectangle, or the boundary with its holes as inner rings; each hole's
/// ceiling in `hole_ceilings`), and one `denied` feature per denied area
/// where the mission places it at t = 0 (a circle as a 64-gon, with its
/// `radius`), with its `ceiling` and `speed` when it has them.
pub fn area(mission: &Mission) -> Value {
    let o = mission.frame();
    let ring = |points: &[[f64; 2]]| -> Vec<[f64; 2]> {
        let mut r: Vec<[f64; 2]> = points.iter().map(|p| o.lon_lat(p[0], p[1])).collect();
        if let Some(&first) = r.first() {
            r.push(first);
        }
        r
    };
    let (w, h) = (mission.area.width, mission.area.height);
    let (geometry, ceilings) = match mission.outline() {
        None => (
            json!({"type": "Polygon", "coordinates": [ring(&[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])]}),
            Vec::new(),
        ),
        Some(outline) => {
            let polygons: Vec<Vec<Vec<[f64; 2]>>> = outline
                .parts
                .iter()
                .map(|p| {
                    std::iter::once(ring(&p.shell))
                        .chain(p.holes.iter().map(|hole| ring(&hole.ring)))
                        .collect()
                })
                .collect();
            let ceilings: Vec<Option<f64>> = outline
                .parts
                .iter()
                .flat_map(|p| p.holes.iter().map(|h| h.ceiling))
                .collect();
            let geometry = if polygons.len() == 1 {
                json!({"type": "Polygon", "coordinates": polygons[0]})
            } else {
                json!({"type": "MultiPolygon", "coordinates": polygons})
            };
            (geometry, ceilings)
        }
    };
    let mut features = vec![json!({
        "type": "Feature",
        "properties": {"role": "area", "cell": mission.area.cell, "hole_ceilings": ceilings},
        "geometry": geometry,
    })];
    for (i, d) in mission.denied_areas.iter().enumerate() {
        let (points, radius) = match d.shape.geometry() {
            Geometry::Circle { x, y, radius } => (
                (0..64)
                    .map(|k| {
                        let a = k as f64 / 64.0 * std::f64::consts::TAU;
                        [x + radius * a.cos(), y + radius * a.sin()]
                    })
                    .collect::<Vec<_>>(),
                Some(radius),
            ),
            Geometry::Polygon { points } => (points, None),
        };
        let mut props = json!({"role": "denied", "index": i});
        if let Some(r) = radius {
            props["radius"] = json!(r);
        }
        if let Some(c) = d.ceiling {
            props["ceiling"] = json!(c);
        }
        if let Some(m) = d.motion {
            props["speed"] = json!(m.speed);
        }
        features.push(json!({
            "type": "Feature",
            "properties": props,
            "geometry": {"type": "Polygon", "coordinates": [ring(&points)]},
        }));
    }
    json!({"type": "FeatureCollection", "name": mission.name, "features": features})
}

/// `[lat, lon]` (the `.plan` order).
fn lat_lon(o: &Frame, x: f64, y: f64) -> [f64; 2] {
    let [lon, lat] = o.lon_lat(x, y);
    [lat, lon]
}

/// The `.plan` geofence: the area included (its rectangle, or each
/// polygon of its boundary with the holes as exclusion polygons), the
/// denied areas excluded.
fn fence(mission: &Mission, o: &Frame) -> Value {
    let (w, h) = (mission.area.width, mission.area.height);
    let ring = |inclusion: bool, points: &[[f64; 2]]| {
        json!({
            "inclusion": inclusion,
            "polygon": points.iter().map(|p| lat_lon(o, p[0], p[1])).collect::<Vec<_>>(),
            "version": 1,
        })
    };
    let mut polygons = match mission.outline() {
        None => vec![ring(true, &[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])],
        Some(outline) => outline
            .parts
            .iter()
            .flat_map(|p| {
                std::iter::once(ring(true, &p.shell))
                    .chain(p.holes.iter().map(|hole| ring(false, &hole.ring)))
            })
            .collect(),
    };
    let mut circles = Vec::new();
    for area in &mission.denied_areas {
        match area.shape.geometry() {
            Geometry::Circle { x, y, radius } => circles.push(json!({
                "circle": {"center": lat_lon(o, x, y), "radius": radius},
                "inclusion": false,
                "version": 1,
            })),
            Geometry::Polygon { points } => polygons.push(ring(false, &points)),
        }
    }
    json!({"circles": circles, "polygons": polygons, "version": 2})
}

/// UAV `uav`'s flown track as a QGroundControl plan: one waypoint
/// (`MAV_CMD_NAV_WAYPOINT` = 16, frame 3 = global, relative altitude) per
/// step it flew, at its type's altitude; the search area as the inclusion
/// geofence and the denied areas, where the mission places them at t = 0,
/// as exclusion polygons and circles; the home position is its start.
/// `None` when the mission has no such UAV (a run that has not flown yet
/// gives a plan without waypoints).
pub fn plan(mission: &Mission, series: &[StepRecord], uav: u32) -> Option<Value> {
    let o = mission.frame();
    // UAV ids are 1-based in fleet order.
    let entry = mission.fleet.get((uav as usize).checked_sub(1)?)?;
    let kind = mission.vehicle_types.get(&entry.vehicle_type)?;
    let flown: Vec<_> = series
        .iter()
        .filter_map(|s| s.uavs.iter().find(|u| u.id == uav && u.active))
        .collect();
    let alt = kind.altitude;
    let items: Vec<Value> = flown
        .iter()
        .enumerate()
        .map(|(k, u)| {
            let [lat, lon] = lat_lon(&o, u.x, u.y);
            json!({
                "type": "SimpleItem",
                "autoContinue": true,
                "command": 16,
                "doJumpId": k + 1,
                "frame": 3,
                "params": [0, 0, 0, null, lat, lon, alt],
                "Altitude": alt,
                "AltitudeMode": 1,
                "AMSLAltAboveTerrain": null,
            })
        })
        .collect();
    let [home_lat, home_lon] = lat_lon(&o, entry.x, entry.y);
    Some(json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "uavsearch",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            // MAV_TYPE: 2 quadrotor, 1 fixed wing.
            "vehicleType": match kind.role { Role::Rotor => 2, Role::FixedWing => 1 },
            "cruiseSpeed": kind.speed_max,
            "hoverSpeed": kind.speed_max,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [home_lat, home_lon, 0],
            "items": items,
        },
        "geoFence": fence(mission, &o),
        "rallyPoints": {"points": [], "version": 2},
    }))
}

/// The per-step series as CSV: global columns, then per UAV (and, for a
/// vehicle with a battery, its state and the seconds of flight left).
pub fn series_csv(series: &[crate::engine::metrics::StepRecord]) -> String {
    let mut s = String::from(
        "step,t,uncertainty,residual_probability,pos,targets_found,false_confirmations,coverage,repeated_looks,messages,bytes_sent",
    );
    if let Some(first) = series.first() {
        for u in &first.uavs {
            for f in [
                "x",
                "y",
                "heading",
                "j",
                "m",
                "active",
                "uncertainty",
                "residual_probability",
            ] {
                s.push_str(&format!(",uav{}_{f}", u.id));
            }
            if u.flight.is_some() {
                s.push_str(&format!(",uav{0}_flight,uav{0}_endurance", u.id));
            }
        }
    }
    s.push('\n');
    for r in series {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.step,
            r.t,
            r.uncertainty,
            r.residual_probability,
            r.pos,
            r.targets_found,
            r.false_confirmations,
            r.coverage,
            r.repeated_looks,
            r.messages,
            r.bytes_sent
        ));
        for u in &r.uavs {
            s.push_str(&format!(
                ",{},{},{},{},{},{},{},{}",
                u.x,
                u.y,
                u.heading,
                u.j,
                u.m,
                u.active as u8,
                u.uncertainty,
                u.residual_probability
            ));
            if let Some(f) = &u.flight {
                s.push_str(&format!(",{},{}", f.state.as_str(), f.endurance));
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_footprint_ahead_of_an_east_bound_uav() {
        let f = Footprint {
            width: 40.0,
            length: 60.0,
            forward: 40.0,
        };
        let ring = footprint_ring(&f, 100.0, 200.0, 0.0);
        assert_eq!(ring.len(), 5);
        assert_eq!(ring[0], ring[4]);
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9;
        // Centre 40 m east: x from 110 to 170, y from 180 to 220.
        assert!(close(ring[0], (110.0, 180.0)));
        assert!(close(ring[2], (170.0, 220.0)));
        // Heading north turns it: centre (100, 240), 40 wide east-west.
        let north = footprint_ring(&f, 100.0, 200.0, 90.0);
        assert!(close(north[0], (120.0, 210.0)));
        assert!(close(north[2], (80.0, 270.0)));
    }
}
