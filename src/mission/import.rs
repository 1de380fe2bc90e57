//! Missions from the operator's map (issue 12, item 4): a GeoJSON
//! FeatureCollection (RFC 7946, parsed by the georust `geojson` crate) or
//! a QGroundControl `.plan` (`plan_mission`) becomes a complete mission
//! document, the rest taken from a base mission (vehicle types, sensing,
//! comms, duration, cell size, solver). Both readers fill one `Parsed`
//! (lon/lat, each item labelled with the field an error names), which
//! `assemble` projects and validates.
//!
//! Each feature's `properties.role`:
//!
//! | role | geometry | properties |
//! |---|---|---|
//! | `area` | Polygon or MultiPolygon | (several area features are the parts of one area) |
//! | `hole` | Polygon (its outer ring) | `ceiling` (m, optional: vehicles above may cross) |
//! | `denied` | Polygon, or Point with `radius` (m) | `speed`, `heading`, `ceiling` (optional) |
//! | `prior` | Point with `c`, `v` (a blob, eq. 4), or Polygon with `poa` (a segment) | |
//! | `start` | Point | `type` (a vehicle type of the base), `heading` (degrees, default 0); for a type with an endurance `launch` (`[lon, lat]`, or `"lon,lat"` from KML), `relaunch` (bool), `turnaround` (s); `lost_at` (s) |
//! | `landing` | Point | (a landing site: where any vehicle on a battery may land) |
//! | `target` | Point | (true positions, for simulation) |
//!
//! The collection may give `name` (the mission's) and `targets`
//! (`{"kind": "drawn", "count": n}`: n targets drawn by the run's seed
//! from the prior map, when no `target` feature places them; without
//! either, targets are drawn from the blobs, or there are none).
//! `features::collection` writes a mission back as such a collection.
//!
//! A hole belongs to the area polygon whose outer ring holds its first
//! vertex. Positions are projected into the area's frame
//! (`geo::Frame`). Every refusal names the feature
//! (`features[3].geometry`, `features[2].properties.role`); the mission's
//! own validation runs last and its fields are translated back to the
//! features they came from.

use std::str::FromStr;

use geojson::{Feature, GeoJson, GeometryValue, JsonObject, Position};
use serde_json::{Value, json};

use super::outline::{Boundary, BoundaryGeometry, BoundaryUnits};
use super::{Area, Mission, MissionError, from_value, limits};

/// The roles a feature may have (`properties.role`; a KML placemark's
/// ExtendedData or a word of its name).
pub(super) const ROLES: [&str; 7] = [
    "area", "hole", "denied", "prior", "start", "landing", "target",
];

/// Most features of an imported file.
pub const MAX_FEATURES: usize = 10_000;

/// The formats `import` reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    GeoJson,
    Plan,
    Kml,
    /// A raster prior (EPSG:4326 GeoTIFF) put on the base mission.
    GeoTiff,
    /// A raster prior as an Esri ASCII grid in lon/lat.
    Ascii,
}

impl FromStr for Format {
    type Err = MissionError;
    fn from_str(s: &str) -> Result<Format, MissionError> {
        match s {
            "geojson" => Ok(Format::GeoJson),
            "plan" => Ok(Format::Plan),
            "kml" => Ok(Format::Kml),
            "geotiff" => Ok(Format::GeoTiff),
            "ascii" => Ok(Format::Ascii),
            _ => Err(MissionError::new(
                "format",
                format!("unknown format {s:?}; known: geojson, plan, kml, geotiff, ascii"),
            )),
        }
    }
}

impl Format {
    /// The format of a file by its extension (`None`: not one of ours).
    pub fn of_extension(ext: &str) -> Option<Format> {
        match ext.to_ascii_lowercase().as_str() {
            "geojson" | "json" => Some(Format::GeoJson),
            "plan" => Some(Format::Plan),
            "kml" => Some(Format::Kml),
            "tif" | "tiff" => Some(Format::GeoTiff),
            "asc" => Some(Format::Ascii),
            _ => None,
        }
    }

    /// The format of a request body by its content type.
    pub fn of_content_type(ct: &str) -> Option<Format> {
        match ct {
            "application/geo+json" | "application/json" | "" => Some(Format::GeoJson),
            "application/vnd.google-earth.kml+xml" => Some(Format::Kml),
            "image/tiff" | "image/geotiff" => Some(Format::GeoTiff),
            _ => None,
        }
    }
}

