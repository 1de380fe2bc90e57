//! An area of any shape (issue 12, model spec 1): `area.boundary`, a
//! GeoJSON `Polygon` or `MultiPolygon` (RFC 7946 geometry) in WGS84
//! lon/lat, or in the local metres of the rectangle when `units` is
//! `"metres"`.
//!
//! ```json
//! "area": {
//!   "cell": 10,
//!   "boundary": {
//!     "geometry": {"type": "Polygon", "coordinates": [[[lon, lat], ...], [[...hole...]]]},
//!     "hole_ceilings": [null, 120]
//!   }
//! }
//! ```
//!
//! A geographic boundary fixes the rectangle: when `width`, `height` and
//! `origin` are not given, parsing sets them (`Mission::resolve_area`) to
//! the boundary's bounding box in the area's transverse Mercator frame
//! (`geo::Frame`, centred on the boundary's lon/lat box). A document that
//! gives them (as one written back by the service does) keeps them, and
//! validation checks that the boundary lies in that rectangle. Inner
//! rings are holes; `hole_ceilings[k]` is the ceiling of the `k`-th hole
//! counted over the polygons in order (absent or `null`: no vehicle may
//! fly over it). Validity (closed rings, no self-intersection, holes in
//! their shell) is checked by `geo`'s OGC validation in local metres.

use geo::{Coord, LineString, MultiPolygon, Polygon, Validation};
use serde::{Deserialize, Serialize};

use super::validate::{finite, positive};
use super::{Area, GeoOrigin, Mission, MissionError, geo as frame};
use crate::engine::area::{MAX_HOLES, Outline, Part};
use crate::engine::grid::Grid;

/// Most segments of a mission.
pub const MAX_SEGMENTS: usize = 256;
/// Most vertices of one segment.
pub const MAX_SEGMENT_POINTS: usize = 2_000;

/// A search segment (land and maritime SAR's unit of prior knowledge): a
/// simple polygon and the probability that the target is in it, spread
/// uniformly over its searched cells (`engine::belief::added_map`
/// says how overlapping segments add and how the map is scaled).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Vertices `[x, y]` in local metres, not closed (as a denied area's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
    /// Or vertices `[lon, lat]` (WGS84, the mission's projection).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_lat: Option<Vec<[f64; 2]>>,
    /// Probability of area, in [0, 1].
    pub poa: f64,
}

/// Most vertices over every ring of a boundary.
pub const MAX_BOUNDARY_VERTICES: usize = 20_000;
/// Most polygons of a multipolygon.
pub const MAX_BOUNDARY_PARTS: usize = 64;

/// The outline of an area that is not the whole rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    pub geometry: BoundaryGeometry,
    /// `lonlat` (WGS84 degrees, the default) or `metres` (the local frame).
    #[serde(default, skip_serializing_if = "BoundaryUnits::is_lon_lat")]
    pub units: BoundaryUnits,
    /// Per hole, in order over the polygons: the ceiling above which it
    /// may be flown over, metres (`null` or absent: never).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hole_ceilings: Vec<Option<f64>>,
}

