//! Proto <-> wire conversions of `Compare` (see the parent module): the healthy-vs-defective
//! form and the general comparison of named models (its fields are numbered 40.. in the
//! existing messages). An empty `models` is the healthy-vs-defective form.

use super::{map, pb, to_u32, to_usize};
use crate::api::ops::{
    CompareRequest, CompareResponse, DirectionComparisonJson, HarmonicComparisonJson,
    ModelComparisonJson, NamedModelJson, TellingLineJson,
};

impl From<pb::CompareRequest> for CompareRequest {
    fn from(r: pb::CompareRequest) -> Self {
        CompareRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            harmonics: r.harmonics.map(to_usize),
            samples: r.samples.map(to_usize),
            timeout_ms: r.timeout_ms,
            // An empty repeated field is the healthy-vs-defective form.
            models: (!r.models.is_empty()).then(|| {
                r.models
                    .into_iter()
                    .map(|m| NamedModelJson {
                        name: m.name,
                        model: m.model.map(Into::into),
                    })
                    .collect()
            }),
            max_lines: r.max_lines.map(to_usize),
            floor: r.floor,
            ratio: r.ratio,
        }
    }
}

impl From<CompareRequest> for pb::CompareRequest {
    fn from(r: CompareRequest) -> Self {
        pb::CompareRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            harmonics: r.harmonics.map(to_u32),
            samples: r.samples.map(to_u32),
            timeout_ms: r.timeout_ms,
            models: r
                .models
                .unwrap_or_default()
                .into_iter()
                .map(|m| pb::NamedModel {
                    name: m.name,
                    model: m.model.map(Into::into),
                })
                .collect(),
            max_lines: r.max_lines.map(to_u32),
            floor: r.floor,
            ratio: r.ratio,
        }
    }
}

impl From<crate::api::BaseJson> for pb::Base {
    fn from(b: crate::api::BaseJson) -> Self {
        pb::Base {
            name: b.name,
            hz: b.hz,
        }
    }
}

impl From<pb::Base> for crate::api::BaseJson {
    fn from(b: pb::Base) -> Self {
        crate::api::BaseJson {
            name: b.name,
            hz: b.hz,
        }
    }
}

impl From<crate::api::LineJson> for pb::Line {
    fn from(l: crate::api::LineJson) -> Self {
        pb::Line {
            k: l.k,
            frequency_hz: l.frequency_hz,
            label: l.label,
            x_cos: l.x.cos,
            x_sin: l.x.sin,
            y_cos: l.y.cos,
            y_sin: l.y.sin,
        }
    }
}

impl From<pb::Line> for crate::api::LineJson {
    fn from(l: pb::Line) -> Self {
        crate::api::LineJson {
            k: l.k,
            frequency_hz: l.frequency_hz,
            label: l.label,
            amplitude: crate::api::MeanJson {
                x: l.x_cos.hypot(l.x_sin),
                y: l.y_cos.hypot(l.y_sin),
            },
            x: crate::api::CosSin {
                cos: l.x_cos,
                sin: l.x_sin,
            },
            y: crate::api::CosSin {
                cos: l.y_cos,
                sin: l.y_sin,
            },
        }
    }
}

impl From<TellingLineJson> for pb::TellingLine {
    fn from(t: TellingLineJson) -> Self {
        pb::TellingLine {
            k: t.k,
            frequency_hz: t.frequency_hz,
            label: t.label,
            direction: t.direction,
            amplitude: t.amplitude,
            others_amplitude: t.others_amplitude,
            closest_model: t.closest_model,
            ratio: t.ratio,
        }
    }
}

impl From<pb::TellingLine> for TellingLineJson {
    fn from(t: pb::TellingLine) -> Self {
        TellingLineJson {
            k: t.k,
            frequency_hz: t.frequency_hz,
            label: t.label,
            direction: t.direction,
            amplitude: t.amplitude,
            others_amplitude: t.others_amplitude,
            closest_model: t.closest_model,
            ratio: t.ratio,
        }
    }
}

impl From<ModelComparisonJson> for pb::ModelComparison {
    fn from(m: ModelComparisonJson) -> Self {
        pb::ModelComparison {
            name: m.name,
            converged: m.converged,
            route: m.route,
            bases: map(m.bases),
            length_scale_m: m.length_scale_m,
            mean_x: m.mean.x,
            mean_y: m.mean.y,
            lines: map(m.lines),
            telling: map(m.telling),
            telling_total: to_u32(m.telling_total),
        }
    }
}

impl From<pb::ModelComparison> for ModelComparisonJson {
    fn from(m: pb::ModelComparison) -> Self {
        ModelComparisonJson {
            name: m.name,
            converged: m.converged,
            route: m.route,
            bases: map(m.bases),
            length_scale_m: m.length_scale_m,
            mean: crate::api::MeanJson {
                x: m.mean_x,
                y: m.mean_y,
            },
            lines: map(m.lines),
            telling: map(m.telling),
            telling_total: to_usize(m.telling_total),
        }
    }
}

impl From<HarmonicComparisonJson> for pb::HarmonicComparison {
    fn from(h: HarmonicComparisonJson) -> Self {
        pb::HarmonicComparison {
            harmonic: to_u32(h.harmonic),
            frequency_hz: h.frequency_hz,
            label: h.label,
            healthy_m: h.healthy_m,
            defective_m: h.defective_m,
            ratio: h.ratio,
        }
    }
}

impl From<pb::HarmonicComparison> for HarmonicComparisonJson {
    fn from(h: pb::HarmonicComparison) -> Self {
        HarmonicComparisonJson {
            harmonic: to_usize(h.harmonic),
            frequency_hz: h.frequency_hz,
            label: h.label,
            healthy_m: h.healthy_m,
            defective_m: h.defective_m,
            ratio: h.ratio,
        }
    }
}

impl From<DirectionComparisonJson> for pb::DirectionComparison {
    fn from(d: DirectionComparisonJson) -> Self {
        pb::DirectionComparison {
            basic: d.basic.map(Into::into),
            second: d.second.map(Into::into),
            harmonics: map(d.harmonics),
        }
    }
}

impl From<pb::DirectionComparison> for DirectionComparisonJson {
    fn from(d: pb::DirectionComparison) -> Self {
        DirectionComparisonJson {
            basic: d.basic.map(Into::into),
            second: d.second.map(Into::into),
            harmonics: map(d.harmonics),
        }
    }
}

impl From<CompareResponse> for pb::CompareResponse {
    fn from(r: CompareResponse) -> Self {
        pb::CompareResponse {
            speed_rpm: r.speed_rpm,
            fundamental_hz: r.fundamental_hz,
            harmonics: to_u32(r.harmonics),
            converged: r.converged,
            x: Some(r.x.into()),
            y: Some(r.y.into()),
            models: map(r.models),
            floor: r.floor,
            ratio: r.ratio,
        }
    }
}

impl From<pb::CompareResponse> for CompareResponse {
    fn from(r: pb::CompareResponse) -> Self {
        CompareResponse {
            speed_rpm: r.speed_rpm,
            fundamental_hz: r.fundamental_hz,
            harmonics: to_usize(r.harmonics),
            converged: r.converged,
            x: r.x.map(Into::into).unwrap_or_default(),
            y: r.y.map(Into::into).unwrap_or_default(),
            models: map(r.models),
            floor: r.floor,
            ratio: r.ratio,
        }
    }
}