/// The mission document `file` describes in `format`, completed from
/// `base`; validated. A raster (`geotiff`, `ascii`) is a prior: the
/// mission is `base` with that raster.
pub fn import(
    file: impl AsRef<[u8]>,
    format: Format,
    base: &Mission,
) -> Result<Mission, MissionError> {
    let bytes = file.as_ref();
    if bytes.len() > limits::MAX_DOCUMENT_BYTES {
        return Err(MissionError::new(
            "",
            format!(
                "the file is larger than {} bytes",
                limits::MAX_DOCUMENT_BYTES
            ),
        ));
    }
    if format == Format::GeoTiff {
        use base64::Engine;
        let data = base64::engine::general_purpose::STANDARD.encode(bytes);
        return raster_mission(super::raster::RasterFormat::Geotiff, data, base);
    }
    let text = std::str::from_utf8(bytes)
        .map_err(|e| MissionError::new("", format!("the file is not UTF-8 text: {e}")))?;
    match format {
        Format::Ascii => raster_mission(super::raster::RasterFormat::Ascii, text.to_string(), base),
        Format::GeoTiff => unreachable!("read as bytes above"),
        Format::GeoJson => geojson_mission(text, base),
        Format::Plan => plan_mission(text, base),
        Format::Kml => kml_mission(text, base),
    }
}

/// `base` with a raster prior (a lon/lat raster: the base must be
/// geographic). The mission must stay a document the service stores.
fn raster_mission(
    format: super::raster::RasterFormat,
    data: String,
    base: &Mission,
) -> Result<Mission, MissionError> {
    if base.area.origin.is_none() {
        return Err(MissionError::new(
            "base",
            "a raster prior is in lon/lat: the base mission needs a geographic area \
             (an origin or a lon/lat boundary)",
        ));
    }
    let mut m = base.clone();
    m.raster = Some(super::raster::RasterSpec {
        format,
        data,
        units: BoundaryUnits::Lonlat,
        peak: super::defaults::segment_peak(),
    });
    m.validate()?;
    let size = serde_json::to_vec(&m).map_or(usize::MAX, |v| v.len());
    if size > limits::MAX_DOCUMENT_BYTES {
        return Err(MissionError::new(
            "",
            format!(
                "the mission with this raster would be {size} bytes, over the {} byte \
                 document limit: coarsen or compress it (gdal_translate -co COMPRESS=DEFLATE)",
                limits::MAX_DOCUMENT_BYTES
            ),
        ));
    }
    Ok(m)
}

/// One feature's place in the mission, for translating the mission's
/// error fields back.
struct Origin {
    /// The mission field prefix, e.g. `fleet[2]`.
    field: String,
    feature: usize,
    /// The feature's property the field came from (`launch`), when not
    /// its geometry.
    property: Option<&'static str>,
}

fn feature_error(i: usize, part: &str, message: impl Into<String>) -> MissionError {
    MissionError::new(format!("features[{i}].{part}"), message)
}

fn number(props: &JsonObject, i: usize, key: &str) -> Result<Option<f64>, MissionError> {
    match props.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => v
            .as_f64()
            .filter(|x| x.is_finite())
            .map(Some)
            .ok_or_else(|| feature_error(i, &format!("properties.{key}"), "must be a number")),
    }
}

fn lon_lat(p: &Position, i: usize) -> Result<[f64; 2], MissionError> {
    let s = p.as_slice();
    if !(2..=3).contains(&s.len()) {
        return Err(feature_error(
            i,
            "geometry",
            "a position is [lon, lat] or [lon, lat, alt]",
        ));
    }
    let (lon, lat) = (s[0], s[1]);
    if !(lon.is_finite() && (-180.0..=180.0).contains(&lon)) {
        return Err(feature_error(
            i,
            "geometry",
            format!("longitude {lon} is outside [-180, 180]"),
        ));
    }
    if !(lat.is_finite() && (-85.0..=85.0).contains(&lat)) {
        return Err(feature_error(
            i,
            "geometry",
            format!("latitude {lat} is outside [-85, 85]"),
        ));
    }
    Ok([lon, lat])
}

fn rings(poly: &[Vec<Position>], i: usize) -> Result<Vec<Vec<[f64; 2]>>, MissionError> {
    poly.iter()
        .map(|r| r.iter().map(|p| lon_lat(p, i)).collect())
        .collect()
}

/// Even-odd point in ring (lon/lat degrees, for assigning holes).
fn ring_holds(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    for k in 0..ring.len() {
        let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
        if (a[1] <= p[1]) != (b[1] <= p[1])
            && a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) <= p[0]
        {
            inside = !inside;
        }
    }
    inside
}

