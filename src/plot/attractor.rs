//! Plots of MODEL.md §12: the bifurcation diagram (the Poincaré points' `Y` against speed,
//! coloured by class, run-up filled and run-down hollow) and one attractor (its Poincaré
//! section in the `X–X'` and `Y–Y'` planes and its `X–Y` phase portrait).

use super::{draw_err, font, format, render, Area, PlotError, COLORS};
use crate::api::attractor::{AttractorJson, BifurcationPointJson};
use plotters::prelude::*;
use std::path::Path;

/// Pixel size of a bifurcation diagram.
pub const BIFURCATION_SIZE: (u32, u32) = (1200, 650);
/// Pixel size of an attractor plot.
pub const ATTRACTOR_SIZE: (u32, u32) = (1500, 520);

const CLASSES: [&str; 5] = [
    "period-1",
    "period-p",
    "quasi-periodic",
    "chaotic",
    "unknown",
];

fn class_color(c: &str) -> RGBColor {
    match c {
        "period-1" => COLORS[0],
        "period-p" => COLORS[2],
        "quasi-periodic" => COLORS[3],
        "chaotic" => COLORS[1],
        _ => RGBColor(120, 120, 120),
    }
}

fn bounds(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

/// The diagram: every point's Poincaré `Y` (component 2 of `[x, x', y, y']`) against speed.
pub fn bifurcation(path: &Path, points: &[BifurcationPointJson]) -> Result<(), PlotError> {
    format(path)?;
    if points.iter().all(|p| p.attractor.poincare.is_empty()) {
        return Err(PlotError::Empty("no Poincaré point"));
    }
    render(
        path,
        BIFURCATION_SIZE,
        |a| draw_bifurcation(a, points),
        |a| draw_bifurcation(a, points),
    )
}

fn draw_bifurcation<DB: DrawingBackend>(
    root: &Area<DB>,
    points: &[BifurcationPointJson],
) -> Result<(), PlotError> {
    let (x0, x1) = bounds(points.iter().map(|p| p.attractor.speed_rpm));
    let (y0, y1) = bounds(
        points
            .iter()
            .flat_map(|p| p.attractor.poincare.iter().map(|q| q[2])),
    );
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Bifurcation diagram: Poincaré section (once per VC period) against speed",
            font(22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("shaft speed [rpm]")
        .x_label_formatter(&|v: &f64| format!("{v:.0}"))
        .y_desc("Y at the section [δ0]")
        .label_style(font(14))
        .axis_desc_style(font(16))
        .draw()
        .map_err(draw_err)?;
    for class in CLASSES {
        let color = class_color(class);
        for pass in ["up", "down"] {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.attractor.class == class && p.direction == pass)
                .flat_map(|p| {
                    let rpm = p.attractor.speed_rpm;
                    p.attractor.poincare.iter().map(move |q| (rpm, q[2]))
                })
                .collect();
            if pts.is_empty() {
                continue;
            }
            let label = format!("{class} ({pass})");
            if pass == "up" {
                chart
                    .draw_series(pts.into_iter().map(|c| Circle::new(c, 2, color.filled())))
                    .map_err(draw_err)?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 6, y), 4, color.filled()));
            } else {
                chart
                    .draw_series(
                        pts.into_iter()
                            .map(|c| Circle::new(c, 4, color.stroke_width(1))),
                    )
                    .map_err(draw_err)?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 6, y), 4, color.stroke_width(1)));
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// One attractor: the section in `X–X'` and `Y–Y'`, and the `X–Y` phase portrait of its last
/// periods (when kept).
pub fn attractor(path: &Path, a: &AttractorJson) -> Result<(), PlotError> {
    format(path)?;
    if a.poincare.is_empty() {
        return Err(PlotError::Empty("no Poincaré point"));
    }
    render(
        path,
        ATTRACTOR_SIZE,
        |r| draw_attractor(r, a),
        |r| draw_attractor(r, a),
    )
}

fn draw_attractor<DB: DrawingBackend>(root: &Area<DB>, a: &AttractorJson) -> Result<(), PlotError> {
    let title = format!(
        "{:.0} rpm: {}{}",
        a.speed_rpm,
        a.class,
        match (a.period, a.second_frequency_hz, a.lyapunov_per_s) {
            (Some(p), _, _) => format!(" (p = {p})"),
            (_, Some(f2), _) => format!(" (f2 = {f2:.2} Hz)"),
            (_, _, Some(l)) => format!(" (λ1 = {l:.2} 1/s)"),
            _ => String::new(),
        }
    );
    let root = root.titled(&title, font(22)).map_err(draw_err)?;
    let panels = root.split_evenly((1, 3));
    let color = class_color(&a.class);
    let section = |i: usize, j: usize| -> Vec<(f64, f64)> {
        a.poincare.iter().map(|q| (q[i], q[j])).collect()
    };
    for (k, (i, j, xd, yd)) in [(0, 1, "X [δ0]", "X' [δ0]"), (2, 3, "Y [δ0]", "Y' [δ0]")]
        .into_iter()
        .enumerate()
    {
        let pts = section(i, j);
        let (x0, x1) = bounds(pts.iter().map(|p| p.0));
        let (y0, y1) = bounds(pts.iter().map(|p| p.1));
        let mut chart = ChartBuilder::on(&panels[k])
            .caption(format!("Poincaré section {xd}–{yd}"), font(16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(xd)
            .y_desc(yd)
            .label_style(font(12))
            .axis_desc_style(font(14))
            .draw()
            .map_err(draw_err)?;
        chart
            .draw_series(pts.into_iter().map(|c| Circle::new(c, 3, color.filled())))
            .map_err(draw_err)?;
    }
    let traj: Vec<(f64, f64)> = match &a.trajectory {
        Some(t) => t.x.iter().copied().zip(t.y.iter().copied()).collect(),
        None => Vec::new(),
    };
    let (x0, x1) = bounds(
        traj.iter()
            .map(|p| p.0)
            .chain(a.poincare.iter().map(|q| q[0])),
    );
    let (y0, y1) = bounds(
        traj.iter()
            .map(|p| p.1)
            .chain(a.poincare.iter().map(|q| q[2])),
    );
    let mut chart = ChartBuilder::on(&panels[2])
        .caption("Phase portrait X–Y (last periods), section ●", font(16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("X [δ0]")
        .y_desc("Y [δ0]")
        .label_style(font(12))
        .axis_desc_style(font(14))
        .draw()
        .map_err(draw_err)?;
    if !traj.is_empty() {
        chart
            .draw_series(LineSeries::new(traj, COLORS[0].stroke_width(1)))
            .map_err(draw_err)?;
    }
    chart
        .draw_series(
            a.poincare
                .iter()
                .map(|q| Circle::new((q[0], q[2]), 3, COLORS[1].filled())),
        )
        .map_err(draw_err)?;
    Ok(())
}
