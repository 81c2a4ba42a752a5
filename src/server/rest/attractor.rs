//! REST handlers of `/v1/attractor` and `/v1/bifurcation` (NDJSON), MODEL.md §12.

use super::{ndjson, unary, JsonBody};
use crate::api::attractor::{AttractorRequest, AttractorResponse, BifurcationRequest};
use crate::server::convert::BifurcationLine;
use crate::server::error::{ErrorBody, ServerError};
use crate::server::metrics::Transport;
use crate::server::ops::{self, names};
use crate::server::AppState;
use axum::extract::State;
use axum::response::Response;
use axum::Json;

/// The attractor at one speed by time integration (MODEL.md E31, E32): transient removed,
/// Poincaré section once per forcing period, classified as period-p, quasi-periodic, chaotic
/// or `unknown` (with the reason), with λ1 and the response spectrum; with `multistart` every
/// distinct attractor and the starts that reached it.
#[utoipa::path(
    post,
    path = "/v1/attractor",
    tag = "bearing",
    request_body = AttractorRequest,
    responses(
        (status = 200, description = "The attractor (and, with `multistart`, every distinct one)", body = AttractorResponse),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `options.window_periods` ≥ 3·`options.max_period` (too short to classify otherwise); `options.transient_periods_max` ≥ `options.transient_periods_min`; `start` of 4 finite numbers with |value| ≤ 1000; `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "A numerical failure", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline (`timeout_ms`, default 60 s) exceeded; the integration stops", body = ErrorBody),
    )
)]
pub async fn attractor(
    State(st): State<AppState>,
    body: Result<JsonBody<AttractorRequest>, ServerError>,
) -> Result<Json<AttractorResponse>, ServerError> {
    unary(
        &st,
        names::ATTRACTOR,
        body,
        |r| r.timeout_ms,
        |req, d| ops::attractor(&st, req, d),
    )
    .await
}

/// The bifurcation diagram (MODEL.md E33), streamed as NDJSON.
///
/// One line per speed (`BifurcationPointJson`: the attractor's fields, its Poincaré points cut
/// to `max_points_per_speed`), each speed starting from the previous speed's attractor, in the
/// order of the passes; the last line is `{"summary": {...}}` (`BifurcationSummaryLine`,
/// `summary.points` = the number of point lines, `hysteresis` the speeds where up and down
/// differ). A failure mid-stream (the deadline) is a last line `ErrorBody`. A client that
/// disconnects stops the diagram.
#[utoipa::path(
    post,
    path = "/v1/bifurcation",
    tag = "bearing",
    request_body = BifurcationRequest,
    responses(
        (status = 200, description = "NDJSON: one `BifurcationPointJson` per line as each speed is characterised, then `{\"summary\": ...}`; a failure mid-stream is a last line `ErrorBody`", body = BifurcationLine, content_type = "application/x-ndjson"),
        (status = 400, description = "Invalid input or malformed JSON; the body names the field and the limit. Beyond the per-field limits of the schema: `to_rpm` > `from_rpm`; at most 2001 speeds, (`to_rpm` − `from_rpm`)/`step_rpm` + 1; `options.window_periods` ≥ 3·`options.max_period`; `options.transient_periods_max` ≥ `options.transient_periods_min`; `model.bearing.pitch_diameter_m` > `ball_diameter_m`, `outer_race_diameter_m` > `inner_race_diameter_m` (each against the default when only one is given)", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "A numerical failure before the first point", body = ErrorBody),
        (status = 500, description = "A server bug (a solve worker panicked); never caused by the request", body = ErrorBody),
        (status = 503, description = "Solve queue full (retry after `Retry-After` seconds) or the server shutting down", body = ErrorBody),
        (status = 504, description = "Deadline exceeded before the first point", body = ErrorBody),
    )
)]
pub async fn bifurcation(
    State(st): State<AppState>,
    body: Result<JsonBody<BifurcationRequest>, ServerError>,
) -> Result<Response, ServerError> {
    ops::track(&st, names::BIFURCATION, Transport::Rest, async {
        let JsonBody(req) = body?;
        let deadline = ops::deadline(&st, req.timeout_ms, None)?;
        ops::bifurcation(&st, req, deadline).await
    })
    .await
    .map(ndjson)
}
