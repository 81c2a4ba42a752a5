//! SVG plots for the CLI (`--plot FILE.svg`): the frequency–amplitude curves of a sweep and
//! labelled spectra. Rendering only, from the API's wire types; plotters' SVG backend needs no
//! font files (the viewer renders the text).

use crate::api::ops::{SpectrumResponse, SweepPointJson, SweepSummaryJson};
use plotters::prelude::*;
use std::path::Path;

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Only `.svg` is supported.
    #[error("--plot: {0}: only .svg files are supported (PNG needs a bundled font)")]
    Format(String),
    /// Nothing to draw.
    #[error("--plot: nothing to draw ({0})")]
    Empty(&'static str),
    /// The backend failed.
    #[error("--plot: {0}")]
    Draw(String),
}

fn check(path: &Path) -> Result<(), PlotError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(()),
        _ => Err(PlotError::Format(path.display().to_string())),
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Amplitudes of harmonics 1 and 2 in x and y against speed; up passes solid, down passes
/// dashed; unstable or unconverged points as hollow circles; resonance peaks as triangles
/// labelled `y2 2345`; jumps as dotted vertical lines.
pub fn sweep(
    path: &Path,
    points: &[SweepPointJson],
    summary: &SweepSummaryJson,
) -> Result<(), PlotError> {
    check(path)?;
    let conv: Vec<&SweepPointJson> = points.iter().filter(|p| p.converged).collect();
    if conv.is_empty() {
        return Err(PlotError::Empty("no converged point"));
    }
    let (lo, hi) = conv
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.speed_rpm), b.max(p.speed_rpm))
        });
    let series: [(&str, usize, usize); 4] = [
        ("|X1|", 0, 0),
        ("|Y1|", 1, 0),
        ("|X2|", 0, 1),
        ("|Y2|", 1, 1),
    ];
    let amp = |p: &SweepPointJson, d: usize, h: usize| {
        let v = if d == 0 {
            &p.amplitude.x
        } else {
            &p.amplitude.y
        };
        v.get(h).copied().unwrap_or(0.0)
    };
    let top = conv
        .iter()
        .flat_map(|p| series.iter().map(move |&(_, d, h)| amp(p, d, h)))
        .fold(0.0f64, f64::max)
        .max(1e-6);
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let pad = (hi - lo).max(1.0) * 0.02;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Frequency–amplitude curves (harmonics of VC)",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..top * 1.12)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("shaft speed [rpm]")
        .y_desc("amplitude [in delta0 = half the radial clearance]")
        .draw()
        .map_err(draw_err)?;
    for (i, &(name, d, h)) in series.iter().enumerate() {
        let color = COLORS[i];
        for pass in ["up", "down"] {
            let pts: Vec<(f64, f64)> = conv
                .iter()
                .filter(|p| p.direction == pass)
                .map(|p| (p.speed_rpm, amp(p, d, h)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            // A pass's branches are joined point to point; a jump shows as a steep segment.
            let style = ShapeStyle::from(&color).stroke_width(2);
            if pass == "up" {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(draw_err)?
                    .label(format!("{name} up"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                    .map_err(draw_err)?
                    .label(format!("{name} down"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 8, y)], color.stroke_width(2))
                    });
            }
        }
        let unstable: Vec<(f64, f64)> = conv
            .iter()
            .filter(|p| p.stable == Some(false))
            .map(|p| (p.speed_rpm, amp(p, d, h)))
            .collect();
        chart
            .draw_series(
                unstable
                    .into_iter()
                    .map(|c| Circle::new(c, 4, color.stroke_width(1))),
            )
            .map_err(draw_err)?;
    }
    for j in &summary.jumps {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(j.from_rpm, 0.0), (j.from_rpm, top * 1.05)],
                2,
                4,
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(draw_err)?;
    }
    // One label per peak: the up and down passes often find the same one.
    let mut marks: Vec<(f64, f64, String, Vec<&str>)> = Vec::new();
    for r in summary
        .resonances
        .iter()
        .filter(|r| r.harmonic <= 2 && r.amplitude >= 0.05 * top)
    {
        let name = format!("{}{}", r.direction, r.harmonic);
        match marks
            .iter_mut()
            .find(|m| m.2 == name && (m.0 - r.speed_rpm).abs() < 1.0)
        {
            Some(m) => m.3.push(&r.pass),
            None => marks.push((r.speed_rpm, r.amplitude, name, vec![&r.pass])),
        }
    }
    for (rpm, a, name, passes) in &marks {
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (*rpm, *a),
                6,
                BLACK.filled(),
            )))
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("{name} {rpm:.0} rpm ({})", passes.join(", ")),
                (*rpm, a + top * 0.03),
                ("sans-serif", 13),
            )))
            .map_err(draw_err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)?;
    Ok(())
}

/// A spectrum: x and y amplitudes as stems at the labelled peaks over the full spectrum
/// (signal spectra), labels naming the characteristic frequency each peak sits on.
pub fn spectrum(path: &Path, s: &SpectrumResponse, title: &str) -> Result<(), PlotError> {
    check(path)?;
    if s.peaks.is_empty() && s.frequency_hz.is_empty() {
        return Err(PlotError::Empty("an empty spectrum"));
    }
    let fmax = s
        .peaks
        .iter()
        .map(|p| p.frequency_hz)
        .chain(s.frequency_hz.iter().copied())
        .fold(0.0f64, f64::max)
        .max(1.0);
    let peak_top = s.peaks.iter().map(|p| p.amplitude).fold(0.0f64, f64::max);
    let top =
        s.x.iter()
            .chain(&s.y)
            .copied()
            .fold(peak_top, f64::max)
            .max(1e-12);
    let unit = if s.units == "delta0" {
        "amplitude [in delta0 = half the radial clearance]"
    } else {
        "amplitude [signal units]"
    };
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..fmax * 1.05, 0.0..top * 1.15)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("frequency [Hz]")
        .y_desc(unit)
        .draw()
        .map_err(draw_err)?;
    if s.source == "signal" && !s.frequency_hz.is_empty() {
        for (i, v) in [&s.x, &s.y].into_iter().enumerate() {
            let pts: Vec<(f64, f64)> = s
                .frequency_hz
                .iter()
                .copied()
                .zip(v.iter().copied())
                .collect();
            chart
                .draw_series(LineSeries::new(pts, COLORS[i].mix(0.5).stroke_width(1)))
                .map_err(draw_err)?;
        }
    }
    for (i, d) in ["x", "y"].into_iter().enumerate() {
        let color = COLORS[i];
        // Offset x and y stems slightly so coinciding lines stay visible.
        let off = if i == 0 { -0.004 } else { 0.004 } * fmax;
        let stems: Vec<_> = s.peaks.iter().filter(|p| p.direction == d).collect();
        chart
            .draw_series(stems.iter().map(|p| {
                PathElement::new(
                    vec![
                        (p.frequency_hz + off, 0.0),
                        (p.frequency_hz + off, p.amplitude),
                    ],
                    color.stroke_width(3),
                )
            }))
            .map_err(draw_err)?
            .label(format!("{d} direction"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
        for p in stems.iter().filter(|p| p.amplitude >= 0.02 * top) {
            if let Some(l) = &p.label {
                chart
                    .draw_series(std::iter::once(Text::new(
                        l.clone(),
                        (p.frequency_hz + off, p.amplitude + top * 0.02),
                        ("sans-serif", 13).into_font().color(&color),
                    )))
                    .map_err(draw_err)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)?;
    Ok(())
}
