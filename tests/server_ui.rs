//! The dashboard's routes (`src/server/ui.rs`) end to end: `GET /` and `GET /ui/{file}` on an
//! in-process server at `127.0.0.1:0`. The page itself is driven in a browser by
//! `tests/browser/run.sh`; here: content types, the embedded bytes equal the files in
//! `src/server/ui/`, ETag revalidation, 404s, the OpenAPI document not listing these routes,
//! and the sweep point counter the browser test reads on `/metrics`.

use bearing::server::{self, Config};
use serde_json::{json, Value};
use std::net::SocketAddr;
use tokio::sync::oneshot;

struct Server {
    addr: SocketAddr,
    stop: oneshot::Sender<()>,
    handle: tokio::task::JoinHandle<std::io::Result<()>>,
    http: reqwest::Client,
}

async fn start() -> Server {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, rx) = oneshot::channel::<()>();
    let handle = tokio::spawn(server::run(listener, Config::default(), async {
        let _ = rx.await;
    }));
    Server {
        addr,
        stop,
        handle,
        http: reqwest::Client::new(),
    }
}

impl Server {
    fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    async fn get(&self, path: &str) -> reqwest::Response {
        self.http.get(self.url(path)).send().await.unwrap()
    }

    async fn shutdown(self) {
        let _ = self.stop.send(());
        self.handle.await.unwrap().unwrap();
    }
}

fn header(r: &reqwest::Response, name: &str) -> String {
    r.headers()
        .get(name)
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default()
}

/// The `ui/...` files `index.html` loads (its `src="ui/…"` and `href="ui/…"`).
fn referenced(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"ui/", "href=\"ui/"] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').unwrap();
            out.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    out
}

#[tokio::test]
async fn index_is_html_and_every_asset_it_loads_is_served_as_on_disk() {
    let s = start().await;
    let r = s.get("/").await;
    assert_eq!(r.status(), 200);
    assert_eq!(header(&r, "content-type"), "text/html; charset=utf-8");
    assert_eq!(header(&r, "cache-control"), "no-cache");
    assert!(header(&r, "etag").starts_with('"'));
    let html = r.text().await.unwrap();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/server/ui");
    assert_eq!(
        html,
        std::fs::read_to_string(dir.join("index.html")).unwrap()
    );
    let files = referenced(&html);
    for want in [
        "app.js",
        "charts.js",
        "style.css",
        "uplot/uPlot.iife.min.js",
    ] {
        assert!(files.iter().any(|f| f == want), "index.html loads {want}");
    }
    files
        .iter()
        .any(|f| f == "uplot/LICENSE")
        .then_some(())
        .expect("the page links the vendored licence");
    for f in &files {
        let r = s.get(&format!("/ui/{f}")).await;
        assert_eq!(r.status(), 200, "/ui/{f}");
        let ct = header(&r, "content-type");
        let want = match f.rsplit('.').next().unwrap() {
            "js" => "text/javascript; charset=utf-8",
            "css" => "text/css; charset=utf-8",
            _ => "text/plain; charset=utf-8",
        };
        assert_eq!(ct, want, "/ui/{f}");
        let body = r.bytes().await.unwrap();
        assert_eq!(
            body.as_ref(),
            std::fs::read(dir.join(f)).unwrap().as_slice(),
            "/ui/{f}"
        );
    }
    s.shutdown().await;
}

#[tokio::test]
async fn etag_revalidation_answers_304_and_a_changed_tag_200() {
    let s = start().await;
    let r = s.get("/ui/app.js").await;
    let tag = header(&r, "etag");
    assert_eq!(tag.len(), 18, "{tag}");
    let again = |t: String| {
        s.http
            .get(s.url("/ui/app.js"))
            .header("if-none-match", t)
            .send()
    };
    let r = again(tag.clone()).await.unwrap();
    assert_eq!(r.status(), 304);
    assert_eq!(header(&r, "etag"), tag);
    assert!(r.bytes().await.unwrap().is_empty());
    let r = again(format!("\"0\", W/{tag}")).await.unwrap();
    assert_eq!(r.status(), 304, "a weak match in a list revalidates too");
    let r = again("\"0000000000000000\"".into()).await.unwrap();
    assert_eq!(r.status(), 200);
    // Each asset has its own tag.
    let other = header(&s.get("/ui/style.css").await, "etag");
    assert_ne!(other, tag);
    s.shutdown().await;
}

#[tokio::test]
async fn unknown_ui_paths_are_the_json_404() {
    let s = start().await;
    for path in [
        "/ui/x",
        "/ui/",
        "/ui/../Cargo.toml",
        "/ui/%2e%2e/Cargo.toml",
        "/ui/uplot",
        "/index.html",
    ] {
        let r = s.get(path).await;
        assert_eq!(r.status(), 404, "{path}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"]["code"], "not_found", "{path}: {v}");
    }
    // Only GET: a POST to the page is the JSON 405 of the other routes.
    let r = s.http.post(s.url("/")).send().await.unwrap();
    assert_eq!(r.status(), 405);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["error"]["code"], "method_not_allowed", "{v}");
    s.shutdown().await;
}

#[tokio::test]
async fn the_openapi_document_does_not_list_the_page() {
    let s = start().await;
    let doc: Value = s.get("/openapi.json").await.json().await.unwrap();
    let paths = doc["paths"].as_object().unwrap();
    assert!(paths.keys().all(|p| p != "/" && !p.starts_with("/ui")));
    assert!(paths.contains_key("/v1/sweep"));
    s.shutdown().await;
}

fn counter(metrics: &str, name: &str) -> u64 {
    metrics
        .lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
        .unwrap_or_else(|| panic!("{name} missing from /metrics"))
}

#[tokio::test]
async fn sweep_points_counter_counts_the_points_sent() {
    let s = start().await;
    let before = counter(
        &s.get("/metrics").await.text().await.unwrap(),
        "bearing_sweep_points_total",
    );
    assert_eq!(before, 0);
    let body = s
        .http
        .post(s.url("/v1/sweep"))
        .json(&json!({"from_rpm": 2300, "to_rpm": 2400, "step_rpm": 50, "direction": "up_down"}))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let lines: Vec<Value> = body
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let points = lines
        .iter()
        .filter(|l| l.get("speed_rpm").is_some())
        .count();
    let summary = &lines.last().unwrap()["summary"];
    assert_eq!(summary["points"], points);
    let after = counter(
        &s.get("/metrics").await.text().await.unwrap(),
        "bearing_sweep_points_total",
    );
    assert_eq!(after, points as u64);
    s.shutdown().await;
}