/// A `start` feature: a fleet entry in lon/lat.
struct Start {
    at: [f64; 2],
    kind: String,
    heading: f64,
    /// The entry's `launch`, `relaunch`, `turnaround` and `lost_at`, as
    /// the feature gave them (`launch` in lon/lat).
    launch: Option<[f64; 2]>,
    relaunch: Option<bool>,
    turnaround: Option<f64>,
    lost_at: Option<f64>,
    feature: usize,
}

impl Start {
    /// A start of `kind` at `at` with nothing more said.
    fn plain(at: [f64; 2], kind: String, heading: f64, feature: usize) -> Self {
        Start {
            at,
            kind,
            heading,
            launch: None,
            relaunch: None,
            turnaround: None,
            lost_at: None,
            feature,
        }
    }
}

/// A start's `launch`: `[lon, lat]`, or the `"lon,lat"` text a KML
/// ExtendedData value gives.
fn launch(props: &JsonObject, i: usize) -> Result<Option<[f64; 2]>, MissionError> {
    let bad = || {
        feature_error(
            i,
            "properties.launch",
            "a launch point is [lon, lat] (or \"lon,lat\")",
        )
    };
    let pair: Vec<f64> = match props.get("launch") {
        None | Some(Value::Null) => return Ok(None),
        Some(Value::Array(a)) => a
            .iter()
            .map(|v| v.as_f64().ok_or_else(bad))
            .collect::<Result<_, _>>()?,
        Some(Value::String(t)) => t
            .split(',')
            .map(|v| v.trim().parse::<f64>().map_err(|_| bad()))
            .collect::<Result<_, _>>()?,
        Some(_) => return Err(bad()),
    };
    if pair.len() != 2 {
        return Err(bad());
    }
    lon_lat(&Position::from(pair), i)
        .map(Some)
        .map_err(|e| feature_error(i, "properties.launch", e.message))
}

/// A boolean property: `true`/`false`, or their text (KML).
fn flag(props: &JsonObject, i: usize, key: &str) -> Result<Option<bool>, MissionError> {
    match props.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Bool(b)) => Ok(Some(*b)),
        Some(Value::String(t)) if t == "true" || t == "false" => Ok(Some(t == "true")),
        Some(_) => Err(feature_error(
            i,
            &format!("properties.{key}"),
            "must be true or false",
        )),
    }
}

/// What the features say, in lon/lat, before projection.
#[derive(Default)]
struct Parsed {
    /// Area polygons (rings, shell first) and the feature of each.
    parts: Vec<(Vec<Vec<[f64; 2]>>, usize)>,
    /// Holes: ring, ceiling, feature.
    holes: Vec<(Vec<[f64; 2]>, Option<f64>, usize)>,
    denied: Vec<(Value, usize)>,
    blobs: Vec<([f64; 2], f64, f64, usize)>,
    segments: Vec<(Vec<[f64; 2]>, f64, usize)>,
    starts: Vec<Start>,
    landings: Vec<([f64; 2], usize)>,
    targets: Vec<([f64; 2], usize)>,
    /// The collection's `targets`: how many to draw from the prior map
    /// when no feature places one.
    drawn: Option<usize>,
    /// By source item (the `usize` above): the field an error names.
    labels: Vec<String>,
}