/// A GeoJSON geometry: positions `[x, y]` (or `[lon, lat]`, an optional
/// third value, the altitude, is ignored), rings closed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type")]
pub enum BoundaryGeometry {
    Polygon {
        coordinates: Vec<Vec<Vec<f64>>>,
    },
    MultiPolygon {
        coordinates: Vec<Vec<Vec<Vec<f64>>>>,
    },
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryUnits {
    #[default]
    Lonlat,
    Metres,
}

impl BoundaryUnits {
    fn is_lon_lat(&self) -> bool {
        *self == BoundaryUnits::Lonlat
    }
}

/// The polygons of a geometry, each a list of rings, with the field path
/// of each ring.
fn polygons(g: &BoundaryGeometry) -> Vec<(String, &[Vec<Vec<f64>>])> {
    const F: &str = "area.boundary.geometry.coordinates";
    match g {
        BoundaryGeometry::Polygon { coordinates } => vec![(F.to_string(), coordinates.as_slice())],
        BoundaryGeometry::MultiPolygon { coordinates } => coordinates
            .iter()
            .enumerate()
            .map(|(k, p)| (format!("{F}[{k}]"), p.as_slice()))
            .collect(),
    }
}

impl Boundary {
    /// Checks the shape of the document (counts, positions, closed rings,
    /// coordinate ranges) before anything is projected.
    fn check_positions(&self) -> Result<(), MissionError> {
        let parts = polygons(&self.geometry);
        if parts.is_empty() {
            return Err(MissionError::new(
                "area.boundary.geometry.coordinates",
                "a MultiPolygon needs at least one polygon",
            ));
        }
        if parts.len() > MAX_BOUNDARY_PARTS {
            return Err(MissionError::new(
                "area.boundary.geometry.coordinates",
                format!("more than {MAX_BOUNDARY_PARTS} polygons"),
            ));
        }
        let mut vertices = 0;
        let mut holes = 0;
        for (f, rings) in &parts {
            if rings.is_empty() {
                return Err(MissionError::new(
                    f.clone(),
                    "a polygon needs its outer ring",
                ));
            }
            holes += rings.len() - 1;
            for (r, ring) in rings.iter().enumerate() {
                let f = format!("{f}[{r}]");
                vertices += ring.len();
                if vertices > MAX_BOUNDARY_VERTICES {
                    return Err(MissionError::new(
                        f,
                        format!("the boundary has more than {MAX_BOUNDARY_VERTICES} positions"),
                    ));
                }
                if ring.len() < 4 {
                    return Err(MissionError::new(
                        f,
                        "a ring needs at least 4 positions (3 corners and the first again)",
                    ));
                }
                for (k, p) in ring.iter().enumerate() {
                    let f = format!("{f}[{k}]");
                    if !(2..=3).contains(&p.len()) {
                        return Err(MissionError::new(f, "a position is [x, y] or [x, y, z]"));
                    }
                    finite(&format!("{f}[0]"), p[0])?;
                    finite(&format!("{f}[1]"), p[1])?;
                    if self.units == BoundaryUnits::Lonlat {
                        if !(-180.0..=180.0).contains(&p[0]) {
                            return Err(MissionError::new(
                                format!("{f}[0]"),
                                format!("longitude {} is outside [-180, 180]", p[0]),
                            ));
                        }
                        if !(-85.0..=85.0).contains(&p[1]) {
                            return Err(MissionError::new(
                                format!("{f}[1]"),
                                format!("latitude {} is outside [-85, 85]", p[1]),
                            ));
                        }
                    }
                }
                if ring[0][..2] != ring[ring.len() - 1][..2] {
                    return Err(MissionError::new(
                        f,
                        "a ring must be closed: its last position repeats its first (RFC 7946)",
                    ));
                }
            }
        }
        if holes > MAX_HOLES {
            return Err(MissionError::new(
                "area.boundary.geometry.coordinates",
                format!("more than {MAX_HOLES} holes"),
            ));
        }
        if self.hole_ceilings.len() > holes {
            return Err(MissionError::new(
                "area.boundary.hole_ceilings",
                format!("{} ceilings for {holes} holes", self.hole_ceilings.len()),
            ));
        }
        for (k, c) in self.hole_ceilings.iter().enumerate() {
            if let Some(c) = c {
                positive(&format!("area.boundary.hole_ceilings[{k}]"), *c)?;
            }
        }
        Ok(())
    }
}

/// The lon/lat bounding box of a geographic boundary:
/// `(lon_min, lat_min, lon_max, lat_max)`.
fn lon_lat_box(g: &BoundaryGeometry) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for (_, rings) in polygons(g) {
        for p in rings.iter().flatten() {
            b = (b.0.min(p[0]), b.1.min(p[1]), b.2.max(p[0]), b.3.max(p[1]));
        }
    }
    b
}

impl Mission {
    /// Fills in the rectangle of a geographic boundary that does not give
    /// it (module docs). Called by parsing, before validation.
    pub(super) fn resolve_area(&mut self) -> Result<(), MissionError> {
        self.area.resolve()
    }
}

