//! Plots for the CLI (`--plot FILE.svg|FILE.png`): a sweep's frequency–amplitude curves,
//! labelled spectra, a steady state's orbit and time response (from its HB coefficients), a
//! simulated time series, and the healthy-vs-defective comparison. Rendering only, from the
//! API's wire types. The format follows the file's extension: SVG (the viewer renders the
//! text) or PNG (plotters' bitmap backend, text rasterised with the DejaVu Sans font embedded
//! in the binary, `src/plot/fonts/`, so no system font is needed).

pub mod attractor;
mod compare;
mod lines;

pub use compare::compare_models;
pub use lines::solve_lines;

use crate::api::ops::{
    CompareResponse, SimulateResponse, SpectrumResponse, SweepPointJson, SweepSummaryJson,
};
use crate::api::{Series, SolveResponse};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Pixel size of a sweep plot.
pub const SWEEP_SIZE: (u32, u32) = (1000, 600);
/// Pixel size of a spectrum plot.
pub const SPECTRUM_SIZE: (u32, u32) = (1000, 600);
/// Pixel size of an orbit + time response plot (`solve`, `simulate`).
pub const ORBIT_SIZE: (u32, u32) = (1200, 600);
/// Pixel size of a comparison plot.
pub const COMPARE_SIZE: (u32, u32) = (1000, 600);

/// DejaVu Sans (Bitstream Vera license, `src/plot/fonts/LICENSE-DejaVu.txt`): it covers the
/// Greek and symbols the labels use (δ0, µm, Ω, ×, –).
static FONT: &[u8] = include_bytes!("plot/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Neither `.svg` nor `.png`.
    #[error("--plot: {0}: the file name must end in .svg or .png")]
    Format(String),
    /// Nothing to draw.
    #[error("--plot: nothing to draw ({0})")]
    Empty(&'static str),
    /// The backend failed.
    #[error("--plot: {0}")]
    Draw(String),
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Format {
    Svg,
    Png,
}

fn format(path: &Path) -> Result<Format, PlotError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Ok(Format::Svg),
        Some(e) if e.eq_ignore_ascii_case("png") => Ok(Format::Png),
        _ => Err(PlotError::Format(path.display().to_string())),
    }
}

/// Checks a `--plot` path's extension (`.svg` or `.png`) without drawing, so a command can
/// refuse it before computing.
pub fn check_path(path: &Path) -> Result<(), PlotError> {
    format(path).map(|_| ())
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Registers the embedded font as `sans-serif` once: both backends lay text out with it (the
/// SVG one to place labels, the bitmap one to draw them).
fn register_font() -> Result<(), PlotError> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw(
            "the embedded font could not be parsed".into(),
        ))
    }
}

type Area<DB> = DrawingArea<DB, Shift>;

/// Draws with `svg` or `png` (the same generic drawing function, instantiated per backend) on
/// a white `size` canvas and writes the file.
fn render(
    path: &Path,
    size: (u32, u32),
    svg: impl FnOnce(&Area<SVGBackend>) -> Result<(), PlotError>,
    png: impl FnOnce(&Area<BitMapBackend>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    let fmt = format(path)?;
    register_font()?;
    match fmt {
        Format::Svg => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            root.fill(&WHITE).map_err(draw_err)?;
            svg(&root)?;
            root.present().map_err(draw_err)
        }
        Format::Png => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            root.fill(&WHITE).map_err(draw_err)?;
            png(&root)?;
            root.present().map_err(draw_err)
        }
    }
    .map_err(|e| match e {
        PlotError::Draw(m) => PlotError::Draw(format!("{}: {m}", path.display())),
        e => e,
    })
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from((FAMILY, size).into_font()).color(&BLACK)
}

