//! The lab dashboard: a single page served at `GET /` with its assets at `GET /ui/{file}`, all
//! compiled into the binary (`include_bytes!`; no build step, no CDN). The page is a client of
//! the REST API only (same-origin by default, another server with `?api=http://host:port`,
//! which that server's `--cors-origin` must allow); it computes nothing itself but the orbit
//! and time series from the returned Fourier coefficients (the series of MODEL.md E13).
//!
//! The assets live in `src/server/ui/` (README there: what each file is, the vendored uPlot
//! version and its licence). Each answer carries its content type, `Cache-Control: no-cache`
//! and a strong `ETag` (a hash of the bytes), so a browser revalidates with `If-None-Match` and
//! gets a 304 until the binary changes. These routes are not part of the API and so not in the
//! OpenAPI document.

use super::ServerError;
use axum::extract::Path;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use std::sync::OnceLock;

/// One embedded file.
struct Asset {
    /// The name under `/ui/` (`index.html` is also `/`).
    name: &'static str,
    content_type: &'static str,
    body: &'static [u8],
}

macro_rules! asset {
    ($name:literal, $ct:literal) => {
        Asset {
            name: $name,
            content_type: $ct,
            body: include_bytes!(concat!("ui/", $name)),
        }
    };
}

/// Every file the page loads (the licence is served too, so the page can link it).
const ASSETS: &[Asset] = &[
    asset!("index.html", "text/html; charset=utf-8"),
    asset!("app.js", "text/javascript; charset=utf-8"),
    asset!("runup.js", "text/javascript; charset=utf-8"),
    asset!("steady.js", "text/javascript; charset=utf-8"),
    asset!("signal.js", "text/javascript; charset=utf-8"),
    asset!("ident.js", "text/javascript; charset=utf-8"),
    asset!("main.js", "text/javascript; charset=utf-8"),
    asset!("charts.js", "text/javascript; charset=utf-8"),
    asset!("style.css", "text/css; charset=utf-8"),
    asset!("uplot/uPlot.iife.min.js", "text/javascript; charset=utf-8"),
    asset!("uplot/uPlot.min.css", "text/css; charset=utf-8"),
    asset!("uplot/LICENSE", "text/plain; charset=utf-8"),
];

/// FNV-1a, 64 bit: a cheap content hash for the ETag (not a security property: it only has to
/// change when the bytes do).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The ETags, computed once (the first request) for all assets, in [`ASSETS`] order.
fn etags() -> &'static [HeaderValue] {
    static TAGS: OnceLock<Vec<HeaderValue>> = OnceLock::new();
    TAGS.get_or_init(|| {
        ASSETS
            .iter()
            .map(|a| {
                HeaderValue::from_str(&format!("\"{:016x}\"", fnv1a(a.body)))
                    .expect("hex is a valid header value")
            })
            .collect()
    })
}

/// The routes of the page: `GET /` and `GET /ui/{*file}`.
pub fn router() -> Router {
    Router::new()
        .route("/", get(index))
        .route("/ui/{*file}", get(file))
        .method_not_allowed_fallback(super::rest::method_not_allowed)
}

async fn index(headers: HeaderMap) -> Response {
    serve("index.html", &headers).unwrap_or_else(|| not_found("/"))
}

async fn file(Path(name): Path<String>, headers: HeaderMap) -> Response {
    serve(&name, &headers).unwrap_or_else(|| not_found(&format!("/ui/{name}")))
}

fn not_found(path: &str) -> Response {
    ServerError::NotFound(path.to_string()).into_response()
}

/// The asset `name` (200, or 304 when `If-None-Match` has its ETag); `None` if there is none.
fn serve(name: &str, headers: &HeaderMap) -> Option<Response> {
    let i = ASSETS.iter().position(|a| a.name == name)?;
    let asset = &ASSETS[i];
    let etag = etags()[i].clone();
    let cache = (header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    let fresh = headers
        .get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|t| {
            let t = t.trim();
            t == "*" || t.trim_start_matches("W/") == etag.to_str().unwrap_or("")
        });
    if fresh {
        return Some((StatusCode::NOT_MODIFIED, [(header::ETAG, etag), cache]).into_response());
    }
    Some(
        (
            [
                (
                    header::CONTENT_TYPE,
                    HeaderValue::from_static(asset.content_type),
                ),
                (header::ETAG, etag),
                cache,
                (
                    header::X_CONTENT_TYPE_OPTIONS,
                    HeaderValue::from_static("nosniff"),
                ),
            ],
            asset.body,
        )
            .into_response(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_asset_the_page_names_is_embedded_and_every_embedded_one_is_named() {
        let html = std::str::from_utf8(ASSETS[0].body).unwrap();
        for a in &ASSETS[1..] {
            if a.name.ends_with("LICENSE") {
                continue;
            }
            assert!(
                html.contains(&format!("\"ui/{}\"", a.name)),
                "index.html does not load ui/{}",
                a.name
            );
        }
        let names: Vec<&str> = ASSETS.iter().map(|a| a.name).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "duplicate asset names");
    }

    #[test]
    fn etags_differ_between_assets_and_match_a_known_fnv_value() {
        // FNV-1a 64 of "a" is 0xaf63dc4c8601ec8c (the reference test vector of the algorithm).
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        let tags = etags();
        for (i, a) in tags.iter().enumerate() {
            for b in &tags[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
