//! The OpenAPI 3.1 document of the REST API, generated from the handlers' `#[utoipa::path]`
//! and the wire types' `ToSchema` derives. Served at `/openapi.json` (Swagger UI at `/docs`)
//! and committed in `openapi/openapi.json`; `tests/server_e2e.rs` fails when the two differ
//! (`UPDATE_OPENAPI=1 cargo test --release --test server_e2e openapi` rewrites the file).

use super::convert::{FrequenciesRequest, SweepLine};
use super::error::{ErrorBody, ErrorDetail};
use super::rest;
use crate::api::ops::{
    Amplitudes, CompareRequest, CompareResponse, DampingFitRequest, DampingFitResponse,
    DirectionComparisonJson, FoldJson, HarmonicComparisonJson, JumpJson, LinearEstimateJson,
    LoadPointJson, PeakJson, ResonanceJson, ResonanceRequest, ResonanceResponse, SignalJson,
    SimulateRequest, SimulateResponse, SpectrumRequest, SpectrumResponse, StiffnessFitRequest,
    StiffnessFitResponse, SweepPointJson, SweepRequest, SweepSummaryJson, SweepSummaryLine,
};
use crate::api::{
    BearingJson, Coefficients, DefectJson, FrequenciesJson, ModelJson, RotorJson, Series,
    SolveRequest, SolveResponse, StabilityJson,
};
use utoipa::OpenApi;

/// The document's definition.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "bearing",
        description = "Rotor–ball-bearing dynamics: HB-AFT steady states, streamed sweeps \
                       (NDJSON), spectra, healthy/defective comparison, resonances, stiffness \
                       and damping identification, RK time series, characteristic frequencies. \
                       gRPC `bearing.v1.BearingDynamics` serves the \
                       same operations on the same port (proto/bearing/v1/bearing.proto)."
    ),
    paths(
        rest::solve,
        rest::frequencies_post,
        rest::frequencies_get,
        rest::sweep,
        rest::spectrum,
        rest::compare,
        rest::resonance,
        rest::fit_stiffness,
        rest::fit_damping,
        rest::simulate,
        rest::healthz,
        rest::readyz,
        rest::metrics,
    ),
    components(schemas(
        SolveRequest,
        SolveResponse,
        ModelJson,
        BearingJson,
        RotorJson,
        DefectJson,
        Coefficients,
        Series,
        FrequenciesJson,
        StabilityJson,
        FrequenciesRequest,
        SweepRequest,
        SweepLine,
        SweepPointJson,
        Amplitudes,
        SweepSummaryLine,
        SweepSummaryJson,
        ResonanceJson,
        JumpJson,
        FoldJson,
        LinearEstimateJson,
        SpectrumRequest,
        SignalJson,
        SpectrumResponse,
        PeakJson,
        CompareRequest,
        CompareResponse,
        DirectionComparisonJson,
        HarmonicComparisonJson,
        ResonanceRequest,
        ResonanceResponse,
        StiffnessFitRequest,
        LoadPointJson,
        StiffnessFitResponse,
        DampingFitRequest,
        DampingFitResponse,
        SimulateRequest,
        SimulateResponse,
        ErrorBody,
        ErrorDetail,
        rest::StatusBody,
    )),
    tags(
        (name = "bearing", description = "Computations"),
        (name = "operations", description = "Health, readiness, metrics"),
    )
)]
pub struct ApiDoc;

/// The document.
pub fn document() -> utoipa::openapi::OpenApi {
    ApiDoc::openapi()
}

/// The document as committed: pretty JSON with a final newline.
pub fn document_json() -> String {
    let mut s = document()
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}
