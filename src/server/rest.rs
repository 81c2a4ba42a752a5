//! REST (axum): one handler per operation, each `JsonBody<Req>` in, `Json<Resp>` out, through
//! [`ops`]. Also the JSON extractor that turns every decoding failure into a 4xx naming the
//! field, the JSON 404 / 405, health, readiness, metrics, `/openapi.json` and `/docs`.

use super::convert::{FrequenciesRequest, SweepLine};
use super::error::{ErrorBody, ServerError};
use super::metrics::Transport;
use super::ops::{self, names};
use super::pool::{Deadline, JobStream};
use super::AppState;
pub mod attractor;
use crate::api::ops::{
    CompareRequest, CompareResponse, DampingFitRequest, DampingFitResponse, ResonanceRequest,
    ResonanceResponse, SimulateRequest, SimulateResponse, SpectrumRequest, SpectrumResponse,
    StiffnessFitRequest, StiffnessFitResponse, SweepRequest,
};
use crate::api::{FrequenciesJson, SolveRequest, SolveResponse};
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, FromRequest, Query, Request, State};
use axum::http::{header, HeaderMap, Method, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::sync::atomic::Ordering;

/// A JSON request body: `Content-Type: application/json` (else 415), at most the body limit
/// (else 413), valid JSON of `T` (else 400 with serde's message and, when serde names one, the
/// dotted path of the field).
#[derive(Debug, Clone)]
pub struct JsonBody<T>(pub T);

fn is_json(headers: &HeaderMap) -> bool {
    let Some(ct) = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    let mime = ct
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    mime == "application/json" || (mime.starts_with("application/") && mime.ends_with("+json"))
}

/// Decodes JSON, naming the field of the first error (`model.bearing.balls`). The body must be
/// a JSON object: serde's derived structs would also take an array of the fields in order
/// (`[null, 3000, null, …]` as a solve), which the API does not define.
pub fn decode_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ServerError> {
    let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
    if first.is_some_and(|&b| b != b'{') {
        if let Ok(v) = serde_json::from_slice::<serde_json::Value>(bytes) {
            let kind = match v {
                serde_json::Value::Array(_) => "an array",
                serde_json::Value::String(_) => "a string",
                serde_json::Value::Number(_) => "a number",
                serde_json::Value::Bool(_) => "a boolean",
                serde_json::Value::Null | serde_json::Value::Object(_) => "null",
            };
            return Err(ServerError::bad_request(
                None,
                format!("invalid request: the body must be a JSON object, got {kind}"),
            ));
        }
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = (!matches!(path.as_str(), "" | "." | "?")).then_some(path);
        let inner = e.into_inner();
        let kind = if inner.is_syntax() || inner.is_eof() {
            "malformed JSON"
        } else {
            "invalid request"
        };
        ServerError::bad_request(field, format!("{kind}: {inner}"))
    })?;
    de.end()
        .map_err(|e| ServerError::bad_request(None, format!("malformed JSON: {e}")))?;
    Ok(value)
}

