//! `bearing-server`: the gRPC + REST computation server. A thin wrapper: flags (each with an
//! environment variable) -> [`bearing::server::Config`], bind, [`bearing::server::run`] until
//! SIGINT/SIGTERM.

use anyhow::Context;
use bearing::server::{self, Config, LogFormat};
use bearing::service::cache::CacheConfig;
use clap::Parser;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "bearing-server",
    version,
    about = "Rotor–ball-bearing dynamics server: gRPC (bearing.v1.BearingDynamics) and REST on one port"
)]
struct Args {
    /// Address to listen on (gRPC and REST share it).
    #[arg(long, env = "BEARING_LISTEN", default_value = "127.0.0.1:8080")]
    listen: String,
    /// Log format.
    #[arg(long, env = "BEARING_LOG_FORMAT", value_enum, default_value = "text")]
    log_format: LogFormat,
    /// Origins allowed by CORS (repeat, or a comma list; `*` for any). Default: none.
    #[arg(long, env = "BEARING_CORS_ORIGIN", value_delimiter = ',')]
    cors_origin: Vec<String>,
    /// Largest request body [bytes] (413 beyond).
    #[arg(long, env = "BEARING_BODY_LIMIT_BYTES", default_value_t = 4 << 20)]
    body_limit_bytes: usize,
    /// Bound on the warm-start cache [bytes].
    #[arg(long, env = "BEARING_CACHE_MAX_BYTES", default_value_t = 64 << 20)]
    cache_max_bytes: u64,
    /// Seconds an unread cache entry is kept.
    #[arg(long, env = "BEARING_CACHE_IDLE_SECS", default_value_t = 600)]
    cache_idle_secs: u64,
    /// Relative speed window of a warm start (0.05: within 5 % of the requested speed).
    #[arg(long, env = "BEARING_CACHE_WINDOW", default_value_t = 0.05)]
    cache_window: f64,
    /// Turn the warm-start cache off (every solve runs cold).
    #[arg(long, env = "BEARING_NO_CACHE")]
    no_cache: bool,
    /// Solves running at once (default: the number of cores).
    #[arg(long, env = "BEARING_WORKERS")]
    workers: Option<usize>,
    /// Solves waiting for a worker before new ones are shed with 503 / RESOURCE_EXHAUSTED
    /// (default: 4 per worker).
    #[arg(long, env = "BEARING_QUEUE_DEPTH")]
    queue_depth: Option<usize>,
    /// Threads of the async runtime (network, JSON, protobuf, cache hits); the solves run on
    /// the `--workers` threads. Default: a quarter of the cores, at least 1.
    #[arg(long, env = "BEARING_IO_THREADS")]
    io_threads: Option<usize>,
    /// Run a unary job (a solve) on the I/O thread that received it when a solve place is free
    /// and no job waits, instead of handing it to a solve thread: no thread hand-off (less CPU
    /// per solve), but that I/O thread does nothing else until the solve returns, and a client
    /// that disconnects does not stop it (its deadline does). Pays when `--io-threads` exceed
    /// `--workers` or for a dedicated single-core server; see the README's "Performance".
    #[arg(long, env = "BEARING_INLINE_SOLVES")]
    inline_solves: bool,
    /// Threads one sweep may use, its solve worker included (1..=64): a defective sweep's
    /// attractor characterisations (its points without a stable periodic orbit) run on the
    /// others while the continuation goes on; the points are the same. Above 1 a sweep can
    /// use more cores than `--workers` counts.
    #[arg(long, env = "BEARING_SWEEP_THREADS", default_value_t = 1,
          value_parser = clap::value_parser!(u16).range(1..=64))]
    sweep_threads: u16,
    /// Deadline of a request that names none [ms].
    #[arg(long, env = "BEARING_DEFAULT_TIMEOUT_MS", default_value_t = 60_000)]
    default_timeout_ms: u64,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    server::init_tracing(a.log_format);
    anyhow::ensure!(
        a.cache_window.is_finite() && (0.0..1.0).contains(&a.cache_window),
        "--cache-window must be in [0, 1), got {}",
        a.cache_window
    );
    anyhow::ensure!(
        a.default_timeout_ms > 0,
        "--default-timeout-ms must be at least 1"
    );
    let defaults = Config::default();
    let workers = a.workers.unwrap_or(defaults.workers).max(1);
    let config = Config {
        cors_origins: a
            .cors_origin
            .iter()
            .map(|o| o.trim().to_string())
            .filter(|o| !o.is_empty())
            .collect(),
        body_limit_bytes: a.body_limit_bytes,
        cache: CacheConfig {
            enabled: !a.no_cache,
            max_bytes: a.cache_max_bytes,
            time_to_idle: Duration::from_secs(a.cache_idle_secs.max(1)),
            warm_window: a.cache_window,
        },
        workers,
        queue_depth: a.queue_depth.unwrap_or(4 * workers),
        default_timeout: Duration::from_millis(a.default_timeout_ms),
        inline_solves: a.inline_solves,
        sweep_threads: usize::from(a.sweep_threads),
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(a.io_threads.unwrap_or(cores / 4).max(1))
        .enable_all()
        .thread_name("bearing-server")
        .build()
        .context("starting the tokio runtime")?;
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(&a.listen)
            .await
            .with_context(|| format!("binding {}", a.listen))?;
        server::run(listener, config, server::shutdown_signal())
            .await
            .context("serving")
    })?;
    // Every request has been answered; solves whose clients already gave up (deadline passed)
    // run on the pool's own threads and end with the process.
    runtime.shutdown_timeout(Duration::from_secs(2));
    Ok(())
}
