//! Built-in scenarios, usable by name everywhere (service spec "Missions").
//!
//! - `paper-homogeneous`: the paper's section VII A-C with the authors'
//!   published layout (model spec 11): 1600 x 800 m, 5 targets with priors
//!   on them, 6 static denied circles, 4 rotors, UAV 4 lost at 100 s.
//!   The base mission has range-limited communication. Variants: `S1`
//!   (ideal communication), `S2` (the base), `S3` (S2 plus the fixed-wing
//!   relay), `S2-offset` (S2 with the true targets drawn by the seed from
//!   the priors, so the priors are off the truth), and `S1-offset`,
//!   `S3-offset` likewise.
//!
//! Both also have the variants `lawnmower`, `expanding-square`, `hedac`
//! and `guided`: `S1` with a baseline planner (`engine::baseline`), HEDAC
//! or the guided MPC instead of the paper's MPC. Any variant takes another
//! planner by a patch (`{"planner": "hedac"}` over `S1-offset`, say).
//!
//! In both, denied areas are obstacles up to 100 m: the rotors at 40 m
//! avoid them; the fixed-wing at 200 m flies over them and avoids only the
//! boundary, as in the paper's Fig. 19.
//!
//! - `paper-dynamic`: designed after section VII E, whose layout is not
//!   published: 2000 x 800 m, 7 targets spread west to east, 8 denied areas
//!   (6 circles, 2 polygons, 40-70 m) moving at 4 m/s in directions drawn
//!   from the seed, 5 rotors with 40 x 60 m footprints 40 m ahead starting
//!   from both short edges, a fixed-wing relay, UAV 4 lost at 100 s. The
//!   base mission is the heterogeneous one (S3); `S1` and `S2` drop the
//!   fixed-wing, with ideal and range-limited communication; `endurance`
//!   is S3 with the rotors on batteries of 300 s (60 s reserve) that land
//!   where they started and fly again after a 60 s swap;
//!   `endurance-sites` gives them two more pads, at (1000, 60) and
//!   (1000, 740).
//!
//! - `sea-drift`: a person in the water, 8 x 4 km of sea in 20 m cells.
//!   Last seen 30 minutes before the search starts at a position known to
//!   about 300 m (one prior, the truth drawn from it by the seed); since
//!   then carried by a 0.5 m/s current to the north-east, a leeway of
//!   0.12-0.18 m/s to the east-south-east growing eastwards (a gridded
//!   field), and a random walk of 10 m^2/s. Four rotors (60 x 60 m camera
//!   footprints, 10 m/s, 1 km radios) planning by HEDAC (40 m potential
//!   blocks) and a fixed-wing relay launch from a ship 700 m west of the
//!   datum (the last known position carried by 30 minutes of the mean
//!   drift, about 1 km east-north-east of it, where the prior's mass is at
//!   the start); an hour of search, decisions every 4 s. The base
//!   mission's maps predict the drift; variants `static-belief` (the maps
//!   stay frozen at the start's while the person drifts on), `lawnmower`,
//!   and `mpc` and `mpc-static-belief` (the paper's MPC instead of HEDAC,
//!   predicting or frozen). Eq. 13's environment term is off (`w2 = 0`):
//!   there is nothing to learn of the sea, and a predicting map's
//!   inflowing water would bring `chi` back for the MPC to chase.
//!
//! - `lake-search`: three hikers overdue around a lake in the Julian Alps
//!   (modelled on Lake Bled's size and place; the coordinates are drawn by
//!   hand, not survey data): a concave area of 4.5 x 3.2 km in lon/lat
//!   (about 13 km^2, a notch cut from its south-east) in 10 m cells, the
//!   lake (2.1 x 1.4 km) a hole the rotors may not cross (ceiling 100 m)
//!   and the relay may, the town on the east shore a no-fly zone for all.
//!   The prior is a SAR planner's segments: the trail the party took from
//!   the road (POA 0.4), the north and south shores (0.25 each), the
//!   western woods (0.1); the three hikers are drawn by the seed from the
//!   prior map. Four rotors (60 x 60 m footprints, 15 m/s, 800 m radios)
//!   and a fixed-wing relay start along the road at the trail's foot;
//!   an hour of search, decisions every 2 s. Variants: `lawnmower`,
//!   `expanding-square`, `hedac` (its potential flows around the lake),
//!   `raster`, the same knowledge as a probability
//!   raster from another tool (`data/lake-search-prior.tif`, EPSG:4326)
//!   instead of the segments, and `endurance`, the rotors on 20-minute
//!   batteries (2 minutes' reserve) swapped in 2 minutes where they
//!   started, whose way home goes round the lake.

