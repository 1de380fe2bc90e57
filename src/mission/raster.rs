//! Raster priors (issue 12, model spec 2): a probability grid from another
//! tool, as a GeoTIFF (EPSG:4326) or an Esri ASCII grid, carried in the
//! mission document as the file itself.
//!
//! ```json
//! "raster": {"format": "geotiff", "data": "<the file, base64>"}
//! "raster": {"format": "ascii", "data": "ncols 40\nnrows 30\n...", "units": "lonlat"}
//! ```
//!
//! Each raster cell's value is the probability mass the other tool put
//! there (nodata and zero: none). [`Mission::raster_mass`] resamples it
//! onto the mission grid **preserving mass**: a raster cell's mass is
//! shared equally by the mission cells whose centres lie in it, and a
//! raster cell that holds no mission cell's centre (a raster finer than
//! the grid) gives its mass to the mission cell that holds its own
//! centre. Every raster cell over the grid is counted exactly once, so
//! the resampled total is the raster's total over the grid (to rounding).
//! Geographic rasters are placed by the mission's projection (`geo`),
//! interpolated over a lattice of every eighth node (the projection is
//! smooth: under a micrometre off over 100 m spans). Mass that falls on
//! unsearched cells (outside an outlined area or in a hole) is dropped
//! with those cells. Like segments, the map is relative: the engine
//! scales it so that the densest searched cell gets `peak`
//! (`engine::belief::added_map`).
//!
//! [`geotiff`] writes the other way: a map of the mission grid as a
//! float32 GeoTIFF in the mission's own transverse Mercator frame, which
//! GDAL reads with the grid's exact extent.

use std::io::Cursor;

use serde::{Deserialize, Serialize};
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;

use super::outline::BoundaryUnits;
use super::{Mission, MissionError, defaults};
use crate::engine::area::Outline;
use crate::engine::grid::Grid;

/// Most cells of a raster prior (the grid's own limit, twice over).
pub const MAX_RASTER_CELLS: usize = 1 << 21;

/// A raster prior as the document carries it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RasterSpec {
    pub format: RasterFormat,
    /// The file: base64 for a GeoTIFF, the text for an ASCII grid.
    pub data: String,
    /// An ASCII grid's units (a GeoTIFF says its own): `lonlat` (WGS84
    /// degrees, the default) or `metres` (the mission's local frame).
    #[serde(default, skip_serializing_if = "is_lon_lat")]
    pub units: BoundaryUnits,
    /// The `p` of the densest searched cell.
    #[serde(
        default = "defaults::segment_peak",
        skip_serializing_if = "defaults::is_segment_peak"
    )]
    pub peak: f64,
}

fn is_lon_lat(u: &BoundaryUnits) -> bool {
    *u == BoundaryUnits::Lonlat
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RasterFormat {
    Geotiff,
    Ascii,
}

/// A parsed raster: `ncols x nrows` cells, row 0 the northernmost, west to
/// east; `values` row-major, `NaN` where there is no data.
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    pub ncols: usize,
    pub nrows: usize,
    /// West edge and north edge (degrees, or local metres).
    pub west: f64,
    pub north: f64,
    /// Cell size east-west and north-south.
    pub dx: f64,
    pub dy: f64,
    pub units: BoundaryUnits,
    pub values: Vec<f64>,
}