impl Area {
    /// [`Mission::resolve_area`] of this area.
    pub(super) fn resolve(&mut self) -> Result<(), MissionError> {
        let Some(b) = &self.boundary else {
            return Ok(());
        };
        b.check_positions()?;
        if b.units != BoundaryUnits::Lonlat {
            return Ok(());
        }
        let given = (self.width != 0.0, self.height != 0.0, self.origin.is_some());
        match given {
            (false, false, false) => {}
            (true, true, true) => return Ok(()),
            _ => {
                return Err(MissionError::new(
                    "area",
                    "a boundary in lon/lat gives width, height and origin all or none \
                     (none: they are its bounding box)",
                ));
            }
        }
        let (lon0, lat0, lon1, lat1) = lon_lat_box(&b.geometry);
        // A provisional frame centred on the lon/lat box.
        let k = 111_320.0;
        let w0 = (lon1 - lon0) * k * ((lat0 + lat1) / 2.0).to_radians().cos();
        let h0 = (lat1 - lat0) * k;
        let f0 = frame::Frame::new(
            GeoOrigin {
                lat: lat0,
                lon: lon0,
            },
            w0,
            h0,
        );
        let mut bx = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for (field, rings) in polygons(&b.geometry) {
            for p in rings.iter().flatten() {
                let (x, y) = f0.local(p[1], p[0]).map_err(|e| {
                    MissionError::new(
                        field.clone(),
                        format!("{e}: the area spans too much of the globe"),
                    )
                })?;
                bx = (bx.0.min(x), bx.1.min(y), bx.2.max(x), bx.3.max(y));
            }
        }
        let [lon, lat] = f0.lon_lat(bx.0, bx.1);
        self.origin = Some(GeoOrigin { lat, lon });
        self.width = bx.2 - bx.0;
        self.height = bx.3 - bx.1;
        Ok(())
    }
}

