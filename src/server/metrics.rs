//! `/metrics` in the Prometheus text format (the `prometheus` crate, no network, no protobuf).
//!
//! | metric | type | labels |
//! |---|---|---|
//! | `bearing_requests_total` | counter | `operation`, `transport` (`rest`/`grpc`), `code` (`ok` or the error code) |
//! | `bearing_request_duration_seconds` | histogram | `operation`, `transport` |
//! | `bearing_solves_in_flight` | gauge | |
//! | `bearing_solves_queued` | gauge | |
//! | `bearing_solve_iterations` | histogram of Newton iterations over the route (periods for `rk`) | `method` |
//! | `bearing_solve_duration_seconds` | histogram of the compute time of each solve on its worker | `method` |
//! | `bearing_cache_{hits,misses,warm_starts,warm_start_fallbacks}_total` | counter | |
//! | `bearing_cache_entries`, `bearing_cache_bytes` | gauge | |
//! | `bearing_sweep_points_total` | counter of sweep points solved and sent (stops rising when a client drops its stream) | |

use crate::service::cache::SolveCache;
use prometheus::{
    Encoder, HistogramOpts, HistogramVec, IntCounter, IntCounterVec, IntGauge, Opts, Registry,
    TextEncoder,
};
use std::sync::Mutex;
use std::time::Duration;

/// Which transport served a request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// axum, JSON.
    Rest,
    /// tonic, protobuf.
    Grpc,
}

impl Transport {
    /// Label value.
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::Rest => "rest",
            Transport::Grpc => "grpc",
        }
    }
}

/// The server's metrics.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    requests: IntCounterVec,
    latency: HistogramVec,
    /// Solves running on the pool.
    pub in_flight: IntGauge,
    /// Solves admitted and waiting for a worker.
    pub queued: IntGauge,
    iterations: HistogramVec,
    compute: HistogramVec,
    cache_hits: IntCounter,
    cache_misses: IntCounter,
    cache_warm: IntCounter,
    cache_fallbacks: IntCounter,
    cache_entries: IntGauge,
    cache_bytes: IntGauge,
    /// Sweep points solved and sent to a client (REST and gRPC).
    pub sweep_points: IntCounter,
    scrape: Mutex<()>,
}

const LATENCY_BUCKETS: &[f64] = &[
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5,
    5.0, 10.0, 30.0, 60.0,
];
const ITERATION_BUCKETS: &[f64] = &[
    0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 30.0, 50.0, 100.0, 200.0, 500.0,
    1000.0,
];