use serde_json::{Value, json};

use super::{Mission, MissionError, from_value};

/// Names of the built-in scenarios.
pub const NAMES: [&str; 4] = [
    "paper-homogeneous",
    "paper-dynamic",
    "sea-drift",
    "lake-search",
];

fn rotor(sensor: Value) -> Value {
    json!({
        "role": "rotor", "altitude": 40, "speed_min": 0, "speed_max": 35, "accel_max": 10,
        "sensor": sensor, "comm_range": 160, "perception_range": 300
    })
}

fn fixed_wing() -> Value {
    json!({
        "role": "fixed_wing", "altitude": 200, "speed_min": 20, "speed_max": 60, "accel_max": 6,
        "comm_range": 300, "perception_range": 600
    })
}

fn uav(kind: &str, x: f64, y: f64, heading: f64, lost_at: Option<f64>) -> Value {
    let mut v = json!({"type": kind, "x": x, "y": y, "heading": heading});
    if let Some(t) = lost_at {
        v["lost_at"] = json!(t);
    }
    v
}

/// Adds the planner variants `lawnmower`, `expanding-square`, `guided`
/// and `hedac`: `S1` with another planner.
fn with_baselines(mut variants: Value) -> Value {
    for (name, planner) in [
        ("lawnmower", "lawnmower"),
        ("expanding-square", "expanding_square"),
        ("guided", "guided_mpc"),
        ("hedac", "hedac"),
    ] {
        let mut v = variants["S1"].clone();
        v["planner"] = json!(planner);
        variants[name] = v;
    }
    variants
}

fn homogeneous() -> Value {
    let targets = [
        (1030.0, 660.0),
        (970.0, 100.0),
        (1130.0, 300.0),
        (870.0, 460.0),
        (430.0, 660.0),
    ];
    let rotors = vec![
        uav("rotor", 200.0, 100.0, 0.0, None),
        uav("rotor", 200.0, 300.0, 0.0, None),
        uav("rotor", 1200.0, 700.0, 180.0, None),
        uav("rotor", 1500.0, 200.0, 180.0, Some(100.0)),
    ];
    let mut with_relay = rotors.clone();
    with_relay.push(uav("fixed_wing", 200.0, 100.0, 0.0, None));
    let with_relay_offset = with_relay.clone();
    let circles = [
        (400.0, 200.0, 60.0),
        (700.0, 400.0, 80.0),
        (900.0, 200.0, 40.0),
        (1100.0, 400.0, 60.0),
        (1200.0, 600.0, 40.0),
        (1300.0, 200.0, 80.0),
    ];
    json!({
        "name": "paper-homogeneous",
        "description": "Paper section VII A-C, published layout: 4 rotors, 5 targets, 6 denied circles; UAV 4 lost at 100 s.",
        "area": {"width": 1600, "height": 800, "cell": 4},
        "duration": 900,
        // The reproduction keeps the paper's planner (new documents default
        // to the guided MPC).
        "planner": "mpc",
        "priors": targets.iter().map(|t| json!({"x": t.0, "y": t.1, "c": 0.3, "v": 50})).collect::<Vec<_>>(),
        "targets": {"kind": "explicit", "positions": targets.iter().map(|t| json!({"x": t.0, "y": t.1})).collect::<Vec<_>>()},
        "denied_areas": circles.iter().map(|c| json!({"shape": {"kind": "circle", "x": c.0, "y": c.1, "radius": c.2}, "ceiling": 100})).collect::<Vec<_>>(),
        "vehicle_types": {
            "rotor": rotor(json!({"width": 40, "length": 40, "forward": 0})),
            "fixed_wing": fixed_wing()
        },
        "fleet": rotors,
        "comms": {"mode": "range", "history": 100},
        "variants": with_baselines(json!({
            "S1": {"comms": {"mode": "ideal"}},
            "S2": {},
            "S3": {"fleet": with_relay},
            "S2-offset": {"targets": {"kind": "from_priors"}},
            "S1-offset": {"comms": {"mode": "ideal"}, "targets": {"kind": "from_priors"}},
            "S3-offset": {"fleet": with_relay_offset, "targets": {"kind": "from_priors"}}
        }))
    })
}

