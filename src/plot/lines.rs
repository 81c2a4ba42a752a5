//! The plot of a several-base (quasi-periodic) solve answer (`bearing solve --plot` when the
//! answer has more than one base, MODEL.md E27–E28): the orbit and x(t), y(t) synthesized from
//! its lines (API.md: `X(t) = mean + Σ_lines (cos·cos 2πft + sin·sin 2πft)`, t from the model's
//! t = 0) over a stated window of VC periods, since such a response never repeats; below it the
//! line spectrum as stems on a logarithmic axis, the largest labelled by combination.

use super::{draw_err, font, format, render, Area, PlotError, Trajectory, COLORS};
use crate::api::{LineJson, SolveResponse};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Pixel size: the orbit and time panels (as [`super::ORBIT_SIZE`]) above a spectrum panel.
pub const LINES_SIZE: (u32, u32) = (1200, 950);
/// Samples per VC period of the synthesized window (the default line sets reach 8·VC, so 64
/// samples per period resolve every line with 8 or more points per cycle).
const SAMPLES_PER_PERIOD: f64 = 64.0;
/// Stems labelled (the largest).
const LABELLED: usize = 10;

fn at(lines: &[LineJson], mean: f64, t: f64, dir: usize) -> f64 {
    lines.iter().fold(mean, |acc, l| {
        let (s, c) = (std::f64::consts::TAU * l.frequency_hz * t).sin_cos();
        let cs = if dir == 0 { &l.x } else { &l.y };
        acc + cs.cos * c + cs.sin * s
    })
}

/// Writes the orbit, x(t), y(t) over `window_periods` VC periods and the labelled line spectrum
/// of `r` to `path`. `delta0_m` as for [`super::solve`].
pub fn solve_lines(
    path: &Path,
    r: &SolveResponse,
    delta0_m: Option<f64>,
    window_periods: f64,
) -> Result<(), PlotError> {
    format(path)?;
    let vc = r.frequencies.vc_hz;
    if r.lines.is_empty() || !(vc.is_finite() && vc > 0.0) {
        return Err(PlotError::Empty("the response has no lines"));
    }
    let finite = |l: &LineJson| {
        [l.frequency_hz, l.x.cos, l.x.sin, l.y.cos, l.y.sin]
            .iter()
            .all(|v| v.is_finite())
    };
    if !(r.lines.iter().all(finite) && r.mean.x.is_finite() && r.mean.y.is_finite()) {
        return Err(PlotError::Empty("the lines are not finite"));
    }
    if !(window_periods.is_finite() && window_periods > 0.0) {
        return Err(PlotError::Empty("an empty time window"));
    }
    let n = (window_periods * SAMPLES_PER_PERIOD).ceil() as usize;
    let t: Vec<f64> = (0..=n)
        .map(|i| i as f64 / n as f64 * window_periods / vc)
        .collect();
    let scale_um = r.length_scale_m * 1e6;
    let unit = match delta0_m {
        Some(d) if (d / r.length_scale_m - 1.0).abs() < 1e-9 => format!("δ0 = {scale_um:.3} µm"),
        _ => format!("L = {scale_um:.3} µm"),
    };
    let bases: Vec<&str> = r.bases.iter().map(|b| b.name.as_str()).collect();
    let span = format!("{window_periods} periods of VC from t = 0");
    let traj = Trajectory {
        title: format!(
            "{} steady state at {} rpm, bases {} (quasi-periodic){}",
            r.method,
            r.speed_rpm,
            bases.join(", "),
            if r.converged { "" } else { ", NOT converged" }
        ),
        x: t.iter().map(|&t| at(&r.lines, r.mean.x, t, 0)).collect(),
        y: t.iter().map(|&t| at(&r.lines, r.mean.y, t, 1)).collect(),
        t_ms: t.iter().map(|t| t * 1e3).collect(),
        unit,
        circle: delta0_m.map(|d| d / r.length_scale_m),
        span: &span,
    };
    render(
        path,
        LINES_SIZE,
        |a| both(a, &traj, r),
        |a| both(a, &traj, r),
    )
}

fn both<DB: DrawingBackend>(
    root: &Area<DB>,
    traj: &Trajectory,
    r: &SolveResponse,
) -> Result<(), PlotError> {
    let (top, bottom) = root.split_vertically(600);
    super::draw_trajectory(&top, traj)?;
    stems(&bottom, r)
}

fn stems<DB: DrawingBackend>(area: &Area<DB>, r: &SolveResponse) -> Result<(), PlotError> {
    let a = |l: &LineJson| l.amplitude.x.max(l.amplitude.y);
    let amax = r.lines.iter().map(a).fold(1e-12f64, f64::max);
    let ylo = amax * 1e-4;
    let fmax = r
        .lines
        .iter()
        .map(|l| l.frequency_hz)
        .fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "line spectrum (larger of x and y), the largest labelled by combination",
            font(17),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(0.0..fmax * 1.05, (ylo..amax * 3.0).log_scale())
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("frequency [Hz]")
        .y_desc("amplitude [δ0]")
        .x_label_formatter(&|v: &f64| format!("{v:.0}"))
        .y_label_formatter(&|v: &f64| format!("{v:.0e}"))
        .label_style(font(13))
        .axis_desc_style(font(15))
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(r.lines.iter().filter(|l| a(l) > ylo).map(|l| {
            PathElement::new(
                vec![(l.frequency_hz, ylo), (l.frequency_hz, a(l))],
                COLORS[0].stroke_width(2),
            )
        }))
        .map_err(draw_err)?;
    let mut largest: Vec<&LineJson> = r.lines.iter().collect();
    largest.sort_by(|p, q| a(q).total_cmp(&a(p)));
    for l in largest.into_iter().take(LABELLED) {
        chart
            .draw_series(std::iter::once(Text::new(
                l.label.clone(),
                (l.frequency_hz, a(l) * 1.15),
                font(12)
                    .color(&COLORS[1])
                    .pos(Pos::new(HPos::Center, VPos::Bottom)),
            )))
            .map_err(draw_err)?;
    }
    Ok(())
}
