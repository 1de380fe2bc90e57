//! KML documents (Google Earth) as the GeoJSON FeatureCollection the
//! importer reads (`import`): each Placemark, in document order through
//! Documents and Folders, is one feature, parsed by the georust `kml`
//! crate.
//!
//! - **Geometry**: a Point; a Polygon (its `outerBoundaryIs`, and its
//!   `innerBoundaryIs` rings, which on an `area` are holes no vehicle
//!   flies over); a MultiGeometry of Polygons (an area's parts). Rings
//!   are closed if the file left them open; altitudes are ignored.
//! - **Role**: the `role` of the placemark's ExtendedData (`<Data
//!   name="role"><value>hole</value></Data>`, or a SchemaData's
//!   `SimpleData`), else the first word of its `name` that is a role
//!   (`area`, `hole`, `denied`, `prior`, `start`, `landing`, `target`;
//!   any case: "Search area", "Hole: the lake", "denied town", "Landing
//!   pad"; `landing` only when no other role word is in the name, so
//!   "Landing strip denied" is a denied area).
//! - **Properties**: every other ExtendedData value by its name
//!   (`ceiling`, `radius`, `speed`, `heading`, `c`, `v`, `poa`, `type`,
//!   a start's `launch` as `lon,lat`, `relaunch`, `turnaround`,
//!   `lost_at`), numbers
//!   where they parse as one.
//!
//! Errors name the placemark: `placemarks[3].geometry`.

use std::str::FromStr;

use kml::Kml;
use kml::types::{Element, Geometry, LinearRing, Placemark};
use serde_json::{Map, Value, json};

use super::MissionError;
use super::import::ROLES;

/// Deepest element nesting read: a guard for the recursive reader
/// against a file of nested folders (a stack overflow is no error).
const MAX_DEPTH: usize = 64;

/// Checks that `text` is well-formed XML (every element closed, end
/// names matching) nesting at most [`MAX_DEPTH`] deep: the `kml` reader
/// waits for an element's end and never returns on a document cut short,
/// so it is only given whole documents.
fn well_formed(text: &str) -> Result<(), MissionError> {
    use quick_xml::events::Event;
    let mut r = quick_xml::Reader::from_str(text);
    r.config_mut().check_end_names = true;
    let mut depth = 0usize;
    loop {
        match r.read_event() {
            Ok(Event::Start(_)) => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(MissionError::new(
                        "",
                        format!("elements nest deeper than {MAX_DEPTH} levels"),
                    ));
                }
            }
            Ok(Event::End(_)) => depth = depth.saturating_sub(1),
            Ok(Event::Eof) if depth == 0 => return Ok(()),
            Ok(Event::Eof) => {
                return Err(MissionError::new(
                    "",
                    format!(
                        "not KML: the document ends inside an element (byte {})",
                        r.buffer_position()
                    ),
                ));
            }
            Ok(_) => {}
            Err(e) => {
                return Err(MissionError::new(
                    "",
                    format!("not KML: at byte {}: {e}", r.error_position()),
                ));
            }
        }
    }
}

fn placemarks(k: Kml, out: &mut Vec<Placemark>, name: &mut Option<String>) {
    match k {
        Kml::Placemark(p) => out.push(p),
        Kml::KmlDocument(d) => d
            .elements
            .into_iter()
            .for_each(|e| placemarks(e, out, name)),
        Kml::Document { elements, .. } => elements.into_iter().for_each(|e| {
            if let Kml::Element(el) = &e
                && el.name == "name"
                && name.is_none()
            {
                *name = el.content.clone();
            }
            placemarks(e, out, name)
        }),
        Kml::Folder(f) => f
            .elements
            .into_iter()
            .for_each(|e| placemarks(e, out, name)),
        _ => {}
    }
}

fn ring(r: &LinearRing) -> Value {
    let mut pts: Vec<[f64; 2]> = r.coords.iter().map(|c| [c.x, c.y]).collect();
    if pts.len() >= 3 && pts.first() != pts.last() {
        pts.push(pts[0]);
    }
    json!(pts)
}

