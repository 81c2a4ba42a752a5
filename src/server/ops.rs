//! One async function per operation, shared by both transports: validate (cheap, on the async
//! runtime), answer from the cache when it can, otherwise run the CPU work on the bounded pool
//! under the request's deadline. [`track`] counts and times a request for `/metrics`.

use super::convert::{BifurcationLine, FrequenciesRequest, SweepLine};
use super::error::ServerError;
use super::metrics::Transport;
use super::pool::{Deadline, JobCtx, JobStream};
use super::AppState;
use crate::api::attractor::{
    AttractorRequest, AttractorResponse, BifurcationRequest, BifurcationSummaryLine,
};
use crate::api::ops::{
    CompareRequest, CompareResponse, DampingFitRequest, DampingFitResponse, ResonanceRequest,
    ResonanceResponse, SimulateRequest, SimulateResponse, SpectrumRequest, SpectrumResponse,
    StiffnessFitRequest, StiffnessFitResponse, SweepRequest, SweepSummaryLine,
};
use crate::api::{FrequenciesJson, SolveRequest, SolveResponse};
use crate::engine::EngineError;
use crate::service::attractor as attractor_service;
use crate::service::cache::{Lookup, Outcome};
use crate::service::ops as service;
use std::future::Future;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Operation names (the `operation` label of the metrics).
pub mod names {
    /// `Solve`.
    pub const SOLVE: &str = "solve";
    /// `Frequencies`.
    pub const FREQUENCIES: &str = "frequencies";
    /// `Sweep` (streamed).
    pub const SWEEP: &str = "sweep";
    /// `Spectrum`.
    pub const SPECTRUM: &str = "spectrum";
    /// `Compare`.
    pub const COMPARE: &str = "compare";
    /// `Resonance`.
    pub const RESONANCE: &str = "resonance";
    /// `FitStiffness`.
    pub const FIT_STIFFNESS: &str = "fit_stiffness";
    /// `FitDamping`.
    pub const FIT_DAMPING: &str = "fit_damping";
    /// `Simulate`.
    pub const SIMULATE: &str = "simulate";
    /// `Attractor`.
    pub const ATTRACTOR: &str = "attractor";
    /// `Bifurcation` (streamed).
    pub const BIFURCATION: &str = "bifurcation";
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
        // Shedding (503), deadlines (504) and shutdown (503) are the load's normal answers, as
        // 4xx are the client's: debug. Only a fault of the server (500) is an error.
        match e {
            ServerError::Internal(_) => {
                tracing::error!(operation, transport = transport.as_str(), error = %e)
            }
            _ => tracing::debug!(operation, transport = transport.as_str(), error = %e),
        }
    }
    r
}

/// Longest deadline a request may ask for with `timeout_ms` [ms] (one hour): with the engine
/// stopping at the deadline, this bounds the work any one request can cause.
pub const MAX_TIMEOUT_MS: u64 = 3_600_000;

/// The deadline of a request: its `timeout_ms` (1..=[`MAX_TIMEOUT_MS`]), the transport's own
/// (gRPC `grpc-timeout`), the earlier of the two; the server's default when neither is given.
pub fn deadline(
    state: &AppState,
    timeout_ms: Option<u64>,
    transport_timeout: Option<Duration>,
) -> Result<Deadline, ServerError> {
    let own = request_timeout(timeout_ms)?;
    let t = match (own, transport_timeout) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => state.config.default_timeout,
    };
    Ok(Deadline::after(t))
}