impl<T: DeserializeOwned> FromRequest<AppState> for JsonBody<T> {
    type Rejection = ServerError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ServerError> {
        if !is_json(req.headers()) {
            return Err(ServerError::UnsupportedMediaType(
                "expected `Content-Type: application/json`".into(),
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|e| {
            if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ServerError::PayloadTooLarge {
                    limit: state.config.body_limit_bytes,
                }
            } else {
                ServerError::bad_request(
                    None,
                    format!("could not read the body: {}", e.body_text()),
                )
            }
        })?;
        decode_json(&bytes).map(JsonBody)
    }
}

/// A JSON answer serialised straight into one buffer sized for a solve's answer (~3.5 KB at
/// K = 8 with stability; axum's `Json` starts at 128 bytes and grows five times). The same
/// bytes and headers as `Json`.
#[derive(Debug, Clone)]
pub struct SizedJson<T>(pub T);

impl<T: serde::Serialize> IntoResponse for SizedJson<T> {
    fn into_response(self) -> Response {
        let mut buf = Vec::with_capacity(4096);
        match serde_json::to_writer(&mut buf, &self.0) {
            Ok(()) => (
                [(
                    header::CONTENT_TYPE,
                    axum::http::HeaderValue::from_static("application/json"),
                )],
                buf,
            )
                .into_response(),
            Err(e) => ServerError::Internal(format!("serialising the answer: {e}")).into_response(),
        }
    }
}

/// The REST routes, with their state, the body limit and the JSON 405.
pub fn router(state: AppState) -> Router {
    let limit = state.config.body_limit_bytes;
    Router::new()
        .route("/v1/solve", post(solve))
        .route(
            "/v1/frequencies",
            post(frequencies_post).get(frequencies_get),
        )
        .route("/v1/sweep", post(sweep))
        .route("/v1/spectrum", post(spectrum))
        .route("/v1/compare", post(compare))
        .route("/v1/resonance", post(resonance))
        .route("/v1/stiffness/fit", post(fit_stiffness))
        .route("/v1/damping/fit", post(fit_damping))
        .route("/v1/simulate", post(simulate))
        .route("/v1/attractor", post(attractor::attractor))
        .route("/v1/bifurcation", post(attractor::bifurcation))
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/metrics", get(metrics))
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(limit))
        .with_state(state)
        .merge(
            utoipa_swagger_ui::SwaggerUi::new("/docs")
                .url("/openapi.json", super::openapi::document()),
        )
}