fn parse_feature(
    p: &mut Parsed,
    i: usize,
    f: &Feature,
    base: &Mission,
) -> Result<(), MissionError> {
    let empty = JsonObject::new();
    let props = f.properties.as_ref().unwrap_or(&empty);
    let role = props.get("role").and_then(Value::as_str).ok_or_else(|| {
        feature_error(
            i,
            "properties.role",
            format!("missing: one of {}", ROLES.join(", ")),
        )
    })?;
    if !ROLES.contains(&role) {
        return Err(feature_error(
            i,
            "properties.role",
            format!("unknown role {role:?}; known: {}", ROLES.join(", ")),
        ));
    }
    let geometry = f
        .geometry
        .as_ref()
        .map(|g| &g.value)
        .ok_or_else(|| feature_error(i, "geometry", "missing"))?;
    let wrong = |what: &str| feature_error(i, "geometry", format!("a {role} feature is {what}"));
    match (role, geometry) {
        ("area", GeometryValue::Polygon { coordinates }) => {
            p.parts.push((rings(coordinates, i)?, i))
        }
        ("area", GeometryValue::MultiPolygon { coordinates }) => {
            for poly in coordinates {
                p.parts.push((rings(poly, i)?, i));
            }
        }
        ("area", _) => return Err(wrong("a Polygon or MultiPolygon")),
        ("hole", GeometryValue::Polygon { coordinates }) if !coordinates.is_empty() => {
            let ring = rings(&coordinates[..1], i)?.remove(0);
            p.holes.push((ring, number(props, i, "ceiling")?, i));
        }
        ("hole", _) => return Err(wrong("a Polygon")),
        ("denied", g) => {
            let shape = match g {
                GeometryValue::Point { coordinates } => {
                    let radius = number(props, i, "radius")?.ok_or_else(|| {
                        feature_error(
                            i,
                            "properties.radius",
                            "a denied Point needs a radius in metres",
                        )
                    })?;
                    json!({"kind": "circle", "lon_lat": lon_lat(coordinates, i)?, "radius": radius})
                }
                GeometryValue::Polygon { coordinates } if !coordinates.is_empty() => {
                    let mut ring = rings(&coordinates[..1], i)?.remove(0);
                    ring.pop();
                    json!({"kind": "polygon", "lon_lat": ring})
                }
                _ => return Err(wrong("a Polygon or a Point with a radius")),
            };
            let mut area = json!({"shape": shape});
            if let Some(speed) = number(props, i, "speed")? {
                area["motion"] = json!({"speed": speed});
                if let Some(h) = number(props, i, "heading")? {
                    area["motion"]["heading"] = json!(h);
                }
            }
            if let Some(c) = number(props, i, "ceiling")? {
                area["ceiling"] = json!(c);
            }
            p.denied.push((area, i));
        }
        ("prior", GeometryValue::Point { coordinates }) => {
            let c = number(props, i, "c")?.ok_or_else(|| {
                feature_error(i, "properties.c", "a prior Point needs its peak c")
            })?;
            let v = number(props, i, "v")?.ok_or_else(|| {
                feature_error(
                    i,
                    "properties.v",
                    "a prior Point needs its width v in metres",
                )
            })?;
            p.blobs.push((lon_lat(coordinates, i)?, c, v, i));
        }
        ("prior", GeometryValue::Polygon { coordinates }) if !coordinates.is_empty() => {
            let poa = number(props, i, "poa")?.ok_or_else(|| {
                feature_error(
                    i,
                    "properties.poa",
                    "a prior Polygon (a segment) needs its poa",
                )
            })?;
            let mut ring = rings(&coordinates[..1], i)?.remove(0);
            ring.pop();
            p.segments.push((ring, poa, i));
        }
        ("prior", _) => return Err(wrong("a Point (with c and v) or a Polygon (with poa)")),
        ("start", GeometryValue::Point { coordinates }) => {
            let kind = match props.get("type") {
                Some(Value::String(s)) => s.clone(),
                None => base
                    .fleet
                    .first()
                    .map(|e| e.vehicle_type.clone())
                    .unwrap_or_default(),
                Some(_) => {
                    return Err(feature_error(
                        i,
                        "properties.type",
                        "must be a vehicle type's name",
                    ));
                }
            };
            if !base.vehicle_types.contains_key(&kind) {
                return Err(feature_error(
                    i,
                    "properties.type",
                    format!(
                        "unknown vehicle type {kind:?}; the base has {:?}",
                        base.vehicle_types.keys().collect::<Vec<_>>()
                    ),
                ));
            }
            let heading = number(props, i, "heading")?.unwrap_or(0.0);
            p.starts.push(Start {
                launch: launch(props, i)?,
                relaunch: flag(props, i, "relaunch")?,
                turnaround: number(props, i, "turnaround")?,
                lost_at: number(props, i, "lost_at")?,
                ..Start::plain(lon_lat(coordinates, i)?, kind, heading, i)
            });
        }
        ("start", _) => return Err(wrong("a Point")),
        ("landing", GeometryValue::Point { coordinates }) => {
            p.landings.push((lon_lat(coordinates, i)?, i))
        }
        ("landing", _) => return Err(wrong("a Point")),
        ("target", GeometryValue::Point { coordinates }) => {
            p.targets.push((lon_lat(coordinates, i)?, i))
        }
        ("target", _) => return Err(wrong("a Point")),
        // Checked above; kept total without a panic.
        (other, _) => {
            return Err(feature_error(
                i,
                "properties.role",
                format!("unknown role {other:?}"),
            ));
        }
    }
    Ok(())
}

fn geojson_mission(text: &str, base: &Mission) -> Result<Mission, MissionError> {
    collection_mission(GeoJson::from_str(text), base, "GeoJSON")
}

