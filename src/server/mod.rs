//! The computation server: gRPC (tonic, package `bearing.v1`, service `BearingDynamics`) and
//! REST (axum, JSON) on one port, both calling the shared service layer ([`crate::service`]).
//!
//! [`run`] takes an already-bound listener, the [`Config`] and a shutdown future, so the binary
//! (`src/bin/bearing-server.rs`) stays a thin clap wrapper and tests bind `127.0.0.1:0`.
//!
//! # Layout
//! - [`ops`]: one async function per operation, transport-independent: validate, consult the
//!   cache, run the CPU work on the [`pool`], count it. Both transports call only this.
//! - [`rest`]: axum handlers (one per operation), the JSON extractor (415 / 400 / 413), the
//!   JSON 404 / 405, health, readiness, metrics, OpenAPI and Swagger UI.
//! - [`grpc`]: the tonic `BearingDynamics` service (one method per operation) and the
//!   `grpc-timeout` deadline.
//! - [`convert`]: proto <-> wire conversions, in one place.
//! - [`proto`]: the generated code and descriptor set.
//! - [`error`]: [`ServerError`], mapped once to HTTP and once to gRPC.
//! - [`pool`]: the bounded solve pool (shedding, deadlines, cancellation flags, streaming jobs,
//!   unary jobs inline on the I/O thread with `--inline-solves`).
//! - [`metrics`]: Prometheus text.
//! - [`openapi`]: the OpenAPI 3.1 document (utoipa), committed in `openapi/openapi.json`.
//! - [`ui`]: the lab dashboard at `GET /` (static assets compiled in; a REST client only).
//!
//! # Adding an operation
//! 1. The shared function in [`crate::service`] (wire request -> wire response, `EngineError`),
//!    and the wire types in [`crate::api`] (with `utoipa::ToSchema`).
//! 2. Its messages and `rpc` in `proto/bearing/v1/bearing.proto`; the `From` impls between
//!    the proto messages and the wire types in [`convert`].
//! 3. `ops::<op>` in [`ops`] (and its name in `ops::names`): cheap validation inline, then the
//!    CPU work on the pool: `state.pool.run(deadline, move |ctx| ...)` for a unary answer, or
//!    `state.pool.stream(deadline, buffer, move |ctx, out| ...)` for a streamed one
//!    (`out.send(item)` returns `false` once the client left or the deadline passed: stop;
//!    `ctx.cancel_flag()` is the `Arc<AtomicBool>` to hand to the engine).
//! 4. A REST handler in [`rest`]: `JsonBody<Req>` in, inside `ops::track(..)`, `Json<Resp>` out
//!    (or `rest::ndjson(stream)` for `application/x-ndjson`); its route in `rest::router`; its
//!    `#[utoipa::path]` and the path (and schemas) in [`openapi::ApiDoc`].
//! 5. The gRPC method in [`grpc`]: `Req::from(request.into_inner())`, the deadline from
//!    `grpc_timeout`, `ops::track(..)`, `Response::new(resp.into())` (or
//!    `type XStream = grpc::ResponseStream<pb::Event>` and `grpc::stream(job)`).
//! 6. Regenerate the document: `UPDATE_OPENAPI=1 cargo test --release --test server_e2e openapi`.
//! 7. End-to-end tests in `tests/server_e2e.rs` (REST and gRPC equal) and `tests/python/`.
//!
//! (`ops::track` times a streamed call until its stream is returned, which for Sweep is once
//! its first point is out (`JobStream::started`), not until it ends.)
//!
//! # Operations
//! | operation | REST | gRPC |
//! |---|---|---|
//! | Solve | `POST /v1/solve` | `Solve` |
//! | Frequencies | `POST`, `GET /v1/frequencies` | `Frequencies` |
//! | Sweep | `POST /v1/sweep` (`application/x-ndjson`) | `Sweep` (server-streaming `SweepEvent`) |
//! | Spectrum | `POST /v1/spectrum` | `Spectrum` |
//! | Compare | `POST /v1/compare` | `Compare` |
//! | Resonance | `POST /v1/resonance` | `Resonance` |
//! | FitStiffness | `POST /v1/stiffness/fit` | `FitStiffness` |
//! | FitDamping | `POST /v1/damping/fit` | `FitDamping` |
//! | Simulate | `POST /v1/simulate` | `Simulate` |
//! | Attractor | `POST /v1/attractor` | `Attractor` |
//! | Bifurcation | `POST /v1/bifurcation` (`application/x-ndjson`) | `Bifurcation` (server-streaming `BifurcationEvent`) |