impl Raster {
    /// Checks the geometry and the values (finite, non-negative, some
    /// mass); `Err` names the cell.
    fn check(&self) -> Result<(), String> {
        let cells = self.ncols.saturating_mul(self.nrows);
        if self.ncols == 0 || self.nrows == 0 || cells > MAX_RASTER_CELLS {
            return Err(format!(
                "{} x {} cells: a raster has 1 to {MAX_RASTER_CELLS} cells",
                self.ncols, self.nrows
            ));
        }
        if !(self.dx.is_finite() && self.dy.is_finite() && self.dx > 0.0 && self.dy > 0.0) {
            return Err(format!(
                "the cell size ({}, {}) must be positive",
                self.dx, self.dy
            ));
        }
        if !(self.west.is_finite() && self.north.is_finite()) {
            return Err("the raster's corner is not a finite position".into());
        }
        if self.units == BoundaryUnits::Lonlat {
            let east = self.west + self.dx * self.ncols as f64;
            let south = self.north - self.dy * self.nrows as f64;
            if !(self.west >= -180.0 && east <= 180.0 && south >= -90.0 && self.north <= 90.0) {
                return Err(format!(
                    "the raster spans lon [{}, {east}], lat [{south}, {}]: outside lon \
                     [-180, 180], lat [-90, 90] (is it in EPSG:4326?)",
                    self.west, self.north
                ));
            }
        }
        let mut total = 0.0;
        for (i, &v) in self.values.iter().enumerate() {
            if v.is_nan() {
                continue;
            }
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "row {}, column {}: {v} is not a probability mass (finite, >= 0)",
                    i / self.ncols,
                    i % self.ncols
                ));
            }
            total += v;
        }
        if total <= 0.0 {
            return Err("the raster holds no probability (every cell is zero or nodata)".into());
        }
        Ok(())
    }
}

/// Reads an Esri ASCII grid: the header (`ncols`, `nrows`, `xllcorner` or
/// `xllcenter`, `yllcorner` or `yllcenter`, `cellsize` or GDAL's `dx` and
/// `dy`, optional `nodata_value`; any order, any case), then the values
/// row by row from the north.
pub fn parse_ascii(text: &str, units: BoundaryUnits) -> Result<Raster, String> {
    let mut header = std::collections::BTreeMap::<String, f64>::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some((n, line)) = lines.peek() {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else {
            lines.next();
            continue;
        };
        if !key.starts_with(|c: char| c.is_ascii_alphabetic()) {
            break;
        }
        let key = key.to_ascii_lowercase();
        let known = [
            "ncols",
            "nrows",
            "xllcorner",
            "xllcenter",
            "yllcorner",
            "yllcenter",
            "cellsize",
            "dx",
            "dy",
            "nodata_value",
        ];
        if !known.contains(&key.as_str()) {
            return Err(format!("line {}: unknown header key {key:?}", n + 1));
        }
        let value = words
            .next()
            .and_then(|w| w.parse::<f64>().ok())
            .ok_or_else(|| format!("line {}: {key} needs a number", n + 1))?;
        if words.next().is_some() || header.insert(key.clone(), value).is_some() {
            return Err(format!("line {}: one {key} with one value", n + 1));
        }
        lines.next();
    }
    let get = |k: &str| header.get(k).copied();
    let count = |k: &str| -> Result<usize, String> {
        match get(k) {
            Some(v) if v >= 1.0 && v.fract() == 0.0 && v <= MAX_RASTER_CELLS as f64 => {
                Ok(v as usize)
            }
            Some(v) => Err(format!(
                "{k} {v}: a whole number from 1 to {MAX_RASTER_CELLS}"
            )),
            None => Err(format!("the header has no {k}")),
        }
    };
    let (ncols, nrows) = (count("ncols")?, count("nrows")?);
    let (dx, dy) = match (get("cellsize"), get("dx"), get("dy")) {
        (Some(c), None, None) => (c, c),
        (None, Some(dx), Some(dy)) => (dx, dy),
        _ => return Err("the header gives cellsize, or dx and dy".into()),
    };
    let edge = |corner: &str, centre: &str, half: f64| match (get(corner), get(centre)) {
        (Some(v), None) => Ok(v),
        (None, Some(v)) => Ok(v - half),
        _ => Err(format!("the header gives {corner} or {centre}")),
    };
    let west = edge("xllcorner", "xllcenter", dx / 2.0)?;
    let south = edge("yllcorner", "yllcenter", dy / 2.0)?;
    let nodata = get("nodata_value");
    if ncols.saturating_mul(nrows) > MAX_RASTER_CELLS {
        return Err(format!(
            "{ncols} x {nrows} cells: a raster has at most {MAX_RASTER_CELLS}"
        ));
    }
    let mut values = Vec::with_capacity(ncols * nrows);
    for (n, line) in lines {
        for w in line.split_whitespace() {
            let k = values.len();
            if k == ncols * nrows {
                return Err(format!(
                    "line {}: more than {ncols} x {nrows} values",
                    n + 1
                ));
            }
            let v: f64 = w.parse().map_err(|_| {
                format!(
                    "line {}: row {}, column {}: {w:?} is not a number",
                    n + 1,
                    k / ncols,
                    k % ncols
                )
            })?;
            values.push(if Some(v) == nodata { f64::NAN } else { v });
        }
    }
    if values.len() != ncols * nrows {
        return Err(format!(
            "{} values for {ncols} x {nrows} cells",
            values.len()
        ));
    }
    let raster = Raster {
        ncols,
        nrows,
        west,
        north: south + dy * nrows as f64,
        dx,
        dy,
        units,
        values,
    };
    raster.check()?;
    Ok(raster)
}

