//! `POST /v1/compare`'s general form through the service layer (MODEL.md §7, §11): healthy,
//! outer, inner, ball and unbalanced at 4055 rpm, the lines that tell each from the others, and
//! the validation of the request by field path.

use bearing::api::ops::{
    CompareRequest, CompareResponse, ModelComparisonJson, NamedModelJson, TellingLineJson,
};
use bearing::api::{LineJson, ModelJson};
use bearing::service::ops::{compare, validate_compare};

fn named(name: &str, json: &str) -> NamedModelJson {
    NamedModelJson {
        name: name.into(),
        model: Some(serde_json::from_str::<ModelJson>(json).unwrap()),
    }
}

/// The five models of the issue at 4055 rpm (MODEL.md §11 angles, depth 100 µm, span π/64
/// on a race, π/12 on the ball; unbalance 2.6e-4 kg·m, ISO G2.5 for this rotor).
fn five() -> Vec<NamedModelJson> {
    vec![
        named("healthy", "{}"),
        named("outer", r#"{"defect": {}}"#),
        named("inner", r#"{"defects": [{"race": "inner"}]}"#),
        named(
            "ball",
            r#"{"defects": [{"race": "ball", "span_rad": 0.2617993877991494}]}"#,
        ),
        named("unbalanced", r#"{"rotor": {"unbalance_kg_m": 2.6e-4}}"#),
    ]
}

fn request(models: Vec<NamedModelJson>) -> CompareRequest {
    CompareRequest {
        models: Some(models),
        speed_rpm: Some(4055.0),
        max_lines: Some(200),
        ..Default::default()
    }
}

fn model<'a>(r: &'a CompareResponse, name: &str) -> &'a ModelComparisonJson {
    r.models.iter().find(|m| m.name == name).unwrap()
}

/// The telling line `label` of `name`, with its ratio (`None`: absent from every other model).
fn told<'a>(m: &'a ModelComparisonJson, label: &str) -> &'a TellingLineJson {
    m.telling
        .iter()
        .find(|t| t.label == label)
        .unwrap_or_else(|| {
            let names: Vec<&str> = m.telling.iter().map(|t| t.label.as_str()).collect();
            panic!("{}: no telling line {label}; has {names:?}", m.name)
        })
}

/// The study's conclusion, extended (MODEL.md §7, §11): each excitation is told by the lines
/// its physics puts there. The inner-race pit turns with the shaft, so BPFI and its ±1X
/// sidebands appear and no other model (whose response has no `Nb·1X − VC` family: healthy and
/// outer are periodic at VC; unbalance is driven at 1X and only weakly mixes into BPFI through
/// the contact's nonlinearity) carries them; a ball pit strikes twice per spin revolution and is
/// carried round by the cage, so 2BSF±FTF, which need the BSF base only the ball model has;
/// unbalance drives 1X directly; the outer pit raises 2VC/2BPFO far above the healthy bearing's
/// (the study's indicator), and above the other defects', which do not sit fixed in the load
/// zone. The default rule: amplitude ≥ 1e-3 δ0 and ≥ 3× every other model's amplitude there.
#[test]
fn each_model_is_told_by_the_lines_its_physics_puts_there() {
    let r = compare(&request(five())).unwrap();
    assert!(r.converged);
    assert_eq!((r.floor, r.ratio), (1e-3, 3.0));
    assert_eq!(r.models.len(), 5);
    let names: Vec<&str> = r.models.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["healthy", "outer", "inner", "ball", "unbalanced"]);

    let inner = model(&r, "inner");
    for l in ["BPFI", "BPFI−1X", "BPFI+1X"] {
        let t = told(inner, l);
        // The only other model with lines on the VC, 1X bases is the unbalanced one; it has
        // the BPFI family two orders of magnitude weaker (a factor 100 is far above the rk_fit
        // residual, ~5e-5 δ0 for unbalance alone).
        assert!(t.ratio.is_none_or(|q| q > 100.0), "{l}: {t:?}");
        assert!(
            (t.frequency_hz - r.models[2].bases[1].hz * 8.0 + r.models[2].bases[0].hz
                - (t.k[1] - 8) as f64 * r.models[2].bases[1].hz)
                .abs()
                < 1e-9 * t.frequency_hz
        );
    }
    let bpfi = told(inner, "BPFI");
    assert_eq!(bpfi.k, [-1, 8]);

    let ball = model(&r, "ball");
    assert_eq!(
        ball.bases
            .iter()
            .map(|b| b.name.as_str())
            .collect::<Vec<_>>(),
        ["FTF", "BSF"]
    );
    for l in ["2BSF−FTF", "2BSF+FTF"] {
        let t = told(ball, l);
        // BSF is a base of the ball model only: no other model has a line there at all.
        assert_eq!((t.ratio, t.closest_model.as_deref()), (None, None), "{l}");
        assert!(t.amplitude >= 1e-2, "{l}: {t:?}");
    }

    let unb = model(&r, "unbalanced");
    let t = told(unb, "1X");
    // The inner-race model has a 1X line too (the pit's modulation), but ≥ 3× weaker.
    assert!(t.ratio.is_none_or(|q| q >= 3.0), "{t:?}");
    assert!(unb.telling.iter().all(|t| t.k.len() == 2 && t.k[1] != 0));

    let outer = model(&r, "outer");
    let t = told(outer, "2VC/2BPFO");
    assert!(t.ratio.is_some_and(|q| q >= 3.0), "{t:?}");
    // Every other model has a 2VC line (the varying compliance), so it is compared, not absent.
    assert!(t.closest_model.is_some());

    // The healthy bearing has nothing the others lack.
    assert_eq!(model(&r, "healthy").telling_total, 0);

    // Per model, the lines are the largest first and labelled; the frequencies of the same
    // combination agree across bases: the ball model's 16·FTF is the others' 2VC.
    for m in &r.models {
        assert!(m.lines.len() <= 200 && !m.lines.is_empty());
        let a = |l: &LineJson| l.amplitude.x.max(l.amplitude.y);
        assert!(
            m.lines.windows(2).all(|w| a(&w[0]) >= a(&w[1])),
            "{}",
            m.name
        );
        assert!(m
            .telling
            .windows(2)
            .all(|w| w[0].amplitude >= w[1].amplitude));
        assert_eq!(m.telling.len(), m.telling_total.min(200));
    }
}