fn dynamic() -> Value {
    let targets = [
        (300.0, 600.0),
        (650.0, 200.0),
        (900.0, 560.0),
        (1150.0, 250.0),
        (1400.0, 650.0),
        (1650.0, 320.0),
        (1850.0, 600.0),
    ];
    let moving = json!({"speed": 4});
    let circle = |x: f64, y: f64, r: f64| json!({"shape": {"kind": "circle", "x": x, "y": y, "radius": r}, "motion": moving, "ceiling": 100});
    let polygon = |pts: Value| json!({"shape": {"kind": "polygon", "points": pts}, "motion": moving, "ceiling": 100});
    let rotors = vec![
        uav("rotor", 100.0, 100.0, 0.0, None),
        uav("rotor", 100.0, 400.0, 0.0, None),
        uav("rotor", 100.0, 700.0, 0.0, None),
        uav("rotor", 1900.0, 150.0, 180.0, Some(100.0)),
        uav("rotor", 1900.0, 650.0, 180.0, None),
    ];
    let mut with_relay = rotors.clone();
    with_relay.push(uav("fixed_wing", 200.0, 100.0, 0.0, None));
    // The rotors on batteries: they land where they started, swap and fly
    // again.
    let mut on_batteries = with_relay.clone();
    for u in on_batteries.iter_mut().filter(|u| u["type"] == "rotor") {
        u["relaunch"] = json!(true);
        u["turnaround"] = json!(60);
    }
    json!({
        "name": "paper-dynamic",
        "description": "After paper section VII E: 5 rotors (40 x 60 m footprints 40 m ahead) and a fixed-wing relay, 7 targets, 8 denied areas moving at 4 m/s; UAV 4 lost at 100 s.",
        "area": {"width": 2000, "height": 800, "cell": 4},
        "duration": 900,
        // The reproduction keeps the paper's planner (new documents default
        // to the guided MPC).
        "planner": "mpc",
        "priors": targets.iter().map(|t| json!({"x": t.0, "y": t.1, "c": 0.3, "v": 50})).collect::<Vec<_>>(),
        "targets": {"kind": "explicit", "positions": targets.iter().map(|t| json!({"x": t.0, "y": t.1})).collect::<Vec<_>>()},
        "denied_areas": [
            circle(450.0, 350.0, 60.0),
            circle(800.0, 680.0, 50.0),
            polygon(json!([[710, 310], [790, 310], [790, 390], [710, 390]])),
            circle(1050.0, 450.0, 70.0),
            circle(1300.0, 130.0, 50.0),
            polygon(json!([[1250, 400], [1360, 420], [1290, 510]])),
            circle(1600.0, 520.0, 60.0),
            circle(1800.0, 200.0, 40.0)
        ],
        "vehicle_types": {
            "rotor": rotor(json!({"width": 40, "length": 60, "forward": 40})),
            "fixed_wing": fixed_wing()
        },
        "fleet": with_relay,
        "comms": {"mode": "range", "history": 100},
        "variants": with_baselines(json!({
            "S1": {"comms": {"mode": "ideal"}, "fleet": rotors},
            "S2": {"fleet": rotors},
            "S3": {},
            "endurance": {
                "vehicle_types": {"rotor": {"endurance": 300, "reserve": 60}},
                "fleet": on_batteries
            },
            // The same with two more pads, mid-way along the long edges.
            "endurance-sites": {
                "vehicle_types": {"rotor": {"endurance": 300, "reserve": 60}},
                "fleet": on_batteries,
                "landing_sites": [{"x": 1000, "y": 60}, {"x": 1000, "y": 740}]
            }
        }))
    })
}