pub mod convert;
pub mod error;
pub mod grpc;
pub mod metrics;
pub mod openapi;
pub mod ops;
pub mod pool;
pub mod proto;
pub mod rest;
pub mod ui;

pub use error::ServerError;

use crate::service::cache::{CacheConfig, SolveCache};
use axum::serve::ListenerExt;
use metrics::Metrics;
use pool::Pool;
use std::future::Future;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::trace::{DefaultMakeSpan, DefaultOnFailure, DefaultOnResponse, TraceLayer};

/// Server settings (the binary's flags).
#[derive(Debug, Clone)]
pub struct Config {
    /// Origins allowed by CORS (`*` for any); empty: no CORS headers.
    pub cors_origins: Vec<String>,
    /// Largest request body [bytes] (REST → 413; gRPC messages likewise).
    pub body_limit_bytes: usize,
    /// The warm-start cache.
    pub cache: CacheConfig,
    /// Solves running at once (the pool's threads).
    pub workers: usize,
    /// Solves waiting for a worker before new ones are shed.
    pub queue_depth: usize,
    /// Deadline of a request that names none.
    pub default_timeout: Duration,
    /// Unary jobs run on the calling I/O thread when a solve place is free and no job waits
    /// (see [`pool`]).
    pub inline_solves: bool,
    /// Threads one sweep may use, its pool worker included: the attractor characterisations
    /// of a defective sweep's points without a stable periodic orbit run on the others
    /// (`--sweep-threads`; 1, the default, keeps every job to its worker's core).
    pub sweep_threads: usize,
}

impl Default for Config {
    fn default() -> Self {
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
        Config {
            cors_origins: Vec::new(),
            body_limit_bytes: 4 << 20,
            cache: CacheConfig::default(),
            workers,
            queue_depth: 4 * workers,
            default_timeout: Duration::from_secs(60),
            inline_solves: false,
            sweep_threads: 1,
        }
    }
}

/// What every handler shares. Cheap to clone.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The settings.
    pub config: Arc<Config>,
    /// The bounded solve pool.
    pub pool: Pool,
    /// The warm-start cache.
    pub cache: Arc<SolveCache>,
    /// The metrics.
    pub metrics: Arc<Metrics>,
    /// Cleared when shutdown starts (`/readyz` then answers 503).
    pub ready: Arc<AtomicBool>,
}

impl AppState {
    /// Fresh state for `config` (starts the pool's worker threads).
    pub fn new(config: Config) -> std::io::Result<AppState> {
        let metrics = Arc::new(Metrics::new());
        let pool = Pool::with_inline(
            config.workers,
            config.queue_depth,
            config.inline_solves,
            metrics.in_flight.clone(),
            metrics.queued.clone(),
        )?;
        Ok(AppState {
            cache: Arc::new(SolveCache::new(config.cache.clone())),
            config: Arc::new(config),
            pool,
            metrics,
            ready: Arc::new(AtomicBool::new(true)),
        })
    }
}

/// Log output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line.
    Json,
}

/// Installs the global tracing subscriber (filter from `RUST_LOG`, default `info`).
pub fn init_tracing(format: LogFormat) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt().with_env_filter(filter);
    let _already_set = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder
            .json()
            .flatten_event(true)
            .with_span_list(false)
            .try_init(),
    };
}

fn cors(origins: &[String]) -> Option<CorsLayer> {
    use axum::http::{header, HeaderValue, Method};
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(
            origins
                .iter()
                .filter_map(|o| HeaderValue::from_str(o).ok())
                .collect::<Vec<_>>(),
        )
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::OPTIONS])
            .allow_headers([header::CONTENT_TYPE, header::ACCEPT])
            .max_age(Duration::from_secs(3600)),
    )
}

