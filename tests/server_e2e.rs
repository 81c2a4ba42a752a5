//! End-to-end tests of `bearing-server`: each test starts the server in-process on
//! `127.0.0.1:0` (`bearing::server::run` with its own shutdown future) and talks to it over
//! REST (reqwest) and gRPC (the tonic client generated from `proto/bearing/v1/bearing.proto`).
//!
//! Slow requests are brute-force RK solves (`method: "rk"`, a few hundred ms here): long enough
//! to hold a worker while a test sheds, times out or shuts down around them.

use bearing::api::{ModelJson, SolveRequest, SolveResponse};
use bearing::server::proto::v1 as pb;
use bearing::server::{self, Config};
use bearing::service::cache::CacheConfig;
use pb::bearing_dynamics_client::BearingDynamicsClient;
use serde_json::{json, Value};
use std::net::SocketAddr;
use std::time::Duration;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;
use tonic::transport::Channel;

struct TestServer {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    handle: JoinHandle<std::io::Result<()>>,
    http: reqwest::Client,
}

impl TestServer {
    async fn start(config: Config) -> TestServer {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, rx) = oneshot::channel::<()>();
        let handle = tokio::spawn(server::run(listener, config, async {
            let _ = rx.await;
        }));
        TestServer {
            addr,
            stop: Some(tx),
            handle,
            http: reqwest::Client::new(),
        }
    }

    fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    async fn grpc(&self) -> BearingDynamicsClient<Channel> {
        let ch = Channel::from_shared(self.url(""))
            .unwrap()
            .connect()
            .await
            .unwrap();
        BearingDynamicsClient::new(ch)
    }

    async fn channel(&self) -> Channel {
        Channel::from_shared(self.url(""))
            .unwrap()
            .connect()
            .await
            .unwrap()
    }

    /// POST JSON; (status, headers, body as JSON).
    async fn post(&self, path: &str, body: &Value) -> (u16, reqwest::header::HeaderMap, Value) {
        let r = self
            .http
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        let headers = r.headers().clone();
        let text = r.text().await.unwrap();
        let v = serde_json::from_str(&text).unwrap_or(Value::String(text));
        (status, headers, v)
    }

    async fn get_text(&self, path: &str) -> (u16, String) {
        let r = self.http.get(self.url(path)).send().await.unwrap();
        (r.status().as_u16(), r.text().await.unwrap())
    }

    /// Waits until `n` solves are running on the pool (from `/metrics`).
    async fn wait_in_flight(&self, n: usize) {
        let want = format!("bearing_solves_in_flight {n}");
        for _ in 0..500 {
            let (_, m) = self.get_text("/metrics").await;
            if m.lines().any(|l| l == want) {
                return;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("never saw {want}");
    }

    /// Occupies a worker with a slow solve at `rpm` and waits until it runs on the pool; the
    /// handle yields that solve's response.
    async fn occupy_worker(&self, rpm: f64) -> tokio::task::JoinHandle<reqwest::Response> {
        let http = self.http.clone();
        let url = self.url("/v1/solve");
        let h = tokio::spawn(async move { http.post(url).json(&slow(rpm)).send().await.unwrap() });
        self.wait_in_flight(1).await;
        h
    }

    /// Triggers the shutdown future and waits for `run` to return.
    async fn stop(mut self) -> std::io::Result<()> {
        let _ = self.stop.take().unwrap().send(());
        tokio::time::timeout(Duration::from_secs(30), self.handle)
            .await
            .expect("server stops within 30 s")
            .expect("server task did not panic")
    }
}

fn no_cache() -> Config {
    Config {
        cache: CacheConfig {
            enabled: false,
            ..CacheConfig::default()
        },
        ..Config::default()
    }
}

/// A slow request (brute-force RK to the steady state).
fn slow(rpm: f64) -> Value {
    json!({"speed_rpm": rpm, "method": "rk"})
}

/// Equal up to a few ulps for numbers (JSON's text round trip), exactly otherwise.
fn assert_close(a: &Value, b: &Value, path: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-15 * x.abs().max(y.abs()),
                "{path}: {x} != {y}"
            );
        }
        (Value::Object(x), Value::Object(y)) => {
            let mut kx: Vec<_> = x.keys().collect();
            let mut ky: Vec<_> = y.keys().collect();
            kx.sort();
            ky.sort();
            assert_eq!(kx, ky, "{path}: keys differ");
            for k in kx {
                assert_close(&x[k], &y[k], &format!("{path}.{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths differ");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                assert_close(p, q, &format!("{path}[{i}]"));
            }
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

fn error_of(v: &Value) -> (&str, Option<&str>) {
    let e = &v["error"];
    (e["code"].as_str().unwrap_or("?"), e["field"].as_str())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn solve_is_equal_over_rest_and_grpc() {
    let s = TestServer::start(no_cache()).await;
    let req = json!({
        "model": {"defect": {}},
        "speed_rpm": 4055.0,
        "stability": true,
        "harmonics": 10
    });
    let (status, _, rest) = s.post("/v1/solve", &req).await;
    assert_eq!(status, 200, "{rest}");
    assert_eq!(rest["converged"], true);
    assert_eq!(rest["warm_start"], "none");
    assert!(rest["stability"]["max_floquet_multiplier"].is_number());

    let wire: SolveRequest = serde_json::from_value(req).unwrap();
    let mut g = s.grpc().await;
    let resp = g
        .solve(pb::SolveRequest::from(wire))
        .await
        .unwrap()
        .into_inner();
    let grpc = serde_json::to_value(SolveResponse::from(resp)).unwrap();
    assert_close(&rest, &grpc, "response");

    // Frequencies too: POST, GET and gRPC agree.
    let (st, _, post) = s
        .post("/v1/frequencies", &json!({"speed_rpm": 4055.0}))
        .await;
    assert_eq!(st, 200, "{post}");
    let (st, text) = s.get_text("/v1/frequencies?speed_rpm=4055").await;
    assert_eq!(st, 200, "{text}");
    assert_close(&post, &serde_json::from_str(&text).unwrap(), "get");
    let f = g
        .frequencies(pb::FrequenciesRequest {
            model: None,
            speed_rpm: Some(4055.0),
        })
        .await
        .unwrap()
        .into_inner();
    let f = serde_json::to_value(bearing::api::FrequenciesJson::from(f)).unwrap();
    assert_close(&post, &f, "frequencies");
    assert_close(&post, &rest["frequencies"], "solve.frequencies");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exact_repeat_is_answered_from_the_cache() {
    let s = TestServer::start(Config::default()).await;
    let req = json!({"speed_rpm": 3100.0, "model": {"defect": {}}});
    let (st, _, first) = s.post("/v1/solve", &req).await;
    assert_eq!(st, 200, "{first}");
    assert_eq!(first["warm_start"], "none");
    let (st, _, again) = s.post("/v1/solve", &req).await;
    assert_eq!(st, 200);
    assert_eq!(again["warm_start"], "cache");
    assert_eq!(again["coefficients"], first["coefficients"]);
    assert_eq!(again["route"], first["route"]);
    // The gRPC twin of the request hits the same entry.
    let wire: SolveRequest = serde_json::from_value(req).unwrap();
    let r = s
        .grpc()
        .await
        .solve(pb::SolveRequest::from(wire))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(r.warm_start, "cache");
    assert_close(
        &serde_json::to_value(SolveResponse::from(r).coefficients).unwrap(),
        &first["coefficients"],
        "grpc",
    );
    let (_, m) = s.get_text("/metrics").await;
    assert!(m.contains("bearing_cache_hits_total 2"), "{m}");
    assert!(m.contains("bearing_cache_misses_total 1"), "{m}");
    assert!(m.contains("bearing_cache_entries 1"), "{m}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn near_speed_warm_starts_from_the_cached_neighbour() {
    let s = TestServer::start(Config::default()).await;
    let (st, _, _) = s.post("/v1/solve", &json!({"speed_rpm": 4055.0})).await;
    assert_eq!(st, 200);
    // 1.1 % away: inside the default 5 % window.
    let (st, _, warm) = s.post("/v1/solve", &json!({"speed_rpm": 4100.0})).await;
    assert_eq!(st, 200, "{warm}");
    assert_eq!(warm["warm_start"], "cache");
    assert_eq!(warm["route"], "guess");
    assert_eq!(warm["converged"], true);
    // The same steady state as a cold solve (both to a 1e-12 residual; the coefficients are
    // O(1), so 1e-8 leaves four orders of margin).
    let cold = bearing::service::solve(&SolveRequest {
        speed_rpm: Some(4100.0),
        ..SolveRequest::default()
    })
    .unwrap();
    assert_eq!(cold.route, "static");
    let w: SolveResponse = serde_json::from_value(warm).unwrap();
    for (a, b) in w
        .coefficients
        .to_vector()
        .iter()
        .zip(cold.coefficients.to_vector())
    {
        assert!((a - b).abs() < 1e-8, "{a} vs {b}");
    }
    // Another model is another family: no warm start.
    let (_, _, other) = s
        .post(
            "/v1/solve",
            &json!({"speed_rpm": 4100.0, "model": {"rotor": {"damping_n_s_per_m": 250.0}}}),
        )
        .await;
    assert_eq!(other["warm_start"], "none");
    let (_, m) = s.get_text("/metrics").await;
    assert!(m.contains("bearing_cache_warm_starts_total 1"), "{m}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_inputs_are_4xx_naming_the_field() {
    let s = TestServer::start(Config {
        body_limit_bytes: 64 * 1024,
        ..Config::default()
    })
    .await;
    let cases = [
        (
            json!({"speed_rpm": 4055.0, "model": {"bearing": {"balls": 2}}}),
            "model.bearing.balls",
        ),
        (json!({"speed_rpm": -1.0}), "speed_rpm"),
        (json!({"harmonics": 8}), "speed_rpm"),
        (json!({"speed_rpm": "fast"}), "speed_rpm"),
        (json!({"speed_rpm": 4055.0, "speed": 1}), "speed"),
        (
            json!({"speed_rpm": 4055.0, "model": {"rotor": {"mass": 1.0}}}),
            "model.rotor.mass",
        ),
        (json!({"speed_rpm": 4055.0, "method": "euler"}), "method"),
        (json!({"speed_rpm": 4055.0, "timeout_ms": 0}), "timeout_ms"),
        // The schema's int64 range was wider than the server's: now both say 1..=3600000.
        (
            json!({"speed_rpm": 4055.0, "timeout_ms": 3_600_001}),
            "timeout_ms",
        ),
        (json!({"speed_rpm": 4055.0, "harmonics": 8.5}), "harmonics"),
        (json!({"speed_rpm": 0.5}), "speed_rpm"),
        (
            json!({"speed_rpm": 4055.0, "model": {"bearing": {"radial_clearance_m": 1e-12}}}),
            "model.bearing.radial_clearance_m",
        ),
        (
            json!({"speed_rpm": 4055.0, "initial_guess": {"x": {"mean": 0, "cos": [1], "sin": []},
                                                          "y": {"mean": 0, "cos": [1], "sin": [1]}}}),
            "initial_guess.x",
        ),
    ];
    for (body, field) in cases {
        let (st, _, v) = s.post("/v1/solve", &body).await;
        assert_eq!(st, 400, "{body} -> {v}");
        assert_eq!(
            error_of(&v),
            ("invalid_argument", Some(field)),
            "{body} -> {v}"
        );
        assert!(!v["error"]["message"].as_str().unwrap().is_empty());
    }

    let raw = |body: &'static str, ct: Option<&'static str>| {
        let mut r = s.http.post(s.url("/v1/solve")).body(body);
        if let Some(ct) = ct {
            r = r.header("content-type", ct);
        }
        r.send()
    };
    // Malformed JSON: 400 with serde's message.
    let r = raw("{\"speed_rpm\": 40", Some("application/json"))
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 400);
    let v: Value = r.json().await.unwrap();
    assert_eq!(error_of(&v).0, "invalid_argument");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("malformed JSON"),
        "{v}"
    );
    // Trailing garbage.
    let r = raw("{\"speed_rpm\": 4055} x", Some("application/json"))
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 400);
    // Wrong or missing content type: 415.
    for ct in [Some("text/plain"), None] {
        let r = raw("{\"speed_rpm\": 4055}", ct).await.unwrap();
        assert_eq!(r.status().as_u16(), 415, "{ct:?}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(error_of(&v).0, "unsupported_media_type");
    }
    // Oversized: 413.
    let big = json!({"speed_rpm": 4055.0, "method": "x".repeat(100_000)});
    let (st, _, v) = s.post("/v1/solve", &big).await;
    assert_eq!(st, 413, "{v}");
    assert_eq!(error_of(&v).0, "payload_too_large");
    // Unknown route: JSON 404 (not gRPC UNIMPLEMENTED); wrong method: JSON 405.
    let (st, text) = s.get_text("/v1/nope").await;
    assert_eq!(st, 404);
    assert_eq!(
        error_of(&serde_json::from_str(&text).unwrap()).0,
        "not_found"
    );
    let (st, text) = s.get_text("/v1/solve").await;
    assert_eq!(st, 405);
    assert_eq!(
        error_of(&serde_json::from_str(&text).unwrap()).0,
        "method_not_allowed"
    );
    // A gRPC call to an unknown service still gets gRPC UNIMPLEMENTED.
    let r = s
        .http
        .post(s.url("/no.Such/Method"))
        .header("content-type", "application/grpc")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["grpc-status"], "12");
    // Query parameters.
    for (q, field) in [
        ("speed_rpm=abc", "speed_rpm"),
        ("speed=1", "speed"),
        ("", "speed_rpm"),
        ("speed_rpm=-5", "speed_rpm"),
    ] {
        let (st, text) = s.get_text(&format!("/v1/frequencies?{q}")).await;
        assert_eq!(st, 400, "{q}: {text}");
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(error_of(&v), ("invalid_argument", Some(field)), "{q}");
    }

    // gRPC: INVALID_ARGUMENT with the field in the message and in `x-error-field`.
    let mut g = s.grpc().await;
    let bad = SolveRequest {
        speed_rpm: Some(4055.0),
        model: Some(ModelJson {
            bearing: Some(bearing::api::BearingJson {
                balls: Some(2),
                ..Default::default()
            }),
            ..Default::default()
        }),
        ..SolveRequest::default()
    };
    let e = g.solve(pb::SolveRequest::from(bad)).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert!(
        e.message().starts_with("model.bearing.balls:"),
        "{}",
        e.message()
    );
    assert_eq!(
        e.metadata().get("x-error-field").unwrap(),
        "model.bearing.balls"
    );
    let e = g.solve(pb::SolveRequest::default()).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert!(e.message().starts_with("speed_rpm:"), "{}", e.message());
    // Nothing above was a 5xx.
    let (_, m) = s.get_text("/metrics").await;
    assert!(!m.contains("code=\"internal\""), "{m}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn non_converged_solve_is_200_with_converged_false() {
    let s = TestServer::start(no_cache()).await;
    let (st, _, v) = s
        .post(
            "/v1/solve",
            // No cold route lands at 1080 rpm (at 4055 rpm the time-integration route's
            // Newton converges within one iteration).
            &json!({"speed_rpm": 1080.0, "model": {"defect": {}}, "max_iterations": 1}),
        )
        .await;
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["converged"], false);
    assert!(v["residual_norm"].as_f64().unwrap() > 0.0);
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deadline_is_504_and_deadline_exceeded() {
    let s = TestServer::start(no_cache()).await;
    let mut body = slow(4055.0);
    body["timeout_ms"] = json!(1);
    let t0 = std::time::Instant::now();
    let (st, _, v) = s.post("/v1/solve", &body).await;
    assert_eq!(st, 504, "{v}");
    assert_eq!(error_of(&v).0, "deadline_exceeded");
    assert!(t0.elapsed() < Duration::from_secs(2));

    // gRPC, the request's own `timeout_ms`.
    let mut g = s.grpc().await;
    let mut req: SolveRequest = serde_json::from_value(slow(4000.0)).unwrap();
    req.timeout_ms = Some(1);
    let e = g.solve(pb::SolveRequest::from(req)).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::DeadlineExceeded, "{e:?}");

    // gRPC, the `grpc-timeout` header. tonic's Channel also enforces that header on the client
    // side (answering CANCELLED first), so this call goes through a plain hyper HTTP/2 client
    // to see the server's own answer.
    let hc = hyper_util::client::legacy::Client::builder(hyper_util::rt::TokioExecutor::new())
        .http2_only(true)
        .build_http::<tonic::body::Body>();
    let mut raw = BearingDynamicsClient::with_origin(hc, s.url("").parse().unwrap());
    let req: SolveRequest = serde_json::from_value(slow(3900.0)).unwrap();
    let mut r = tonic::Request::new(pb::SolveRequest::from(req));
    r.set_timeout(Duration::from_millis(30));
    let e = raw.solve(r).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::DeadlineExceeded, "{e:?}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn full_queue_sheds_with_503_and_resource_exhausted() {
    let s = TestServer::start(Config {
        workers: 1,
        queue_depth: 0,
        ..no_cache()
    })
    .await;
    let first = s.occupy_worker(4055.0).await;
    let mut shed = 0;
    let mut others = Vec::new();
    for i in 0..3 {
        let http = s.http.clone();
        let url = s.url("/v1/solve");
        others.push(tokio::spawn(async move {
            http.post(url)
                .json(&slow(3000.0 + 10.0 * f64::from(i)))
                .send()
                .await
                .unwrap()
        }));
    }
    for o in others {
        let r = o.await.unwrap();
        if r.status().as_u16() == 503 {
            shed += 1;
            assert_eq!(r.headers()["retry-after"], "1");
            let v: Value = r.json().await.unwrap();
            assert_eq!(error_of(&v).0, "resource_exhausted");
        } else {
            assert_eq!(r.status().as_u16(), 200);
        }
    }
    assert!(shed >= 1, "no request was shed");
    assert_eq!(first.await.unwrap().status().as_u16(), 200);
    // Over gRPC while the worker is busy.
    let busy = s.occupy_worker(4100.0).await;
    let req: SolveRequest = serde_json::from_value(slow(4200.0)).unwrap();
    let e = s.grpc().await.solve(pb::SolveRequest::from(req)).await;
    let e = e.expect_err("the pool is busy");
    assert_eq!(e.code(), tonic::Code::ResourceExhausted, "{e:?}");
    assert_eq!(busy.await.unwrap().status().as_u16(), 200);
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_finishes_the_request_in_flight() {
    let s = TestServer::start(no_cache()).await;
    let in_flight = {
        let http = s.http.clone();
        let url = s.url("/v1/solve");
        tokio::spawn(async move {
            let r = http.post(url).json(&slow(4055.0)).send().await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        })
    };
    s.wait_in_flight(1).await;
    let addr = s.addr;
    s.stop().await.expect("run() returns Ok");
    let (st, v) = in_flight.await.unwrap();
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["converged"], true);
    // The listener is closed.
    assert!(tokio::net::TcpStream::connect(addr).await.is_err());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_reflection_and_readiness() {
    use tonic_health::pb::health_check_response::ServingStatus;
    use tonic_health::pb::{health_client::HealthClient, HealthCheckRequest};
    let s = TestServer::start(Config::default()).await;
    let mut h = HealthClient::new(s.channel().await);
    for service in ["bearing.v1.BearingDynamics", ""] {
        let r = h
            .check(HealthCheckRequest {
                service: service.into(),
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(r.status(), ServingStatus::Serving, "{service:?}");
    }

    use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1::server_reflection_request::MessageRequest;
    use tonic_reflection::pb::v1::server_reflection_response::MessageResponse;
    use tonic_reflection::pb::v1::ServerReflectionRequest;
    let mut refl = ServerReflectionClient::new(s.channel().await);
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut stream = refl
        .server_reflection_info(tokio_stream::once(req))
        .await
        .unwrap()
        .into_inner();
    let msg = stream.message().await.unwrap().unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = msg.message_response else {
        panic!("unexpected reflection answer {msg:?}");
    };
    let names: Vec<_> = list.service.iter().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"bearing.v1.BearingDynamics"), "{names:?}");
    assert!(names.contains(&"grpc.health.v1.Health"), "{names:?}");
    // v1alpha answers too.
    {
        use tonic_reflection::pb::v1alpha::server_reflection_client::ServerReflectionClient as C;
        use tonic_reflection::pb::v1alpha::server_reflection_request::MessageRequest as M;
        use tonic_reflection::pb::v1alpha::ServerReflectionRequest as R;
        let mut c = C::new(s.channel().await);
        let req = R {
            host: String::new(),
            message_request: Some(M::ListServices(String::new())),
        };
        let mut st = c
            .server_reflection_info(tokio_stream::once(req))
            .await
            .unwrap()
            .into_inner();
        assert!(st.message().await.unwrap().is_some());
    }

    assert_eq!(
        s.get_text("/healthz").await,
        (200, "{\"status\":\"ok\"}".into())
    );
    assert_eq!(
        s.get_text("/readyz").await,
        (200, "{\"status\":\"ready\"}".into())
    );
    let (st, html) = s.get_text("/docs/").await;
    assert_eq!(st, 200);
    assert!(html.to_lowercase().contains("swagger"), "{html}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_requests_latency_cache_and_iterations() {
    let s = TestServer::start(Config::default()).await;
    let (st, _, _) = s.post("/v1/solve", &json!({"speed_rpm": 4055.0})).await;
    assert_eq!(st, 200);
    let (st, _, _) = s.post("/v1/solve", &json!({"speed_rpm": 4055.0})).await;
    assert_eq!(st, 200);
    let (st, _, _) = s.post("/v1/solve", &json!({"speed_rpm": -4.0})).await;
    assert_eq!(st, 400);
    let req: SolveRequest = serde_json::from_value(json!({"speed_rpm": 4150.0})).unwrap();
    s.grpc()
        .await
        .solve(pb::SolveRequest::from(req))
        .await
        .unwrap();
    let (st, m) = s.get_text("/metrics").await;
    assert_eq!(st, 200);
    for line in [
        "bearing_requests_total{code=\"ok\",operation=\"solve\",transport=\"rest\"} 2",
        "bearing_requests_total{code=\"invalid_argument\",operation=\"solve\",transport=\"rest\"} 1",
        "bearing_requests_total{code=\"ok\",operation=\"solve\",transport=\"grpc\"} 1",
        "bearing_request_duration_seconds_count{operation=\"solve\",transport=\"rest\"} 3",
        "bearing_solves_in_flight 0",
        "bearing_solves_queued 0",
        "bearing_cache_hits_total 1",
        "bearing_cache_misses_total 2",
        "bearing_cache_warm_starts_total 1",
        "bearing_solve_iterations_count{method=\"hb\"} 2",
    ] {
        assert!(m.lines().any(|l| l == line), "missing {line:?} in\n{m}");
    }
    assert!(m.contains("bearing_cache_bytes "), "{m}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_only_for_configured_origins() {
    let s = TestServer::start(Config {
        cors_origins: vec!["http://dash.lab".into()],
        ..Config::default()
    })
    .await;
    let preflight = |origin: &'static str| {
        s.http
            .request(reqwest::Method::OPTIONS, s.url("/v1/solve"))
            .header("origin", origin)
            .header("access-control-request-method", "POST")
            .header("access-control-request-headers", "content-type")
            .send()
    };
    let r = preflight("http://dash.lab").await.unwrap();
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "http://dash.lab"
    );
    let r = preflight("http://elsewhere").await.unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    s.stop().await.unwrap();

    let s = TestServer::start(Config::default()).await;
    let r = s
        .http
        .get(s.url("/healthz"))
        .header("origin", "http://dash.lab")
        .send()
        .await
        .unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    s.stop().await.unwrap();
}

/// The committed `openapi/openapi.json` is the document the server serves.
/// Regenerate: `UPDATE_OPENAPI=1 cargo test --release --test server_e2e openapi`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn openapi_document_is_committed() {
    let s = TestServer::start(Config::default()).await;
    let (st, served) = s.get_text("/openapi.json").await;
    assert_eq!(st, 200);
    let served: Value = serde_json::from_str(&served).unwrap();
    assert_eq!(served["openapi"], "3.1.0");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("openapi/openapi.json");
    if std::env::var_os("UPDATE_OPENAPI").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, bearing::server::openapi::document_json()).unwrap();
    }
    let committed = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_OPENAPI=1 writes it)", path.display()));
    let committed: Value = serde_json::from_str(&committed).unwrap();
    assert!(
        committed == served,
        "openapi/openapi.json differs from the served document: regenerate it with \
         `UPDATE_OPENAPI=1 cargo test --release --test server_e2e openapi` and commit it"
    );
    assert_eq!(
        serde_json::to_value(bearing::server::openapi::document()).unwrap(),
        served
    );
    s.stop().await.unwrap();
}