fn sea_drift() -> Value {
    // Leeway by node, 1 km apart: 0.12 m/s to the east-south-east at the
    // west edge, 0.18 m/s at the east edge.
    let (nx, ny) = (9, 5);
    let mut velocities = Vec::new();
    for _row in 0..ny {
        for col in 0..nx {
            let speed = 0.12 + 0.06 * col as f64 / (nx - 1) as f64;
            let (s, c) = (-20f64).to_radians().sin_cos();
            let round = |v: f64| (v * 1e4).round() / 1e4;
            velocities.push(json!([round(speed * c), round(speed * s)]));
        }
    }
    // A person's head in the water is a few pixels wide: the camera sees
    // 60 x 60 m from 60 m and the rotor flies it at 10 m/s (sharp frames).
    let rotor = json!({
        "role": "rotor", "altitude": 60, "speed_min": 0, "speed_max": 10, "accel_max": 5,
        "sensor": {"width": 60, "length": 60, "forward": 0},
        "comm_range": 1000, "perception_range": 600
    });
    let relay = json!({
        "role": "fixed_wing", "altitude": 300, "speed_min": 20, "speed_max": 40, "accel_max": 4,
        "comm_range": 3000, "perception_range": 1000
    });
    let fleet = vec![
        uav("rotor", 3800.0, 1900.0, 0.0, None),
        uav("rotor", 3800.0, 2050.0, 0.0, None),
        uav("rotor", 3800.0, 2200.0, 0.0, None),
        uav("rotor", 3800.0, 2350.0, 0.0, None),
        uav("fixed_wing", 3700.0, 2100.0, 0.0, None),
    ];
    json!({
        "name": "sea-drift",
        "description": "A person in the water, last seen 30 minutes before the search at a position known to about 300 m, drifting with a 0.5 m/s current, leeway and a random walk over 8 x 4 km of sea; 4 rotors (60 m camera footprints, 10 m/s, HEDAC) and a fixed-wing relay from a ship near the datum; an hour of search.",
        "area": {"width": 8000, "height": 4000, "cell": 20},
        "dt": 4,
        "duration": 3600,
        // HEDAC, the strongest planner on areas of this size (issue 13's
        // evidence); 40 m potential blocks (200 x 100 on this area).
        "planner": "hedac",
        "hedac": {"cell": 40},
        // Eq. 13's environment term off (HEDAC does not read it; the MPC
        // variants do): at sea there is nothing of the environment to
        // learn (no denied areas, no threats), and a predicting map's
        // water flowing in across the upstream edge brings `chi = 1` back
        // for the term to chase. On tuning seeds 1-20 the MPC found the
        // person 19/20 in 746 s on average with `w2 = 0`.
        "weights": {"w2": 0},
        "priors": [{"x": 3500, "y": 1800, "c": 0.3, "v": 300}],
        "p_floor": 0.001,
        "targets": {"kind": "from_priors"},
        "drift": {
            "current": {"speed": 0.5, "heading": 30},
            "field": {"spacing": 1000, "nx": nx, "ny": ny, "velocities": velocities},
            "diffusion": 10,
            "prior_age": 1800
        },
        "vehicle_types": {"rotor": rotor, "fixed_wing": relay},
        "fleet": fleet,
        "comms": {"mode": "range", "history": 100},
        "variants": {
            "static-belief": {"drift": {"believed": false}},
            "lawnmower": {"planner": "lawnmower"},
            "mpc": {"planner": "mpc"},
            "mpc-static-belief": {"planner": "mpc", "drift": {"believed": false}}
        }
    })
}

/// The `raster` variant's prior (`data/lake-search-prior.py` made it).
const LAKE_SEARCH_RASTER: &[u8] = include_bytes!("../../data/lake-search-prior.tif");