/// The general form's answer is independent of the order of the models (the rule is
/// symmetric), and a stricter ratio only removes telling lines: those whose ratio is below it.
#[test]
fn the_rule_is_symmetric_and_monotone_in_the_ratio() {
    let two = vec![five()[1].clone(), five()[4].clone()];
    let a = compare(&request(two.clone())).unwrap();
    let b = compare(&request(two.iter().cloned().rev().collect())).unwrap();
    assert_eq!(a.models[0], b.models[1]);
    assert_eq!(a.models[1], b.models[0]);
    // Outer and unbalanced share the VC harmonics, so the outer model has finite ratios.
    let lowest = a.models[0]
        .telling
        .iter()
        .filter_map(|t| t.ratio)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest.is_finite() && lowest >= 3.0, "{lowest}");
    let mut strict = request(two);
    strict.ratio = Some(lowest * 1.01);
    let s = compare(&strict).unwrap();
    assert!(s.models[0].telling_total < a.models[0].telling_total);
    for t in &s.models[0].telling {
        assert!(t.ratio.is_none_or(|q| q >= lowest * 1.01));
        assert!(a.models[0].telling.contains(t));
    }
}

/// Bad input names the field (dotted path with the model's index) and the limit, before any
/// solve; the healthy-vs-defective form keeps working and refuses the general form's options.
#[test]
fn the_general_form_is_validated_by_path() {
    let err = |req: CompareRequest| validate_compare(&req).unwrap_err();
    let mut bad = five();
    bad[2] = named(
        "inner",
        r#"{"defects": [{"race": "inner", "span_rad": 0.0}]}"#,
    );
    let e = err(request(bad));
    assert_eq!(
        e.field(),
        Some("models[2].model.defects[0].span_rad"),
        "{e}"
    );
    let mut bad = five();
    bad[3].name = "outer".into();
    let e = err(request(bad));
    assert_eq!(e.field(), Some("models[3].name"));
    assert!(e.to_string().contains("models[1].name"), "{e}");
    let mut bad = five();
    bad[0].name = " ".into();
    assert_eq!(err(request(bad)).field(), Some("models[0].name"));
    let e = err(request(five()[..1].to_vec()));
    assert_eq!(e.field(), Some("models"));
    assert!(e.to_string().contains("2..=6"), "{e}");
    let mut seven = five();
    seven.extend(five().into_iter().take(2).map(|mut m| {
        m.name.push('2');
        m
    }));
    assert_eq!(err(request(seven)).field(), Some("models"));
    let mut both = request(five());
    both.model = Some(ModelJson::default());
    assert_eq!(err(both).field(), Some("model"));
    for (f, req) in [
        (
            "max_lines",
            CompareRequest {
                max_lines: Some(0),
                ..request(five())
            },
        ),
        (
            "floor",
            CompareRequest {
                floor: Some(f64::NAN),
                ..request(five())
            },
        ),
        (
            "ratio",
            CompareRequest {
                ratio: Some(0.5),
                ..request(five())
            },
        ),
        (
            "speed_rpm",
            CompareRequest {
                speed_rpm: None,
                ..request(five())
            },
        ),
        (
            "harmonics",
            CompareRequest {
                harmonics: Some(0),
                ..request(five())
            },
        ),
    ] {
        assert_eq!(err(req).field(), Some(f));
    }
    // The old form: unchanged answer shape, and the general options refused without models.
    let old = CompareRequest {
        speed_rpm: Some(4055.0),
        ..Default::default()
    };
    let r = compare(&old).unwrap();
    assert!(r.models.is_empty() && r.x.second.is_some());
    let e = err(CompareRequest {
        max_lines: Some(5),
        ..old
    });
    assert_eq!(e.field(), Some("max_lines"));
}