fn geometry(g: &Geometry, i: usize) -> Result<Value, MissionError> {
    let polygon = |p: &kml::types::Polygon| {
        let mut rings = vec![ring(&p.outer)];
        rings.extend(p.inner.iter().map(ring));
        Value::Array(rings)
    };
    match g {
        Geometry::Point(p) => Ok(json!({"type": "Point", "coordinates": [p.coord.x, p.coord.y]})),
        Geometry::Polygon(p) => Ok(json!({"type": "Polygon", "coordinates": polygon(p)})),
        Geometry::MultiGeometry(m) => {
            let polys: Option<Vec<Value>> = m
                .geometries
                .iter()
                .map(|g| match g {
                    Geometry::Polygon(p) => Some(polygon(p)),
                    _ => None,
                })
                .collect();
            polys
                .filter(|p| !p.is_empty())
                .map(|p| json!({"type": "MultiPolygon", "coordinates": p}))
                .ok_or_else(|| {
                    MissionError::new(
                        format!("placemarks[{i}].geometry"),
                        "a MultiGeometry is read as polygons only",
                    )
                })
        }
        other => Err(MissionError::new(
            format!("placemarks[{i}].geometry"),
            format!(
                "a {} is no role's geometry (Point, Polygon, MultiGeometry of Polygons)",
                match other {
                    Geometry::LineString(_) => "LineString",
                    Geometry::LinearRing(_) => "LinearRing",
                    _ => "model",
                }
            ),
        )),
    }
}

/// ExtendedData values by name: `Data` (`<value>`) and `SimpleData`.
fn extended(children: &[Element], props: &mut Map<String, Value>) {
    for c in children {
        match c.name.as_str() {
            "ExtendedData" | "SchemaData" => extended(&c.children, props),
            "Data" => {
                if let Some(n) = c.attrs.get("name") {
                    let v = c
                        .children
                        .iter()
                        .find(|v| v.name == "value")
                        .and_then(|v| v.content.clone())
                        .unwrap_or_default();
                    props.insert(n.clone(), typed(&v));
                }
            }
            "SimpleData" => {
                if let Some(n) = c.attrs.get("name") {
                    props.insert(n.clone(), typed(c.content.as_deref().unwrap_or("")));
                }
            }
            _ => {}
        }
    }
}

fn typed(v: &str) -> Value {
    let v = v.trim();
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => json!(x),
        _ => json!(v),
    }
}

/// The KML document `text` as a GeoJSON FeatureCollection (with the
/// document's name) and each feature's placemark name.
pub(super) fn collection(text: &str) -> Result<(Value, Vec<String>), MissionError> {
    well_formed(text)?;
    // The reader also panics on some well-formed documents it cannot
    // shape (a Point without coordinates): that is a bad file, not a
    // fault of the service.
    let k = std::panic::catch_unwind(|| Kml::<f64>::from_str(text))
        .map_err(|_| {
            MissionError::new(
                "",
                "not KML the reader can take (an element without what it needs: a Point \
                 or a ring without coordinates?)",
            )
        })?
        .map_err(|e| MissionError::new("", format!("not KML: {e}")))?;
    let (mut marks, mut name) = (Vec::new(), None);
    placemarks(k, &mut marks, &mut name);
    if marks.len() > super::import::MAX_FEATURES {
        return Err(MissionError::new(
            "placemarks",
            format!("more than {} placemarks", super::import::MAX_FEATURES),
        ));
    }
    let mut features = Vec::with_capacity(marks.len());
    let mut names = Vec::with_capacity(marks.len());
    for (i, p) in marks.iter().enumerate() {
        let mut props = Map::new();
        extended(&p.children, &mut props);
        let label = p.name.clone().unwrap_or_default();
        // The first role word of the name; "landing" only when no other
        // is there ("Landing strip denied" is a denied area).
        let words: Vec<String> = label
            .split(|c: char| !c.is_ascii_alphabetic())
            .map(str::to_ascii_lowercase)
            .filter(|w| ROLES.contains(&w.as_str()))
            .collect();
        let named = words
            .iter()
            .find(|w| *w != "landing")
            .or(words.first())
            .cloned();
        if !props.contains_key("role")
            && let Some(word) = named
        {
            props.insert("role".into(), json!(word));
        }
        let geometry = match &p.geometry {
            Some(g) => geometry(g, i)?,
            None => Value::Null,
        };
        features.push(json!({"type": "Feature", "properties": props, "geometry": geometry}));
        names.push(label);
    }
    let mut fc = json!({"type": "FeatureCollection", "features": features});
    if let Some(n) = name {
        fc["name"] = json!(n.trim());
    }
    Ok((fc, names))
}