fn lake_search() -> Value {
    use base64::Engine;
    let shell = json!([
        [14.066, 46.347],
        [14.100, 46.347],
        [14.108, 46.3545],
        [14.124, 46.351],
        [14.124, 46.376],
        [14.066, 46.376],
        [14.066, 46.347]
    ]);
    let lake = json!([
        [14.10768, 46.3627],
        [14.10623, 46.36552],
        [14.10212, 46.36766],
        [14.09645, 46.36864],
        [14.09082, 46.36809],
        [14.0847, 46.36777],
        [14.08001, 46.36568],
        [14.08068, 46.3627],
        [14.08191, 46.36014],
        [14.08528, 46.35797],
        [14.09044, 46.35655],
        [14.09683, 46.35601],
        [14.10153, 46.35807],
        [14.10434, 46.3603],
        [14.10768, 46.3627]
    ]);
    let rotor = json!({
        "role": "rotor", "altitude": 50, "speed_min": 0, "speed_max": 15, "accel_max": 5,
        "sensor": {"width": 60, "length": 60, "forward": 0},
        "comm_range": 800, "perception_range": 400
    });
    let relay = json!({
        "role": "fixed_wing", "altitude": 200, "speed_min": 20, "speed_max": 40, "accel_max": 4,
        "comm_range": 2500, "perception_range": 800
    });
    // Along the road at the trail's foot, vehicles about 40 m apart
    // fanning out (two rotors side by side with one heading and one map
    // plan alike and stay together: see the README's note on starts).
    let at = |k: f64, kind: &str| json!({"type": kind, "lon": 14.0700 + 0.0005 * k, "lat": 46.3495, "heading": 30.0 + 30.0 * k});
    // The rotors on 20-minute batteries, swapped at their starts.
    let on_batteries = |k: f64| {
        let mut e = at(k, "rotor");
        e["relaunch"] = json!(true);
        e["turnaround"] = json!(120);
        e
    };
    let raster = base64::engine::general_purpose::STANDARD.encode(LAKE_SEARCH_RASTER);
    json!({
        "name": "lake-search",
        "description": "Three hikers overdue around a lake (modelled on Lake Bled; hand-drawn coordinates): a concave 13 km^2 area in lon/lat with the lake as a hole and the town as a no-fly zone, segment priors on the trail, the shores and the woods; 4 rotors and a fixed-wing relay from a road point.",
        "area": {
            "cell": 10,
            "boundary": {
                "geometry": {"type": "Polygon", "coordinates": [shell, lake]},
                "hole_ceilings": [100]
            }
        },
        "dt": 2,
        "duration": 3600,
        // The paper's MPC, as when the scenario was made (its golden runs
        // and figures); `{"planner": "guided_mpc"}` patches it.
        "planner": "mpc",
        "priors": [],
        "segments": [
            {"lon_lat": [[14.0700, 46.3490], [14.0730, 46.3485], [14.0790, 46.3700], [14.0760, 46.3705]], "poa": 0.4},
            {"lon_lat": [[14.0790, 46.3655], [14.1085, 46.3660], [14.1085, 46.3705], [14.0790, 46.3700]], "poa": 0.25},
            {"lon_lat": [[14.0800, 46.3540], [14.1070, 46.3545], [14.1070, 46.3585], [14.0800, 46.3585]], "poa": 0.25},
            {"lon_lat": [[14.0665, 46.3475], [14.0780, 46.3475], [14.0780, 46.3755], [14.0665, 46.3755]], "poa": 0.1}
        ],
        "p_floor": 0.002,
        "targets": {"kind": "drawn", "count": 3},
        "denied_areas": [
            {"shape": {"kind": "polygon", "lon_lat": [[14.1085, 46.3655], [14.1185, 46.3655], [14.1185, 46.3725], [14.1085, 46.3725]]}}
        ],
        "vehicle_types": {"rotor": rotor, "fixed_wing": relay},
        "fleet": [at(0.0, "rotor"), at(1.0, "rotor"), at(2.0, "rotor"), at(3.0, "rotor"), at(4.0, "fixed_wing")],
        "comms": {"mode": "range", "history": 100},
        "variants": {
            "lawnmower": {"planner": "lawnmower"},
            "expanding-square": {"planner": "expanding_square"},
            "hedac": {"planner": "hedac"},
            "raster": {"segments": [], "raster": {"format": "geotiff", "data": raster}},
            "endurance": {
                "vehicle_types": {"rotor": {"endurance": 1200, "reserve": 120}},
                "fleet": [on_batteries(0.0), on_batteries(1.0), on_batteries(2.0), on_batteries(3.0), at(4.0, "fixed_wing")]
            }
        }
    })
}