/// One steady state.
#[utoipa::path(
    post,
    path = "/v1/solve",
    tag = "bearing",
    request_body = SolveRequest,
    responses(
        (status = 200, description = "The steady state (converged or not: see `converged`)", body = SolveResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `samples` ≥ 4·`harmonics` + 2 (`harmonics` defaults to 8); `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given); `initial_guess`: `x` and `y` with `cos` and `sin` all of one length; `truncation_tolerance` only with method `hb` of a one-base model", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The integrator failed on this model (state not finite), or `truncation_tolerance` was not reached within 128 harmonics (the body names the estimate)", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (`timeout_ms`, default 60 s) exceeded", body = ErrorBody),
    )
)]
pub async fn solve(
    State(st): State<AppState>,
    body: Result<JsonBody<SolveRequest>, ServerError>,
) -> Result<SizedJson<SolveResponse>, ServerError> {
    ops::track(&st, names::SOLVE, Transport::Rest, async {
        let JsonBody(req) = body?;
        let deadline = ops::deadline(&st, req.timeout_ms, None)?;
        ops::solve(&st, req, deadline).await
    })
    .await
    .map(SizedJson)
}

/// Characteristic frequencies of a model's bearing at a speed.
#[utoipa::path(
    post,
    path = "/v1/frequencies",
    tag = "bearing",
    request_body = FrequenciesRequest,
    responses(
        (status = 200, description = "The frequencies", body = FrequenciesJson),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
    )
)]
pub async fn frequencies_post(
    State(st): State<AppState>,
    body: Result<JsonBody<FrequenciesRequest>, ServerError>,
) -> Result<Json<FrequenciesJson>, ServerError> {
    ops::track(&st, names::FREQUENCIES, Transport::Rest, async {
        let JsonBody(req) = body?;
        ops::frequencies(&req)
    })
    .await
    .map(Json)
}

/// Characteristic frequencies of the study's bearing at a speed.
#[utoipa::path(
    get,
    path = "/v1/frequencies",
    tag = "bearing",
    params(("speed_rpm" = f64, Query, description = "Shaft speed [rpm]", minimum = 1.0, maximum = 100000.0)),
    responses(
        (status = 200, description = "The frequencies", body = FrequenciesJson),
        (status = 400, description = "Missing, invalid or unknown parameter (the body names it and the limit)", body = ErrorBody),
    )
)]
pub async fn frequencies_get(
    State(st): State<AppState>,
    query: Result<Query<HashMap<String, String>>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<FrequenciesJson>, ServerError> {
    ops::track(&st, names::FREQUENCIES, Transport::Rest, async {
        let Query(q) = query.map_err(|e| ServerError::bad_request(None, e.body_text()))?;
        let mut req = FrequenciesRequest::default();
        for (k, v) in q {
            match k.as_str() {
                "speed_rpm" => {
                    let rpm = v.trim().parse::<f64>().map_err(|e| {
                        ServerError::bad_request(Some(k.clone()), format!("not a number ({e})"))
                    })?;
                    req.speed_rpm = Some(rpm);
                }
                _ => {
                    return Err(ServerError::bad_request(
                        Some(k.clone()),
                        "unknown query parameter (expected `speed_rpm`)",
                    ))
                }
            }
        }
        ops::frequencies(&req)
    })
    .await
    .map(Json)
}

/// A run-up, run-down or both, streamed as NDJSON.
///
/// One line per solved speed (`SweepPointJson`), written as it is solved, in the order of the
/// passes (`up`: ascending speed; `down`: descending); the last line is `{"summary": {...}}`
/// (`SweepSummaryLine`, `summary.points` = the number of point lines). The request is checked
/// before the stream starts (an invalid one is a plain 400), and the response starts with the
/// first point (a failure before it is a plain error status). A failure after that, e.g. the
/// deadline (`timeout_ms`, default 60 s) passing mid-sweep, is a last line
/// `{"error": {"code": "deadline_exceeded", ...}}` (`ErrorBody`) instead of the summary; the
/// server shutting down likewise ends it after the current point (`"code": "unavailable"`).
/// A client that disconnects stops the sweep within a point.
#[utoipa::path(
    post,
    path = "/v1/sweep",
    tag = "bearing",
    request_body = SweepRequest,
    responses(
        (status = 200, description = "NDJSON: one `SweepPointJson` per line as each speed is solved, then `{\"summary\": ...}`; a failure mid-stream is a last line `ErrorBody`", body = SweepLine, content_type = "application/x-ndjson"),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `to_rpm` > `from_rpm`; at most 20001 speeds, (`to_rpm` − `from_rpm`)/`step_rpm` + 1; `samples` ≥ 4·`harmonics` + 2 (`harmonics` defaults to 8); `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The integrator failed before the first point", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline exceeded before the first point", body = ErrorBody),
    )
)]
pub async fn sweep(
    State(st): State<AppState>,
    body: Result<JsonBody<SweepRequest>, ServerError>,
) -> Result<Response, ServerError> {
    ops::track(&st, names::SWEEP, Transport::Rest, async {
        let JsonBody(req) = body?;
        let deadline = ops::deadline(&st, req.timeout_ms, None)?;
        ops::sweep(&st, req, deadline).await
    })
    .await
    .map(ndjson)
}

/// A unary operation: decode, the deadline from `timeout_ms`, `op` inside [`ops::track`].
async fn unary<Req, Resp, Fut>(
    st: &AppState,
    name: &'static str,
    body: Result<JsonBody<Req>, ServerError>,
    timeout_ms: fn(&Req) -> Option<u64>,
    op: impl FnOnce(Req, Deadline) -> Fut,
) -> Result<Json<Resp>, ServerError>
where
    Fut: std::future::Future<Output = Result<Resp, ServerError>>,
{
    ops::track(st, name, Transport::Rest, async {
        let JsonBody(req) = body?;
        let deadline = ops::deadline(st, timeout_ms(&req), None)?;
        op(req, deadline).await
    })
    .await
    .map(Json)
}

/// The spectrum of the steady state (a line spectrum) or of a measured `signal`, with peaks
/// labelled by the characteristic frequencies.
#[utoipa::path(
    post,
    path = "/v1/spectrum",
    tag = "bearing",
    request_body = SpectrumRequest,
    responses(
        (status = 200, description = "The spectrum and its labelled peaks", body = SpectrumResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `signal.y` as long as `signal.x`; `samples` ≥ 4·`harmonics` + 2 (`harmonics` defaults to 8); `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The steady state did not converge (no line spectrum)", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (`timeout_ms`, default 60 s) exceeded", body = ErrorBody),
    )
)]
pub async fn spectrum(
    State(st): State<AppState>,
    body: Result<JsonBody<SpectrumRequest>, ServerError>,
) -> Result<Json<SpectrumResponse>, ServerError> {
    unary(
        &st,
        names::SPECTRUM,
        body,
        |r| r.timeout_ms,
        |req, d| ops::spectrum(&st, req, d),
    )
    .await
}