/// A KML document: its placemarks as features (`kml`), errors naming the
/// placemark.
fn kml_mission(text: &str, base: &Mission) -> Result<Mission, MissionError> {
    let (fc, names) = super::kml::collection(text)?;
    collection_mission(serde_json::from_value(fc), base, "KML")
        .map_err(|e| super::kml::placemark_error(e, &names))
}

fn collection_mission<E: std::fmt::Display>(
    parsed: Result<GeoJson, E>,
    base: &Mission,
    source: &str,
) -> Result<Mission, MissionError> {
    let collection = match parsed {
        Ok(GeoJson::FeatureCollection(c)) => c,
        Ok(_) => return Err(MissionError::new("type", "expected a FeatureCollection")),
        Err(e) => return Err(MissionError::new("", format!("not {source}: {e}"))),
    };
    if collection.features.len() > MAX_FEATURES {
        return Err(MissionError::new(
            "features",
            format!("more than {MAX_FEATURES} features"),
        ));
    }
    let mut p = Parsed::default();
    for (i, f) in collection.features.iter().enumerate() {
        parse_feature(&mut p, i, f, base)?;
        p.labels.push(format!("features[{i}].geometry"));
    }
    if p.parts.is_empty() {
        return Err(MissionError::new("features", "no feature with role area"));
    }
    if p.starts.is_empty() {
        return Err(MissionError::new(
            "features",
            "no feature with role start: the fleet needs its positions",
        ));
    }
    let name = collection
        .foreign_members
        .as_ref()
        .and_then(|m| m.get("name"))
        .and_then(Value::as_str)
        .unwrap_or("imported")
        .to_string();
    p.drawn = drawn_targets(collection.foreign_members.as_ref())?;
    assemble(p, &name, source, base)
}

/// The collection's `targets` member: `{"kind": "drawn", "count": n}`
/// (the only kind a collection gives this way; explicit targets are
/// features, and blobs' targets follow from the blobs).
fn drawn_targets(members: Option<&JsonObject>) -> Result<Option<usize>, MissionError> {
    let Some(t) = members.and_then(|m| m.get("targets")) else {
        return Ok(None);
    };
    let count = t
        .get("count")
        .and_then(Value::as_u64)
        .filter(|_| t.get("kind").and_then(Value::as_str) == Some("drawn"));
    match count {
        Some(n) if (1..=limits::MAX_TARGETS as u64).contains(&n) => Ok(Some(n as usize)),
        _ => Err(MissionError::new(
            "targets",
            format!(
                "a collection's targets is {{\"kind\": \"drawn\", \"count\": n}} with n in 1..={}",
                limits::MAX_TARGETS
            ),
        )),
    }
}