/// Amplitudes of harmonics 1 and 2 in x and y against speed; up passes solid, down passes
/// dashed; unstable or unconverged points as hollow circles; resonance peaks as triangles
/// labelled `y2 2345`; jumps as dotted vertical lines.
pub fn sweep(
    path: &Path,
    points: &[SweepPointJson],
    summary: &SweepSummaryJson,
) -> Result<(), PlotError> {
    format(path)?;
    if !points.iter().any(|p| p.converged) {
        return Err(PlotError::Empty("no converged point"));
    }
    render(
        path,
        SWEEP_SIZE,
        |a| draw_sweep(a, points, summary),
        |a| draw_sweep(a, points, summary),
    )
}

/// The labels of the two lines of a multi-base sweep with the largest amplitude at any point
/// (`None` for the study's sweeps).
fn sweep_lines(points: &[&SweepPointJson]) -> Option<Vec<String>> {
    let mut best: Vec<(String, f64)> = Vec::new();
    for m in points.iter().filter_map(|p| p.multi_base.as_deref()) {
        for l in &m.lines {
            let a = l.amplitude.x.max(l.amplitude.y);
            match best.iter_mut().find(|b| b.0 == l.label) {
                Some(b) => b.1 = b.1.max(a),
                None => best.push((l.label.clone(), a)),
            }
        }
    }
    if !points.iter().any(|p| p.multi_base.is_some()) {
        return None;
    }
    best.sort_by(|a, b| b.1.total_cmp(&a.1));
    Some(best.into_iter().take(2).map(|b| b.0).collect())
}