/// A request's own `timeout_ms`, checked (1..=[`MAX_TIMEOUT_MS`]); `None` when absent.
pub fn request_timeout(timeout_ms: Option<u64>) -> Result<Option<Duration>, ServerError> {
    match timeout_ms {
        Some(ms) if !(1..=MAX_TIMEOUT_MS).contains(&ms) => Err(EngineError::invalid(
            "timeout_ms",
            format!("must be in 1..={MAX_TIMEOUT_MS} (milliseconds), got {ms}"),
        )
        .into()),
        Some(ms) => Ok(Some(Duration::from_millis(ms))),
        None => Ok(None),
    }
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

/// Points a sweep may run ahead of its client (back-pressure beyond that: the worker waits).
pub const SWEEP_BUFFER: usize = 4;

/// `Sweep`: validated here (an invalid request is a plain error, not a stream), then run on the
/// pool, each point sent as it is solved and the summary last. Returns once the first point is
/// out (a failure before it is still a plain error). The client leaving (the stream dropped),
/// the deadline or the server's shutdown raises the job's flag, which the engine checks
/// between points: a client that left gets nothing more; a passed deadline ends the stream
/// with `DeadlineExceeded`, a shutdown with `ShuttingDown` (after the current point).
pub async fn sweep(
    state: &AppState,
    req: SweepRequest,
    deadline: Deadline,
) -> Result<JobStream<SweepLine>, ServerError> {
    service::sweep_spec(&req)?;
    let budget_ms = deadline.budget_ms();
    let ready = state.ready.clone();
    let points = state.metrics.sweep_points.clone();
    let threads = state.config.sweep_threads;
    let job = state.pool.stream(deadline, SWEEP_BUFFER, move |ctx, out| {
        let cancel = ctx.cancel_flag();
        let mut sent = 0usize;
        let r = service::sweep(
            &req,
            &mut |p| {
                let stop = ctx.is_cancelled() || !ready.load(Ordering::SeqCst);
                if stop || !out.send(SweepLine::Point(p)) {
                    cancel.store(true, Ordering::Relaxed);
                } else {
                    sent += 1;
                    points.inc();
                }
            },
            &cancel,
            threads,
        );
        // Why the sweep stopped early: the stream's last line says so (nothing for a client
        // that left).
        let stopped = |sent: usize| {
            if Instant::now() >= ctx.deadline() {
                tracing::debug!(points = sent, "sweep stopped at its deadline");
                Err(ServerError::DeadlineExceeded(budget_ms))
            } else if !ready.load(Ordering::SeqCst) {
                tracing::info!(points = sent, "sweep ended by the shutdown");
                Err(ServerError::ShuttingDown)
            } else {
                tracing::debug!(points = sent, "sweep stopped: the client left");
                Ok(())
            }
        };
        match r {
            // The flag raised during the last point (that point withheld) or after it: the
            // engine finished, but the summary cannot go out (the emitter refuses once the flag
            // is up). The stream must still end with the reason, not just stop.
            Ok(_) if cancel.load(Ordering::Relaxed) => stopped(sent),
            Ok(summary) => {
                if out.send(SweepLine::Summary(SweepSummaryLine { summary })) {
                    Ok(())
                } else {
                    stopped(sent)
                }
            }
            Err(EngineError::Cancelled) => stopped(sent),
            Err(e) => Err(e.into()),
        }
    })?;
    job.ends_with(|l| matches!(l, SweepLine::Summary(_)))
        .started()
        .await
}

/// Runs a unary operation's CPU work on the pool under `deadline`. (Each operation first makes
/// the checks that need no computation, here on the runtime: a bad request is a 400 even when
/// the pool is full, not a 503 that a retry turns into the 400.)
async fn on_pool<T, F>(state: &AppState, deadline: Deadline, f: F) -> Result<T, ServerError>
where
    F: FnOnce(&JobCtx) -> crate::engine::Result<T> + Send + 'static,
    T: Send + 'static,
{
    state
        .pool
        .run(deadline, move |ctx| f(ctx).map_err(ServerError::from))
        .await
}

/// `Spectrum`: a signal's windowed FFT, or the steady state's line spectrum (a solve).
pub async fn spectrum(
    state: &AppState,
    req: SpectrumRequest,
    deadline: Deadline,
) -> Result<SpectrumResponse, ServerError> {
    service::validate_spectrum(&req)?;
    on_pool(state, deadline, move |_| service::spectrum(&req)).await
}

/// `Compare`: two solves (healthy, defective).
pub async fn compare(
    state: &AppState,
    req: CompareRequest,
    deadline: Deadline,
) -> Result<CompareResponse, ServerError> {
    service::validate_compare(&req)?;
    on_pool(state, deadline, move |_| service::compare(&req)).await
}

/// `Resonance`: a whole sweep, stopped between points by the job's flag (deadline, client
/// gone).
pub async fn resonance(
    state: &AppState,
    req: ResonanceRequest,
    deadline: Deadline,
) -> Result<ResonanceResponse, ServerError> {
    service::validate_resonance(&req)?;
    let threads = state.config.sweep_threads;
    on_pool(state, deadline, move |ctx| {
        service::resonance(&req, &ctx.cancel_flag(), threads)
    })
    .await
}

/// `FitStiffness`: E21 least squares.
pub async fn fit_stiffness(
    state: &AppState,
    req: StiffnessFitRequest,
    deadline: Deadline,
) -> Result<StiffnessFitResponse, ServerError> {
    service::validate_fit_stiffness(&req)?;
    on_pool(state, deadline, move |_| service::fit_stiffness(&req)).await
}

/// `FitDamping`: E23 over the peaks of a free decay.
pub async fn fit_damping(
    state: &AppState,
    req: DampingFitRequest,
    deadline: Deadline,
) -> Result<DampingFitResponse, ServerError> {
    service::validate_fit_damping(&req)?;
    on_pool(state, deadline, move |_| service::fit_damping(&req)).await
}

/// `Simulate`: an RK time series (a solve first, for the default `start: "steady"`).
pub async fn simulate(
    state: &AppState,
    req: SimulateRequest,
    deadline: Deadline,
) -> Result<SimulateResponse, ServerError> {
    service::validate_simulate(&req)?;
    on_pool(state, deadline, move |_| service::simulate(&req)).await
}

/// `Attractor`: a time integration (several, with `multistart`), stopped by the job's flag.
pub async fn attractor(
    state: &AppState,
    req: AttractorRequest,
    deadline: Deadline,
) -> Result<AttractorResponse, ServerError> {
    attractor_service::validate_attractor(&req)?;
    on_pool(state, deadline, move |_| attractor_service::attractor(&req)).await
}

/// `Bifurcation`: like [`sweep`]: validated here, run on the pool, one line per speed as it is
/// characterised and the summary last; the client leaving, the deadline or the shutdown raise
/// the job's flag, which the engine checks between periods.
pub async fn bifurcation(
    state: &AppState,
    req: BifurcationRequest,
    deadline: Deadline,
) -> Result<JobStream<BifurcationLine>, ServerError> {
    attractor_service::bifurcation_spec(&req)?;
    let budget_ms = deadline.budget_ms();
    let ready = state.ready.clone();
    let job = state.pool.stream(deadline, SWEEP_BUFFER, move |ctx, out| {
        let cancel = ctx.cancel_flag();
        let mut sent = 0usize;
        let r = attractor_service::bifurcation(&req, &mut |p| {
            let stop = ctx.is_cancelled() || !ready.load(Ordering::SeqCst);
            if stop || !out.send(BifurcationLine::Point(Box::new(p))) {
                cancel.store(true, Ordering::Relaxed);
                false
            } else {
                sent += 1;
                true
            }
        });
        let stopped = |sent: usize| {
            if Instant::now() >= ctx.deadline() {
                tracing::debug!(points = sent, "bifurcation stopped at its deadline");
                Err(ServerError::DeadlineExceeded(budget_ms))
            } else if !ready.load(Ordering::SeqCst) {
                tracing::info!(points = sent, "bifurcation ended by the shutdown");
                Err(ServerError::ShuttingDown)
            } else {
                tracing::debug!(points = sent, "bifurcation stopped: the client left");
                Ok(())
            }
        };
        match r {
            Ok(_) if cancel.load(Ordering::Relaxed) => stopped(sent),
            Ok(summary) => {
                if out.send(BifurcationLine::Summary(BifurcationSummaryLine { summary })) {
                    Ok(())
                } else {
                    stopped(sent)
                }
            }
            Err(EngineError::Cancelled) => stopped(sent),
            Err(e) => Err(e.into()),
        }
    })?;
    job.ends_with(|l| matches!(l, BifurcationLine::Summary(_)))
        .started()
        .await
}