/// The mission of what a file said, on `base`.
fn assemble(
    mut p: Parsed,
    name: &str,
    source: &str,
    base: &Mission,
) -> Result<Mission, MissionError> {
    // Holes join the polygon that holds their first vertex.
    let mut origins: Vec<Origin> = Vec::new();
    let mut ceilings: Vec<Vec<Option<f64>>> = vec![Vec::new(); p.parts.len()];
    let mut hole_features: Vec<Vec<usize>> = vec![Vec::new(); p.parts.len()];
    for (ring, ceiling, i) in p.holes {
        let first = *ring
            .first()
            .ok_or_else(|| feature_error(i, "geometry", "an empty ring"))?;
        let k = p
            .parts
            .iter()
            .position(|(rs, _)| rs.first().is_some_and(|shell| ring_holds(shell, first)))
            .ok_or_else(|| feature_error(i, "geometry", "a hole outside every area polygon"))?;
        p.parts[k].0.push(ring);
        ceilings[k].push(ceiling);
        hole_features[k].push(i);
    }
    for (k, (_, i)) in p.parts.iter().enumerate() {
        let f = if p.parts.len() == 1 {
            "area.boundary.geometry.coordinates".to_string()
        } else {
            format!("area.boundary.geometry.coordinates[{k}]")
        };
        origins.push(Origin {
            field: format!("{f}[0]"),
            feature: *i,
            property: None,
        });
        for (h, &hf) in hole_features[k].iter().enumerate() {
            origins.push(Origin {
                field: format!("{f}[{}]", h + 1),
                feature: hf,
                property: None,
            });
        }
        origins.push(Origin {
            field: f,
            feature: *i,
            property: None,
        });
    }
    let to_positions = |rs: &[Vec<[f64; 2]>]| -> Vec<Vec<Vec<f64>>> {
        rs.iter()
            .map(|r| r.iter().map(|q| q.to_vec()).collect())
            .collect()
    };
    let geometry = if p.parts.len() == 1 {
        BoundaryGeometry::Polygon {
            coordinates: to_positions(&p.parts[0].0),
        }
    } else {
        BoundaryGeometry::MultiPolygon {
            coordinates: p.parts.iter().map(|(rs, _)| to_positions(rs)).collect(),
        }
    };
    let mut area = Area {
        width: 0.0,
        height: 0.0,
        cell: base.area.cell,
        origin: None,
        boundary: Some(Boundary {
            geometry,
            units: BoundaryUnits::Lonlat,
            hole_ceilings: ceilings.into_iter().flatten().collect(),
        }),
    };
    area.resolve()
        .map_err(|e| translate(e, &origins, &p.labels))?;
    let frame = super::geo::Frame::new(area.origin.expect("resolved"), area.width, area.height);
    let local = |q: [f64; 2], i: usize| {
        frame
            .local(q[1], q[0])
            .map_err(|e| MissionError::new(p.labels[i].clone(), e.to_string()))
    };
    let mut doc = serde_json::to_value(base).expect("a mission serialises");
    doc["name"] = json!(name);
    doc["description"] = json!(format!("imported from {source} onto {}", base.name));
    doc["area"] = serde_json::to_value(&area).expect("an area serialises");
    doc["variants"] = json!({});
    let mut priors = Vec::new();
    for (k, (q, c, v, i)) in p.blobs.iter().enumerate() {
        let (x, y) = local(*q, *i)?;
        priors.push(json!({"x": x, "y": y, "c": c, "v": v}));
        origins.push(Origin {
            field: format!("priors[{k}]"),
            feature: *i,
            property: None,
        });
    }
    doc["priors"] = json!(priors);
    let segments: Vec<Value> = p
        .segments
        .iter()
        .enumerate()
        .map(|(k, (ring, poa, i))| {
            origins.push(Origin {
                field: format!("segments[{k}]"),
                feature: *i,
                property: None,
            });
            json!({"lon_lat": ring, "poa": poa})
        })
        .collect();
    doc["segments"] = json!(segments);
    let mut denied = Vec::new();
    for (k, (mut d, i)) in p.denied.into_iter().enumerate() {
        let shape = &mut d["shape"];
        let ll: Vec<[f64; 2]> = match shape["lon_lat"].clone() {
            Value::Array(a) if a.first().is_some_and(Value::is_array) => {
                serde_json::from_value(Value::Array(a)).expect("built above")
            }
            one => vec![serde_json::from_value(one).expect("built above")],
        };
        let xy: Vec<[f64; 2]> = ll
            .iter()
            .map(|&q| local(q, i).map(|(x, y)| [x, y]))
            .collect::<Result<_, _>>()?;
        shape.as_object_mut().expect("an object").remove("lon_lat");
        if shape["kind"] == "circle" {
            shape["x"] = json!(xy[0][0]);
            shape["y"] = json!(xy[0][1]);
        } else {
            shape["points"] = json!(xy);
        }
        denied.push(d);
        origins.push(Origin {
            field: format!("denied_areas[{k}]"),
            feature: i,
            property: None,
        });
    }
    doc["denied_areas"] = json!(denied);
    let mut fleet = Vec::new();
    for (k, s) in p.starts.iter().enumerate() {
        let (x, y) = local(s.at, s.feature)?;
        let mut e = json!({"type": s.kind, "x": x, "y": y, "heading": s.heading});
        if let Some(q) = s.launch {
            let (x, y) = frame
                .local(q[1], q[0])
                .map_err(|err| feature_error(s.feature, "properties.launch", err.to_string()))?;
            e["launch"] = json!({"x": x, "y": y});
        }
        if let Some(r) = s.relaunch {
            e["relaunch"] = json!(r);
        }
        if let Some(t) = s.turnaround {
            e["turnaround"] = json!(t);
        }
        if let Some(t) = s.lost_at {
            e["lost_at"] = json!(t);
        }
        fleet.push(e);
        // The entry's own fields name the property they came from; the
        // rest of it, the feature's geometry.
        for key in ["launch", "relaunch", "turnaround", "lost_at"] {
            origins.push(Origin {
                field: format!("fleet[{k}].{key}"),
                feature: s.feature,
                property: Some(key),
            });
        }
        origins.push(Origin {
            field: format!("fleet[{k}]"),
            feature: s.feature,
            property: None,
        });
    }
    doc["fleet"] = json!(fleet);
    // Landing sites are the features' own: none given, none kept (the
    // base's are in the base's frame, not this area's).
    let mut landings = Vec::new();
    for (k, (q, i)) in p.landings.iter().enumerate() {
        let (x, y) = local(*q, *i)?;
        landings.push(json!({"x": x, "y": y}));
        origins.push(Origin {
            field: format!("landing_sites[{k}]"),
            feature: *i,
            property: None,
        });
    }
    // What is wrong with them all (too many, no battery to land) is said
    // at the first.
    if let Some((_, i)) = p.landings.first() {
        origins.push(Origin {
            field: "landing_sites".into(),
            feature: *i,
            property: None,
        });
    }
    doc["landing_sites"] = json!(landings);
    if let (true, Some(count)) = (p.targets.is_empty(), p.drawn) {
        doc["targets"] = json!({"kind": "drawn", "count": count});
    } else if p.targets.is_empty() && !p.blobs.is_empty() {
        doc["targets"] = json!({"kind": "from_priors"});
    } else if p.targets.is_empty() {
        // Nothing to draw targets from: a search with no true target (its
        // coverage and uncertainty still tell).
        doc["targets"] = json!({"kind": "explicit", "positions": []});
    } else {
        let mut positions = Vec::new();
        for (k, (q, i)) in p.targets.iter().enumerate() {
            let (x, y) = local(*q, *i)?;
            positions.push(json!({"x": x, "y": y}));
            origins.push(Origin {
                field: format!("targets.positions[{k}]"),
                feature: *i,
                property: None,
            });
        }
        doc["targets"] = json!({"kind": "explicit", "positions": positions});
    }
    let mission = from_value(doc).map_err(|e| translate(e, &origins, &p.labels))?;
    mission
        .validate()
        .map_err(|e| translate(e, &origins, &p.labels))?;
    Ok(mission)
}