fn draw_sweep<DB: DrawingBackend>(
    root: &Area<DB>,
    points: &[SweepPointJson],
    summary: &SweepSummaryJson,
) -> Result<(), PlotError> {
    let conv: Vec<&SweepPointJson> = points.iter().filter(|p| p.converged).collect();
    let (lo, hi) = conv
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.speed_rpm), b.max(p.speed_rpm))
        });
    // A multi-base sweep draws the RMS of the whole signal per direction and its two
    // largest lines (h = 2, 3: the lines' indices in `multi`); the study's, harmonics 1 and 2.
    let multi = sweep_lines(&conv);
    let series: Vec<(String, usize, usize)> = match &multi {
        Some(labels) => {
            let mut v = vec![("rms X".to_string(), 0, 0), ("rms Y".to_string(), 1, 0)];
            for (i, l) in labels.iter().enumerate() {
                v.push((format!("|{l}|"), 2, i));
            }
            v
        }
        None => vec![
            ("|X1|".into(), 0, 0),
            ("|Y1|".into(), 1, 0),
            ("|X2|".into(), 0, 1),
            ("|Y2|".into(), 1, 1),
        ],
    };
    let amp = |p: &SweepPointJson, d: usize, h: usize| {
        if let Some(m) = p.multi_base.as_deref() {
            return match (d, &multi) {
                (0, _) => m.rms.x,
                (1, _) => m.rms.y,
                (_, Some(labels)) => m
                    .lines
                    .iter()
                    .find(|l| l.label == labels[h])
                    .map_or(0.0, |l| l.amplitude.x.max(l.amplitude.y)),
                _ => 0.0,
            };
        }
        let v = if d == 0 {
            &p.amplitude.x
        } else {
            &p.amplitude.y
        };
        v.get(h).copied().unwrap_or(0.0)
    };
    let caption = if multi.is_some() {
        "Amplitude against speed (RMS and the two largest lines)"
    } else {
        "Frequency–amplitude curves (harmonics of VC)"
    };
    let top = conv
        .iter()
        .flat_map(|p| series.iter().map(move |&(_, d, h)| amp(p, d, h)))
        .chain(
            summary
                .resonances
                .iter()
                .filter(|r| r.harmonic <= 2)
                .map(|r| r.amplitude),
        )
        .fold(0.0f64, f64::max)
        .max(1e-6);
    let pad = (hi - lo).max(1.0) * 0.02;
    let mut chart = ChartBuilder::on(root)
        .caption(caption, font(22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..top * 1.12)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("shaft speed [rpm]")
        .x_label_formatter(&|v: &f64| format!("{v:.0}"))
        .y_desc("amplitude [δ0 = half the radial clearance]")
        .label_style(font(14))
        .axis_desc_style(font(16))
        .draw()
        .map_err(draw_err)?;
    for (i, (name, d, h)) in series.iter().enumerate() {
        let (d, h) = (*d, *h);
        let color = COLORS[i % COLORS.len()];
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
                font(13),
            )))
            .map_err(draw_err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// A spectrum: x and y amplitudes as stems at the labelled peaks over the full spectrum
/// (signal spectra), labels naming the characteristic frequency each peak sits on.
pub fn spectrum(path: &Path, s: &SpectrumResponse, title: &str) -> Result<(), PlotError> {
    format(path)?;
    if s.peaks.is_empty() && s.frequency_hz.is_empty() {
        return Err(PlotError::Empty("an empty spectrum"));
    }
    render(
        path,
        SPECTRUM_SIZE,
        |a| draw_spectrum(a, s, title),
        |a| draw_spectrum(a, s, title),
    )
}

fn draw_spectrum<DB: DrawingBackend>(
    root: &Area<DB>,
    s: &SpectrumResponse,
    title: &str,
) -> Result<(), PlotError> {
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
    // A measured signal in metres has amplitudes ~1e-6: scale by a power of 1000 so the tick
    // labels have digits.
    let exp = if !(1e-2..1e4).contains(&top) {
        3.0 * (top.log10() / 3.0).floor()
    } else {
        0.0
    };
    let scale = 10f64.powf(exp);
    let top = top / scale;
    let unit = match (s.units == "delta0", exp == 0.0) {
        (true, true) => "amplitude [δ0 = half the radial clearance]".to_string(),
        (true, false) => format!("amplitude [1e{exp} δ0]"),
        (false, true) => "amplitude [signal units]".to_string(),
        (false, false) => format!("amplitude [1e{exp} signal units]"),
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, font(22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..fmax * 1.05, 0.0..top * 1.15)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("frequency [Hz]")
        .x_label_formatter(&|v: &f64| format!("{v:.0}"))
        .y_desc(unit)
        .label_style(font(14))
        .axis_desc_style(font(16))
        .draw()
        .map_err(draw_err)?;
    if s.source == "signal" && !s.frequency_hz.is_empty() {
        for (i, v) in [&s.x, &s.y].into_iter().enumerate() {
            let pts: Vec<(f64, f64)> = s
                .frequency_hz
                .iter()
                .copied()
                .zip(v.iter().map(|a| a / scale))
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
                        (p.frequency_hz + off, p.amplitude / scale),
                    ],
                    color.stroke_width(3),
                )
            }))
            .map_err(draw_err)?
            .label(format!("{d} direction"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
        for p in stems.iter().filter(|p| p.amplitude / scale >= 0.02 * top) {
            if let Some(l) = &p.label {
                // x labels end at their stem, y labels start at theirs: a pair at one
                // frequency does not overlap.
                let h = if i == 0 { HPos::Right } else { HPos::Left };
                chart
                    .draw_series(std::iter::once(Text::new(
                        l.clone(),
                        (p.frequency_hz + off, p.amplitude / scale + top * 0.01),
                        font(13).color(&color).pos(Pos::new(h, VPos::Bottom)),
                    )))
                    .map_err(draw_err)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// One direction's HB series at `t` [s]: `mean + Σ_k (cos[k−1]·cos(kΩt) + sin[k−1]·sin(kΩt))`
/// with `Ω = 2π·fundamental_hz` (README's sign convention).
fn synthesize(s: &Series, fundamental_hz: f64, t: f64) -> f64 {
    let w = std::f64::consts::TAU * fundamental_hz;
    s.cos
        .iter()
        .zip(&s.sin)
        .enumerate()
        .fold(s.mean, |acc, (k, (a, b))| {
            let kw = (k + 1) as f64 * w * t;
            acc + a * kw.cos() + b * kw.sin()
        })
}

/// What the orbit figure draws: samples, the unit of x and y, and where the balls start to
/// touch.
struct Trajectory<'a> {
    title: String,
    /// Times [ms].
    t_ms: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Axis unit, e.g. `δ0 = 1 µm` or `µm`.
    unit: String,
    /// Radius of the clearance circle in the plot's unit (contact onset, |r| = δ0).
    circle: Option<f64>,
    /// What the time panels cover, for their titles.
    span: &'a str,
}

/// A steady state's orbit (x–y, equal aspect, with the clearance circle when it is in view)
/// and its time response x(t), y(t) over three periods of VC, synthesized from the response's
/// coefficients (any method: rk and shooting return the same coefficients). Lengths in the
/// response's unit `length_scale_m`. `delta0_m`: half the radial clearance of the model [m],
/// `None` at zero clearance.
pub fn solve(path: &Path, r: &SolveResponse, delta0_m: Option<f64>) -> Result<(), PlotError> {
    format(path)?;
    let c = &r.coefficients;
    if c.x.cos.is_empty()
        || c.x.cos.len() != c.x.sin.len()
        || c.y.cos.len() != c.y.sin.len()
        || !r.fundamental_hz.is_finite()
        || r.fundamental_hz <= 0.0
    {
        return Err(PlotError::Empty("the response has no coefficients"));
    }
    if !c.to_vector().iter().all(|v| v.is_finite()) {
        return Err(PlotError::Empty("the coefficients are not finite"));
    }
    let periods = 3.0;
    let n = 600;
    let t: Vec<f64> = (0..=n)
        .map(|i| i as f64 / n as f64 * periods / r.fundamental_hz)
        .collect();
    let scale_um = r.length_scale_m * 1e6;
    let unit = match delta0_m {
        Some(d) if (d / r.length_scale_m - 1.0).abs() < 1e-9 => {
            format!("δ0 = {scale_um:.3} µm")
        }
        _ => format!("L = {scale_um:.3} µm"),
    };
    let traj = Trajectory {
        title: format!(
            "{} steady state at {} rpm (VC = {:.2} Hz){}",
            r.method,
            r.speed_rpm,
            r.fundamental_hz,
            if r.converged { "" } else { ", NOT converged" }
        ),
        x: t.iter()
            .map(|&t| synthesize(&c.x, r.fundamental_hz, t))
            .collect(),
        y: t.iter()
            .map(|&t| synthesize(&c.y, r.fundamental_hz, t))
            .collect(),
        t_ms: t.iter().map(|t| t * 1e3).collect(),
        unit,
        circle: delta0_m.map(|d| d / r.length_scale_m),
        span: "3 periods of VC",
    };
    render(
        path,
        ORBIT_SIZE,
        |a| draw_trajectory(a, &traj),
        |a| draw_trajectory(a, &traj),
    )
}

/// A simulated time series: x(t), y(t) in µm, and its orbit (all samples: a transient shows as
/// the path onto the orbit). `delta0_m` as for [`solve`].
pub fn simulate(
    path: &Path,
    r: &SimulateResponse,
    rpm: f64,
    delta0_m: Option<f64>,
) -> Result<(), PlotError> {
    format(path)?;
    if r.time_s.len() < 2 || r.x_m.len() != r.time_s.len() || r.y_m.len() != r.time_s.len() {
        return Err(PlotError::Empty("fewer than two samples"));
    }
    let traj = Trajectory {
        title: format!(
            "RK simulation at {rpm} rpm (VC = {:.2} Hz, {} samples at {} Hz)",
            r.fundamental_hz,
            r.time_s.len(),
            r.sample_rate_hz
        ),
        t_ms: r.time_s.iter().map(|t| t * 1e3).collect(),
        x: r.x_m.iter().map(|v| v * 1e6).collect(),
        y: r.y_m.iter().map(|v| v * 1e6).collect(),
        unit: "µm".into(),
        circle: delta0_m.map(|d| d * 1e6),
        span: "every sample",
    };
    render(
        path,
        ORBIT_SIZE,
        |a| draw_trajectory(a, &traj),
        |a| draw_trajectory(a, &traj),
    )
}

/// A tick label with as many decimals as a step of `span / n` needs, and no `-0.0`.
fn tick(v: f64, span: f64, n: usize) -> String {
    let step = span / n.max(1) as f64;
    let d = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 9.0) as usize
    } else {
        3
    };
    let s = format!("{v:.d$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

fn bounds(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// `lo..hi` widened by `frac` of its span on each side, and to at least `min_span`.
fn padded((lo, hi): (f64, f64), frac: f64, min_span: f64) -> (f64, f64) {
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (lo + hi);
    (mid - span * (0.5 + frac), mid + span * (0.5 + frac))
}

/// Left: the orbit; right: x(t) above y(t).
fn draw_trajectory<DB: DrawingBackend>(root: &Area<DB>, tr: &Trajectory) -> Result<(), PlotError> {
    let body = root.titled(&tr.title, font(22)).map_err(draw_err)?;
    let (w, _) = body.dim_in_pixel();
    let (left, right) = body.split_horizontally(w * 47 / 100);
    let (bx, by) = (bounds(&tr.x), bounds(&tr.y));
    let orbit_span = (bx.1 - bx.0).max(by.1 - by.0).max(1e-9);
    // The clearance circle (about the bearing centre, the origin) is drawn when it does not
    // shrink the orbit to a speck: the gravity sag often puts the orbit several δ0 below it.
    let circle = tr.circle.filter(|&r| {
        let ux = (bx.0.min(-r), bx.1.max(r));
        let uy = (by.0.min(-r), by.1.max(r));
        r > 0.0 && (ux.1 - ux.0).max(uy.1 - uy.0) <= 4.0 * orbit_span
    });
    let (vx, vy) = match circle {
        Some(r) => ((bx.0.min(-r), bx.1.max(r)), (by.0.min(-r), by.1.max(r))),
        None => (bx, by),
    };
    let (vx, vy) = (
        padded(vx, 0.08, orbit_span * 0.2),
        padded(vy, 0.08, orbit_span * 0.2),
    );
    // Equal aspect: one unit is as many pixels across as up; widen the shorter range.
    let (margin, xlab, ylab) = (12u32, 45u32, 75u32);
    let caption_h = 30u32;
    let (aw, ah) = left.dim_in_pixel();
    let pw = aw.saturating_sub(2 * margin + ylab).max(1) as f64;
    let ph = ah.saturating_sub(2 * margin + xlab + caption_h).max(1) as f64;
    let per_px = ((vx.1 - vx.0) / pw).max((vy.1 - vy.0) / ph);
    let centre = |(a, b): (f64, f64), px: f64| {
        let m = 0.5 * (a + b);
        (m - 0.5 * per_px * px, m + 0.5 * per_px * px)
    };
    let (vx, vy) = (centre(vx, pw), centre(vy, ph));
    let caption = match (tr.circle, circle) {
        (Some(r), None) => {
            format!("orbit (x–y); clearance circle r = {r:.3} about (0, 0) out of view")
        }
        _ => "orbit (x–y)".to_string(),
    };
    let mut chart = ChartBuilder::on(&left)
        .caption(caption, font(17))
        .margin(margin)
        .x_label_area_size(xlab)
        .y_label_area_size(ylab)
        .build_cartesian_2d(vx.0..vx.1, vy.0..vy.1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(format!("x (horizontal) [{}]", tr.unit))
        .y_desc(format!("y (vertical, up) [{}]", tr.unit))
        .label_style(font(13))
        .axis_desc_style(font(15))
        .x_labels(6)
        .y_labels(8)
        .x_label_formatter(&|v: &f64| tick(*v, vx.1 - vx.0, 6))
        .y_label_formatter(&|v: &f64| tick(*v, vy.1 - vy.0, 8))
        .draw()
        .map_err(draw_err)?;
    if let Some(r) = circle {
        let ring: Vec<(f64, f64)> = (0..=200)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 200.0;
                (r * a.cos(), r * a.sin())
            })
            .collect();
        chart
            .draw_series(DashedLineSeries::new(
                ring,
                6,
                4,
                BLACK.mix(0.6).stroke_width(1),
            ))
            .map_err(draw_err)?
            .label("clearance circle |r| = δ0")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.6)));
    }
    let orbit: Vec<(f64, f64)> = tr.x.iter().copied().zip(tr.y.iter().copied()).collect();
    chart
        .draw_series(LineSeries::new(
            orbit.iter().copied(),
            COLORS[0].stroke_width(2),
        ))
        .map_err(draw_err)?
        .label("orbit")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[0].stroke_width(2)));
    chart
        .draw_series(std::iter::once(Circle::new(
            orbit[0],
            5,
            COLORS[1].filled(),
        )))
        .map_err(draw_err)?
        .label(format!("start, t = {:.1} ms", tr.t_ms[0]))
        .legend(|(x, y)| Circle::new((x + 10, y), 5, COLORS[1].filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;

    let (top, bottom) = right.split_vertically(right.dim_in_pixel().1 / 2);
    let t = bounds(&tr.t_ms);
    for (area, name, v, color) in [
        (&top, "x", &tr.x, COLORS[0]),
        (&bottom, "y", &tr.y, COLORS[1]),
    ] {
        let range = padded(bounds(v), 0.08, orbit_span * 0.05);
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{name}(t), {}", tr.span), font(16))
            .margin(margin)
            .x_label_area_size(40)
            .y_label_area_size(ylab)
            .build_cartesian_2d(t.0..t.1, range.0..range.1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("time [ms]")
            .y_desc(format!("{name} [{}]", tr.unit))
            .label_style(font(13))
            .axis_desc_style(font(15))
            .y_labels(6)
            .y_label_formatter(&|v: &f64| tick(*v, range.1 - range.0, 6))
            .draw()
            .map_err(draw_err)?;
        chart
            .draw_series(LineSeries::new(
                tr.t_ms.iter().copied().zip(v.iter().copied()),
                color.stroke_width(2),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// The study's key figure: healthy vs defective at one speed, the amplitudes at VC/BPFO and
/// 2VC/2BPFO in x and y as grouped bars [µm], each pair labelled with defective/healthy; a log
/// axis when the amplitudes span more than 20×.
pub fn compare(path: &Path, r: &CompareResponse) -> Result<(), PlotError> {
    format(path)?;
    let groups = compare_groups(r);
    if groups.is_empty() {
        return Err(PlotError::Empty("no harmonic compared"));
    }
    render(
        path,
        COMPARE_SIZE,
        |a| draw_compare(a, r, &groups),
        |a| draw_compare(a, r, &groups),
    )
}

/// `(label, healthy µm, defective µm, ratio)` for x and y at VC and 2VC.
fn compare_groups(r: &CompareResponse) -> Vec<(String, f64, f64, Option<f64>)> {
    [("x", &r.x), ("y", &r.y)]
        .into_iter()
        .flat_map(|(d, c)| {
            [&c.basic, &c.second].into_iter().flatten().map(move |h| {
                (
                    format!("{d}: {}", h.label),
                    h.healthy_m * 1e6,
                    h.defective_m * 1e6,
                    h.ratio,
                )
            })
        })
        .collect()
}

/// A decade `10^e` as `0.001`, `1`, `100`.
fn decade(e: f64) -> String {
    let e = e.round() as i32;
    let v = 10f64.powi(e);
    if e >= 0 {
        format!("{v:.0}")
    } else {
        let d = (-e) as usize;
        format!("{v:.d$}")
    }
}

/// Three significant digits, no exponent for the amplitudes seen here (1e-4..1e2 µm).
fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

fn draw_compare<DB: DrawingBackend>(
    root: &Area<DB>,
    r: &CompareResponse,
    groups: &[(String, f64, f64, Option<f64>)],
) -> Result<(), PlotError> {
    let values: Vec<f64> = groups.iter().flat_map(|g| [g.1, g.2]).collect();
    let vmax = values.iter().copied().fold(0.0f64, f64::max).max(1e-12);
    let vmin = values
        .iter()
        .copied()
        .filter(|&v| v > 0.0)
        .fold(vmax, f64::min);
    let log = vmax / vmin > 20.0;
    // In log mode the bars are drawn in log10 space (y = log10 µm) and the ticks relabelled.
    let (y0, y1) = if log {
        ((vmin.log10() - 0.3).floor(), (vmax.log10() + 0.3).ceil())
    } else {
        (0.0, vmax * 1.25)
    };
    let ty = |v: f64| {
        if log {
            if v > 0.0 {
                v.log10().max(y0)
            } else {
                y0
            }
        } else {
            v
        }
    };
    let n = groups.len() as f64;
    let (xlab, ylab) = (65u32, 80u32);
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!(
                "Healthy vs defective at {} rpm (VC = BPFO = {:.2} Hz){}",
                r.speed_rpm,
                r.fundamental_hz,
                if r.converged { "" } else { ", NOT converged" }
            ),
            font(22),
        )
        .margin(15)
        .x_label_area_size(xlab)
        .y_label_area_size(ylab)
        .build_cartesian_2d(0.0..n, y0..y1)
        .map_err(draw_err)?;
    let decades = (y1 - y0).round() as usize;
    let y_fmt = |v: &f64| if log { decade(*v) } else { sig3(*v) };
    let mut mesh = chart.configure_mesh();
    mesh.disable_x_mesh()
        .x_labels(0)
        .x_desc("above each pair: defective / healthy")
        .y_labels(if log { decades + 1 } else { 8 })
        .y_label_formatter(&y_fmt);
    if log {
        // Linear subdivisions of a log axis mislead; the 2..9 lines are drawn below.
        mesh.y_max_light_lines(0);
    }
    mesh.y_desc(if log {
        "amplitude [µm], log scale"
    } else {
        "amplitude [µm]"
    })
    .label_style(font(14))
    .axis_desc_style(font(16))
    .draw()
    .map_err(draw_err)?;
    if log {
        let minor = (y0 as i32..y1 as i32)
            .flat_map(|e| (2..10).map(move |m| ((m as f64).log10() + e as f64, ())));
        chart
            .draw_series(minor.map(|(y, ())| {
                PathElement::new(vec![(0.0, y), (n, y)], BLACK.mix(0.08).stroke_width(1))
            }))
            .map_err(draw_err)?;
    }
    let kinds = [("healthy", COLORS[0], 0.08), ("defective", COLORS[1], 0.5)];
    for (k, (name, color, off)) in kinds.into_iter().enumerate() {
        chart
            .draw_series(groups.iter().enumerate().map(|(i, g)| {
                let v = if k == 0 { g.1 } else { g.2 };
                let x = i as f64 + off;
                Rectangle::new([(x, y0), (x + 0.42, ty(v))], color.filled())
            }))
            .map_err(draw_err)?
            .label(name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], color.filled()));
    }
    let bottom_px = chart.backend_coord(&(0.0, y0)).1;
    for (i, g) in groups.iter().enumerate() {
        for (k, v) in [g.1, g.2].into_iter().enumerate() {
            let (px, py) = chart.backend_coord(&(i as f64 + 0.29 + 0.42 * k as f64, ty(v)));
            root.draw(&Text::new(
                sig3(v),
                (px, py - 4),
                font(13).pos(Pos::new(HPos::Center, VPos::Bottom)),
            ))
            .map_err(draw_err)?;
        }
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, ty(g.1.max(g.2))));
        let ratio = g.3.map_or("ratio n/a".to_string(), |q| format!("× {q:.2}"));
        root.draw(&Text::new(
            ratio,
            (px, py - 24),
            font(16).pos(Pos::new(HPos::Center, VPos::Bottom)),
        ))
        .map_err(draw_err)?;
        root.draw(&Text::new(
            g.0.clone(),
            (px, bottom_px + 10),
            font(16).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw_err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(font(14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}