impl Mission {
    /// The boundary's rings in local metres: by polygon, shell first.
    fn local_rings(&self, b: &Boundary) -> Result<Vec<Vec<Vec<[f64; 2]>>>, MissionError> {
        let f = (b.units == BoundaryUnits::Lonlat).then(|| self.frame());
        polygons(&b.geometry)
            .into_iter()
            .map(|(field, rings)| {
                rings
                    .iter()
                    .map(|ring| {
                        // The closing position is implicit in the engine.
                        ring[..ring.len() - 1]
                            .iter()
                            .map(|p| match &f {
                                None => Ok([p[0], p[1]]),
                                Some(f) => f
                                    .local(p[1], p[0])
                                    .map(|(x, y)| [x, y])
                                    .map_err(|e| MissionError::new(field.clone(), e.to_string())),
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect()
    }

    /// Validates the boundary of a resolved area: it lies in the
    /// rectangle, it is a valid (multi)polygon, it searches some cells,
    /// and the mission uses nothing that does not yet know outlines.
    /// Returns the outline it checked (`None`: the whole rectangle).
    pub(super) fn check_boundary(&self) -> Result<Option<Outline>, MissionError> {
        let Some(b) = &self.area.boundary else {
            return Ok(None);
        };
        b.check_positions()?;
        let rings = self.local_rings(b)?;
        let (w, h) = (self.area.width, self.area.height);
        let tol = 1.0 + 1e-6 * w.max(h);
        for ((field, _), polygon) in polygons(&b.geometry).iter().zip(&rings) {
            for (r, ring) in polygon.iter().enumerate() {
                for (k, p) in ring.iter().enumerate() {
                    if p[0] < -tol || p[1] < -tol || p[0] > w + tol || p[1] > h + tol {
                        return Err(MissionError::new(
                            format!("{field}[{r}][{k}]"),
                            format!(
                                "lies at ({:.1}, {:.1}) m, outside the {w} x {h} m area",
                                p[0], p[1]
                            ),
                        ));
                    }
                }
            }
            let poly = Polygon::new(
                line_string(&polygon[0]),
                polygon[1..].iter().map(|r| line_string(r)).collect(),
            );
            if let Err(e) = poly.check_validation() {
                return Err(MissionError::new(
                    field.clone(),
                    format!("not a valid polygon: {e}"),
                ));
            }
        }
        if rings.len() > 1 {
            let multi = MultiPolygon::new(
                rings
                    .iter()
                    .map(|p| {
                        Polygon::new(
                            line_string(&p[0]),
                            p[1..].iter().map(|r| line_string(r)).collect(),
                        )
                    })
                    .collect(),
            );
            if let Err(e) = multi.check_validation() {
                return Err(MissionError::new(
                    "area.boundary.geometry.coordinates",
                    format!("not a valid multipolygon: {e}"),
                ));
            }
        }
        let outline = outline_of(b, rings);
        let grid = Grid::new(w, h, self.area.cell);
        let searched = crate::engine::area::AreaMask::new(&grid, &outline).searched_cells();
        if searched == 0 {
            return Err(MissionError::new(
                "area.boundary",
                format!("holds no cell centre of {} m cells", self.area.cell),
            ));
        }
        // Where the vehicles start and land, and the true targets.
        for (i, e) in self.fleet.iter().enumerate() {
            let alt = self.vehicle_types[&e.vehicle_type].altitude;
            let launch = e.launch.map(|p| (p.x, p.y));
            for (f, p) in [
                (format!("fleet[{i}]"), Some((e.x, e.y))),
                (format!("fleet[{i}].launch"), launch),
            ] {
                let Some((x, y)) = p else { continue };
                if !outline.flies(&grid, x, y, alt) {
                    return Err(MissionError::new(
                        f,
                        format!(
                            "({x:.1}, {y:.1}) m is outside the area's boundary or in a hole it may not fly over"
                        ),
                    ));
                }
            }
        }
        for (k, p) in self.landing_sites.iter().enumerate() {
            let barred = self.vehicle_types.iter().find(|(_, t)| {
                t.endurance.is_some() && !outline.flies(&grid, p.x, p.y, t.altitude)
            });
            if let Some((name, _)) = barred {
                return Err(MissionError::new(
                    format!("landing_sites[{k}]"),
                    format!(
                        "({:.1}, {:.1}) m is outside the area's boundary or in a hole vehicle type {name:?} may not fly over",
                        p.x, p.y
                    ),
                ));
            }
        }
        if let super::Targets::Explicit { positions } = &self.targets {
            for (i, p) in positions.iter().enumerate() {
                if !outline.searches(&grid, p.x, p.y) {
                    return Err(MissionError::new(
                        format!("targets.positions[{i}]"),
                        format!(
                            "({:.1}, {:.1}) m is outside the area's boundary or in a hole",
                            p.x, p.y
                        ),
                    ));
                }
            }
        }
        Ok(Some(outline))
    }

    /// The segments' rings in local metres, with their POA (validated
    /// missions only).
    pub(super) fn segment_rings(&self) -> Vec<(Vec<[f64; 2]>, f64)> {
        let f = self.frame();
        self.segments
            .iter()
            .map(|s| {
                let ring = match (&s.points, &s.lon_lat) {
                    (Some(p), _) => p.clone(),
                    (None, Some(ll)) => ll
                        .iter()
                        .map(|p| f.local(p[1], p[0]).map_or([f64::NAN; 2], |(x, y)| [x, y]))
                        .collect(),
                    (None, None) => Vec::new(),
                };
                (ring, s.poa)
            })
            .collect()
    }

    /// Validates the segments: one vertex list each, 3 to
    /// [`MAX_SEGMENT_POINTS`] vertices inside the rectangle, a valid simple
    /// polygon, POA in [0, 1], some searched cell; `segment_peak` in (0, 1).
    pub(super) fn check_segments(&self, outline: Option<&Outline>) -> Result<(), MissionError> {
        if self.segments.len() > MAX_SEGMENTS {
            return Err(MissionError::new(
                "segments",
                format!("more than {MAX_SEGMENTS} segments"),
            ));
        }
        super::validate::within("segment_peak", self.segment_peak, 1e-6, 1.0 - 1e-6)?;
        if self.segments.is_empty() {
            return Ok(());
        }
        for (i, s) in self.segments.iter().enumerate() {
            let f = format!("segments[{i}]");
            super::validate::within(&format!("{f}.poa"), s.poa, 0.0, 1.0)?;
            let (key, given) = match (&s.points, &s.lon_lat) {
                (Some(p), None) => ("points", p),
                (None, Some(p)) => ("lon_lat", p),
                _ => {
                    return Err(MissionError::new(
                        f,
                        "give the vertices as exactly one of points ([x, y] metres) or lon_lat",
                    ));
                }
            };
            if key == "lon_lat" && self.area.origin.is_none() {
                return Err(MissionError::new(
                    format!("{f}.lon_lat"),
                    "lon/lat vertices need the area's origin (or a lon/lat boundary)",
                ));
            }
            if !(3..=MAX_SEGMENT_POINTS).contains(&given.len()) {
                return Err(MissionError::new(
                    format!("{f}.{key}"),
                    format!("a segment has 3 to {MAX_SEGMENT_POINTS} vertices"),
                ));
            }
            for (k, p) in given.iter().enumerate() {
                finite(&format!("{f}.{key}[{k}][0]"), p[0])?;
                finite(&format!("{f}.{key}[{k}][1]"), p[1])?;
                if key == "lon_lat"
                    && !((-180.0..=180.0).contains(&p[0]) && (-85.0..=85.0).contains(&p[1]))
                {
                    return Err(MissionError::new(
                        format!("{f}.{key}[{k}]"),
                        "lon must lie in [-180, 180] and lat in [-85, 85]",
                    ));
                }
            }
        }
        let (w, h) = (self.area.width, self.area.height);
        let grid = Grid::new(w, h, self.area.cell);
        for (i, (ring, _)) in self.segment_rings().iter().enumerate() {
            let f = format!("segments[{i}]");
            for (k, p) in ring.iter().enumerate() {
                if !(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= w && p[1] <= h) {
                    return Err(MissionError::new(
                        format!("{f}: vertex {k}"),
                        format!(
                            "lies at ({:.1}, {:.1}) m, outside the {w} x {h} m area",
                            p[0], p[1]
                        ),
                    ));
                }
            }
            if let Err(e) = Polygon::new(line_string(ring), vec![]).check_validation() {
                return Err(MissionError::new(f, format!("not a valid polygon: {e}")));
            }
            let cells = crate::engine::area::cells_in(&grid, ring);
            let searched = cells.iter().any(|&c| {
                outline.is_none_or(|o| {
                    let (x, y) = grid.centre_of_index(c);
                    o.searches(&grid, x, y)
                })
            });
            if !searched {
                return Err(MissionError::new(
                    f,
                    "holds no searched cell centre: its probability would be lost",
                ));
            }
        }
        Ok(())
    }

    /// The engine's outline of the area (`None`: the whole rectangle).
    /// Validated missions only.
    pub fn outline(&self) -> Option<Outline> {
        let b = self.area.boundary.as_ref()?;
        let rings = self.local_rings(b).ok()?;
        Some(outline_of(b, rings))
    }
}

/// The engine's outline of a boundary's local rings (by polygon, shell
/// first), each hole with its ceiling.
fn outline_of(b: &Boundary, rings: Vec<Vec<Vec<[f64; 2]>>>) -> Outline {
    let mut ceilings = b
        .hole_ceilings
        .iter()
        .copied()
        .chain(std::iter::repeat(None));
    Outline {
        parts: rings
            .into_iter()
            .map(|mut p| {
                let shell = p.remove(0);
                Part {
                    shell,
                    holes: p
                        .into_iter()
                        .map(|ring| crate::engine::area::Hole {
                            ring,
                            ceiling: ceilings.next().flatten(),
                        })
                        .collect(),
                }
            })
            .collect(),
    }
}

fn line_string(ring: &[[f64; 2]]) -> LineString {
    LineString::new(ring.iter().map(|p| Coord { x: p[0], y: p[1] }).collect())
}

/// The document's field of a JSON pointer (`/fleet/2/launch` is
/// `fleet[2].launch`).
fn field_of(pointer: &str) -> String {
    let mut f = String::new();
    for part in pointer.split('/').skip(1) {
        if part.parse::<usize>().is_ok() {
            f.push_str(&format!("[{part}]"));
        } else {
            if !f.is_empty() {
                f.push('.');
            }
            f.push_str(part);
        }
    }
    f
}

/// True when a position object gives `lon` or `lat`.
fn gives_lon_lat(v: &serde_json::Value) -> bool {
    v.get("lon").is_some() || v.get("lat").is_some()
}

/// Positions given as `lon`/`lat` (WGS84 degrees) instead of `x`/`y`:
/// priors, fleet starts and launches, explicit targets, circle centres;
/// polygon denied areas as `lon_lat` instead of `points`. Each is
/// projected into the area's frame (its origin given, or set by a lon/lat
/// boundary) and written back as `x`/`y` (or `points`), so the parsed
/// mission, and the document the service stores, is in metres. Works on
/// the document before it is deserialised; true when it changed one.
pub(super) fn resolve_positions(doc: &mut serde_json::Value) -> Result<bool, MissionError> {
    let mut points: Vec<String> = Vec::new();
    let mut rings: Vec<String> = Vec::new();
    // The arrays are as long as the document (at most 1 MiB) allows;
    // validation bounds them afterwards.
    let each = |doc: &serde_json::Value, key: &str| {
        0..doc
            .pointer(key)
            .and_then(|v| v.as_array())
            .map_or(0, |a| a.len())
    };
    for i in each(doc, "/priors") {
        points.push(format!("/priors/{i}"));
    }
    for i in each(doc, "/fleet") {
        points.push(format!("/fleet/{i}"));
        points.push(format!("/fleet/{i}/launch"));
    }
    for i in each(doc, "/landing_sites") {
        points.push(format!("/landing_sites/{i}"));
    }
    for i in each(doc, "/targets/positions") {
        points.push(format!("/targets/positions/{i}"));
    }
    for i in each(doc, "/denied_areas") {
        points.push(format!("/denied_areas/{i}/shape"));
        rings.push(format!("/denied_areas/{i}/shape"));
    }
    points.retain(|p| doc.pointer(p).is_some_and(gives_lon_lat));
    rings.retain(|p| doc.pointer(p).is_some_and(|v| v.get("lon_lat").is_some()));
    let Some(first) = points.first().or(rings.first()) else {
        return Ok(false);
    };
    let first = field_of(first);
    let mut area: Area = serde_path_to_error::deserialize(
        doc.get("area").cloned().unwrap_or(serde_json::Value::Null),
    )
    .map_err(|e| MissionError::new(format!("area.{}", e.path()), e.into_inner().to_string()))?;
    area.resolve()?;
    let Some(origin) = area.origin else {
        return Err(MissionError::new(
            first,
            "lon/lat positions need the area's origin (or a lon/lat boundary)",
        ));
    };
    let f = frame::Frame::new(origin, area.width, area.height);
    let project = |field: &str, lon: &serde_json::Value, lat: &serde_json::Value| {
        let (Some(lon), Some(lat)) = (lon.as_f64(), lat.as_f64()) else {
            return Err(MissionError::new(
                field,
                "lon and lat are numbers, both given",
            ));
        };
        if !((-180.0..=180.0).contains(&lon) && (-85.0..=85.0).contains(&lat)) {
            return Err(MissionError::new(
                field,
                format!("lon {lon}, lat {lat}: lon must lie in [-180, 180] and lat in [-85, 85]"),
            ));
        }
        f.local(lat, lon)
            .map_err(|e| MissionError::new(field, e.to_string()))
    };
    for p in &points {
        let field = field_of(p);
        let obj = doc
            .pointer_mut(p)
            .and_then(|v| v.as_object_mut())
            .ok_or_else(|| MissionError::new(field.clone(), "a position is an object"))?;
        if obj.contains_key("x") || obj.contains_key("y") {
            return Err(MissionError::new(
                field,
                "give x and y, or lon and lat, not both",
            ));
        }
        let lon = obj.remove("lon").unwrap_or_default();
        let lat = obj.remove("lat").unwrap_or_default();
        let (x, y) = project(&field, &lon, &lat)?;
        obj.insert("x".into(), x.into());
        obj.insert("y".into(), y.into());
    }
    for p in &rings {
        let field = field_of(p);
        let obj = doc
            .pointer_mut(p)
            .and_then(|v| v.as_object_mut())
            .ok_or_else(|| MissionError::new(field.clone(), "a shape is an object"))?;
        if obj.contains_key("points") {
            return Err(MissionError::new(field, "give points or lon_lat, not both"));
        }
        let ll = obj.remove("lon_lat").unwrap_or_default();
        let ll = ll.as_array().ok_or_else(|| {
            MissionError::new(format!("{field}.lon_lat"), "vertices [[lon, lat], ...]")
        })?;
        let mut xy = Vec::with_capacity(ll.len().min(super::limits::MAX_POLYGON_POINTS + 1));
        for (k, v) in ll
            .iter()
            .enumerate()
            .take(super::limits::MAX_POLYGON_POINTS + 1)
        {
            let pair = v.as_array().filter(|a| a.len() == 2).ok_or_else(|| {
                MissionError::new(format!("{field}.lon_lat[{k}]"), "a vertex is [lon, lat]")
            })?;
            let (x, y) = project(&format!("{field}.lon_lat[{k}]"), &pair[0], &pair[1])?;
            xy.push(serde_json::json!([x, y]));
        }
        obj.insert("points".into(), serde_json::Value::Array(xy));
    }
    Ok(true)
}