/// The feature a mission error's field came from, when it came from one:
/// `features[i].geometry` (or `.properties...` for a property), the
/// mission's own words after it.
fn translate(e: MissionError, origins: &[Origin], labels: &[String]) -> MissionError {
    let hit = origins.iter().find(|o| {
        e.field == o.field
            || e.field.starts_with(&format!("{}.", o.field))
            || e.field.starts_with(&format!("{}[", o.field))
            || e.field.starts_with(&format!("{}:", o.field))
    });
    match hit {
        Some(o) => {
            let label = &labels[o.feature];
            let field = match (o.property, label.strip_suffix(".geometry")) {
                (Some(key), Some(feature)) => format!("{feature}.properties.{key}"),
                _ => label.clone(),
            };
            MissionError::new(field, format!("{} ({})", e.message, e.field))
        }
        None => e,
    }
}

/// A QGroundControl `.plan` (its JSON), as much as a search needs.
#[derive(serde::Deserialize)]
struct PlanFile {
    #[serde(rename = "fileType")]
    file_type: String,
    #[serde(rename = "geoFence", default)]
    geo_fence: Option<GeoFence>,
    #[serde(default)]
    mission: Option<PlanItems>,
}

#[derive(serde::Deserialize)]
struct GeoFence {
    #[serde(default)]
    polygons: Vec<FencePolygon>,
    #[serde(default)]
    circles: Vec<FenceCircle>,
}

#[derive(serde::Deserialize)]
struct FencePolygon {
    inclusion: bool,
    /// `[lat, lon]` vertices, not closed.
    polygon: Vec<Vec<f64>>,
}

#[derive(serde::Deserialize)]
struct FenceCircle {
    inclusion: bool,
    circle: Circle,
}

#[derive(serde::Deserialize)]
struct Circle {
    center: Vec<f64>,
    radius: f64,
}

#[derive(serde::Deserialize)]
struct PlanItems {
    #[serde(rename = "plannedHomePosition", default)]
    home: Option<Vec<f64>>,
    #[serde(default)]
    items: Vec<Value>,
}

/// `[lat, lon, ...]` (the `.plan` order) to `[lon, lat]`, checked.
fn plan_point(p: &[f64], field: &str) -> Result<[f64; 2], MissionError> {
    if p.len() < 2 {
        return Err(MissionError::new(
            field,
            "a position is [lat, lon] or [lat, lon, alt]",
        ));
    }
    let position = Position::from(vec![p[1], p[0]]);
    lon_lat(&position, 0).map_err(|e| MissionError::new(field, e.message))
}

fn plan_ring(points: &[Vec<f64>], field: &str) -> Result<Vec<[f64; 2]>, MissionError> {
    if points.len() < 3 {
        return Err(MissionError::new(
            field,
            "a polygon needs at least 3 vertices",
        ));
    }
    let mut ring: Vec<[f64; 2]> = points
        .iter()
        .enumerate()
        .map(|(k, p)| plan_point(p, &format!("{field}[{k}]")))
        .collect::<Result<_, _>>()?;
    ring.push(ring[0]);
    Ok(ring)
}