/// A measured signal's peaks are labelled by the nearest line combination of the model's bases
/// within the spectral resolution (fs/n = 0.25 Hz here): tones placed exactly at BPFI, BPFI−1X
/// and 1X of an inner-race model read so; with the study's healthy model the BPFI−1X tone
/// (265.0 Hz, 5.3 Hz from 4X) has no characteristic frequency within tolerance.
#[test]
fn signal_peaks_take_the_models_line_labels() {
    use bearing::api::ops::{SignalJson, SpectrumRequest};
    let inner: ModelJson = serde_json::from_str(r#"{"defects": [{"race": "inner"}]}"#).unwrap();
    let f = bearing::service::frequencies(Some(&inner), Some(4055.0)).unwrap();
    let tones = [
        (f.bpfi_hz, 1.0),
        (f.bpfi_hz - f.shaft_hz, 0.5),
        (f.shaft_hz, 0.3),
    ];
    let (fs, n) = (4096.0, 16384);
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            tones
                .iter()
                .map(|(hz, a)| a * (std::f64::consts::TAU * hz * t + 0.3).cos())
                .sum()
        })
        .collect();
    let req = |model: ModelJson| SpectrumRequest {
        model: Some(model),
        speed_rpm: Some(4055.0),
        signal: Some(SignalJson {
            sample_rate_hz: fs,
            x: x.clone(),
            y: x.iter().map(|v| 0.1 * v).collect(),
        }),
        ..Default::default()
    };
    let r = bearing::service::ops::spectrum(&req(inner)).unwrap();
    let label_at = |r: &bearing::api::ops::SpectrumResponse, hz: f64| {
        r.peaks
            .iter()
            .filter(|p| p.direction == "x")
            .min_by(|a, b| {
                (a.frequency_hz - hz)
                    .abs()
                    .total_cmp(&(b.frequency_hz - hz).abs())
            })
            .and_then(|p| p.label.clone())
    };
    assert_eq!(label_at(&r, tones[0].0).as_deref(), Some("BPFI"));
    assert_eq!(label_at(&r, tones[1].0).as_deref(), Some("BPFI−1X"));
    assert_eq!(label_at(&r, tones[2].0).as_deref(), Some("1X"));
    let healthy = bearing::service::ops::spectrum(&req(ModelJson::default())).unwrap();
    assert_eq!(label_at(&healthy, tones[1].0), None);
}

/// The gRPC form carries the general comparison both ways unchanged (proto fields 40..43 of
/// CompareRequest, 40..42 of CompareResponse; convert/compare.rs), including a telling line
/// absent from the others (no closest model, no ratio).
#[test]
fn the_general_form_round_trips_through_the_proto() {
    use bearing::server::proto::v1 as pb;
    let req = CompareRequest {
        max_lines: Some(7),
        floor: Some(2e-3),
        ratio: Some(4.0),
        ..request(five())
    };
    let back = CompareRequest::from(pb::CompareRequest::from(req.clone()));
    assert_eq!(back, req);
    // An empty repeated field is the healthy-vs-defective form.
    let old = CompareRequest {
        speed_rpm: Some(4055.0),
        ..Default::default()
    };
    assert_eq!(
        CompareRequest::from(pb::CompareRequest::from(old.clone())),
        old
    );
    let r = compare(&request(vec![five()[1].clone(), five()[2].clone()])).unwrap();
    assert!(r.models[1].telling.iter().any(|t| t.ratio.is_none()));
    let back = CompareResponse::from(pb::CompareResponse::from(r.clone()));
    // Amplitudes are rebuilt from cos/sin on the way back: equal to round-off.
    for (a, b) in r.models.iter().zip(&back.models) {
        assert_eq!(a.telling, b.telling);
        assert_eq!(a.bases, b.bases);
        for (la, lb) in a.lines.iter().zip(&b.lines) {
            assert_eq!(
                (&la.k, &la.label, la.x.cos, la.y.sin),
                (&lb.k, &lb.label, lb.x.cos, lb.y.sin)
            );
            assert!((la.amplitude.x - lb.amplitude.x).abs() <= 1e-15 * la.amplitude.x.max(1.0));
        }
    }
    assert_eq!(
        (back.floor, back.ratio, back.converged),
        (r.floor, r.ratio, r.converged)
    );
}