/// Healthy vs defective at one speed: amplitudes at VC = BPFO and 2VC = 2BPFO.
#[utoipa::path(
    post,
    path = "/v1/compare",
    tag = "bearing",
    request_body = CompareRequest,
    responses(
        (status = 200, description = "The comparison", body = CompareResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `samples` ≥ 4·`harmonics` + 2 (`harmonics` defaults to 8); `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The integrator failed on this model", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (`timeout_ms`, default 60 s) exceeded", body = ErrorBody),
    )
)]
pub async fn compare(
    State(st): State<AppState>,
    body: Result<JsonBody<CompareRequest>, ServerError>,
) -> Result<Json<CompareResponse>, ServerError> {
    unary(
        &st,
        names::COMPARE,
        body,
        |r| r.timeout_ms,
        |req, d| ops::compare(&st, req, d),
    )
    .await
}

/// The linearised resonance estimates (E17–E20) beside the nonlinear peaks of a sweep
/// (default 1000→6000 rpm, step 25, up and down).
#[utoipa::path(
    post,
    path = "/v1/resonance",
    tag = "bearing",
    request_body = ResonanceRequest,
    responses(
        (status = 200, description = "Estimates, peaks and jumps", body = ResonanceResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `to_rpm` > `from_rpm` (defaults 1000 and 6000 rpm); at most 20001 speeds; `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The integrator failed on this model", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (`timeout_ms`, default 60 s) exceeded; the sweep stops", body = ErrorBody),
    )
)]
pub async fn resonance(
    State(st): State<AppState>,
    body: Result<JsonBody<ResonanceRequest>, ServerError>,
) -> Result<Json<ResonanceResponse>, ServerError> {
    unary(
        &st,
        names::RESONANCE,
        body,
        |r| r.timeout_ms,
        |req, d| ops::resonance(&st, req, d),
    )
    .await
}

/// The contact stiffness K_c from a static load test (E21), with the empirical radial
/// stiffness (E22) beside it.
#[utoipa::path(
    post,
    path = "/v1/stiffness/fit",
    tag = "bearing",
    request_body = StiffnessFitRequest,
    responses(
        (status = 200, description = "The fit", body = StiffnessFitResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: at least 3 `measurements` with `fit_clearance`; some load, (`load_n` + `rotor_weight_n`)/2 > 0; some point beyond the clearance; with `fit_clearance`, data that separate K_c from the clearance", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The fit failed on these data", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (default 60 s) exceeded", body = ErrorBody),
    )
)]
pub async fn fit_stiffness(
    State(st): State<AppState>,
    body: Result<JsonBody<StiffnessFitRequest>, ServerError>,
) -> Result<Json<StiffnessFitResponse>, ServerError> {
    unary(
        &st,
        names::FIT_STIFFNESS,
        body,
        |_| None,
        |req, d| ops::fit_stiffness(&st, req, d),
    )
    .await
}