/// A QGroundControl plan: the inclusion geofence polygons are the area
/// (else the polygon of the first Survey complex item), exclusion
/// polygons and circles are denied areas (all altitudes), and the planned
/// home position is the fleet's start: the base's fleet, in its order and
/// types, 10 m apart eastwards from home.
fn plan_mission(text: &str, base: &Mission) -> Result<Mission, MissionError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let plan: PlanFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { String::new() } else { path };
        MissionError::new(
            field,
            format!("not a QGroundControl plan: {}", e.into_inner()),
        )
    })?;
    if plan.file_type != "Plan" {
        return Err(MissionError::new(
            "fileType",
            "a QGroundControl plan says \"Plan\"",
        ));
    }
    let mut p = Parsed::default();
    let label = |p: &mut Parsed, field: String| {
        p.labels.push(field);
        p.labels.len() - 1
    };
    let fence = plan.geo_fence.unwrap_or(GeoFence {
        polygons: Vec::new(),
        circles: Vec::new(),
    });
    if fence.polygons.len() + fence.circles.len() > MAX_FEATURES {
        return Err(MissionError::new(
            "geoFence",
            format!("more than {MAX_FEATURES} fences"),
        ));
    }
    for (k, f) in fence.polygons.iter().enumerate() {
        let field = format!("geoFence.polygons[{k}].polygon");
        let ring = plan_ring(&f.polygon, &field)?;
        let i = label(&mut p, field);
        if f.inclusion {
            p.parts.push((vec![ring], i));
        } else {
            let mut open = ring;
            open.pop();
            p.denied
                .push((json!({"shape": {"kind": "polygon", "lon_lat": open}}), i));
        }
    }
    for (k, c) in fence.circles.iter().enumerate() {
        let field = format!("geoFence.circles[{k}].circle");
        let centre = plan_point(&c.circle.center, &format!("{field}.center"))?;
        if c.inclusion {
            return Err(MissionError::new(
                format!("geoFence.circles[{k}].inclusion"),
                "an inclusion circle is not an area uavsearch searches; draw the area as a polygon",
            ));
        }
        let i = label(&mut p, field);
        p.denied.push((
            json!({"shape": {"kind": "circle", "lon_lat": centre, "radius": c.circle.radius}}),
            i,
        ));
    }
    let items = plan
        .mission
        .as_ref()
        .map_or(&[][..], |m| m.items.as_slice());
    if p.parts.is_empty() {
        let survey = items
            .iter()
            .enumerate()
            .find(|(_, it)| it["type"] == "ComplexItem" && it["complexItemType"] == "survey");
        let Some((k, it)) = survey else {
            return Err(MissionError::new(
                "geoFence.polygons",
                "no inclusion polygon and no Survey item: the plan has no area",
            ));
        };
        let field = format!("mission.items[{k}].polygon");
        let points: Vec<Vec<f64>> = serde_json::from_value(it["polygon"].clone()).map_err(|e| {
            MissionError::new(
                field.clone(),
                format!("a survey polygon is [[lat, lon], ...]: {e}"),
            )
        })?;
        let ring = plan_ring(&points, &field)?;
        let i = label(&mut p, field);
        p.parts.push((vec![ring], i));
    }
    let home_field = "mission.plannedHomePosition".to_string();
    let home = plan
        .mission
        .as_ref()
        .and_then(|m| m.home.as_deref())
        .ok_or_else(|| {
            MissionError::new(
                home_field.clone(),
                "the plan has no planned home position: the fleet needs its start",
            )
        })?;
    let home = plan_point(home, &home_field)?;
    // 10 m east per vehicle: degrees of longitude at the home's latitude.
    let step = 10.0 / (111_320.0 * home[1].to_radians().cos().max(1e-6));
    for (k, e) in base.fleet.iter().enumerate() {
        let i = label(&mut p, home_field.clone());
        // The entry's battery and loss, not its launch point (in the
        // base's frame): it lands where it starts.
        p.starts.push(Start {
            relaunch: e.relaunch,
            turnaround: e.turnaround,
            lost_at: e.lost_at,
            ..Start::plain(
                [home[0] + k as f64 * step, home[1]],
                e.vehicle_type.clone(),
                e.heading,
                i,
            )
        });
    }
    assemble(p, "imported plan", "a QGroundControl plan", base)
}