// GeoTIFF keys (OGC GeoTIFF 1.1, annex).
const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GT_CITATION: u16 = 1026;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
const PROJECTION: u16 = 3074;
const PROJ_COORD_TRANS: u16 = 3075;
const PROJ_LINEAR_UNITS: u16 = 3076;
const PROJ_NAT_ORIGIN_LONG: u16 = 3080;
const PROJ_NAT_ORIGIN_LAT: u16 = 3081;
const PROJ_FALSE_EASTING: u16 = 3082;
const PROJ_FALSE_NORTHING: u16 = 3083;
const PROJ_SCALE_AT_NAT_ORIGIN: u16 = 3092;

/// The short values of a GeoKey directory, by key (values stored in other
/// tags are left out: only short-valued keys are read).
fn geo_keys(dir: &[u16]) -> Result<Vec<(u16, u16)>, String> {
    if dir.len() < 4 {
        return Err("the GeoKey directory is truncated".into());
    }
    let n = dir[3] as usize;
    if dir.len() < 4 + 4 * n {
        return Err("the GeoKey directory is truncated".into());
    }
    Ok(dir[4..4 + 4 * n]
        .chunks_exact(4)
        .filter(|k| k[1] == 0)
        .map(|k| (k[0], k[3]))
        .collect())
}

fn as_f64(d: DecodingResult) -> Vec<f64> {
    match d {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f64).collect(),
    }
}