/// A GeoJSON importer error about `features[i]` as one about the
/// placemark.
pub(super) fn placemark_error(e: MissionError, names: &[String]) -> MissionError {
    if e.field == "features" {
        return MissionError::new("placemarks", e.message.replace("feature", "placemark"));
    }
    let Some(rest) = e.field.strip_prefix("features[") else {
        return e;
    };
    let Some((num, tail)) = rest.split_once(']') else {
        return e;
    };
    let named = num
        .parse::<usize>()
        .ok()
        .and_then(|i| names.get(i))
        .filter(|n| !n.is_empty());
    let message = match named {
        Some(n) => format!("{} (placemark {n:?})", e.message),
        None => e.message,
    };
    MissionError::new(format!("placemarks[{num}]{tail}"), message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_whole_shallow_documents_reach_the_reader() {
        assert!(well_formed("<?xml version=\"1.0\"?><a><b/><c><d>x</d></c></a>").is_ok());
        assert!(well_formed("<!-- <x> --><a></a>").is_ok());
        for (bad, says) in [
            ("<kml><Document><Placemark>", "ends inside"),
            ("<a><b></a>", "byte"),
            (&"<Folder>".repeat(200), "nest deeper"),
        ] {
            let e = collection(bad).unwrap_err();
            assert!(e.message.contains(says), "{bad}: {}", e.message);
        }
    }

    #[test]
    fn roles_come_from_extended_data_or_the_name() {
        let text = r#"<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>Test</name>
  <Placemark><name>Hole: the lake</name>
    <ExtendedData><Data name="ceiling"><value>120</value></Data></ExtendedData>
    <Polygon><outerBoundaryIs><LinearRing><coordinates>1,1 2,1 2,2 1,1</coordinates></LinearRing></outerBoundaryIs></Polygon>
  </Placemark>
  <Folder><Placemark><name>Town</name>
    <ExtendedData><Data name="role"><value>denied</value></Data></ExtendedData>
    <Point><coordinates>1.5,1.5,0</coordinates></Point>
  </Placemark></Folder>
</Document></kml>"#;
        let (fc, names) = collection(text).unwrap();
        assert_eq!(fc["name"], "Test");
        assert_eq!(names, vec!["Hole: the lake", "Town"]);
        let f = &fc["features"];
        assert_eq!(
            f[0]["properties"],
            json!({"role": "hole", "ceiling": 120.0})
        );
        assert_eq!(f[0]["geometry"]["coordinates"][0][3], json!([1.0, 1.0]));
        assert_eq!(f[1]["properties"]["role"], "denied");
        assert_eq!(
            f[1]["geometry"],
            json!({"type": "Point", "coordinates": [1.5, 1.5]})
        );
    }

    #[test]
    fn landing_is_the_role_only_when_the_name_has_no_other() {
        let mark = |name: &str| {
            format!(
                "<Placemark><name>{name}</name><Point><coordinates>1.5,1.5</coordinates></Point></Placemark>"
            )
        };
        let text = format!(
            r#"<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document>{}{}{}</Document></kml>"#,
            mark("Landing pad 2"),
            mark("Landing strip denied"),
            mark("start by the landing")
        );
        let (fc, _) = collection(&text).unwrap();
        let roles: Vec<&str> = (0..3)
            .map(|i| fc["features"][i]["properties"]["role"].as_str().unwrap())
            .collect();
        assert_eq!(roles, ["landing", "denied", "start"]);
    }
}