/// The damping from a free decay (E23), over all its peaks.
#[utoipa::path(
    post,
    path = "/v1/damping/fit",
    tag = "bearing",
    request_body = DampingFitRequest,
    responses(
        (status = 200, description = "The fit", body = DampingFitResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `displacement_m` as long as `time_s`; `time_s` strictly increasing; at least 3 complete positive peaks (an oscillation about zero)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The fit failed on these data", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (default 60 s) exceeded", body = ErrorBody),
    )
)]
pub async fn fit_damping(
    State(st): State<AppState>,
    body: Result<JsonBody<DampingFitRequest>, ServerError>,
) -> Result<Json<DampingFitResponse>, ServerError> {
    unary(
        &st,
        names::FIT_DAMPING,
        body,
        |_| None,
        |req, d| ops::fit_damping(&st, req, d),
    )
    .await
}

/// An RK time series at a sample rate (from the steady state, or from rest).
#[utoipa::path(
    post,
    path = "/v1/simulate",
    tag = "bearing",
    request_body = SimulateRequest,
    responses(
        (status = 200, description = "The time series", body = SimulateResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `duration_s` × `sample_rate_hz` ≤ 400000 samples; `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "The time integration failed (state not finite)", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (`timeout_ms`, default 60 s) exceeded", body = ErrorBody),
    )
)]
pub async fn simulate(
    State(st): State<AppState>,
    body: Result<JsonBody<SimulateRequest>, ServerError>,
) -> Result<Json<SimulateResponse>, ServerError> {
    unary(
        &st,
        names::SIMULATE,
        body,
        |r| r.timeout_ms,
        |req, d| ops::simulate(&st, req, d),
    )
    .await
}

/// A streaming job's items as `application/x-ndjson`: one JSON object per line, written as each
/// item is produced; a failure mid-stream (deadline, engine error) is a last line
/// `{"error": {...}}` (the status line is long gone by then). The client disconnecting drops
/// the stream, which cancels the job. For a streaming operation (Sweep): `state.pool.stream(..)`
/// in `ops`, then `Ok(ndjson(stream))` here.
pub fn ndjson<T>(stream: JobStream<T>) -> Response
where
    T: serde::Serialize + Send + 'static,
{
    let body = axum::body::Body::from_stream(NdjsonBody { inner: stream });
    ([(header::CONTENT_TYPE, "application/x-ndjson")], body).into_response()
}

struct NdjsonBody<T> {
    inner: JobStream<T>,
}

impl<T: serde::Serialize> futures_core::Stream for NdjsonBody<T> {
    type Item = Result<Bytes, std::convert::Infallible>;

    fn poll_next(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Self::Item>> {
        use std::task::Poll;
        let line = match std::pin::Pin::new(&mut self.inner).poll_next(cx) {
            Poll::Pending => return Poll::Pending,
            Poll::Ready(None) => return Poll::Ready(None),
            Poll::Ready(Some(Ok(item))) => serde_json::to_vec(&item).unwrap_or_else(|e| {
                serde_json::to_vec(&ServerError::Internal(e.to_string()).body()).unwrap_or_default()
            }),
            Poll::Ready(Some(Err(e))) => serde_json::to_vec(&e.body()).unwrap_or_default(),
        };
        let mut line = line;
        line.push(b'\n');
        Poll::Ready(Some(Ok(Bytes::from(line))))
    }
}

/// HTTP/1: a response written before its request's body was read to the end (415, 404, 405, 413
/// and any other early rejection) ends the connection, since hyper cannot find the next request
/// after an unread body. Say so with `Connection: close`; without it a keep-alive client sends
/// its next request into the closed socket and loses it (a broken pipe or "connection closed
/// without response"). Requests without a body and HTTP/2 (gRPC) pass untouched.
pub async fn close_if_body_unread(req: Request, next: axum::middleware::Next) -> Response {
    let h = req.headers();
    let has_body = h.contains_key(header::TRANSFER_ENCODING)
        || h.get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.trim() != "0");
    if req.version() > axum::http::Version::HTTP_11 || !has_body {
        return next.run(req).await;
    }
    let ended = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = ended.clone();
    let req = req.map(|inner| axum::body::Body::new(EndTracked { inner, ended: flag }));
    let mut res = next.run(req).await;
    if !ended.load(Ordering::Acquire) {
        res.headers_mut().insert(
            header::CONNECTION,
            axum::http::HeaderValue::from_static("close"),
        );
    }
    res
}

/// A request body that raises `ended` once it has been read to its end.
struct EndTracked {
    inner: axum::body::Body,
    ended: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl http_body::Body for EndTracked {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<http_body::Frame<Bytes>, axum::Error>>> {
        let r = std::pin::Pin::new(&mut self.inner).poll_frame(cx);
        if matches!(r, std::task::Poll::Ready(None)) || self.inner.is_end_stream() {
            self.ended.store(true, Ordering::Release);
        }
        r
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// `{"status": ...}` of health and readiness.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct StatusBody {
    /// `ok`, `ready` or `shutting_down`.
    pub status: String,
}

/// Liveness: 200 while the process serves.
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "Alive", body = StatusBody)))]
pub async fn healthz() -> Json<StatusBody> {
    Json(StatusBody {
        status: "ok".into(),
    })
}

/// Readiness: 200 when accepting work, 503 once shutdown has begun.
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, description = "Ready", body = StatusBody),
        (status = 503, description = "Shutting down", body = StatusBody),
    ))]
pub async fn readyz(State(st): State<AppState>) -> Response {
    if st.ready.load(Ordering::SeqCst) {
        Json(StatusBody {
            status: "ready".into(),
        })
        .into_response()
    } else {
        (
            StatusCode::SERVICE_UNAVAILABLE,
            Json(StatusBody {
                status: "shutting_down".into(),
            }),
        )
            .into_response()
    }
}

/// Prometheus text exposition.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus text format 0.0.4", body = String, content_type = "text/plain")))]
pub async fn metrics(State(st): State<AppState>) -> Response {
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        st.metrics.render(&st.cache),
    )
        .into_response()
}

/// 405 with a JSON body.
pub async fn method_not_allowed(method: Method, uri: Uri) -> ServerError {
    ServerError::MethodNotAllowed(format!("{method} {}", uri.path()))
}

/// The fallback of the whole application: a gRPC call to an unknown service gets gRPC
/// `UNIMPLEMENTED`; anything else a JSON 404.
pub async fn not_found(headers: HeaderMap, uri: Uri) -> Response {
    let grpc = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| ct.starts_with("application/grpc"));
    if grpc {
        let status = tonic::Status::unimplemented(format!("no service for {}", uri.path()));
        let (parts, ()) = status.into_http::<()>().into_parts();
        return Response::from_parts(parts, axum::body::Body::empty());
    }
    ServerError::NotFound(uri.path().to_string()).into_response()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::server::pool::{Deadline, Pool};
    use std::time::Duration;

    #[tokio::test]
    async fn ndjson_writes_one_line_per_item_and_the_error_last() {
        let g = || prometheus::IntGauge::new("g", "g").unwrap();
        let pool = Pool::new(1, 0, g(), g()).unwrap();
        let s = pool
            .stream(Deadline::after(Duration::from_secs(5)), 2, |_, out| {
                out.send(serde_json::json!({"speed_rpm": 1.0}));
                out.send(serde_json::json!({"speed_rpm": 2.0}));
                Err(ServerError::Internal("boom".into()))
            })
            .unwrap();
        let r = ndjson(s);
        assert_eq!(r.headers()[header::CONTENT_TYPE], "application/x-ndjson");
        let body = axum::body::to_bytes(r.into_body(), 1 << 20).await.unwrap();
        let lines: Vec<serde_json::Value> = std::str::from_utf8(&body)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[1]["speed_rpm"], 2.0);
        assert_eq!(lines[2]["error"]["code"], "internal");
    }
}
