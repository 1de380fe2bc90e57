//! Rasters both ways (issue 12, items 3 and 6): probability rasters from
//! another tool (GeoTIFFs GDAL writes, Esri ASCII grids) as priors,
//! resampled preserving mass; and the maps of a run as GeoTIFFs that
//! GDAL's own `gdalinfo` reads with the grid's extent, and the area as
//! GeoJSON that `ogrinfo` reads. Needs Debian's `gdal-bin` (`.ci/run`
//! installs it).

mod common;

use std::path::PathBuf;
use std::process::Command;

use proptest::prelude::*;
use serde_json::{Value, json};

use common::*;
use uavsearch::engine::grid::Grid;
use uavsearch::mission::import::{Format, import};
use uavsearch::mission::outline::BoundaryUnits;
use uavsearch::mission::raster::{RasterFormat, RasterSpec, parse_ascii, parse_geotiff};
use uavsearch::mission::{GeoOrigin, Mission, scenarios};

const LAKE: &str = include_str!("fixtures/lake.geojson");
const ASC: &str = include_str!("fixtures/prior.asc");
const TIF: &[u8] = include_bytes!("fixtures/prior.tif");

/// A GDAL tool's output; a clear failure when GDAL is not installed.
fn gdal(tool: &str, args: &[&str]) -> String {
    let out = Command::new(tool).args(args).output().unwrap_or_else(|e| {
        panic!("{tool} is needed by these tests (Debian: apt-get install gdal-bin): {e}")
    });
    assert!(
        out.status.success(),
        "{tool} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "uavsearch-raster-{}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The lake fixture as a mission: a lon/lat area with a hole.
fn lake() -> Mission {
    let mut m = import(
        LAKE,
        Format::GeoJson,
        &scenarios::scenario("paper-homogeneous").unwrap(),
    )
    .unwrap();
    m.duration = 30.0;
    m
}

fn with_raster(mut m: Mission, format: RasterFormat, data: String) -> Mission {
    m.raster = Some(RasterSpec {
        format,
        data,
        units: BoundaryUnits::Lonlat,
        peak: 0.3,
    });
    m
}

fn b64(bytes: &[u8]) -> String {
    use base64::Engine;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// A lon/lat raster wholly inside a rectangle keeps its mass on the grid
/// to 1e-6 (relative), and its centre of mass lands where the projection
/// puts the raster's, within a cell.
#[test]
fn a_lon_lat_raster_keeps_its_mass_on_the_grid() {
    let mut m = scenarios::scenario("paper-homogeneous").unwrap();
    m.area.origin = Some(GeoOrigin {
        lat: 45.99,
        lon: 9.99,
    });
    (m.area.width, m.area.height, m.area.cell) = (4000.0, 4000.0, 8.0);
    let m = with_raster(m, RasterFormat::Ascii, ASC.to_string());
    let raster = parse_ascii(ASC, BoundaryUnits::Lonlat).unwrap();
    let total: f64 = raster.values.iter().filter(|v| !v.is_nan()).sum();
    let c = m.compile().unwrap();
    let mass = c.raster.unwrap().mass;
    let got: f64 = mass.iter().sum();
    assert!(
        ((got - total) / total).abs() < 1e-6,
        "{got} of {total}: the raster lies inside the grid"
    );
    let grid = Grid::new(m.area.width, m.area.height, m.area.cell);
    let (mut gx, mut gy) = (0.0, 0.0);
    for (i, v) in mass.iter().enumerate() {
        let (x, y) = grid.centre_of_index(i);
        gx += v * x / got;
        gy += v * y / got;
    }
    let f = m.frame();
    let (mut rx, mut ry) = (0.0, 0.0);
    for (k, v) in raster.values.iter().enumerate() {
        if v.is_nan() {
            continue;
        }
        let (col, row) = ((k % raster.ncols) as f64, (k / raster.ncols) as f64);
        let lon = raster.west + (col + 0.5) * raster.dx;
        let lat = raster.north - (row + 0.5) * raster.dy;
        let (x, y) = f.local(lat, lon).unwrap();
        rx += v * x / total;
        ry += v * y / total;
    }
    assert!(
        (gx - rx).hypot(gy - ry) < m.area.cell,
        "centre of mass ({gx}, {gy}) vs the raster's ({rx}, {ry})"
    );
}

/// GDAL's GeoTIFFs of the ASCII grid (deflate; LZW and tiled; float64;
/// pixel-is-point) give the ASCII grid's map, bit for bit; an integer
/// raster sixteen times as large gives the same prior (the map is
/// relative).
#[test]
fn geotiffs_from_gdal_give_the_ascii_grids_prior() {
    let asc = scratch("prior.asc");
    std::fs::write(&asc, ASC).unwrap();
    let reference = with_raster(lake(), RasterFormat::Ascii, ASC.to_string())
        .compile()
        .unwrap();
    let want = reference.raster.clone().unwrap().mass;
    let fixture = with_raster(lake(), RasterFormat::Geotiff, b64(TIF))
        .compile()
        .unwrap();
    assert_eq!(fixture.raster.unwrap().mass, want, "the fixture");
    for (name, opts) in [
        (
            "lzw-tiled",
            &[
                "-ot",
                "Float32",
                "-co",
                "COMPRESS=LZW",
                "-co",
                "TILED=YES",
                "-co",
                "BLOCKXSIZE=16",
                "-co",
                "BLOCKYSIZE=16",
            ][..],
        ),
        ("float64", &["-ot", "Float64"][..]),
        (
            "point",
            &["-ot", "Float32", "-mo", "AREA_OR_POINT=Point"][..],
        ),
    ] {
        let tif = asc.with_file_name(format!("{name}.tif"));
        let mut args = vec!["-q", "-of", "GTiff", "-a_srs", "EPSG:4326"];
        args.extend_from_slice(opts);
        args.push(asc.to_str().unwrap());
        args.push(tif.to_str().unwrap());
        gdal("gdal_translate", &args);
        let bytes = std::fs::read(&tif).unwrap();
        let c = with_raster(lake(), RasterFormat::Geotiff, b64(&bytes))
            .compile()
            .unwrap();
        assert_eq!(c.raster.unwrap().mass, want, "{name}");
    }
    // Sixteenths as whole numbers: UInt16 (from the fixture, which has
    // the coordinate system).
    let fixture_tif = asc.with_file_name("fixture.tif");
    std::fs::write(&fixture_tif, TIF).unwrap();
    let ints = asc.with_file_name("ints.tif");
    gdal(
        "gdal_calc.py",
        &[
            "--quiet",
            "-A",
            fixture_tif.to_str().unwrap(),
            "--outfile",
            ints.to_str().unwrap(),
            "--calc",
            "where(A < 0, 0, A * 16)",
            "--type",
            "UInt16",
            "--NoDataValue",
            "65535",
        ],
    );
    let c = with_raster(
        lake(),
        RasterFormat::Geotiff,
        b64(&std::fs::read(&ints).unwrap()),
    )
    .compile()
    .unwrap();
    let sim_ints = uavsearch::engine::sim::Simulation::new(&c, 1).unwrap();
    let sim_ref = uavsearch::engine::sim::Simulation::new(&reference, 1).unwrap();
    let (g1, g2) = (sim_ints.global(), sim_ref.global());
    let model = sim_ref.sensor_model();
    for i in 0..g1.len() {
        assert!(
            (g1.probability(model, i) - g2.probability(model, i)).abs() < 1e-12,
            "cell {i}"
        );
    }
    std::fs::remove_dir_all(asc.parent().unwrap()).ok();
}

/// The prior: the densest searched cell gets the peak, cells the raster
/// leaves empty keep the blobs' and segments' `p`, a hole stays 0.
#[test]
fn the_prior_peaks_where_the_raster_is_densest() {
    let mut m = with_raster(lake(), RasterFormat::Ascii, ASC.to_string());
    m.priors.clear();
    m.segments.clear();
    let c = m.compile().unwrap();
    let mass = c.raster.clone().unwrap().mass;
    let floor = m.p_floor;
    let sim = uavsearch::engine::sim::Simulation::new(&c, 3).unwrap();
    let (g, model) = (sim.global(), sim.sensor_model());
    let searched: Vec<usize> = (0..g.len()).filter(|&i| sim.searched(i)).collect();
    let densest = *searched
        .iter()
        .max_by(|&&a, &&b| mass[a].total_cmp(&mass[b]))
        .unwrap();
    let max = searched
        .iter()
        .map(|&i| g.probability(model, i))
        .fold(0.0, f64::max);
    assert!((max - 0.3).abs() < 1e-12, "{max}");
    assert!((g.probability(model, densest) - 0.3).abs() < 1e-12);
    for &i in &searched {
        let want = (0.3 * mass[i] / mass[densest]).max(floor);
        assert!((g.probability(model, i) - want).abs() < 1e-12, "cell {i}");
    }
    assert!(
        (0..g.len())
            .filter(|&i| !sim.searched(i))
            .all(|i| g.probability(model, i) == 0.0)
    );
}

#[test]
fn bad_rasters_are_refused_naming_what_is_wrong() {
    let asc = scratch("utm.asc");
    std::fs::write(&asc, ASC).unwrap();
    let utm = asc.with_file_name("utm.tif");
    // UTM zone 32 N: a projected system.
    gdal(
        "gdal_translate",
        &[
            "-q",
            "-a_srs",
            "EPSG:32632",
            "-a_ullr",
            "500000",
            "5100000",
            "500300",
            "5099800",
            asc.to_str().unwrap(),
            utm.to_str().unwrap(),
        ],
    );
    let e = with_raster(
        lake(),
        RasterFormat::Geotiff,
        b64(&std::fs::read(&utm).unwrap()),
    )
    .validate()
    .unwrap_err();
    assert_eq!(e.field, "raster.data");
    assert!(e.message.contains("EPSG:32632"), "{}", e.message);
    std::fs::remove_dir_all(asc.parent().unwrap()).ok();
    let cases: Vec<(Mission, &str, &str)> = vec![
        (
            with_raster(lake(), RasterFormat::Geotiff, "%%%".into()),
            "raster.data",
            "base64",
        ),
        (
            with_raster(lake(), RasterFormat::Geotiff, b64(b"II*\0junk")),
            "raster.data",
            "TIFF",
        ),
        (
            with_raster(lake(), RasterFormat::Geotiff, b64(&TIF[..300])),
            "raster.data",
            "",
        ),
        (
            with_raster(lake(), RasterFormat::Ascii, ASC.replace("0.5625", "-0.5")),
            "raster.data",
            "not a probability",
        ),
        (
            // Far away from the area: nothing on a searched cell.
            with_raster(
                lake(),
                RasterFormat::Ascii,
                ASC.replace("xllcorner 10.0", "xllcorner 12.0"),
            ),
            "raster",
            "searched cell",
        ),
        (
            with_raster(
                scenarios::scenario("paper-homogeneous").unwrap(),
                RasterFormat::Ascii,
                ASC.into(),
            ),
            "raster",
            "origin",
        ),
    ];
    for (m, field, says) in cases {
        let e = m.validate().unwrap_err();
        assert_eq!(e.field, field, "{e:?}");
        assert!(e.message.contains(says), "{e:?}");
    }
    let mut m = with_raster(lake(), RasterFormat::Ascii, ASC.into());
    m.raster.as_mut().unwrap().peak = 1.5;
    assert_eq!(m.validate().unwrap_err().field, "raster.peak");
}

#[test]
fn rasters_import_from_the_command_line() {
    let dir = scratch("x").parent().unwrap().to_path_buf();
    let base = dir.join("lake.json");
    std::fs::write(&base, serde_json::to_string(&lake()).unwrap()).unwrap();
    let tif = dir.join("prior.tif");
    std::fs::write(&tif, TIF).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .arg("import")
        .arg(&tif)
        .arg("--base")
        .arg(&base)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = Mission::from_json(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
    assert_eq!(m.raster.as_ref().unwrap().format, RasterFormat::Geotiff);
    assert_eq!(m.area, lake().area);
    // A raster onto a rectangle without an origin: refused, exit 3.
    let out = Command::new(env!("CARGO_BIN_EXE_uavsearch"))
        .arg("import")
        .arg(&tif)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("geographic"));
    std::fs::remove_dir_all(&dir).ok();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_server_imports_a_raster_onto_a_stored_mission() {
    let app = spawn_app(None).await;
    let (s, created) = post_json(
        &app,
        "/api/missions",
        &serde_json::to_string(&lake()).unwrap(),
    )
    .await;
    assert_eq!(s, 201, "{created}");
    let base = created["id"].as_i64().unwrap();
    let (s, _, b) = request(
        &app,
        "POST",
        &format!("/api/missions/import?base={base}"),
        &[("Content-Type", "image/tiff")],
        TIF,
    )
    .await;
    let got: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(s, 201, "{got}");
    let (_, stored) = get_json(&app, &format!("/api/missions/{}", got["id"])).await;
    assert_eq!(stored["mission"]["raster"]["format"], "geotiff");
    let (s, _, b) = request(
        &app,
        "POST",
        &format!("/api/missions/import?format=ascii&base={base}"),
        &[],
        ASC.replace("0.5625", "nan?").as_bytes(),
    )
    .await;
    let e: Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(s, 422, "{e}");
    assert_eq!(e["field"], "raster.data", "{e}");
    assert!(e["error"].as_str().unwrap_or("").contains("line 11"), "{e}");
    let (_, list) = get_json(&app, "/api/missions?limit=100").await;
    assert_eq!(
        list.as_array().unwrap().len(),
        2,
        "nothing stored on refusal"
    );
}

/// A run's maps as GeoTIFFs: `gdalinfo` reads the grid's size, its
/// extent in the mission frame, the frame's lon/lat corners, nodata; the
/// POS map sums to the run's POS at that step; nodata exactly off the
/// area. `ogrinfo` reads the area's GeoJSON with the boundary's extent.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn maps_export_as_geotiffs_gdal_reads() {
    let app = spawn_app(None).await;
    let m = lake();
    let (_, created) = post_json(&app, "/api/missions", &serde_json::to_string(&m).unwrap()).await;
    let (s, run) = post_json(
        &app,
        "/api/runs",
        &json!({"mission_id": created["id"], "seed": 4, "duration": 30}).to_string(),
    )
    .await;
    assert_eq!(s, 202, "{run}");
    let id = run["id"].as_i64().unwrap();
    wait_run(&app, id).await;
    let grid = Grid::new(m.area.width, m.area.height, m.area.cell);
    let dir = scratch("x").parent().unwrap().to_path_buf();
    let (_, metrics) = get_json(&app, &format!("/api/runs/{id}/metrics?uavs=false")).await;
    let sim = uavsearch::engine::sim::Simulation::new(&m.compile().unwrap(), 4).unwrap();
    let searched = (0..grid.len()).filter(|&i| sim.searched(i)).count();
    for (map, step) in [
        ("probability", Some(10)),
        ("uncertainty", Some(0)),
        ("pos", Some(20)),
        ("pos", None),
    ] {
        let q = step.map_or(String::new(), |s| format!("?step={s}"));
        let (s, head, body) = request(
            &app,
            "GET",
            &format!("/api/runs/{id}/maps/{map}.tif{q}"),
            &[],
            b"",
        )
        .await;
        assert_eq!(s, 200, "{map}: {}", String::from_utf8_lossy(&body));
        assert!(head.to_ascii_lowercase().contains("image/tiff"), "{head}");
        let file = dir.join(format!("{map}-{step:?}.tif"));
        std::fs::write(&file, &body).unwrap();
        let info: Value = serde_json::from_str(&gdal(
            "gdalinfo",
            &["-json", "-stats", file.to_str().unwrap()],
        ))
        .unwrap();
        assert_eq!(info["size"], json!([grid.nx, grid.ny]), "{map}");
        let gt: Vec<f64> = serde_json::from_value(info["geoTransform"].clone()).unwrap();
        assert_eq!(
            gt,
            vec![
                0.0,
                m.area.cell,
                0.0,
                grid.ny as f64 * m.area.cell,
                0.0,
                -m.area.cell
            ]
        );
        let band = &info["bands"][0];
        assert_eq!(band["type"], "Float32");
        assert_eq!(band["noDataValue"], -9999.0);
        // The frame's corner, as GDAL's PROJ projects it back.
        let ll = &info["cornerCoordinates"]["lowerLeft"];
        assert_eq!(
            (ll[0].as_f64().unwrap(), ll[1].as_f64().unwrap()),
            (0.0, 0.0)
        );
        let f = m.frame();
        let ring = &info["wgs84Extent"]["coordinates"][0];
        let corners: Vec<[f64; 2]> = serde_json::from_value(ring.clone()).unwrap();
        let top = grid.ny as f64 * m.area.cell;
        let right = grid.nx as f64 * m.area.cell;
        for want in [
            f.lon_lat(0.0, top),
            f.lon_lat(0.0, 0.0),
            f.lon_lat(right, 0.0),
            f.lon_lat(right, top),
        ] {
            assert!(
                corners
                    .iter()
                    .any(|c| (c[0] - want[0]).abs() < 1e-7 && (c[1] - want[1]).abs() < 1e-7),
                "{want:?} in {corners:?}"
            );
        }
        let v = read_f32(&body);
        assert_eq!(
            v.iter().filter(|&&x| x != -9999.0).count(),
            searched,
            "{map}"
        );
        assert!(v.iter().all(|&x| x == -9999.0 || (0.0..=1.0).contains(&x)));
        if map == "pos" {
            let last = metrics["series"].as_array().unwrap().len() - 1;
            let k = step.map_or(last, |s| s as usize);
            let want = metrics["series"][k]["pos"].as_f64().unwrap();
            let got: f64 = v.iter().filter(|&&x| x != -9999.0).map(|&x| x as f64).sum();
            assert!((got - want).abs() < 1e-5, "POS {got} vs {want} at {k}");
            assert!(want > 0.0);
        }
        if map == "uncertainty" {
            // Nothing looked at yet: every searched cell is fully uncertain.
            assert!(v.iter().all(|&x| x == -9999.0 || x == 1.0));
        }
    }
    let (s, _, _) = request(
        &app,
        "GET",
        &format!("/api/runs/{id}/maps/heat.tif"),
        &[],
        b"",
    )
    .await;
    assert_eq!(s, 404);
    let (s, _, b) = request(
        &app,
        "GET",
        &format!("/api/runs/{id}/maps/pos.tif?step=9999"),
        &[],
        b"",
    )
    .await;
    assert_eq!(s, 422, "{}", String::from_utf8_lossy(&b));
    // The area as flown, read by OGR: one area feature with its hole and
    // the boundary's extent.
    let (_, _, area) = request(
        &app,
        "GET",
        &format!("/api/runs/{id}/area.geojson"),
        &[],
        b"",
    )
    .await;
    let file = dir.join("area.geojson");
    std::fs::write(&file, &area).unwrap();
    let info = gdal("ogrinfo", &["-ro", "-al", "-so", file.to_str().unwrap()]);
    assert!(info.contains("Feature Count: 3"), "{info}");
    assert!(
        info.contains("Extent: (10.000000, 46.000000) - (10.030000, 46.020000)"),
        "{info}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A GeoTIFF's float32 samples, by our own reader (GDAL checked the rest).
fn read_f32(bytes: &[u8]) -> Vec<f32> {
    let mut d = tiff::decoder::Decoder::new(std::io::Cursor::new(bytes)).unwrap();
    match d.read_image().unwrap() {
        tiff::decoder::DecodingResult::F32(v) => v,
        _ => panic!("float32"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// No file makes the raster readers panic: junk, and GDAL's fixture
    /// cut or with bytes changed.
    #[test]
    fn no_file_panics_the_raster_readers(
        junk in proptest::collection::vec(any::<u8>(), 0..600),
        cut in 0usize..600,
        at in proptest::collection::vec((0usize..600, any::<u8>()), 0..8),
        text in "\\PC{0,200}",
    ) {
        let _ = parse_geotiff(&junk);
        let _ = parse_geotiff(&TIF[..cut.min(TIF.len())]);
        let mut changed = TIF.to_vec();
        for (k, b) in at {
            let k = k % changed.len();
            changed[k] = b;
        }
        let _ = parse_geotiff(&changed);
        let _ = parse_ascii(&text, BoundaryUnits::Lonlat);
        let _ = parse_ascii(&format!("{}{text}", &ASC[..cut.min(ASC.len())]), BoundaryUnits::Metres);
    }
}
