//! Proto <-> wire conversions of `Attractor` and `Bifurcation` (see the parent module). A
//! state `[x, x', y, y']` is a `State` of 4 entries; a malformed one from a peer reads as
//! `NaN`s (only responses carry states, so only clients read them; a request's `start` is a
//! `repeated double` checked by the service layer).

use super::{pb, to_u32, to_usize};
use crate::api::attractor::*;

fn state(s: Option<pb::State>) -> [f64; 4] {
    match s.map(|s| s.v).as_deref() {
        Some([a, b, c, d]) => [*a, *b, *c, *d],
        _ => [f64::NAN; 4],
    }
}

fn pb_state(s: [f64; 4]) -> pb::State {
    pb::State { v: s.to_vec() }
}

fn start_from(v: Vec<f64>) -> Option<Vec<f64>> {
    (!v.is_empty()).then_some(v)
}

impl From<pb::AttractorOptions> for AttractorOptionsJson {
    fn from(o: pb::AttractorOptions) -> Self {
        AttractorOptionsJson {
            transient_periods_min: o.transient_periods_min.map(to_usize),
            transient_periods_max: o.transient_periods_max.map(to_usize),
            window_periods: o.window_periods.map(to_usize),
            max_period: o.max_period.map(to_usize),
            lyapunov: o.lyapunov,
            lyapunov_warmup_periods: o.lyapunov_warmup_periods.map(to_usize),
            tolerance: o.tolerance,
            rtol: o.rtol,
        }
    }
}

impl From<AttractorOptionsJson> for pb::AttractorOptions {
    fn from(o: AttractorOptionsJson) -> Self {
        pb::AttractorOptions {
            transient_periods_min: o.transient_periods_min.map(to_u32),
            transient_periods_max: o.transient_periods_max.map(to_u32),
            window_periods: o.window_periods.map(to_u32),
            max_period: o.max_period.map(to_u32),
            lyapunov: o.lyapunov,
            lyapunov_warmup_periods: o.lyapunov_warmup_periods.map(to_u32),
            tolerance: o.tolerance,
            rtol: o.rtol,
        }
    }
}

