//! The web dashboard: a small single-page application served by the same binary as the API.
//!
//! Every page (`/`, `/jobs/{id}`, `/jobs/{id}/designs/{k}`, `/compare`, `/compare/jobs`) is the
//! same app shell; the scripts read the address and draw the page, so any page can be loaded
//! directly or bookmarked.
//! The scripts, the style sheet, the plotting library (Plotly, vendored from npm, see
//! `dashboard/vendor/VENDORED.md`) and the bundled example documents are compiled into the binary:
//! the dashboard needs nothing from the internet.
//!
//! Caching: the shell is `no-cache` (it is tiny and names the assets); it refers to the assets
//! under `/assets/v{VERSION}/…`, where `VERSION` is a hash of every asset's content, and those
//! addresses are immutable. The same assets are also served under `/assets/…` without the version,
//! revalidated by `ETag`.

use std::sync::OnceLock;

use axum::extract::Path;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

/// One embedded file: its name under `/assets/`, content type and bytes.
struct Asset {
    name: &'static str,
    content_type: &'static str,
    body: &'static [u8],
}

const JS: &str = "text/javascript; charset=utf-8";
const JSON: &str = "application/json";

macro_rules! asset {
    ($name:literal, $type:expr, $path:literal) => {
        Asset { name: $name, content_type: $type, body: include_bytes!($path) }
    };
}

static ASSETS: &[Asset] = &[
    asset!("app.css", "text/css; charset=utf-8", "dashboard/app.css"),
    asset!("app.js", JS, "dashboard/app.js"),
    asset!("api.js", JS, "dashboard/api.js"),
    asset!("util.js", JS, "dashboard/util.js"),
    asset!("beam.js", JS, "dashboard/beam.js"),
    asset!("plots.js", JS, "dashboard/plots.js"),
    asset!("page-jobs.js", JS, "dashboard/page-jobs.js"),
    asset!("page-job.js", JS, "dashboard/page-job.js"),
    asset!("page-design.js", JS, "dashboard/page-design.js"),
    asset!("page-compare.js", JS, "dashboard/page-compare.js"),
    asset!("page-compare-jobs.js", JS, "dashboard/page-compare-jobs.js"),
    asset!("view-optimisation.js", JS, "dashboard/view-optimisation.js"),
    asset!("live.js", JS, "dashboard/live.js"),
    asset!("front-table.js", JS, "dashboard/front-table.js"),
    asset!("plot-parallel.js", JS, "dashboard/plot-parallel.js"),
    asset!("priorities.js", JS, "dashboard/priorities.js"),
    asset!("exports.js", JS, "dashboard/exports.js"),
    asset!("hypervolume.js", JS, "dashboard/hypervolume.js"),
    asset!("favicon.svg", "image/svg+xml", "dashboard/favicon.svg"),
    asset!("plotly.min.js", JS, "dashboard/vendor/plotly.min.js"),
    asset!("plotly.LICENSE", "text/plain; charset=utf-8", "dashboard/vendor/plotly.LICENSE"),
    asset!("VENDORED.md", "text/markdown; charset=utf-8", "dashboard/vendor/VENDORED.md"),
    asset!("examples/m-shape.json", JSON, "../../examples/m-shape.json"),
    asset!("examples/ramp.json", JSON, "../../examples/ramp.json"),
    asset!("examples/parameter-study.json", JSON, "../../examples/parameter-study.json"),
];

const SHELL: &str = include_str!("dashboard/index.html");

/// The dashboard's routes. Merge them into the API router; they hold no state of their own.
pub fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(shell))
        .route("/jobs", get(shell))
        .route("/jobs/{id}", get(shell))
        .route("/jobs/{id}/designs/{k}", get(shell))
        .route("/compare", get(shell))
        .route("/compare/jobs", get(shell))
        .route("/favicon.ico", get(favicon))
        .route("/assets/{*path}", get(asset))
}

/// A short hash of every asset (FNV-1a, 64 bits), so a new build gets new asset addresses.
fn version() -> &'static str {
    static VERSION: OnceLock<String> = OnceLock::new();
    VERSION.get_or_init(|| {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for asset in ASSETS {
            for byte in asset.name.bytes().chain(asset.body.iter().copied()) {
                hash ^= u64::from(byte);
                hash = hash.wrapping_mul(0x0100_0000_01b3);
            }
        }
        format!("{:012x}", hash >> 16)
    })
}