/// The whole application: REST routes, the dashboard ([`ui`]), the gRPC services (tonic's routes as an axum router),
/// then the JSON 404 fallback (added after the merge, or REST 404s would come back as gRPC
/// `UNIMPLEMENTED`), CORS and request tracing. Returns the health reporter too, so shutdown can
/// mark the service NOT_SERVING.
pub async fn app(
    state: AppState,
) -> std::io::Result<(axum::Router, tonic_health::server::HealthReporter)> {
    let (reporter, health) = tonic_health::server::health_reporter();
    reporter.set_serving::<grpc::Server>().await;
    let reflection = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let io = |e: tonic_reflection::server::Error| std::io::Error::other(e.to_string());
    let grpc = tonic::service::Routes::new(grpc::server(state.clone()))
        .add_service(health)
        .add_service(reflection().build_v1().map_err(io)?)
        .add_service(reflection().build_v1alpha().map_err(io)?)
        .into_axum_router();
    let mut app = rest::router(state.clone())
        .merge(ui::router())
        .merge(grpc)
        .fallback(rest::not_found)
        .layer(axum::middleware::from_fn(rest::close_if_body_unread));
    if let Some(c) = cors(&state.config.cors_origins) {
        app = app.layer(c);
    }
    let app = app.layer(
        TraceLayer::new_for_http()
            .make_span_with(DefaultMakeSpan::new().level(tracing::Level::INFO))
            .on_response(
                DefaultOnResponse::new()
                    .level(tracing::Level::INFO)
                    .latency_unit(tower_http::LatencyUnit::Micros),
            )
            // Every 5xx would be a second line at ERROR, a shed 503 or a 504 included (two per
            // request under overload); `ops::track` logs the internal errors at ERROR itself.
            .on_failure(DefaultOnFailure::new().level(tracing::Level::DEBUG)),
    );
    Ok((app, reporter))
}

/// Serves on `listener` until `shutdown` resolves, then stops accepting, lets the requests in
/// flight finish (streams end after their current item), and returns.
pub async fn run<F>(listener: TcpListener, config: Config, shutdown: F) -> std::io::Result<()>
where
    F: Future<Output = ()> + Send + 'static,
{
    let state = AppState::new(config)?;
    let (app, reporter) = app(state.clone()).await?;
    let addr = listener.local_addr()?;
    tracing::info!(
        %addr,
        workers = state.pool.workers(),
        queue_depth = state.config.queue_depth,
        cache = state.config.cache.enabled,
        "bearing-server listening (gRPC and REST)"
    );
    let ready = state.ready.clone();
    let graceful = async move {
        shutdown.await;
        tracing::info!("shutdown requested: finishing requests in flight");
        ready.store(false, Ordering::SeqCst);
        reporter.set_not_serving::<grpc::Server>().await;
        reporter
            .set_service_status("", tonic_health::ServingStatus::NotServing)
            .await;
    };
    axum::serve(without_nagle(listener), app)
        .with_graceful_shutdown(graceful)
        .await?;
    tracing::info!("bearing-server stopped");
    Ok(())
}

/// `listener` with `TCP_NODELAY` set on every connection it accepts. HTTP/2 writes a response's
/// HEADERS, DATA and trailers as separate small segments; with Nagle's algorithm the kernel
/// holds each behind the peer's ACK of the last, which the peer delays by up to 40 ms when it
/// has nothing to send. A unary gRPC solve took 44 ms (median) from tonic's and from Python's
/// clients without this, against ~1 ms with it (README "Performance", ninth round).
pub fn without_nagle(
    listener: TcpListener,
) -> impl axum::serve::Listener<Io = tokio::net::TcpStream, Addr = std::net::SocketAddr> {
    listener.tap_io(|tcp| {
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::warn!(error = %e, "could not set TCP_NODELAY on a connection");
        }
    })
}

/// Resolves on SIGINT or SIGTERM (the binary's shutdown future).
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => tracing::info!("SIGINT"),
        () = term => tracing::info!("SIGTERM"),
    }
}
