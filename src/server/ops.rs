//! One async function per operation, shared by both transports: validate (cheap, on the async
//! runtime), answer from the cache when it can, otherwise run the CPU work on the bounded pool
//! under the request's deadline. [`track`] counts and times a request for `/metrics`.

use super::convert::FrequenciesRequest;
use super::error::ServerError;
use super::metrics::Transport;
use super::pool::Deadline;
use super::AppState;
use crate::api::{FrequenciesJson, SolveRequest, SolveResponse};
use crate::engine::EngineError;
use crate::service::cache::{Lookup, Outcome};
use std::future::Future;
use std::time::{Duration, Instant};

/// Operation names (the `operation` label of the metrics).
pub mod names {
    /// `Solve`.
    pub const SOLVE: &str = "solve";
    /// `Frequencies`.
    pub const FREQUENCIES: &str = "frequencies";
}

/// Runs one request's future, counting it by result code and timing it.
pub async fn track<T, Fut>(
    state: &AppState,
    operation: &'static str,
    transport: Transport,
    fut: Fut,
) -> Result<T, ServerError>
where
    Fut: Future<Output = Result<T, ServerError>>,
{
    let t0 = Instant::now();
    let r = fut.await;
    let code = match &r {
        Ok(_) => "ok",
        Err(e) => e.code(),
    };
    state
        .metrics
        .observe_request(operation, transport, code, t0.elapsed());
    if let Err(e) = &r {
        match e.http_status().as_u16() {
            500.. => tracing::error!(operation, transport = transport.as_str(), error = %e),
            _ => tracing::debug!(operation, transport = transport.as_str(), error = %e),
        }
    }
    r
}

/// The deadline of a request: its `timeout_ms` (1 or more), the transport's own (gRPC
/// `grpc-timeout`), the earlier of the two; the server's default when neither is given.
pub fn deadline(
    state: &AppState,
    timeout_ms: Option<u64>,
    transport_timeout: Option<Duration>,
) -> Result<Deadline, ServerError> {
    let own = match timeout_ms {
        Some(0) => {
            return Err(
                EngineError::invalid("timeout_ms", "must be at least 1 (milliseconds)").into(),
            )
        }
        Some(ms) => Some(Duration::from_millis(ms)),
        None => None,
    };
    let t = match (own, transport_timeout) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => state.config.default_timeout,
    };
    Ok(Deadline::after(t))
}

/// `Solve`: an exact repeat from the cache at once; otherwise the solve on the pool (warm
/// started from a cached neighbour when there is one).
pub async fn solve(
    state: &AppState,
    req: SolveRequest,
    deadline: Deadline,
) -> Result<SolveResponse, ServerError> {
    let pending = match state.cache.lookup(&req)? {
        Lookup::Hit(r) => return Ok(r),
        Lookup::Solve(p) => p,
    };
    let cache = state.cache.clone();
    let metrics = state.metrics.clone();
    state
        .pool
        .run(deadline, move |_ctx| {
            let t0 = Instant::now();
            let (resp, outcome): (SolveResponse, Outcome) = cache.solve_pending(pending)?;
            metrics.observe_solve(&resp.method, resp.total_iterations, t0.elapsed());
            tracing::debug!(
                speed_rpm = resp.speed_rpm,
                converged = resp.converged,
                iterations = resp.total_iterations,
                route = %resp.route,
                cache = outcome.as_str(),
                "solved"
            );
            Ok(resp)
        })
        .await
}

/// `Frequencies`: closed forms, microseconds: computed inline, no pool.
pub fn frequencies(req: &FrequenciesRequest) -> Result<FrequenciesJson, ServerError> {
    Ok(crate::service::frequencies(
        req.model.as_ref(),
        req.speed_rpm,
    )?)
}