/// Reads a single-band GeoTIFF in EPSG:4326 (WGS84 lon/lat) placed by a
/// tie point and pixel scale or by an unrotated model transformation.
/// GDAL's `GDAL_NODATA` marks cells without data.
pub fn parse_geotiff(bytes: &[u8]) -> Result<Raster, String> {
    fn e(what: &'static str) -> impl Fn(tiff::TiffError) -> String {
        move |err| format!("{what}: {err}")
    }
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_RASTER_CELLS * 8;
    limits.intermediate_buffer_size = MAX_RASTER_CELLS * 8;
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(e("not a TIFF file"))?
        .with_limits(limits);
    let (w, h) = dec.dimensions().map_err(e("the image size"))?;
    let (ncols, nrows) = (w as usize, h as usize);
    if ncols.saturating_mul(nrows) > MAX_RASTER_CELLS || ncols == 0 || nrows == 0 {
        return Err(format!(
            "{ncols} x {nrows} cells: a raster has 1 to {MAX_RASTER_CELLS} cells"
        ));
    }
    match dec.colortype().map_err(e("the sample layout"))? {
        tiff::ColorType::Gray(_) => {}
        other => {
            return Err(format!(
                "{other:?} samples: a probability raster has one band"
            ));
        }
    }
    let tag_f64 =
        |dec: &mut Decoder<Cursor<&[u8]>>, tag: Tag| -> Result<Option<Vec<f64>>, String> {
            match dec.find_tag(tag).map_err(e("a GeoTIFF tag"))? {
                Some(v) => v.into_f64_vec().map(Some).map_err(e("a GeoTIFF tag")),
                None => Ok(None),
            }
        };
    let keys = match dec
        .find_tag(Tag::GeoKeyDirectoryTag)
        .map_err(e("the GeoKey directory"))?
    {
        Some(v) => geo_keys(&v.into_u16_vec().map_err(e("the GeoKey directory"))?)?,
        None => return Err("no GeoKey directory: not a GeoTIFF (no coordinate system)".into()),
    };
    let key = |k: u16| keys.iter().find(|(id, _)| *id == k).map(|(_, v)| *v);
    if let Some(code) = key(PROJECTED_CS_TYPE) {
        return Err(format!(
            "the raster is in a projected system (EPSG:{code}); give it in EPSG:4326 \
             (gdalwarp -t_srs EPSG:4326)"
        ));
    }
    if key(GT_MODEL_TYPE) != Some(2) || key(GEOGRAPHIC_TYPE).is_some_and(|g| g != 4326) {
        return Err(format!(
            "the raster's coordinate system (model type {:?}, geographic type {:?}) is \
             not EPSG:4326 lon/lat; reproject it (gdalwarp -t_srs EPSG:4326)",
            key(GT_MODEL_TYPE),
            key(GEOGRAPHIC_TYPE)
        ));
    }
    let (west, north, dx, dy) = match (
        tag_f64(&mut dec, Tag::ModelTiepointTag)?,
        tag_f64(&mut dec, Tag::ModelPixelScaleTag)?,
        tag_f64(&mut dec, Tag::ModelTransformationTag)?,
    ) {
        (Some(tp), Some(s), _) if tp.len() >= 6 && s.len() >= 2 => {
            (tp[3] - tp[0] * s[0], tp[4] + tp[1] * s[1], s[0], s[1])
        }
        (_, _, Some(m)) if m.len() >= 16 => {
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err("the raster is rotated; give it north-up (gdalwarp)".into());
            }
            (m[3], m[7], m[0], -m[5])
        }
        _ => return Err("the raster has no tie point and pixel scale".into()),
    };
    // Pixel-is-point rasters tie a cell's centre.
    let (west, north) = if key(GT_RASTER_TYPE) == Some(2) {
        (west - dx / 2.0, north + dy / 2.0)
    } else {
        (west, north)
    };
    let nodata = match dec.find_tag(Tag::GdalNodata).map_err(e("GDAL_NODATA"))? {
        Some(v) => {
            let s = v.into_string().map_err(e("GDAL_NODATA"))?;
            let s = s.trim_matches(char::from(0)).trim();
            Some(
                s.parse::<f64>()
                    .map_err(|_| format!("GDAL_NODATA {s:?} is not a number"))?,
            )
        }
        None => None,
    };
    let mut values = as_f64(dec.read_image().map_err(e("the image data"))?);
    if values.len() != ncols * nrows {
        return Err(format!(
            "{} samples for {ncols} x {nrows} cells: a probability raster has one band",
            values.len()
        ));
    }
    if let Some(nd) = nodata {
        for v in &mut values {
            if *v == nd || (nd.is_nan() && v.is_nan()) {
                *v = f64::NAN;
            }
        }
    }
    let raster = Raster {
        ncols,
        nrows,
        west,
        north,
        dx,
        dy,
        units: BoundaryUnits::Lonlat,
        values,
    };
    raster.check()?;
    Ok(raster)
}

impl RasterSpec {
    /// The raster of this prior; `Err` says what is wrong with the file.
    pub fn parse(&self) -> Result<Raster, String> {
        match self.format {
            RasterFormat::Ascii => parse_ascii(&self.data, self.units),
            RasterFormat::Geotiff => {
                use base64::Engine;
                if self.units != BoundaryUnits::Lonlat {
                    return Err("a GeoTIFF says its own units (EPSG:4326)".into());
                }
                let bytes = base64::engine::general_purpose::STANDARD
                    .decode(self.data.trim())
                    .map_err(|e| format!("not base64: {e}"))?;
                parse_geotiff(&bytes)
            }
        }
    }
}

