//! The dashboard (service spec "Dashboard"): the files of `web/`, embedded
//! in the binary so that it serves them from any working directory. The
//! app routes in the browser; the server answers its page URLs
//! (`/`, `/runs/{id}`, `/experiments/{id}`, `/editor`) with the same page, which loads
//! the app as ES modules from `/js/` (no build step: each module is served
//! as it is in `web/js/`). Any other path, `/js/` ones included, falls
//! through to the router's 404.

use axum::Router;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;

const INDEX: &str = include_str!("../../web/index.html");
const STYLE: &str = include_str!("../../web/style.css");

/// Every module of the app: the path it is served at (`/js/` + its path
/// under `web/js/`) and its text. A test checks that this lists every file
/// of `web/js/` and that every relative import resolves to one of them.
pub const MODULES: &[(&str, &str)] = &[
    ("/js/main.js", include_str!("../../web/js/main.js")),
    ("/js/api.js", include_str!("../../web/js/api.js")),
    ("/js/cells.js", include_str!("../../web/js/cells.js")),
    ("/js/charts.js", include_str!("../../web/js/charts.js")),
    ("/js/colors.js", include_str!("../../web/js/colors.js")),
    ("/js/dom.js", include_str!("../../web/js/dom.js")),
    ("/js/map.js", include_str!("../../web/js/map.js")),
    ("/js/tiles.js", include_str!("../../web/js/tiles.js")),
    (
        "/js/editor-map.js",
        include_str!("../../web/js/editor-map.js"),
    ),
    ("/js/stream.js", include_str!("../../web/js/stream.js")),
    (
        "/js/views/delete.js",
        include_str!("../../web/js/views/delete.js"),
    ),
    (
        "/js/views/editor.js",
        include_str!("../../web/js/views/editor.js"),
    ),
    (
        "/js/views/experiment.js",
        include_str!("../../web/js/views/experiment.js"),
    ),
    (
        "/js/views/home.js",
        include_str!("../../web/js/views/home.js"),
    ),
    (
        "/js/views/run.js",
        include_str!("../../web/js/views/run.js"),
    ),
    (
        "/js/views/run-controls.js",
        include_str!("../../web/js/views/run-controls.js"),
    ),
    (
        "/js/views/run-panels.js",
        include_str!("../../web/js/views/run-panels.js"),
    ),
];

const JAVASCRIPT: &str = "text/javascript; charset=utf-8";

/// One embedded file, always revalidated (the binary may change under it).
fn asset(content_type: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
}

async fn index() -> impl IntoResponse {
    asset("text/html; charset=utf-8", INDEX)
}

async fn style() -> impl IntoResponse {
    asset("text/css; charset=utf-8", STYLE)
}