/// The built-in scenario `name` as a JSON document.
pub fn document(name: &str) -> Option<Value> {
    match name {
        "paper-homogeneous" => Some(homogeneous()),
        "paper-dynamic" => Some(dynamic()),
        "sea-drift" => Some(sea_drift()),
        "lake-search" => Some(lake_search()),
        _ => None,
    }
}

/// The built-in scenario `name`, validated.
pub fn scenario(name: &str) -> Result<Mission, MissionError> {
    let doc = document(name).ok_or_else(|| {
        MissionError::new(
            "scenario",
            format!("unknown scenario {name:?}; built-in: {}", NAMES.join(", ")),
        )
    })?;
    let m = from_value(doc)?;
    m.validate()?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_scenario_and_variant_validates() {
        for name in NAMES {
            let m = scenario(name).unwrap();
            for v in m.variant_names() {
                m.with_variant(&v).unwrap();
            }
        }
    }

    #[test]
    fn homogeneous_matches_the_published_layout() {
        let m = scenario("paper-homogeneous").unwrap();
        assert_eq!(
            (m.area.width, m.area.height, m.area.cell),
            (1600.0, 800.0, 4.0)
        );
        assert_eq!(m.fleet.len(), 4);
        assert_eq!(m.fleet[3].lost_at, Some(100.0));
        assert_eq!(m.with_variant("S3").unwrap().fleet.len(), 5);
        assert_eq!(
            m.with_variant("S1").unwrap().comms.mode,
            crate::mission::CommsMode::Ideal
        );
        assert_eq!(m.denied_areas.len(), 6);
    }

    #[test]
    fn new_documents_default_to_the_guided_mpc_and_the_scenarios_name_theirs() {
        use crate::engine::baseline::Planner;
        let mut doc = document("paper-homogeneous").unwrap();
        assert_eq!(from_value(doc.clone()).unwrap().planner, Planner::Mpc);
        doc.as_object_mut().unwrap().remove("planner");
        let m = from_value(doc).unwrap();
        assert_eq!(m.planner, Planner::GuidedMpc);
        // Written back, the document names its planner, whichever it is.
        for p in [Planner::GuidedMpc, Planner::Mpc] {
            let mut m = m.clone();
            m.planner = p;
            let back = serde_json::to_value(&m).unwrap();
            assert_eq!(back["planner"], serde_json::to_value(p).unwrap());
        }
        let planners = |name: &str| {
            let m = scenario(name).unwrap();
            let mut all = vec![("base".to_string(), m.planner)];
            for v in m.variant_names() {
                all.push((v.clone(), m.with_variant(&v).unwrap().planner));
            }
            all
        };
        for name in ["paper-homogeneous", "paper-dynamic"] {
            for (v, p) in planners(name) {
                let want = match v.as_str() {
                    "lawnmower" => Planner::Lawnmower,
                    "expanding-square" => Planner::ExpandingSquare,
                    "guided" => Planner::GuidedMpc,
                    "hedac" => Planner::Hedac,
                    _ => Planner::Mpc,
                };
                assert_eq!(p, want, "{name}/{v}");
            }
        }
        assert_eq!(scenario("lake-search").unwrap().planner, Planner::Mpc);
    }

    #[test]
    fn sea_drift_is_a_drifting_person_in_the_water() {
        let m = scenario("sea-drift").unwrap();
        let d = m.drift.as_ref().unwrap();
        assert_eq!(
            (d.current.speed, d.prior_age, d.believed),
            (0.5, 1800.0, true)
        );
        assert!(
            !m.with_variant("static-belief")
                .unwrap()
                .drift
                .unwrap()
                .believed
        );
        assert_eq!(
            m.with_variant("static-belief")
                .unwrap()
                .drift
                .unwrap()
                .prior_age,
            1800.0
        );
        assert_eq!(m.fleet.len(), 5);
        assert_eq!(m.planner, crate::engine::baseline::Planner::Hedac);
        assert_eq!((m.weights.w1, m.weights.w2), (0.8, 0.0));
        assert_eq!(m.duration, 3600.0);
        for v in ["mpc", "mpc-static-belief"] {
            let v = m.with_variant(v).unwrap();
            assert_eq!(v.planner, crate::engine::baseline::Planner::Mpc);
        }
        assert!(
            !m.with_variant("mpc-static-belief")
                .unwrap()
                .drift
                .unwrap()
                .believed
        );
        // The truth starts 30 minutes of drift (about 0.6 m/s) from where
        // it was last seen, inside the area.
        let t = m.true_targets(1).unwrap();
        assert_eq!(t.len(), 1);
        let gone = (t[0].x - 3500.0).hypot(t[0].y - 1800.0);
        assert!((500.0..2500.0).contains(&gone), "{gone}");
    }

    #[test]
    fn lake_search_is_on_real_coordinates() {
        let m = scenario("lake-search").unwrap();
        let o = m.area.origin.unwrap();
        // The south-west corner of the boundary's box in the area's frame
        // (grid north, not the meridian: a few metres off the lon/lat box).
        assert!(
            (o.lon - 14.066).abs() < 2e-4 && (o.lat - 46.347).abs() < 2e-4,
            "{o:?}"
        );
        // 4.5 x 3.2 km, 10 m cells.
        assert!((4400.0..4500.0).contains(&m.area.width), "{}", m.area.width);
        assert!(
            (3200.0..3260.0).contains(&m.area.height),
            "{}",
            m.area.height
        );
        let b = m.area.boundary.as_ref().unwrap();
        assert_eq!(b.hole_ceilings, vec![Some(100.0)]);
        assert_eq!(
            (m.segments.len(), m.denied_areas.len(), m.fleet.len()),
            (4, 1, 5)
        );
        // The starts were given in lon/lat: 38.5 m apart along the road.
        let (a, b2) = (&m.fleet[0], &m.fleet[1]);
        assert!(((b2.x - a.x).hypot(b2.y - a.y) - 38.5).abs() < 0.5);
        // Three hikers, drawn anew by each seed, on searched ground outside
        // the town.
        let outline = m.outline().unwrap();
        let grid = crate::engine::grid::Grid::new(m.area.width, m.area.height, m.area.cell);
        let (t1, t2) = (m.true_targets(1).unwrap(), m.true_targets(2).unwrap());
        assert_eq!((t1.len(), t2.len()), (3, 3));
        assert_ne!(t1, t2);
        let town = m.denied_areas[0].compile().geometry;
        for t in t1.iter().chain(&t2) {
            assert!(outline.searches(&grid, t.x, t.y), "{t:?}");
            assert!(town.distance((t.x, t.y)) > 0.0, "{t:?} in the town");
        }
        // The raster variant: the segments' knowledge as a GeoTIFF.
        let r = m.with_variant("raster").unwrap();
        assert!(r.segments.is_empty());
        assert!(r.compile().unwrap().raster.is_some());
    }

    #[test]
    fn dynamic_resembles_section_vii_e() {
        let m = scenario("paper-dynamic").unwrap();
        assert_eq!((m.area.width, m.area.height), (2000.0, 800.0));
        assert_eq!(m.denied_areas.len(), 8);
        assert!(
            m.denied_areas
                .iter()
                .all(|d| d.motion.is_some_and(|mo| mo.speed == 4.0))
        );
        assert_eq!(m.fleet.len(), 6);
        assert_eq!(m.vehicle(0).sensor.unwrap().forward, 40.0);
    }
}