impl Metrics {
    /// A registry with every metric registered.
    pub fn new() -> Metrics {
        let registry = Registry::new();
        let requests = IntCounterVec::new(
            Opts::new(
                "bearing_requests_total",
                "Requests by operation, transport and result code",
            ),
            &["operation", "transport", "code"],
        )
        .expect("valid metric");
        let latency = HistogramVec::new(
            HistogramOpts::new(
                "bearing_request_duration_seconds",
                "Request latency by operation and transport",
            )
            .buckets(LATENCY_BUCKETS.to_vec()),
            &["operation", "transport"],
        )
        .expect("valid metric");
        let in_flight =
            IntGauge::new("bearing_solves_in_flight", "Solves running on the pool").expect("valid");
        let queued = IntGauge::new("bearing_solves_queued", "Solves waiting for a worker")
            .expect("valid metric");
        let iterations = HistogramVec::new(
            HistogramOpts::new(
                "bearing_solve_iterations",
                "Newton iterations over the whole route of each computed solve (periods for rk)",
            )
            .buckets(ITERATION_BUCKETS.to_vec()),
            &["method"],
        )
        .expect("valid metric");
        let compute = HistogramVec::new(
            HistogramOpts::new(
                "bearing_solve_duration_seconds",
                "Compute time of each solve on its worker (queue wait excluded)",
            )
            .buckets(LATENCY_BUCKETS.to_vec()),
            &["method"],
        )
        .expect("valid metric");
        let counter = |name: &str, help: &str| IntCounter::new(name, help).expect("valid metric");
        let gauge = |name: &str, help: &str| IntGauge::new(name, help).expect("valid metric");
        let m = Metrics {
            cache_hits: counter(
                "bearing_cache_hits_total",
                "Exact repeats answered by the cache",
            ),
            cache_misses: counter(
                "bearing_cache_misses_total",
                "Cache lookups without an exact repeat",
            ),
            cache_warm: counter(
                "bearing_cache_warm_starts_total",
                "Solves that converged from a cached neighbour",
            ),
            cache_fallbacks: counter(
                "bearing_cache_warm_start_fallbacks_total",
                "Solves where Newton failed from the cached neighbour and went cold",
            ),
            cache_entries: gauge("bearing_cache_entries", "Entries in the warm-start cache"),
            cache_bytes: gauge(
                "bearing_cache_bytes",
                "Estimated bytes in the warm-start cache",
            ),
            sweep_points: counter(
                "bearing_sweep_points_total",
                "Sweep points solved and sent to a client",
            ),
            registry,
            requests,
            latency,
            in_flight,
            queued,
            iterations,
            compute,
            scrape: Mutex::new(()),
        };
        let r = &m.registry;
        let all: [Box<dyn prometheus::core::Collector>; 13] = [
            Box::new(m.requests.clone()),
            Box::new(m.latency.clone()),
            Box::new(m.in_flight.clone()),
            Box::new(m.queued.clone()),
            Box::new(m.iterations.clone()),
            Box::new(m.compute.clone()),
            Box::new(m.cache_hits.clone()),
            Box::new(m.cache_misses.clone()),
            Box::new(m.cache_warm.clone()),
            Box::new(m.cache_fallbacks.clone()),
            Box::new(m.cache_entries.clone()),
            Box::new(m.cache_bytes.clone()),
            Box::new(m.sweep_points.clone()),
        ];
        for c in all {
            r.register(c).expect("metric names are unique");
        }
        m
    }

    /// Counts one finished request.
    pub fn observe_request(&self, operation: &str, transport: Transport, code: &str, dt: Duration) {
        self.requests
            .with_label_values(&[operation, transport.as_str(), code])
            .inc();
        self.latency
            .with_label_values(&[operation, transport.as_str()])
            .observe(dt.as_secs_f64());
    }

    /// Records a computed solve: its iterations and its compute time.
    pub fn observe_solve(&self, method: &str, iterations: usize, compute: Duration) {
        self.iterations
            .with_label_values(&[method])
            .observe(iterations as f64);
        self.compute
            .with_label_values(&[method])
            .observe(compute.as_secs_f64());
    }

    /// The text exposition, with the cache's figures brought up to date.
    pub fn render(&self, cache: &SolveCache) -> String {
        let _one_at_a_time = self.scrape.lock().unwrap_or_else(|e| e.into_inner());
        let st = cache.stats();
        let catch_up = |c: &IntCounter, v: u64| c.inc_by(v.saturating_sub(c.get()));
        catch_up(&self.cache_hits, st.hits);
        catch_up(&self.cache_misses, st.misses);
        catch_up(&self.cache_warm, st.warm_starts);
        catch_up(&self.cache_fallbacks, st.warm_start_fallbacks);
        self.cache_entries
            .set(i64::try_from(st.entries).unwrap_or(i64::MAX));
        self.cache_bytes
            .set(i64::try_from(st.bytes).unwrap_or(i64::MAX));
        let mut buf = Vec::new();
        if let Err(e) = TextEncoder::new().encode(&self.registry.gather(), &mut buf) {
            tracing::error!(error = %e, "encoding metrics");
        }
        String::from_utf8(buf).unwrap_or_default()
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics::new()
    }
}