impl From<pb::AttractorRequest> for AttractorRequest {
    fn from(r: pb::AttractorRequest) -> Self {
        AttractorRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            start: start_from(r.start),
            options: r.options.map(Into::into),
            multistart: r.multistart.map(|m| MultistartJson {
                count: m.count.map(to_usize),
                size: m.size,
                seed: m.seed,
            }),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<AttractorRequest> for pb::AttractorRequest {
    fn from(r: AttractorRequest) -> Self {
        pb::AttractorRequest {
            model: r.model.map(Into::into),
            speed_rpm: r.speed_rpm,
            start: r.start.unwrap_or_default(),
            options: r.options.map(Into::into),
            multistart: r.multistart.map(|m| pb::Multistart {
                count: m.count.map(to_u32),
                size: m.size,
                seed: m.seed,
            }),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<AttractorJson> for pb::Attractor {
    fn from(a: AttractorJson) -> Self {
        pb::Attractor {
            speed_rpm: a.speed_rpm,
            class: a.class,
            period: a.period.map(to_u32),
            lyapunov_per_s: a.lyapunov_per_s,
            lyapunov_spread: a.lyapunov_spread,
            second_frequency_hz: a.second_frequency_hz,
            rotation_number: a.rotation_number,
            poincare: a.poincare.into_iter().map(pb_state).collect(),
            final_state: Some(pb_state(a.final_state)),
            transient_periods: to_u32(a.transient_periods),
            period_defect: a.period_defect,
            tolerance: a.tolerance,
            forcing_frequency_hz: a.forcing_frequency_hz,
            length_scale_m: a.length_scale_m,
            reason: a.reason,
            spectrum: a.spectrum.map(Into::into),
            trajectory: a.trajectory.map(|t| pb::Trajectory {
                sample_rate_hz: t.sample_rate_hz,
                x: t.x,
                y: t.y,
            }),
        }
    }
}

impl From<pb::Attractor> for AttractorJson {
    fn from(a: pb::Attractor) -> Self {
        AttractorJson {
            speed_rpm: a.speed_rpm,
            class: a.class,
            period: a.period.map(to_usize),
            lyapunov_per_s: a.lyapunov_per_s,
            lyapunov_spread: a.lyapunov_spread,
            second_frequency_hz: a.second_frequency_hz,
            rotation_number: a.rotation_number,
            poincare: a.poincare.into_iter().map(|s| state(Some(s))).collect(),
            final_state: state(a.final_state),
            transient_periods: to_usize(a.transient_periods),
            period_defect: a.period_defect,
            tolerance: a.tolerance,
            forcing_frequency_hz: a.forcing_frequency_hz,
            length_scale_m: a.length_scale_m,
            reason: a.reason,
            spectrum: a.spectrum.map(Into::into),
            trajectory: a.trajectory.map(|t| TrajectoryJson {
                sample_rate_hz: t.sample_rate_hz,
                x: t.x,
                y: t.y,
            }),
        }
    }
}

impl From<AttractorResponse> for pb::AttractorResponse {
    fn from(r: AttractorResponse) -> Self {
        pb::AttractorResponse {
            attractor: Some(r.attractor.into()),
            attractors: r
                .attractors
                .into_iter()
                .map(|f| pb::FoundAttractor {
                    attractor: Some(f.attractor.into()),
                    starts: f
                        .starts
                        .into_iter()
                        .map(|s| pb::Start {
                            kind: s.kind,
                            index: s.index.map(to_u32),
                            state: Some(pb_state(s.state)),
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

impl From<pb::AttractorResponse> for AttractorResponse {
    fn from(r: pb::AttractorResponse) -> Self {
        AttractorResponse {
            attractor: r.attractor.map(Into::into).unwrap_or_default(),
            attractors: r
                .attractors
                .into_iter()
                .map(|f| FoundAttractorJson {
                    attractor: f.attractor.map(Into::into).unwrap_or_default(),
                    starts: f
                        .starts
                        .into_iter()
                        .map(|s| StartJson {
                            kind: s.kind,
                            index: s.index.map(to_usize),
                            state: state(s.state),
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

impl From<pb::BifurcationRequest> for BifurcationRequest {
    fn from(r: pb::BifurcationRequest) -> Self {
        BifurcationRequest {
            model: r.model.map(Into::into),
            from_rpm: r.from_rpm,
            to_rpm: r.to_rpm,
            step_rpm: r.step_rpm,
            direction: r.direction,
            options: r.options.map(Into::into),
            max_points_per_speed: r.max_points_per_speed.map(to_usize),
            start: start_from(r.start),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<BifurcationRequest> for pb::BifurcationRequest {
    fn from(r: BifurcationRequest) -> Self {
        pb::BifurcationRequest {
            model: r.model.map(Into::into),
            from_rpm: r.from_rpm,
            to_rpm: r.to_rpm,
            step_rpm: r.step_rpm,
            direction: r.direction,
            options: r.options.map(Into::into),
            max_points_per_speed: r.max_points_per_speed.map(to_u32),
            start: r.start.unwrap_or_default(),
            timeout_ms: r.timeout_ms,
        }
    }
}

impl From<BifurcationSummaryJson> for pb::BifurcationSummary {
    fn from(s: BifurcationSummaryJson) -> Self {
        pb::BifurcationSummary {
            points: to_u32(s.points),
            periodic: to_u32(s.periodic),
            quasi_periodic: to_u32(s.quasi_periodic),
            chaotic: to_u32(s.chaotic),
            unknown: to_u32(s.unknown),
            hysteresis: s
                .hysteresis
                .into_iter()
                .map(|h| pb::Hysteresis {
                    speed_rpm: h.speed_rpm,
                    up: h.up,
                    down: h.down,
                    distance: h.distance,
                })
                .collect(),
        }
    }
}

impl From<pb::BifurcationSummary> for BifurcationSummaryJson {
    fn from(s: pb::BifurcationSummary) -> Self {
        BifurcationSummaryJson {
            points: to_usize(s.points),
            periodic: to_usize(s.periodic),
            quasi_periodic: to_usize(s.quasi_periodic),
            chaotic: to_usize(s.chaotic),
            unknown: to_usize(s.unknown),
            hysteresis: s
                .hysteresis
                .into_iter()
                .map(|h| HysteresisJson {
                    speed_rpm: h.speed_rpm,
                    up: h.up,
                    down: h.down,
                    distance: h.distance,
                })
                .collect(),
        }
    }
}

/// One item of the bifurcation stream: a point per speed, the summary last (REST: one NDJSON
/// line each, the point object itself or `{"summary": {...}}`; gRPC: a `BifurcationEvent`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum BifurcationLine {
    /// The last line.
    Summary(BifurcationSummaryLine),
    /// A characterised speed (boxed: it is much larger than the summary).
    Point(Box<BifurcationPointJson>),
}

impl From<BifurcationLine> for pb::BifurcationEvent {
    fn from(l: BifurcationLine) -> Self {
        use pb::bifurcation_event::Event;
        pb::BifurcationEvent {
            event: Some(match l {
                BifurcationLine::Point(p) => Event::Point(pb::BifurcationPoint {
                    index: to_u32(p.index),
                    direction: p.direction,
                    attractor: Some(p.attractor.into()),
                }),
                BifurcationLine::Summary(s) => Event::Summary(s.summary.into()),
            }),
        }
    }
}

impl From<pb::bifurcation_event::Event> for BifurcationLine {
    fn from(e: pb::bifurcation_event::Event) -> Self {
        use pb::bifurcation_event::Event;
        match e {
            Event::Point(p) => BifurcationLine::Point(Box::new(BifurcationPointJson {
                index: to_usize(p.index),
                direction: p.direction,
                attractor: p.attractor.map(Into::into).unwrap_or_default(),
            })),
            Event::Summary(s) => {
                BifurcationLine::Summary(BifurcationSummaryLine { summary: s.into() })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point line round-trips through JSON (flattened attractor) and through the proto.
    #[test]
    fn bifurcation_lines_round_trip() {
        let p = BifurcationLine::Point(Box::new(BifurcationPointJson {
            index: 3,
            direction: "down".into(),
            attractor: AttractorJson {
                speed_rpm: 1100.0,
                class: "period-p".into(),
                period: Some(2),
                poincare: vec![[1.0, 2.0, 3.0, 4.0]],
                final_state: [0.5, 0.0, -1.0, 0.25],
                ..Default::default()
            },
        }));
        let v = serde_json::to_value(&p).unwrap();
        assert_eq!(v["class"], "period-p");
        assert_eq!(serde_json::from_value::<BifurcationLine>(v).unwrap(), p);
        let e = pb::BifurcationEvent::from(p.clone());
        assert_eq!(BifurcationLine::from(e.event.unwrap()), p);
    }
}
