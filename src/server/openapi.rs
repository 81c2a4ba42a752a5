//! The OpenAPI 3.1 document of the REST API, generated from the handlers' `#[utoipa::path]`
//! and the wire types' `ToSchema` derives. Served at `/openapi.json` (Swagger UI at `/docs`)
//! and committed in `openapi/openapi.json`; `tests/server_e2e.rs` fails when the two differ
//! (`UPDATE_OPENAPI=1 cargo test --release --test server_e2e openapi` rewrites the file).

use super::convert::{BifurcationLine, FrequenciesRequest, SweepLine};
use super::error::{ErrorBody, ErrorDetail};
use super::rest;
use crate::api::attractor::{
    AttractorJson, AttractorOptionsJson, AttractorRequest, AttractorResponse, BifurcationPointJson,
    BifurcationRequest, BifurcationSummaryJson, BifurcationSummaryLine, FoundAttractorJson,
    HysteresisJson, MultistartJson, StartJson, TrajectoryJson,
};
use crate::api::ops::{
    Amplitudes, CompareRequest, CompareResponse, DampingFitRequest, DampingFitResponse,
    DirectionComparisonJson, FoldJson, HarmonicComparisonJson, JumpJson, LinearEstimateJson,
    LoadPointJson, PeakJson, PeriodSwitchJson, ResonanceJson, ResonanceRequest, ResonanceResponse,
    SignalJson, SimulateRequest, SimulateResponse, SpectrumRequest, SpectrumResponse,
    StiffnessFitRequest, StiffnessFitResponse, SweepAttractorJson, SweepPointJson, SweepRequest,
    SweepSummaryJson, SweepSummaryLine,
};
use crate::api::{
    BearingJson, Coefficients, DefectJson, DirectionName, FrequenciesJson, MethodName, ModelJson,
    RaceName, RotorJson, Series, SolveRequest, SolveResponse, StabilityJson, StartName, WindowName,
};
use utoipa::OpenApi;

/// The document's definition.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "bearing",
        description = "Rotor–ball-bearing dynamics: HB-AFT steady states, streamed sweeps \
                       (NDJSON), spectra, healthy/defective comparison, resonances, stiffness \
                       and damping identification, RK time series, attractors (Poincaré sections, \
                       Lyapunov exponents) and bifurcation diagrams (NDJSON), characteristic \
                       frequencies. \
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
        rest::attractor::attractor,
        rest::attractor::bifurcation,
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
        PeriodSwitchJson,
        SweepAttractorJson,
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
        AttractorRequest,
        AttractorOptionsJson,
        MultistartJson,
        AttractorResponse,
        AttractorJson,
        TrajectoryJson,
        FoundAttractorJson,
        StartJson,
        BifurcationRequest,
        BifurcationLine,
        BifurcationPointJson,
        BifurcationSummaryLine,
        BifurcationSummaryJson,
        HysteresisJson,
        ErrorBody,
        ErrorDetail,
        rest::StatusBody,
        MethodName,
        DirectionName,
        WindowName,
        StartName,
        RaceName,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::{MAX_HARMONICS, MAX_SAMPLES, MAX_SPEED_RPM, MIN_SPEED_RPM};
    use serde_json::Value;

    fn prop(doc: &Value, schema: &str, field: &str) -> Value {
        doc["components"]["schemas"][schema]["properties"][field].clone()
    }

    /// The limits written as literals in the `#[schema(...)]` attributes are the constants the
    /// validation uses.
    #[test]
    fn the_documented_limits_are_the_enforced_ones() {
        let doc: Value = serde_json::from_str(&document_json()).unwrap();
        for schema in [
            "SolveRequest",
            "SweepRequest",
            "SpectrumRequest",
            "CompareRequest",
        ] {
            let h = prop(&doc, schema, "harmonics");
            assert_eq!(h["minimum"], 1, "{schema}");
            assert_eq!(
                h["maximum"].as_u64(),
                Some(MAX_HARMONICS as u64),
                "{schema}"
            );
            let n = prop(&doc, schema, "samples");
            // 4·K + 2 at the smallest K = 1.
            assert_eq!(n["minimum"].as_u64(), Some(6), "{schema}");
            assert_eq!(n["maximum"].as_u64(), Some(MAX_SAMPLES as u64), "{schema}");
            let t = prop(&doc, schema, "timeout_ms");
            assert_eq!(t["minimum"], 1, "{schema}");
            assert_eq!(
                t["maximum"].as_u64(),
                Some(super::super::ops::MAX_TIMEOUT_MS)
            );
        }
        for (schema, field) in [
            ("SolveRequest", "speed_rpm"),
            ("SweepRequest", "from_rpm"),
            ("SweepRequest", "to_rpm"),
            ("SpectrumRequest", "speed_rpm"),
            ("CompareRequest", "speed_rpm"),
            ("SimulateRequest", "speed_rpm"),
            ("FrequenciesRequest", "speed_rpm"),
            ("ResonanceRequest", "from_rpm"),
        ] {
            let p = prop(&doc, schema, field);
            assert_eq!(
                p["minimum"].as_f64(),
                Some(MIN_SPEED_RPM),
                "{schema}.{field}"
            );
            assert_eq!(
                p["maximum"].as_f64(),
                Some(MAX_SPEED_RPM),
                "{schema}.{field}"
            );
        }
        let a = prop(&doc, "BearingJson", "contact_angle_rad");
        assert_eq!(
            a["oneOf"][1]["exclusiveMaximum"].as_f64(),
            Some(std::f64::consts::FRAC_PI_2)
        );
        let s = prop(&doc, "DefectJson", "span_rad");
        assert_eq!(
            s["oneOf"][1]["exclusiveMaximum"].as_f64(),
            Some(std::f64::consts::PI)
        );
        let c = prop(&doc, "BearingJson", "radial_clearance_m");
        assert_eq!(c["oneOf"][1]["enum"][0].as_f64(), Some(0.0));
        assert_eq!(
            c["oneOf"][2]["minimum"].as_f64(),
            Some(crate::engine::model::MIN_POSITIVE_CLEARANCE_M)
        );
        let x = prop(&doc, "SignalJson", "x");
        assert_eq!(
            x["maxItems"].as_u64(),
            Some(crate::engine::spectrum::MAX_SIGNAL_SAMPLES as u64)
        );
        assert_eq!(
            x["minItems"].as_u64(),
            Some(crate::engine::spectrum::MIN_SIGNAL_SAMPLES as u64)
        );
        // The comparison of models: its bounds are the service's.
        let m = prop(&doc, "CompareRequest", "models");
        let items = if m["minItems"].is_null() {
            &m["oneOf"][1]
        } else {
            &m
        };
        assert_eq!(
            items["minItems"].as_u64(),
            Some(crate::api::compare::MIN_MODELS as u64),
            "{m}"
        );
        assert_eq!(
            items["maxItems"].as_u64(),
            Some(crate::api::compare::MAX_MODELS as u64)
        );
        let l = prop(&doc, "CompareRequest", "max_lines");
        assert_eq!(
            l["maximum"].as_u64(),
            Some(crate::api::compare::MAX_MAX_LINES as u64)
        );
        let n = prop(&doc, "NamedModelJson", "name");
        assert_eq!(
            n["maxLength"].as_u64(),
            Some(crate::api::compare::MAX_NAME_CHARS as u64)
        );
        // Required where the service says "is required".
        let req = &doc["components"]["schemas"]["SweepRequest"]["required"];
        for f in ["from_rpm", "to_rpm", "step_rpm"] {
            assert!(req.as_array().unwrap().iter().any(|v| v == f), "{f}");
        }
    }
}
