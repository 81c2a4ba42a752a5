//! The OpenAPI 3.1 document of the REST API, generated from the handlers' `#[utoipa::path]`
//! and the wire types' `ToSchema` derives. Served at `/openapi.json` (Swagger UI at `/docs`)
//! and committed in `openapi/openapi.json`; `tests/server_e2e.rs` fails when the two differ
//! (`UPDATE_OPENAPI=1 cargo test --release --test server_e2e openapi` rewrites the file).

use super::convert::FrequenciesRequest;
use super::error::{ErrorBody, ErrorDetail};
use super::rest;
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
        description = "Rotor–ball-bearing dynamics: HB-AFT steady states, RK reference, \
                       characteristic frequencies. gRPC `bearing.v1.BearingDynamics` serves the \
                       same operations on the same port (proto/bearing/v1/bearing.proto)."
    ),
    paths(
        rest::solve,
        rest::frequencies_post,
        rest::frequencies_get,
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