/// A map from fractional lattice positions to a plane, sampled at every
/// [`LATTICE`]-th node and at the last, bilinear in between.
struct Lattice {
    nodes_x: Vec<f64>,
    nodes_y: Vec<f64>,
    values: Vec<(f64, f64)>,
}

/// The lattice's node spacing, in cells.
const LATTICE: usize = 8;

impl Lattice {
    fn new(nx: usize, ny: usize, f: impl Fn(f64, f64) -> (f64, f64)) -> Lattice {
        let nodes = |n: usize| -> Vec<f64> {
            let mut v: Vec<f64> = (0..n.max(1)).step_by(LATTICE).map(|i| i as f64).collect();
            if *v.last().unwrap() != (n.max(1) - 1) as f64 {
                v.push((n.max(1) - 1) as f64);
            }
            v
        };
        let (nodes_x, nodes_y) = (nodes(nx), nodes(ny));
        let values = nodes_y
            .iter()
            .flat_map(|&j| nodes_x.iter().map(move |&i| (i, j)))
            .map(|(i, j)| f(i, j))
            .collect();
        Lattice {
            nodes_x,
            nodes_y,
            values,
        }
    }

    /// The value at whole position `(i, j)`.
    fn at(&self, i: usize, j: usize) -> (f64, f64) {
        let seg = |nodes: &[f64], k: usize| -> (usize, f64) {
            if nodes.len() == 1 {
                return (0, 0.0);
            }
            let s = (k / LATTICE).min(nodes.len() - 2);
            (s, (k as f64 - nodes[s]) / (nodes[s + 1] - nodes[s]))
        };
        let (sx, u) = seg(&self.nodes_x, i);
        let (sy, v) = seg(&self.nodes_y, j);
        let n = self.nodes_x.len();
        let get = |a: usize, b: usize| {
            self.values[(sy + b).min(self.nodes_y.len() - 1) * n + (sx + a).min(n - 1)]
        };
        let (p00, p10, p01, p11) = (get(0, 0), get(1, 0), get(0, 1), get(1, 1));
        let mix = |a: f64, b: f64, c: f64, d: f64| {
            (1.0 - u) * (1.0 - v) * a + u * (1.0 - v) * b + (1.0 - u) * v * c + u * v * d
        };
        (
            mix(p00.0, p10.0, p01.0, p11.0),
            mix(p00.1, p10.1, p01.1, p11.1),
        )
    }
}