fn rendered_shell() -> &'static str {
    static PAGE: OnceLock<String> = OnceLock::new();
    PAGE.get_or_init(|| SHELL.replace("{{ASSETS}}", &format!("/assets/v{}", version())))
}

async fn shell() -> Response {
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static("text/html; charset=utf-8")),
            (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
            (header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff")),
            (header::REFERRER_POLICY, HeaderValue::from_static("same-origin")),
        ],
        rendered_shell(),
    )
        .into_response()
}

async fn favicon() -> Response {
    serve(find("favicon.svg").expect("embedded favicon"), false, &HeaderMap::new())
}

async fn asset(Path(path): Path<String>, headers: HeaderMap) -> Response {
    let (name, immutable) = match path.strip_prefix('v').and_then(|rest| rest.split_once('/')) {
        Some((v, name)) if v == version() => (name, true),
        // An address of an older build: serve today's file, but do not let it be cached for long.
        Some((v, name)) if v.len() == 12 && v.bytes().all(|b| b.is_ascii_hexdigit()) => {
            (name, false)
        }
        _ => (path.as_str(), false),
    };
    match find(name) {
        Some(asset) => serve(asset, immutable, &headers),
        None => (
            StatusCode::NOT_FOUND,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            format!("no dashboard asset named {name:?}\n"),
        )
            .into_response(),
    }
}

fn find(name: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.name == name)
}

fn serve(asset: &'static Asset, immutable: bool, request: &HeaderMap) -> Response {
    let etag = format!("\"{}-{}\"", version(), asset.body.len());
    let cache = if immutable { "public, max-age=31536000, immutable" } else { "no-cache" };
    let fresh = request
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.split(',').any(|tag| tag.trim() == etag));
    let headers = [
        (header::CACHE_CONTROL, HeaderValue::from_static(cache)),
        (header::ETAG, HeaderValue::from_str(&etag).expect("ascii etag")),
        (header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff")),
    ];
    if fresh {
        return (StatusCode::NOT_MODIFIED, headers).into_response();
    }
    let mut response = (headers, asset.body).into_response();
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(asset.content_type));
    response
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::http::Request;
    use tower::ServiceExt;

    async fn get(path: &str) -> Response {
        router::<()>().oneshot(Request::get(path).body(Body::empty()).unwrap()).await.unwrap()
    }

    #[tokio::test]
    async fn every_page_is_the_shell_and_names_versioned_assets() {
        for path in
            ["/", "/jobs/3f2a", "/jobs/3f2a/designs/4", "/compare?d=a:1", "/compare/jobs?jobs=a,b"]
        {
            let response = get(path).await;
            assert_eq!(response.status(), StatusCode::OK, "{path}");
            assert_eq!(response.headers()[header::CONTENT_TYPE], "text/html; charset=utf-8");
        }
        assert!(rendered_shell().contains(&format!("/assets/v{}/app.js", version())));
        assert!(!rendered_shell().contains("{{"));
    }

    #[tokio::test]
    async fn assets_have_types_and_cache_headers() {
        let versioned = get(&format!("/assets/v{}/app.js", version())).await;
        assert_eq!(versioned.status(), StatusCode::OK);
        assert_eq!(versioned.headers()[header::CONTENT_TYPE], JS);
        assert!(versioned.headers()[header::CACHE_CONTROL].to_str().unwrap().contains("immutable"));
        let plain = get("/assets/examples/m-shape.json").await;
        assert_eq!(plain.headers()[header::CONTENT_TYPE], JSON);
        assert_eq!(plain.headers()[header::CACHE_CONTROL], "no-cache");
        assert_eq!(get("/assets/nothing.js").await.status(), StatusCode::NOT_FOUND);
        assert_eq!(get("/assets/v000000000000/app.css").await.status(), StatusCode::OK);
    }

    #[test]
    fn every_asset_the_scripts_import_is_embedded() {
        for asset in ASSETS.iter().filter(|a| a.name.ends_with(".js")) {
            let text = std::str::from_utf8(asset.body).unwrap_or("");
            for (at, _) in text.match_indices("from './") {
                let rest = &text[at + "from './".len()..];
                let name = &rest[..rest.find('\'').expect("a closing quote")];
                assert!(find(name).is_some(), "{} imports {name}, not embedded", asset.name);
            }
        }
    }
}