/// The dashboard's routes (outside `/api`, no token: the page asks for one
/// when the API wants it).
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    let mut router = Router::new()
        .route("/", get(index))
        .route("/runs/{id}", get(index))
        .route("/experiments/{id}", get(index))
        .route("/editor", get(index))
        .route("/style.css", get(style));
    for &(path, body) in MODULES {
        router = router.route(path, get(move || async move { asset(JAVASCRIPT, body) }));
    }
    router
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;
    use std::path::Path;

    use axum::body::{Body, to_bytes};
    use axum::http::{Request, StatusCode};
    use tower::ServiceExt;

    use super::*;
    use crate::server::frame::Cells;

    /// The files under `dir`, as `/js/...` paths.
    fn files(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let entry = entry.unwrap();
            let name = format!("{prefix}/{}", entry.file_name().to_string_lossy());
            if entry.file_type().unwrap().is_dir() {
                files(&entry.path(), &name, out);
            } else {
                out.insert(name);
            }
        }
    }

    #[test]
    fn every_module_is_embedded_and_every_import_resolves() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("web/js");
        let mut on_disk = BTreeSet::new();
        files(&dir, "/js", &mut on_disk);
        let served: BTreeSet<String> = MODULES.iter().map(|(p, _)| p.to_string()).collect();
        assert_eq!(served, on_disk, "MODULES must list every file of web/js");
        assert!(INDEX.contains(r#"<script type="module" src="/js/main.js">"#));
        for (path, body) in MODULES {
            let base = &path[..path.rfind('/').unwrap()];
            for spec in body
                .split(" from '")
                .skip(1)
                .filter_map(|s| s.split('\'').next())
            {
                // Relative to the module's own URL (not the page's, so that
                // the app loads from /runs/5 as from /).
                let mut at: Vec<&str> = base.split('/').collect();
                for part in spec.split('/') {
                    match part {
                        "." => {}
                        ".." => {
                            at.pop();
                        }
                        p => at.push(p),
                    }
                }
                let target = at.join("/");
                assert!(
                    spec.starts_with("./") || spec.starts_with("../"),
                    "{path} imports {spec}: imports are relative"
                );
                assert!(served.contains(&target), "{path} imports {spec} = {target}");
            }
        }
    }

    async fn get_path(path: &str) -> (StatusCode, Option<String>, Option<String>, String) {
        let r = routes::<()>()
            .oneshot(Request::get(path).body(Body::empty()).unwrap())
            .await
            .unwrap();
        let h = |k| {
            r.headers()
                .get(k)
                .map(|v: &axum::http::HeaderValue| v.to_str().unwrap().to_string())
        };
        let (ty, cache) = (h(header::CONTENT_TYPE), h(header::CACHE_CONTROL));
        let status = r.status();
        let body = to_bytes(r.into_body(), usize::MAX).await.unwrap();
        (status, ty, cache, String::from_utf8(body.to_vec()).unwrap())
    }

    #[tokio::test]
    async fn modules_are_served_as_javascript_and_unknown_ones_are_not() {
        for (path, body) in MODULES {
            let (status, ty, cache, text) = get_path(path).await;
            assert_eq!(status, StatusCode::OK, "{path}");
            assert_eq!(ty.as_deref(), Some(JAVASCRIPT), "{path}");
            assert_eq!(cache.as_deref(), Some("no-cache"), "{path}");
            assert_eq!(&text, body);
        }
        for page in ["/", "/runs/5", "/experiments/2", "/editor"] {
            let (status, ty, _, text) = get_path(page).await;
            assert_eq!(status, StatusCode::OK, "{page}");
            assert_eq!(ty.as_deref(), Some("text/html; charset=utf-8"));
            assert_eq!(text, INDEX);
        }
        // The classic script of earlier versions is gone.
        for missing in ["/js/nope.js", "/js/views/nope.js", "/app.js", "/js/"] {
            assert_eq!(
                get_path(missing).await.0,
                StatusCode::NOT_FOUND,
                "{missing}"
            );
        }
    }

    /// web/tests/cells.fixture.json pins the JavaScript decoder
    /// (web/tests/cells.test.mjs) and the Rust encoder to the same bytes:
    /// each case's cells encode, on the wire, to its base64, and decode
    /// back.
    #[test]
    fn the_cell_fixture_of_the_javascript_tests_is_what_the_encoder_writes() {
        let fixture: serde_json::Value =
            serde_json::from_str(include_str!("../../web/tests/cells.fixture.json")).unwrap();
        let cases = fixture["cases"].as_array().unwrap();
        assert!(cases.len() >= 5);
        for case in cases {
            let name = case["name"].as_str().unwrap();
            let list = |k: &str| -> Vec<u64> {
                case[k]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap())
                    .collect()
            };
            let cells = Cells {
                index: list("index").into_iter().map(|v| v as u32).collect(),
                p: list("p").into_iter().map(|v| v as u8).collect(),
                u: list("u").into_iter().map(|v| v as u8).collect(),
            };
            let wire = serde_json::to_value(&cells).unwrap();
            assert_eq!(wire, case["base64"], "{name}");
            assert_eq!(
                serde_json::from_value::<Cells>(wire).unwrap(),
                cells,
                "{name}"
            );
        }
        // The long run: `count` consecutive cells from `start`, the k-th
        // with p = k % 251 and chi = 255 - k % 256, split where the u16
        // length ends.
        let long = &fixture["long_run"];
        let (start, count) = (
            long["start"].as_u64().unwrap() as u32,
            long["count"].as_u64().unwrap() as u32,
        );
        let cells = Cells {
            index: (0..count).map(|k| start + k).collect(),
            p: (0..count).map(|k| (k % 251) as u8).collect(),
            u: (0..count).map(|k| (255 - k % 256) as u8).collect(),
        };
        let blob = cells.encode();
        assert_eq!(blob.len() as u64, long["bytes"].as_u64().unwrap());
        for head in long["heads"].as_array().unwrap() {
            let at = head["at"].as_u64().unwrap() as usize;
            let hex: String = blob[at..at + 6]
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            assert_eq!(hex, head["hex"].as_str().unwrap(), "header at {at}");
        }
        assert_eq!(
            format!("{:08x}", fnv1a(&blob)),
            long["fnv1a32"].as_str().unwrap()
        );
    }

    /// 32-bit FNV-1a, as the JavaScript test computes it.
    fn fnv1a(bytes: &[u8]) -> u32 {
        bytes.iter().fold(0x811c_9dc5, |h, &b| {
            (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
        })
    }
}