/// `raster`'s mass resampled onto `grid` (module docs), by cell; the
/// mission's projection places a lon/lat raster.
pub fn resample(raster: &Raster, grid: &Grid, frame: Option<&super::geo::Frame>) -> Vec<f64> {
    let (nx, ny) = (grid.nx as usize, grid.ny as usize);
    let (nc, nr) = (raster.ncols, raster.nrows);
    // A mission cell centre's position in the raster's units.
    let to_raster = Lattice::new(nx, ny, |i, j| {
        let (x, y) = ((i + 0.5) * grid.cell, (j + 0.5) * grid.cell);
        match frame {
            Some(f) => {
                let [lon, lat] = f.lon_lat(x, y);
                (lon, lat)
            }
            None => (x, y),
        }
    });
    // A raster cell centre's local position.
    let to_local = Lattice::new(nc, nr, |i, j| {
        let (a, b) = (
            raster.west + (i + 0.5) * raster.dx,
            raster.north - (j + 0.5) * raster.dy,
        );
        match frame {
            Some(f) => f.local(b, a).unwrap_or((f64::NAN, f64::NAN)),
            None => (a, b),
        }
    });
    let raster_cell = |(a, b): (f64, f64)| -> Option<usize> {
        let c = (a - raster.west) / raster.dx;
        let r = (raster.north - b) / raster.dy;
        (c >= 0.0 && r >= 0.0 && c < nc as f64 && r < nr as f64)
            .then(|| r as usize * nc + c as usize)
    };
    let mass = |r: usize| {
        let v = raster.values[r];
        if v.is_nan() { 0.0 } else { v }
    };
    let mut owner = vec![u32::MAX; nx * ny];
    let mut hits = vec![0u32; nc * nr];
    for cy in 0..ny {
        for cx in 0..nx {
            if let Some(r) = raster_cell(to_raster.at(cx, cy)) {
                owner[cy * nx + cx] = r as u32;
                hits[r] += 1;
            }
        }
    }
    let mut out: Vec<f64> = owner
        .iter()
        .map(|&r| {
            if r == u32::MAX {
                0.0
            } else {
                mass(r as usize) / hits[r as usize] as f64
            }
        })
        .collect();
    for row in 0..nr {
        for col in 0..nc {
            let r = row * nc + col;
            let m = mass(r);
            if hits[r] > 0 || m == 0.0 {
                continue;
            }
            let (x, y) = to_local.at(col, row);
            let (cx, cy) = ((x / grid.cell).floor(), (y / grid.cell).floor());
            if cx >= 0.0 && cy >= 0.0 && cx < nx as f64 && cy < ny as f64 {
                out[cy as usize * nx + cx as usize] += m;
            }
        }
    }
    out
}

impl Mission {
    /// The raster prior's mass on this mission's grid (validated
    /// missions; `None` without a raster).
    pub fn raster_mass(&self) -> Option<Vec<f64>> {
        let raster = self.raster.as_ref()?.parse().ok()?;
        Some(self.resampled(&raster))
    }

    /// `raster`'s mass on this mission's grid.
    fn resampled(&self, raster: &Raster) -> Vec<f64> {
        let grid = Grid::new(self.area.width, self.area.height, self.area.cell);
        let frame = (raster.units == BoundaryUnits::Lonlat).then(|| self.frame());
        resample(raster, &grid, frame.as_ref())
    }

    /// Validates the raster prior: a readable file, lon/lat only with an
    /// origin, some of its mass on a searched cell; `peak` in (0, 1).
    pub(super) fn check_raster(&self, outline: Option<&Outline>) -> Result<(), MissionError> {
        let Some(spec) = &self.raster else {
            return Ok(());
        };
        super::validate::within("raster.peak", spec.peak, 1e-6, 1.0 - 1e-6)?;
        let raster = spec
            .parse()
            .map_err(|m| MissionError::new("raster.data", m))?;
        if raster.units == BoundaryUnits::Lonlat && self.area.origin.is_none() {
            return Err(MissionError::new(
                "raster",
                "a lon/lat raster needs the area's origin (or a lon/lat boundary)",
            ));
        }
        let mass = self.resampled(&raster);
        let grid = Grid::new(self.area.width, self.area.height, self.area.cell);
        let searched = |i: usize| {
            outline.is_none_or(|o| {
                let (x, y) = grid.centre_of_index(i);
                o.searches(&grid, x, y)
            })
        };
        if !mass
            .iter()
            .enumerate()
            .any(|(i, &m)| m > 0.0 && searched(i))
        {
            return Err(MissionError::new(
                "raster",
                "none of the raster's probability lies on a searched cell of the area",
            ));
        }
        Ok(())
    }
}

/// The transverse Mercator a GeoTIFF export is written in: the mission
/// frame's centre and the false easting and northing that make its
/// coordinates the local metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TmFrame {
    pub lat0: f64,
    pub lon0: f64,
    pub false_easting: f64,
    pub false_northing: f64,
}

