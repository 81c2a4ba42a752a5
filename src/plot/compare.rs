//! The plot of a comparison of models (`bearing compare --model A --model B ... --plot`): one
//! panel per model, its lines as stems on a logarithmic amplitude axis (the larger of x and y,
//! in δ0), the lines that tell it from the others drawn in colour and labelled by their
//! combination (the largest eight), the rest grey.

use super::{draw_err, font, format, render, Area, PlotError, COLORS};
use crate::api::ops::CompareResponse;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Width of the plot; each model's panel is [`PANEL_HEIGHT`] high.
pub const COMPARE_MODELS_WIDTH: u32 = 1100;
/// Height of one model's panel.
pub const PANEL_HEIGHT: u32 = 230;
/// Telling lines labelled per panel (the largest).
const LABELLED: usize = 8;

/// Writes the comparison of models to `path` (SVG or PNG).
pub fn compare_models(path: &Path, r: &CompareResponse) -> Result<(), PlotError> {
    format(path)?;
    if r.models.iter().all(|m| m.lines.is_empty()) {
        return Err(PlotError::Empty("no model has a line"));
    }
    let size = (
        COMPARE_MODELS_WIDTH,
        PANEL_HEIGHT * r.models.len() as u32 + 40,
    );
    render(path, size, |a| draw(a, r), |a| draw(a, r))
}

fn amp(x: f64, y: f64) -> f64 {
    x.max(y)
}

fn draw<DB: DrawingBackend>(root: &Area<DB>, r: &CompareResponse) -> Result<(), PlotError> {
    let title = format!(
        "{} models at {} rpm: lines that tell each (≥ {:e} δ0, ≥ {}× the others)",
        r.models.len(),
        r.speed_rpm,
        r.floor,
        r.ratio
    );
    let (top, rest) = root.split_vertically(40);
    top.titled(&title, font(20)).map_err(draw_err)?;
    let fmax = r
        .models
        .iter()
        .flat_map(|m| m.lines.iter().map(|l| l.frequency_hz))
        .chain(
            r.models
                .iter()
                .flat_map(|m| m.telling.iter().map(|t| t.frequency_hz)),
        )
        .fold(1.0f64, f64::max);
    let all_amps = r.models.iter().flat_map(|m| {
        m.lines
            .iter()
            .map(|l| amp(l.amplitude.x, l.amplitude.y))
            .chain(m.telling.iter().map(|t| t.amplitude))
    });
    let amax = all_amps
        .filter(|a| a.is_finite() && *a > 0.0)
        .fold(1e-12f64, f64::max);
    let (ylo, yhi) = ((r.floor.max(1e-12) * 0.3).min(amax * 1e-3), amax * 3.0);
    let panels = rest.split_evenly((r.models.len(), 1));
    for (i, (m, panel)) in r.models.iter().zip(&panels).enumerate() {
        let color = COLORS[i % COLORS.len()];
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{} ({} telling)", m.name, m.telling_total),
                font(15),
            )
            .margin(8)
            .x_label_area_size(if i + 1 == r.models.len() { 35 } else { 18 })
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..fmax * 1.05, (ylo..yhi).log_scale())
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(if i + 1 == r.models.len() {
                "frequency [Hz]"
            } else {
                ""
            })
            .x_label_formatter(&|v: &f64| format!("{v:.0}"))
            .y_desc("amp. [δ0]")
            .y_label_formatter(&|v: &f64| format!("{v:.0e}"))
            .label_style(font(12))
            .axis_desc_style(font(13))
            .draw()
            .map_err(draw_err)?;
        let grey = RGBColor(150, 150, 150);
        chart
            .draw_series(m.lines.iter().filter_map(|l| {
                let a = amp(l.amplitude.x, l.amplitude.y);
                (a > ylo).then(|| {
                    PathElement::new(
                        vec![(l.frequency_hz, ylo), (l.frequency_hz, a)],
                        grey.stroke_width(2),
                    )
                })
            }))
            .map_err(draw_err)?;
        chart
            .draw_series(m.telling.iter().filter(|t| t.amplitude > ylo).map(|t| {
                PathElement::new(
                    vec![(t.frequency_hz, ylo), (t.frequency_hz, t.amplitude)],
                    color.stroke_width(3),
                )
            }))
            .map_err(draw_err)?;
        for t in m.telling.iter().take(LABELLED) {
            chart
                .draw_series(std::iter::once(Text::new(
                    t.label.clone(),
                    (t.frequency_hz, t.amplitude * 1.15),
                    font(12)
                        .color(&color)
                        .pos(Pos::new(HPos::Center, VPos::Bottom)),
                )))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}