// ------------------------------------------------------------------ the operations beyond solve

use bearing::api::ops::{
    CompareRequest, CompareResponse, DampingFitRequest, DampingFitResponse, ResonanceRequest,
    ResonanceResponse, SimulateRequest, SimulateResponse, SpectrumRequest, SpectrumResponse,
    StiffnessFitRequest, StiffnessFitResponse, SweepRequest,
};
use bearing::server::convert::SweepLine;
use std::time::Instant;

/// An NDJSON response read line by line as it arrives.
struct Lines {
    status: u16,
    content_type: String,
    /// Each line with the time it arrived (from just before the request was sent).
    lines: Vec<(Duration, Value)>,
    /// Until the body ended.
    total: Duration,
}

impl TestServer {
    async fn post_lines(&self, path: &str, body: &Value) -> Lines {
        let t0 = Instant::now();
        let mut r = self
            .http
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        let content_type = r
            .headers()
            .get("content-type")
            .map(|v| v.to_str().unwrap().to_string())
            .unwrap_or_default();
        let mut buf = Vec::new();
        let mut lines = Vec::new();
        while let Some(chunk) = r.chunk().await.unwrap() {
            let at = t0.elapsed();
            buf.extend_from_slice(&chunk);
            while let Some(i) = buf.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = buf.drain(..=i).collect();
                let v: Value = serde_json::from_slice(&line).unwrap_or_else(|e| {
                    panic!("not JSON ({e}): {}", String::from_utf8_lossy(&line))
                });
                lines.push((at, v));
            }
        }
        assert!(buf.is_empty(), "unterminated last line");
        Lines {
            status,
            content_type,
            lines,
            total: t0.elapsed(),
        }
    }

    /// The in-flight gauge now.
    async fn in_flight(&self) -> i64 {
        let (_, m) = self.get_text("/metrics").await;
        m.lines()
            .find_map(|l| l.strip_prefix("bearing_solves_in_flight "))
            .and_then(|v| v.trim().parse().ok())
            .expect("bearing_solves_in_flight in /metrics")
    }

    /// Waits (at most `limit`) for the pool to be idle; how long it took.
    async fn idle_within(&self, limit: Duration) -> Duration {
        let t0 = Instant::now();
        while t0.elapsed() < limit {
            if self.in_flight().await == 0 {
                return t0.elapsed();
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("the pool was still busy after {limit:?}");
    }
}

/// The long sweep of the cancellation tests: 1001 points of the defective model, about 6 s
/// of compute here (the points near 1070 rpm take up to a second each).
fn long_sweep() -> Value {
    json!({"model": {"defect": {}}, "from_rpm": 1000.0, "to_rpm": 6000.0, "step_rpm": 5.0})
}

/// Collects a gRPC sweep stream as wire lines (the status of a failure, if any, last).
async fn grpc_sweep(
    g: &mut BearingDynamicsClient<Channel>,
    req: pb::SweepRequest,
) -> (Vec<SweepLine>, Option<tonic::Status>) {
    let mut s = match g.sweep(req).await {
        Ok(r) => r.into_inner(),
        Err(e) => return (Vec::new(), Some(e)),
    };
    let mut lines = Vec::new();
    loop {
        match s.message().await {
            Ok(Some(ev)) => lines.push(SweepLine::from(ev.event.expect("an event"))),
            Ok(None) => return (lines, None),
            Err(e) => return (lines, Some(e)),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweep_streams_points_as_solved_then_the_summary_over_rest_and_grpc() {
    let s = TestServer::start(no_cache()).await;
    let req =
        json!({"model": {"defect": {}}, "from_rpm": 2000.0, "to_rpm": 4000.0, "step_rpm": 10.0});
    let r = s.post_lines("/v1/sweep", &req).await;
    assert_eq!(r.status, 200);
    assert_eq!(r.content_type, "application/x-ndjson");
    let (summary, points) = r.lines.split_last().expect("lines");
    assert_eq!(points.len(), 201);
    for (i, (_, p)) in points.iter().enumerate() {
        let rpm = p["speed_rpm"].as_f64().expect("a point line");
        assert!(
            (rpm - (2000.0 + 10.0 * i as f64)).abs() < 1e-9,
            "point {i}: {rpm}"
        );
        assert_eq!(p["direction"], "up");
        // K = 8 harmonics of VC/ν: 8ν of them for a period-ν point (issue 12).
        let nu = p["period"].as_u64().expect("a period") as usize;
        assert_eq!(p["amplitude"]["x"].as_array().unwrap().len(), 8 * nu);
        assert!(p["coefficients"]["y"]["mean"].is_number());
    }
    assert_eq!(summary.1["summary"]["points"], 201, "{}", summary.1);
    // Streamed: the first point arrived long before the stream ended.
    let first = points[0].0;
    eprintln!(
        "first line after {first:?}, stream ended after {:?}",
        r.total
    );
    assert!(
        first.as_secs_f64() < 0.5 * r.total.as_secs_f64(),
        "first line after {first:?}, stream ended after {:?}",
        r.total
    );

    // gRPC: the same events, equal to the REST lines.
    let wire: SweepRequest = serde_json::from_value(req).unwrap();
    let (lines, err) = grpc_sweep(&mut s.grpc().await, wire.into()).await;
    assert!(err.is_none(), "{err:?}");
    assert!(matches!(lines.last(), Some(SweepLine::Summary(_))));
    assert!(lines[..lines.len() - 1]
        .iter()
        .all(|l| matches!(l, SweepLine::Point(_))));
    let rest = Value::Array(r.lines.into_iter().map(|(_, v)| v).collect());
    assert_close(&rest, &serde_json::to_value(&lines).unwrap(), "sweep");
    let (_, m) = s.get_text("/metrics").await;
    for t in ["rest", "grpc"] {
        let line = format!(
            "bearing_requests_total{{code=\"ok\",operation=\"sweep\",transport=\"{t}\"}} 1"
        );
        assert!(m.lines().any(|l| l == line), "missing {line:?} in\n{m}");
    }
    s.stop().await.unwrap();
}

/// Starts [`long_sweep`] over REST, reads its first line (1000 rpm) while the sweep runs, drops
/// the connection, and returns how soon the pool was idle (at most 2 s, or it panics).
async fn rest_sweep_left_after_its_first_line(s: &TestServer) -> Duration {
    let mut r = s
        .http
        .post(s.url("/v1/sweep"))
        .json(&long_sweep())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let chunk = r.chunk().await.unwrap().expect("a first chunk");
    let first: Value =
        serde_json::from_slice(chunk.split(|&b| b == b'\n').next().unwrap()).unwrap();
    assert_eq!(first["speed_rpm"], 1000.0);
    assert_eq!(s.in_flight().await, 1, "the sweep is running");
    drop(r);
    s.idle_within(Duration::from_secs(2)).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweep_stops_when_the_client_disconnects() {
    let s = TestServer::start(no_cache()).await;
    let t = rest_sweep_left_after_its_first_line(&s).await;
    eprintln!("REST: pool idle {t:?} after the disconnect");

    // gRPC: take the first event, then drop the call (the client cancels it).
    let wire: SweepRequest = serde_json::from_value(long_sweep()).unwrap();
    let mut g = s.grpc().await;
    let mut stream = g
        .sweep(pb::SweepRequest::from(wire))
        .await
        .unwrap()
        .into_inner();
    let ev = stream.message().await.unwrap().unwrap();
    assert!(matches!(ev.event, Some(pb::sweep_event::Event::Point(_))));
    assert_eq!(s.in_flight().await, 1, "the sweep is running");
    drop(stream);
    let t = s.idle_within(Duration::from_secs(2)).await;
    eprintln!("gRPC: pool idle {t:?} after the cancel");
    // Not an error of the server's.
    let (_, m) = s.get_text("/metrics").await;
    assert!(!m.contains("code=\"internal\""), "{m}");
    s.stop().await.unwrap();
}

/// `sweep_threads: 2`: the defective 2000→4000 rpm sweep, whose 3040–3070 rpm points are
/// characterised on the helper, streams the same lines as on one thread, value for value;
/// and a client that leaves a long sweep still frees the pool at once (the helper's
/// characterisations stop with the job's flag).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_on_helper_threads_streams_the_same_lines_and_stops_with_its_client() {
    let one = TestServer::start(no_cache()).await;
    let two = TestServer::start(Config {
        sweep_threads: 2,
        ..no_cache()
    })
    .await;
    let req =
        json!({"model": {"defect": {}}, "from_rpm": 2000.0, "to_rpm": 4000.0, "step_rpm": 10.0});
    let (a, b) = (
        one.post_lines("/v1/sweep", &req).await,
        two.post_lines("/v1/sweep", &req).await,
    );
    assert_eq!((a.status, b.status), (200, 200));
    let values = |r: Lines| r.lines.into_iter().map(|(_, v)| v).collect::<Vec<_>>();
    let (a, b) = (values(a), values(b));
    let characterised = a.iter().filter(|v| v.get("attractor").is_some()).count();
    assert!(characterised >= 4, "{characterised} points characterised");
    assert_eq!(a.len(), 202);
    assert_eq!(a, b);
    one.stop().await.unwrap();

    let t = rest_sweep_left_after_its_first_line(&two).await;
    eprintln!("two threads: pool idle {t:?} after the disconnect");
    two.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweep_and_resonance_deadlines_end_the_work() {
    let s = TestServer::start(no_cache()).await;
    // REST: the stream ends with an error line after the points sent so far.
    let mut body = long_sweep();
    body["timeout_ms"] = json!(200);
    let r = s.post_lines("/v1/sweep", &body).await;
    assert_eq!(r.status, 200);
    assert!(r.total < Duration::from_secs(2), "{:?}", r.total);
    let (last, points) = r.lines.split_last().unwrap();
    assert!(!points.is_empty());
    assert!(points.iter().all(|(_, p)| p["speed_rpm"].is_number()));
    assert_eq!(error_of(&last.1).0, "deadline_exceeded", "{}", last.1);
    s.idle_within(Duration::from_secs(2)).await;

    // gRPC, the request's `timeout_ms`: DEADLINE_EXCEEDED after some points.
    let mut wire: SweepRequest = serde_json::from_value(long_sweep()).unwrap();
    wire.timeout_ms = Some(200);
    let t0 = Instant::now();
    let (lines, err) = grpc_sweep(&mut s.grpc().await, wire.into()).await;
    let err = err.expect("the deadline ends the call");
    assert_eq!(err.code(), tonic::Code::DeadlineExceeded, "{err:?}");
    assert!(t0.elapsed() < Duration::from_secs(2));
    assert!(!lines.is_empty() && lines.iter().all(|l| matches!(l, SweepLine::Point(_))));
    s.idle_within(Duration::from_secs(2)).await;

    // gRPC, the `grpc-timeout` header (through plain hyper: tonic's Channel would cancel first).
    let hc = hyper_util::client::legacy::Client::builder(hyper_util::rt::TokioExecutor::new())
        .http2_only(true)
        .build_http::<tonic::body::Body>();
    let mut raw = BearingDynamicsClient::with_origin(hc, s.url("").parse().unwrap());
    let wire: SweepRequest = serde_json::from_value(long_sweep()).unwrap();
    let mut req = tonic::Request::new(pb::SweepRequest::from(wire));
    req.set_timeout(Duration::from_millis(300));
    let mut st = raw.sweep(req).await.unwrap().into_inner();
    let e = loop {
        match st.message().await {
            Ok(Some(_)) => continue,
            Ok(None) => panic!("the stream ended without the deadline"),
            Err(e) => break e,
        }
    };
    assert_eq!(e.code(), tonic::Code::DeadlineExceeded, "{e:?}");
    s.idle_within(Duration::from_secs(2)).await;

    // Resonance runs a whole sweep on the pool: its deadline stops it too.
    let t0 = Instant::now();
    let (st, _, v) = s
        .post(
            "/v1/resonance",
            &json!({"model": {"defect": {}}, "step_rpm": 5.0, "timeout_ms": 200}),
        )
        .await;
    assert_eq!(st, 504, "{v}");
    assert_eq!(error_of(&v).0, "deadline_exceeded");
    assert!(t0.elapsed() < Duration::from_secs(1));
    s.idle_within(Duration::from_secs(2)).await;
    s.stop().await.unwrap();
}

/// E21 data from K_c = 7.26e9, clearance 2 µm, W_r = 431.49 N, θs = π/4 (noise-free).
fn load_test() -> Value {
    let (kc, d0, wr, ts) = (7.26e9f64, 1e-6f64, 431.49f64, std::f64::consts::FRAC_PI_4);
    let measurements: Vec<Value> = (3..=12)
        .map(|i| {
            let dr = d0 + 10e-6 + 2e-6 * f64::from(i);
            let g = 2.0 * (dr * ts.cos() - d0).max(0.0).powf(1.5) * ts.cos()
                + (dr - d0).max(0.0).powf(1.5);
            json!({"load_n": 2.0 * kc * g - wr, "displacement_m": dr})
        })
        .collect();
    json!({"measurements": measurements, "rotor_weight_n": wr})
}

/// A free decay with c = 200 N·s/m on M = 22 kg, 150 Hz.
fn free_decay() -> Value {
    let (m, c, wn) = (22.0f64, 200.0f64, 2.0 * std::f64::consts::PI * 150.0);
    let sig = c / (2.0 * m);
    let wd = (wn * wn - sig * sig).sqrt();
    let t: Vec<f64> = (0..8192).map(|i| f64::from(i) / 16384.0).collect();
    let x: Vec<f64> = t
        .iter()
        .map(|t| 1e-5 * (-sig * t).exp() * (wd * t).cos())
        .collect();
    json!({"time_s": t, "displacement_m": x})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unary_operations_are_equal_over_rest_and_grpc() {
    let s = TestServer::start(no_cache()).await;
    let mut g = s.grpc().await;
    // REST and gRPC for one request: both succeed, and their answers are equal as JSON (the
    // gRPC reply converted with the From impls); the REST answer.
    macro_rules! both {
        ($path:expr, $body:expr, $req:ty, $resp:ty, $method:ident, $pb:ty) => {{
            let body: Value = $body;
            let (st, _, rest) = s.post($path, &body).await;
            assert_eq!(st, 200, "{}: {rest}", $path);
            let req: $req = serde_json::from_value(body).unwrap();
            let reply = g
                .$method(<$pb>::from(req))
                .await
                .unwrap_or_else(|e| panic!("{}: {e:?}", $path));
            let grpc = serde_json::to_value(<$resp>::from(reply.into_inner())).unwrap();
            assert_close(&rest, &grpc, $path);
            rest
        }};
    }

    // Simulate: a short series (its samples are then the signal of a spectrum).
    let sim = both!(
        "/v1/simulate",
        json!({"model": {"defect": {}}, "speed_rpm": 4055.0, "duration_s": 0.125,
               "sample_rate_hz": 8192.0}),
        SimulateRequest,
        SimulateResponse,
        simulate,
        pb::SimulateRequest
    );
    assert_eq!(sim["time_s"].as_array().unwrap().len(), 1024);
    assert_eq!(sim["sample_rate_hz"], 8192.0);

    // Spectrum of the steady state (line) and of the simulated signal.
    let line = both!(
        "/v1/spectrum",
        json!({"model": {"defect": {}}, "speed_rpm": 4055.0}),
        SpectrumRequest,
        SpectrumResponse,
        spectrum,
        pb::SpectrumRequest
    );
    assert_eq!(line["source"], "line");
    let labels: Vec<&str> = line["peaks"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p["label"].as_str())
        .collect();
    assert!(labels.contains(&"VC/BPFO"), "{labels:?}");
    let signal = both!(
        "/v1/spectrum",
        json!({"model": {"defect": {}}, "speed_rpm": 4055.0, "window": "flat_top",
               "signal": {"sample_rate_hz": 8192.0, "x": sim["x_m"], "y": sim["y_m"]}}),
        SpectrumRequest,
        SpectrumResponse,
        spectrum,
        pb::SpectrumRequest
    );
    assert_eq!(signal["source"], "signal");
    assert_eq!(signal["x"].as_array().unwrap().len(), 513);

    // Compare.
    let cmp = both!(
        "/v1/compare",
        json!({"speed_rpm": 4055.0}),
        CompareRequest,
        CompareResponse,
        compare,
        pb::CompareRequest
    );
    assert_eq!(cmp["converged"], true);
    assert!(cmp["y"]["second"]["ratio"].as_f64().unwrap() > 1.0, "{cmp}");

    // Resonance (a sweep on the pool), healthy, the default range and passes.
    let res = both!(
        "/v1/resonance",
        json!({}),
        ResonanceRequest,
        ResonanceResponse,
        resonance,
        pb::ResonanceRequest
    );
    assert_eq!(res["linear_estimates"].as_array().unwrap().len(), 2);
    assert!(!res["resonances"].as_array().unwrap().is_empty(), "{res}");

    // The fits.
    let k = both!(
        "/v1/stiffness/fit",
        load_test(),
        StiffnessFitRequest,
        StiffnessFitResponse,
        fit_stiffness,
        pb::FitStiffnessRequest
    );
    let kc = k["contact_stiffness_n_per_m1_5"].as_f64().unwrap();
    assert!((kc / 7.26e9 - 1.0).abs() < 1e-6, "{k}");
    assert_eq!(k["ci95"].as_array().unwrap().len(), 2);
    assert_eq!(k["clearance_ci95"], Value::Null);
    assert_eq!(k["points"], 10);
    let mut with_clearance = load_test();
    with_clearance["fit_clearance"] = json!(true);
    let k = both!(
        "/v1/stiffness/fit",
        with_clearance,
        StiffnessFitRequest,
        StiffnessFitResponse,
        fit_stiffness,
        pb::FitStiffnessRequest
    );
    assert_eq!(k["clearance_ci95"].as_array().unwrap().len(), 2, "{k}");
    let d = both!(
        "/v1/damping/fit",
        free_decay(),
        DampingFitRequest,
        DampingFitResponse,
        fit_damping,
        pb::FitDampingRequest
    );
    let c = d["damping_n_s_per_m"].as_f64().unwrap();
    assert!((c / 200.0 - 1.0).abs() < 0.02, "{d}");

    let (_, m) = s.get_text("/metrics").await;
    for op in [
        "simulate",
        "spectrum",
        "compare",
        "resonance",
        "fit_stiffness",
        "fit_damping",
    ] {
        let line =
            format!("bearing_requests_total{{code=\"ok\",operation=\"{op}\",transport=\"grpc\"}}");
        assert!(m.lines().any(|l| l.starts_with(&line)), "missing {line:?}");
    }
    assert!(m.contains("bearing_solves_in_flight 0"), "{m}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_inputs_for_the_operations_name_the_field() {
    let s = TestServer::start(Config::default()).await;
    let sweep = |extra: Value| {
        let mut b = json!({"from_rpm": 2000.0, "to_rpm": 2100.0, "step_rpm": 10.0});
        for (k, v) in extra.as_object().unwrap() {
            b[k] = v.clone();
        }
        b
    };
    let signal = |nx: usize, ny: usize| {
        json!({"speed_rpm": 4055.0,
               "signal": {"sample_rate_hz": 8192.0, "x": vec![0.0; nx], "y": vec![0.0; ny]}})
    };
    let mut neg = load_test();
    neg["measurements"][0]["load_n"] = json!(-5.0);
    let mut unknown_point = load_test();
    unknown_point["measurements"][1]["force"] = json!(1.0);
    let cases = [
        ("/v1/sweep", sweep(json!({"to_rpm": 1000.0})), "to_rpm"),
        ("/v1/sweep", sweep(json!({"step_rpm": 0.0})), "step_rpm"),
        (
            "/v1/sweep",
            sweep(json!({"direction": "sideways"})),
            "direction",
        ),
        (
            "/v1/sweep",
            json!({"to_rpm": 2100.0, "step_rpm": 10.0}),
            "from_rpm",
        ),
        ("/v1/sweep", sweep(json!({"timeout_ms": 0})), "timeout_ms"),
        ("/v1/sweep", sweep(json!({"speed_rpm": 1.0})), "speed_rpm"),
        (
            "/v1/sweep",
            sweep(json!({"model": {"bearing": {"balls": 2}}})),
            "model.bearing.balls",
        ),
        ("/v1/spectrum", json!({}), "speed_rpm"),
        ("/v1/spectrum", signal(64, 63), "signal.y"),
        ("/v1/spectrum", signal(4, 4), "signal.x"),
        (
            "/v1/spectrum",
            json!({"speed_rpm": 4055.0, "window": "hamming"}),
            "window",
        ),
        (
            "/v1/spectrum",
            json!({"speed_rpm": 4055.0, "signal": {"sample_rate_hz": 1.0, "x": [], "y": [], "z": []}}),
            "signal.z",
        ),
        ("/v1/compare", json!({"harmonics": 8}), "speed_rpm"),
        (
            "/v1/compare",
            json!({"speed_rpm": 4055.0, "defect": {}}),
            "defect",
        ),
        (
            "/v1/resonance",
            json!({"direction": "sideways"}),
            "direction",
        ),
        ("/v1/resonance", json!({"step": 5.0}), "step"),
        ("/v1/stiffness/fit", neg, "measurements[0].load_n"),
        ("/v1/stiffness/fit", unknown_point, "measurements[1].force"),
        (
            "/v1/stiffness/fit",
            json!({"measurements": []}),
            "measurements",
        ),
        (
            "/v1/damping/fit",
            json!({"time_s": [0.0], "displacement_m": [0.0], "mass": 1}),
            "mass",
        ),
        (
            "/v1/simulate",
            json!({"speed_rpm": 4055.0, "duration_s": 1000.0}),
            "duration_s",
        ),
        ("/v1/simulate", json!({"duration_s": 0.1}), "speed_rpm"),
        (
            "/v1/simulate",
            json!({"speed_rpm": 4055.0, "start": "moving"}),
            "start",
        ),
    ];
    for (path, body, field) in cases {
        let r = s.http.post(s.url(path)).json(&body).send().await.unwrap();
        let status = r.status().as_u16();
        let ct = r.headers()["content-type"].to_str().unwrap().to_string();
        let v: Value = r.json().await.unwrap();
        assert_eq!(status, 400, "{path} {body} -> {v}");
        assert_eq!(
            ct, "application/json",
            "{path}: a plain error, not a stream"
        );
        assert_eq!(
            error_of(&v),
            ("invalid_argument", Some(field)),
            "{path} {body} -> {v}"
        );
    }

    // gRPC: INVALID_ARGUMENT naming the field, before any event of a sweep.
    let mut g = s.grpc().await;
    let bad: SweepRequest = serde_json::from_value(sweep(json!({"to_rpm": 1000.0}))).unwrap();
    let (lines, e) = grpc_sweep(&mut g, bad.into()).await;
    let e = e.expect("an error");
    assert!(lines.is_empty());
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert_eq!(e.metadata().get("x-error-field").unwrap(), "to_rpm");
    let bad: StiffnessFitRequest = serde_json::from_value({
        let mut b = load_test();
        b["measurements"][0]["load_n"] = json!(-5.0);
        b
    })
    .unwrap();
    let e = g
        .fit_stiffness(pb::FitStiffnessRequest::from(bad))
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert!(
        e.message().starts_with("measurements[0].load_n:"),
        "{}",
        e.message()
    );
    let e = g
        .simulate(pb::SimulateRequest {
            speed_rpm: Some(4055.0),
            duration_s: Some(1000.0),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert_eq!(e.metadata().get("x-error-field").unwrap(), "duration_s");
    let e = g
        .spectrum(pb::SpectrumRequest::default())
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert!(e.message().starts_with("speed_rpm:"), "{}", e.message());
    let (_, m) = s.get_text("/metrics").await;
    assert!(!m.contains("code=\"internal\""), "{m}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_ends_a_sweep_in_flight_after_its_current_point() {
    let s = TestServer::start(no_cache()).await;
    let mut r = s
        .http
        .post(s.url("/v1/sweep"))
        .json(&long_sweep())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let first = r.chunk().await.unwrap().expect("a first chunk");
    let reader = tokio::spawn(async move {
        let mut body = first.to_vec();
        while let Some(c) = r.chunk().await.unwrap() {
            body.extend_from_slice(&c);
        }
        body
    });
    let t0 = Instant::now();
    s.stop().await.expect("run() returns Ok");
    // Far sooner than the ~6 s the whole sweep takes.
    assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", t0.elapsed());
    let body = reader.await.unwrap();
    let lines: Vec<Value> = std::str::from_utf8(&body)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let (last, points) = lines.split_last().unwrap();
    assert!(!points.is_empty() && points.iter().all(|p| p["speed_rpm"].is_number()));
    assert_eq!(error_of(last).0, "unavailable", "{last}");
}

// ---- Found by the soak test (bench/soak.py) ----

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_json_array_is_not_a_request() {
    // serde's derived structs also take an array of their fields in order; the API takes
    // objects only (this one used to be solved at 3000 rpm).
    let s = TestServer::start(no_cache()).await;
    let body = json!([null, 3000.0, null, null, null, null, null, null, null, null]);
    let (st, _, v) = s.post("/v1/solve", &body).await;
    assert_eq!(st, 400, "{v}");
    assert_eq!(error_of(&v).0, "invalid_argument");
    let msg = v["error"]["message"].as_str().unwrap();
    assert!(msg.contains("must be a JSON object, got an array"), "{msg}");
    s.stop().await.unwrap();
}

/// One raw HTTP/1.1 exchange on `conn`: (status, lower-case head, body).
async fn raw_exchange(conn: &mut tokio::net::TcpStream, request: &str) -> (u16, String, String) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    conn.write_all(request.as_bytes()).await.unwrap();
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    let head_end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i + 4;
        }
        let n = conn.read(&mut chunk).await.unwrap();
        assert!(n > 0, "connection closed before a response");
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).to_ascii_lowercase();
    let len: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .map_or(0, |v| v.trim().parse().unwrap());
    while buf.len() < head_end + len {
        let n = conn.read(&mut chunk).await.unwrap();
        assert!(n > 0, "connection closed inside the body");
        buf.extend_from_slice(&chunk[..n]);
    }
    let status = head[9..12].parse().unwrap();
    let body = String::from_utf8_lossy(&buf[head_end..head_end + len]).into_owned();
    (status, head, body)
}

fn post_raw(path: &str, content_type: &str, body: &str) -> String {
    format!(
        "POST {path} HTTP/1.1\r\nhost: t\r\ncontent-type: {content_type}\r\ncontent-length: {}\r\n\r\n{body}",
        body.len()
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_answer_before_the_body_is_read_says_connection_close() {
    // A 415 or 404 is written without reading the body, after which hyper ends the connection;
    // without `Connection: close` a keep-alive client sent its next request into the closed
    // socket (a broken pipe under the soak). A 400 reads the body: the connection stays.
    let s = TestServer::start(no_cache()).await;
    let body = r#"{"speed_rpm": 3000}"#;
    for (path, ct, want) in [
        ("/v1/solve", "text/plain", 415),
        ("/v1/nope", "application/json", 404),
    ] {
        let mut c = tokio::net::TcpStream::connect(s.addr).await.unwrap();
        let (st, head, _) = raw_exchange(&mut c, &post_raw(path, ct, body)).await;
        assert_eq!(st, want, "{head}");
        assert!(head.contains("connection: close"), "{path}: {head}");
    }
    let mut c = tokio::net::TcpStream::connect(s.addr).await.unwrap();
    let bad = post_raw("/v1/solve", "application/json", r#"{"speed_rpm": -1}"#);
    let (st, head, _) = raw_exchange(&mut c, &bad).await;
    assert_eq!(st, 400);
    assert!(!head.contains("connection: close"), "{head}");
    let (st, _, v) = raw_exchange(
        &mut c,
        &post_raw("/v1/frequencies", "application/json", body),
    )
    .await;
    assert_eq!(st, 200, "the connection was not reusable: {v}");
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_are_400_even_when_the_pool_is_full() {
    // The checks that need no computation run before the pool: a bad request is its 400, not a
    // 503 that a retry turns into the 400 (spectrum, compare, resonance, simulate and the fits
    // were only checked on the pool).
    let s = TestServer::start(Config {
        workers: 1,
        queue_depth: 0,
        ..no_cache()
    })
    .await;
    let busy = s.occupy_worker(4055.0).await;
    let cases = [
        (
            "/v1/spectrum",
            json!({"speed_rpm": 3000, "window": "hamming"}),
            "window",
        ),
        (
            "/v1/spectrum",
            json!({"speed_rpm": 3000, "signal": {"sample_rate_hz": 1000.0, "x": [1.0, 2.0], "y": [1.0]}}),
            "signal.x",
        ),
        ("/v1/compare", json!({"speed_rpm": -1}), "speed_rpm"),
        ("/v1/resonance", json!({"step_rpm": 0}), "step_rpm"),
        (
            "/v1/simulate",
            json!({"speed_rpm": 3000, "duration_s": 100}),
            "duration_s",
        ),
        (
            "/v1/simulate",
            json!({"speed_rpm": 3000, "start": "moving"}),
            "start",
        ),
        (
            "/v1/stiffness/fit",
            json!({"measurements": [{"load_n": 100.0, "displacement_m": 1e-5}]}),
            "measurements",
        ),
        (
            "/v1/damping/fit",
            json!({"time_s": [0.0, 1.0, 2.0], "displacement_m": [1.0, 2.0]}),
            "displacement_m",
        ),
    ];
    for (path, body, field) in cases {
        let (st, _, v) = s.post(path, &body).await;
        assert_eq!(st, 400, "{path} {body}: {v}");
        assert_eq!(error_of(&v), ("invalid_argument", Some(field)), "{path}");
    }
    // A good one is shed: the pool was full all along.
    let (st, _, v) = s.post("/v1/spectrum", &json!({"speed_rpm": 3000})).await;
    assert_eq!(st, 503, "{v}");
    assert_eq!(busy.await.unwrap().status().as_u16(), 200);
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shutdown_during_the_last_point_of_a_sweep_ends_it_with_unavailable() {
    // Two points of ~0.1 s each (K = 64, N = 8192); the shutdown comes while the second, the
    // last, is solved: the engine finishes, the point is withheld, and the summary could not
    // go out, so the stream used to end after the first point with neither summary nor error.
    let s = TestServer::start(no_cache()).await;
    let body = json!({"from_rpm": 2345.0, "to_rpm": 2346.0, "step_rpm": 1.0,
                      "harmonics": 64, "samples": 8192});
    let mut r = s
        .http
        .post(s.url("/v1/sweep"))
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let mut buf = r.chunk().await.unwrap().expect("the first point").to_vec();
    let reader = tokio::spawn(async move {
        while let Some(c) = r.chunk().await.unwrap() {
            buf.extend_from_slice(&c);
        }
        buf
    });
    s.stop().await.expect("run() returns Ok");
    let body = reader.await.unwrap();
    let lines: Vec<Value> = std::str::from_utf8(&body)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let (last, points) = lines.split_last().unwrap();
    assert_eq!(points.len(), 1, "{lines:?}");
    assert_eq!(points[0]["speed_rpm"], 2345.0);
    assert_eq!(error_of(last).0, "unavailable", "{last}");
}

// ------------------------------------------------------------------ attractor, bifurcation

use bearing::api::attractor::{AttractorRequest, AttractorResponse, BifurcationRequest};
use bearing::server::convert::BifurcationLine;

/// Collects a gRPC bifurcation stream as wire lines (the status of a failure, if any, last).
async fn grpc_bifurcation(
    g: &mut BearingDynamicsClient<Channel>,
    req: pb::BifurcationRequest,
) -> (Vec<BifurcationLine>, Option<tonic::Status>) {
    let mut s = match g.bifurcation(req).await {
        Ok(r) => r.into_inner(),
        Err(e) => return (Vec::new(), Some(e)),
    };
    let mut lines = Vec::new();
    loop {
        match s.message().await {
            Ok(Some(ev)) => lines.push(BifurcationLine::from(ev.event.expect("an event"))),
            Ok(None) => return (lines, None),
            Err(e) => return (lines, Some(e)),
        }
    }
}

/// Cheap per-speed options for the e2e tests (the classes at these speeds are the same as with
/// the defaults: tests/engine_attractor.rs checks them there).
fn quick() -> Value {
    json!({"transient_periods_min": 100, "window_periods": 64, "lyapunov_warmup_periods": 16})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn attractor_and_bifurcation_are_equal_over_rest_and_grpc() {
    let s = TestServer::start(no_cache()).await;
    // The study's defect at 1310 rpm: a period-2 orbit (its multipliers and the P² fixed point
    // are checked in tests/engine_attractor.rs), with a two-start multistart.
    let req = json!({"model": {"defect": {}}, "speed_rpm": 1310.0, "options": quick(),
                     "multistart": {"count": 1, "size": 0.2, "seed": 3}});
    let (st, _, rest) = s.post("/v1/attractor", &req).await;
    assert_eq!(st, 200, "{rest}");
    assert_eq!(rest["class"], "period-p", "{}", rest["reason"]);
    assert_eq!(rest["period"], 2);
    assert_eq!(rest["poincare"].as_array().unwrap().len(), 64);
    assert!(rest["spectrum"]["peaks"].as_array().unwrap().len() > 1);
    let found = rest["attractors"].as_array().unwrap();
    let starts: usize = found
        .iter()
        .map(|f| f["starts"].as_array().unwrap().len())
        .sum();
    assert_eq!(starts, 2, "the static start and one random start");
    let wire: AttractorRequest = serde_json::from_value(req).unwrap();
    let g = s
        .grpc()
        .await
        .attractor(pb::AttractorRequest::from(wire))
        .await
        .unwrap()
        .into_inner();
    let grpc = serde_json::to_value(AttractorResponse::from(g)).unwrap();
    assert_close(&rest, &grpc, "attractor");

    // The diagram over 1300–1330 rpm (period 2 throughout in a run-up), REST and gRPC equal.
    let req = json!({"model": {"defect": {}}, "from_rpm": 1300.0, "to_rpm": 1330.0,
                     "step_rpm": 10.0, "options": quick(), "max_points_per_speed": 8});
    let r = s.post_lines("/v1/bifurcation", &req).await;
    assert_eq!(r.status, 200);
    assert_eq!(r.content_type, "application/x-ndjson");
    let (summary, points) = r.lines.split_last().expect("lines");
    assert_eq!(points.len(), 4);
    for (i, (_, p)) in points.iter().enumerate() {
        assert_eq!(p["index"], i);
        assert_eq!(p["direction"], "up");
        assert_eq!(p["speed_rpm"].as_f64().unwrap(), 1300.0 + 10.0 * i as f64);
        assert!(p["class"].is_string());
        assert_eq!(p["poincare"].as_array().unwrap().len(), 8);
    }
    assert_eq!(summary.1["summary"]["points"], 4, "{}", summary.1);
    let wire: BifurcationRequest = serde_json::from_value(req).unwrap();
    let (lines, err) = grpc_bifurcation(&mut s.grpc().await, wire.into()).await;
    assert!(err.is_none(), "{err:?}");
    let rest = Value::Array(r.lines.into_iter().map(|(_, v)| v).collect());
    assert_close(&rest, &serde_json::to_value(&lines).unwrap(), "bifurcation");
    let (_, m) = s.get_text("/metrics").await;
    for op in ["attractor", "bifurcation"] {
        for t in ["rest", "grpc"] {
            let line = format!(
                "bearing_requests_total{{code=\"ok\",operation=\"{op}\",transport=\"{t}\"}} 1"
            );
            assert!(m.lines().any(|l| l == line), "missing {line:?}");
        }
    }
    s.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn attractor_and_bifurcation_bad_input_names_the_field() {
    let s = TestServer::start(no_cache()).await;
    let diagram = |extra: Value| {
        let mut b = json!({"from_rpm": 1000.0, "to_rpm": 2000.0, "step_rpm": 10.0});
        b.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        b
    };
    let cases = [
        ("/v1/attractor", json!({}), "speed_rpm"),
        (
            "/v1/attractor",
            json!({"speed_rpm": 1500.0, "options": {"window_periods": 40, "max_period": 16}}),
            "options.window_periods",
        ),
        (
            "/v1/attractor",
            json!({"speed_rpm": 1500.0, "options": {"max_period": 17}}),
            "options.max_period",
        ),
        (
            "/v1/attractor",
            json!({"speed_rpm": 1500.0, "start": [0.0, 1.0, 2.0]}),
            "start",
        ),
        (
            "/v1/attractor",
            json!({"speed_rpm": 1500.0, "multistart": {"count": 17}}),
            "multistart.count",
        ),
        (
            "/v1/attractor",
            json!({"speed_rpm": 1500.0, "options": {"window": 64}}),
            "options.window",
        ),
        (
            "/v1/bifurcation",
            diagram(json!({"step_rpm": 0.01})),
            "step_rpm",
        ),
        (
            "/v1/bifurcation",
            diagram(json!({"to_rpm": 900.0})),
            "to_rpm",
        ),
        (
            "/v1/bifurcation",
            diagram(json!({"max_points_per_speed": 0})),
            "max_points_per_speed",
        ),
        (
            "/v1/bifurcation",
            diagram(json!({"direction": "sideways"})),
            "direction",
        ),
    ];
    for (path, body, field) in cases {
        let (status, _, v) = s.post(path, &body).await;
        assert_eq!(status, 400, "{path} {body} -> {v}");
        assert_eq!(
            error_of(&v),
            ("invalid_argument", Some(field)),
            "{path} {body} -> {v}"
        );
    }
    let mut g = s.grpc().await;
    let bad: BifurcationRequest =
        serde_json::from_value(diagram(json!({"step_rpm": 0.01}))).unwrap();
    let (lines, e) = grpc_bifurcation(&mut g, bad.into()).await;
    let e = e.expect("an error");
    assert!(lines.is_empty());
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert_eq!(e.metadata().get("x-error-field").unwrap(), "step_rpm");
    let e = g
        .attractor(pb::AttractorRequest {
            speed_rpm: Some(1500.0),
            options: Some(pb::AttractorOptions {
                max_period: Some(0),
                ..Default::default()
            }),
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    assert_eq!(
        e.metadata().get("x-error-field").unwrap(),
        "options.max_period"
    );
    s.stop().await.unwrap();
}

/// A client that leaves stops the diagram (REST: the connection dropped; gRPC: the call
/// cancelled): the pool is idle again within a couple of periods' integration.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bifurcation_stops_when_the_client_disconnects() {
    let s = TestServer::start(no_cache()).await;
    let long = json!({"model": {"defect": {}}, "from_rpm": 1000.0, "to_rpm": 2000.0,
                      "step_rpm": 1.0, "options": quick()});
    let mut r = s
        .http
        .post(s.url("/v1/bifurcation"))
        .json(&long)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let chunk = r.chunk().await.unwrap().expect("a first chunk");
    let first: Value =
        serde_json::from_slice(chunk.split(|&b| b == b'\n').next().unwrap()).unwrap();
    assert_eq!(first["speed_rpm"], 1000.0);
    assert_eq!(s.in_flight().await, 1, "the diagram is running");
    drop(r);
    let t = s.idle_within(Duration::from_secs(2)).await;
    eprintln!("REST: pool idle {t:?} after the disconnect");
    let wire: BifurcationRequest = serde_json::from_value(long).unwrap();
    let mut g = s.grpc().await;
    let mut stream = g
        .bifurcation(pb::BifurcationRequest::from(wire))
        .await
        .unwrap()
        .into_inner();
    let ev = stream.message().await.unwrap().unwrap();
    assert!(matches!(
        ev.event,
        Some(pb::bifurcation_event::Event::Point(_))
    ));
    drop(stream);
    let t = s.idle_within(Duration::from_secs(2)).await;
    eprintln!("gRPC: pool idle {t:?} after the cancel");
    s.stop().await.unwrap();
}

/// `truncation_tolerance` on the wire (issue 14): the answer names the K it used, equal over
/// REST and gRPC (field 50); the bound is a 422 naming the estimate, a bad value a 400 naming
/// the field; a sweep's points carry their `harmonics`, each estimate within the tolerance.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn truncation_tolerance_over_rest_and_grpc() {
    let s = TestServer::start(no_cache()).await;
    let req = json!({"model": {"defect": {}}, "speed_rpm": 4055.0, "truncation_tolerance": 1e-3});
    let (status, _, rest) = s.post("/v1/solve", &req).await;
    assert_eq!(status, 200, "{rest}");
    // K = 8 leaves ~4e-3 at 4055 rpm; the ladder's next rung, 12, meets 1e-3.
    assert_eq!(rest["harmonics"], 12, "{rest}");
    assert!(rest["truncation_estimate"].as_f64().unwrap() <= 1e-3);
    assert_eq!(
        rest["coefficients"]["x"]["cos"].as_array().unwrap().len(),
        12
    );
    let wire: SolveRequest = serde_json::from_value(req).unwrap();
    let mut g = s.grpc().await;
    let resp = g
        .solve(pb::SolveRequest::from(wire))
        .await
        .unwrap()
        .into_inner();
    assert_close(
        &rest,
        &serde_json::to_value(SolveResponse::from(resp)).unwrap(),
        "response",
    );

    let (status, _, e) = s
        .post(
            "/v1/solve",
            &json!({"model": {"defect": {}}, "speed_rpm": 1000.0, "truncation_tolerance": 1e-6}),
        )
        .await;
    assert_eq!(status, 422, "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("MAX_HARMONICS = 128"),
        "{e}"
    );
    for bad in [json!(0.5), json!(0.0), json!(1e-12)] {
        let (status, _, e) = s
            .post(
                "/v1/solve",
                &json!({"speed_rpm": 4055.0, "truncation_tolerance": bad}),
            )
            .await;
        assert_eq!(status, 400, "{e}");
        assert_eq!(
            error_of(&e),
            ("invalid_argument", Some("truncation_tolerance")),
            "{e}"
        );
    }

    let sweep = json!({"model": {"defect": {}}, "from_rpm": 1200.0, "to_rpm": 1250.0,
                       "step_rpm": 10.0, "truncation_tolerance": 1e-3});
    let r = s.post_lines("/v1/sweep", &sweep).await;
    assert_eq!(r.status, 200);
    let (_, points) = r.lines.split_last().expect("lines");
    assert_eq!(points.len(), 6);
    for (_, p) in points {
        let k = p["harmonics"].as_u64().unwrap() as usize;
        assert_eq!(p["amplitude"]["x"].as_array().unwrap().len(), k, "{p}");
        if p["converged"] == true {
            assert!(
                k > 8 && p["truncation_estimate"].as_f64().unwrap() <= 1e-3,
                "{p}"
            );
        }
    }
    let wire: SweepRequest = serde_json::from_value(sweep).unwrap();
    let (lines, err) = grpc_sweep(&mut g, wire.into()).await;
    assert!(err.is_none(), "{err:?}");
    let rest = Value::Array(r.lines.into_iter().map(|(_, v)| v).collect());
    assert_close(&rest, &serde_json::to_value(&lines).unwrap(), "sweep");
    s.stop().await.unwrap();
}

/// Every connection the server accepts has `TCP_NODELAY` (`server::without_nagle`, what
/// `server::run` serves on): without it, Nagle's algorithm holds an HTTP/2 response's later
/// small frames behind the client's delayed ACK, and a unary gRPC solve took 44 ms instead of
/// ~1 ms. Checked on the accepted socket itself (Linux leaves the option off by default, so
/// the assertion fails without the wrapper), not by timing.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn accepted_connections_do_not_wait_for_nagle() {
    use axum::serve::Listener;
    let plain = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = plain.local_addr().unwrap();
    let mut listener = server::without_nagle(plain);
    let client = tokio::spawn(async move { tokio::net::TcpStream::connect(addr).await });
    let (io, _) = listener.accept().await;
    assert!(
        io.nodelay().unwrap(),
        "accepted connection without TCP_NODELAY"
    );
    // The default, for contrast: a socket accepted without the wrapper has it off.
    let raw = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let raw_addr = raw.local_addr().unwrap();
    let c2 = tokio::spawn(async move { tokio::net::TcpStream::connect(raw_addr).await });
    let (io2, _) = raw.accept().await.unwrap();
    assert!(!io2.nodelay().unwrap());
    client.await.unwrap().unwrap();
    c2.await.unwrap().unwrap();
}