/// A float32 GeoTIFF of a map on a grid of `nx x ny` cells of `cell`
/// metres (`values` by cell index, row 0 the southernmost as the engine
/// keeps them; `NaN` for cells outside the area, written as nodata
/// -9999), georeferenced in `tm` (pixel is area; the upper-left corner at
/// local `(0, ny * cell)`).
pub fn geotiff(
    nx: usize,
    ny: usize,
    cell: f64,
    tm: TmFrame,
    values: &[f64],
) -> Result<Vec<u8>, tiff::TiffError> {
    use tiff::encoder::{TiffEncoder, colortype::Gray32Float};
    const NODATA: f32 = -9999.0;
    let mut rows = Vec::with_capacity(nx * ny);
    for r in (0..ny).rev() {
        rows.extend(
            values[r * nx..(r + 1) * nx].iter().map(
                |&v| {
                    if v.is_nan() { NODATA } else { v as f32 }
                },
            ),
        );
    }
    let citation = "uavsearch mission frame (transverse Mercator, WGS84)|";
    let doubles = [tm.lon0, tm.lat0, tm.false_easting, tm.false_northing, 1.0];
    let d = 34736u16; // GeoDoubleParamsTag
    let a = 34737u16; // GeoAsciiParamsTag
    let keys: [[u16; 4]; 13] = [
        [GT_MODEL_TYPE, 0, 1, 1],
        [GT_RASTER_TYPE, 0, 1, 1],
        [GT_CITATION, a, citation.len() as u16, 0],
        [GEOGRAPHIC_TYPE, 0, 1, 4326],
        [PROJECTED_CS_TYPE, 0, 1, 32767],
        [PROJECTION, 0, 1, 32767],
        [PROJ_COORD_TRANS, 0, 1, 1],
        [PROJ_LINEAR_UNITS, 0, 1, 9001],
        [PROJ_NAT_ORIGIN_LONG, d, 1, 0],
        [PROJ_NAT_ORIGIN_LAT, d, 1, 1],
        [PROJ_FALSE_EASTING, d, 1, 2],
        [PROJ_FALSE_NORTHING, d, 1, 3],
        [PROJ_SCALE_AT_NAT_ORIGIN, d, 1, 4],
    ];
    let mut dir: Vec<u16> = vec![1, 1, 0, keys.len() as u16];
    dir.extend(keys.iter().flatten());
    let mut out = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out)?;
    let mut image = enc.new_image::<Gray32Float>(nx as u32, ny as u32)?;
    let top = ny as f64 * cell;
    image
        .encoder()
        .write_tag(Tag::ModelPixelScaleTag, &[cell, cell, 0.0][..])?;
    image
        .encoder()
        .write_tag(Tag::ModelTiepointTag, &[0.0, 0.0, 0.0, 0.0, top, 0.0][..])?;
    image
        .encoder()
        .write_tag(Tag::GeoKeyDirectoryTag, &dir[..])?;
    image
        .encoder()
        .write_tag(Tag::GeoDoubleParamsTag, &doubles[..])?;
    image
        .encoder()
        .write_tag(Tag::GeoAsciiParamsTag, citation)?;
    image.encoder().write_tag(Tag::GdalNodata, "-9999")?;
    image.write_data(&rows)?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metres(ncols: usize, nrows: usize, west: f64, north: f64, d: f64, v: Vec<f64>) -> Raster {
        Raster {
            ncols,
            nrows,
            west,
            north,
            dx: d,
            dy: d,
            units: BoundaryUnits::Metres,
            values: v,
        }
    }

    /// A raster cell four mission cells wide shares its mass among the 16
    /// cells whose centres it holds, by hand.
    #[test]
    fn a_coarse_cell_is_shared_by_the_cells_it_holds() {
        let grid = Grid::new(80.0, 40.0, 10.0);
        let r = metres(2, 1, 0.0, 40.0, 40.0, vec![0.8, 0.16]);
        let m = resample(&r, &grid, None);
        assert_eq!(m.len(), 32);
        for cy in 0..4 {
            for cx in 0..8 {
                let want = if cx < 4 { 0.05 } else { 0.01 };
                assert!((m[cy * 8 + cx] - want).abs() < 1e-15, "{cx} {cy}");
            }
        }
    }

    /// Fine raster cells add up in the mission cell that holds them.
    #[test]
    fn fine_cells_add_up_in_their_cell() {
        let grid = Grid::new(20.0, 10.0, 10.0);
        // 4 x 2 cells of 5 m: the west mission cell holds the first two
        // columns of both rows.
        let r = metres(
            4,
            2,
            0.0,
            10.0,
            5.0,
            vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
        );
        let m = resample(&r, &grid, None);
        assert_eq!(m, vec![1.0 + 2.0 + 5.0 + 6.0, 3.0 + 4.0 + 7.0 + 8.0]);
    }

    /// An odd offset raster over the grid keeps its mass to 1e-12, and a
    /// raster half outside keeps what lies over the grid.
    #[test]
    fn mass_is_preserved() {
        let grid = Grid::new(1000.0, 700.0, 10.0);
        let values: Vec<f64> = (0..37 * 23)
            .map(|i| ((i * 7919) % 101) as f64 / 100.0)
            .collect();
        let total: f64 = values.iter().sum();
        let r = metres(37, 23, 13.3, 690.1, 26.7, values.clone());
        let m = resample(&r, &grid, None);
        assert!((m.iter().sum::<f64>() - total).abs() < 1e-12 * total);
        let half = metres(2, 1, -20.0, 700.0, 20.0, vec![3.0, 5.0]);
        assert!((resample(&half, &grid, None).iter().sum::<f64>() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn ascii_grids_are_read_and_bad_ones_named() {
        let t = "NCOLS 3\nnrows 2\nxllcenter 14.5\nyllcorner 46\ncellsize 0.01\nNODATA_value -1\n\
                 0 0.5 -1\n0.25 0 1\n";
        let r = parse_ascii(t, BoundaryUnits::Lonlat).unwrap();
        assert_eq!((r.ncols, r.nrows), (3, 2));
        assert!((r.west - 14.495).abs() < 1e-12 && (r.north - 46.02).abs() < 1e-12);
        assert!(r.values[2].is_nan() && r.values[3] == 0.25);
        for (bad, says) in [
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1\n",
                "1 values",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 x\n",
                "column 1",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 -2\n",
                "row 0, column 1",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 0\n1 2\n",
                "cell size",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\n1 2\n",
                "cellsize",
            ),
            ("ncols 2\nnrows 1\nwhat 3\n", "unknown header key"),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n0 0\n",
                "no probability",
            ),
            ("ncols 9000000\nnrows 9000000\n", "from 1 to"),
            (
                "ncols 2000\nnrows 2000\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                "at most",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 179.5\nyllcorner 0\ncellsize 1\n1 1\n",
                "EPSG:4326",
            ),
        ] {
            let e = parse_ascii(bad, BoundaryUnits::Lonlat).unwrap_err();
            assert!(e.contains(says), "{bad:?}: {e}");
        }
    }

    /// What `geotiff` writes, the reader takes back (as a lon/lat raster
    /// it is refused: it is in the mission's projected frame).
    #[test]
    fn a_written_geotiff_is_a_projected_tiff() {
        let tm = TmFrame {
            lat0: 46.0,
            lon0: 14.5,
            false_easting: 1000.0,
            false_northing: -5e6,
        };
        let values = vec![0.1, 0.2, f64::NAN, 0.4, 0.5, 0.6];
        let bytes = geotiff(3, 2, 10.0, tm, &values).unwrap();
        let mut dec = Decoder::new(Cursor::new(&bytes[..])).unwrap();
        assert_eq!(dec.dimensions().unwrap(), (3, 2));
        let DecodingResult::F32(v) = dec.read_image().unwrap() else {
            panic!("float32")
        };
        // North row first.
        assert_eq!(v, vec![0.4, 0.5, 0.6, 0.1, 0.2, -9999.0]);
        let e = parse_geotiff(&bytes).unwrap_err();
        assert!(e.contains("projected system (EPSG:32767)"), "{e}");
    }
}
