//! The CSV files: reading the named columns of a measurement (spectrum `--signal`, the fits),
//! writing a sweep's points, a spectrum's rows and a simulated time series.

use crate::api::ops::{SimulateResponse, SpectrumResponse, SweepPointJson};
use anyhow::Context;
use std::io::Write;

/// The named columns of a CSV file (header row required; bad rows name their line).
pub(crate) fn read_csv(path: &std::path::Path, columns: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(crate::api::csv::read_columns(
        &text,
        columns,
        &path.display().to_string(),
    )?)
}

/// A sweep as CSV: one row per point, the amplitudes of every harmonic in units of δ0. `amp_x{h}`
/// is harmonic h of the point's own fundamental, VC/`period` (a period-2 point's `amp_x2` is at
/// VC); a point with fewer harmonics than the widest leaves the rest empty.
pub(crate) fn write_sweep_csv(
    path: &std::path::Path,
    points: &[SweepPointJson],
) -> anyhow::Result<()> {
    // Points may differ in their number of harmonics (a truncation tolerance adapts K, a
    // period-ν orbit has more lines): the widest point sets the columns, the others leave
    // theirs empty.
    let k = points
        .iter()
        .map(|p| p.amplitude.x.len())
        .max()
        .unwrap_or(0);
    let mut w =
        ::csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    let mut header: Vec<String> = [
        "speed_rpm",
        "pass",
        "converged",
        "stable",
        "max_floquet_multiplier",
        "branch",
        "period",
        "mean_x_delta0",
        "mean_y_delta0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for d in ["x", "y"] {
        for h in 1..=k {
            header.push(format!("amp_{d}{h}_delta0"));
        }
    }
    // A multi-base sweep: the RMS per direction, E29's exponent and verdict, and one column
    // pair per line that is among some point's largest (empty where it is not).
    let multi = points.iter().any(|p| p.multi_base.is_some());
    let mut labels: Vec<&str> = Vec::new();
    for m in points.iter().filter_map(|p| p.multi_base.as_deref()) {
        for l in &m.lines {
            if !labels.contains(&l.label.as_str()) {
                labels.push(&l.label);
            }
        }
    }
    if multi {
        for c in ["rms_x_delta0", "rms_y_delta0", "lyapunov_per_s", "verdict"] {
            header.push(c.into());
        }
        for l in &labels {
            header.push(format!("amp_x_{l}_delta0"));
            header.push(format!("amp_y_{l}_delta0"));
        }
    }
    header.push("reason".into());
    w.write_record(&header)?;
    for p in points {
        let mut row = vec![
            p.speed_rpm.to_string(),
            p.direction.clone(),
            p.converged.to_string(),
            p.stable.map_or(String::new(), |s| s.to_string()),
            p.max_floquet_multiplier
                .map_or(String::new(), |v| v.to_string()),
            p.branch.to_string(),
            p.period.to_string(),
            p.coefficients.x.mean.to_string(),
            p.coefficients.y.mean.to_string(),
        ];
        for amp in [&p.amplitude.x, &p.amplitude.y] {
            row.extend((0..k).map(|h| amp.get(h).map_or(String::new(), |a| a.to_string())));
        }
        if multi {
            let m = p.multi_base.as_deref();
            let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
            row.push(opt(m.map(|m| m.rms.x)));
            row.push(opt(m.map(|m| m.rms.y)));
            row.push(opt(m.and_then(|m| m.lyapunov_per_s)));
            row.push(m.and_then(|m| m.verdict.clone()).unwrap_or_default());
            for l in &labels {
                let line = m.and_then(|m| m.lines.iter().find(|x| x.label == *l));
                row.push(opt(line.map(|x| x.amplitude.x)));
                row.push(opt(line.map(|x| x.amplitude.y)));
            }
        }
        row.push(p.reason.clone().unwrap_or_default());
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// A spectrum as CSV: one row per frequency of the spectrum arrays, the amplitudes in the
/// response's units (`delta0` for a line spectrum, `signal` — the signal's own units — for a
/// measured one), and the label of each peak on the row of the frequency nearest to it.
pub(crate) fn write_spectrum_csv(
    path: &std::path::Path,
    r: &SpectrumResponse,
) -> anyhow::Result<()> {
    let mut labels: Vec<Vec<&str>> = vec![Vec::new(); r.frequency_hz.len()];
    for p in &r.peaks {
        let nearest = r
            .frequency_hz
            .iter()
            .enumerate()
            .min_by(|a, b| {
                (a.1 - p.frequency_hz)
                    .abs()
                    .total_cmp(&(b.1 - p.frequency_hz).abs())
            })
            .map(|(i, _)| i);
        if let (Some(label), Some(i)) = (p.label.as_deref(), nearest) {
            if !labels[i].contains(&label) {
                labels[i].push(label);
            }
        }
    }
    let mut w =
        ::csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record([
        "frequency_hz".to_string(),
        format!("amp_x_{}", r.units),
        format!("amp_y_{}", r.units),
        "label".to_string(),
    ])?;
    let value = |v: &[f64], i: usize| v.get(i).map_or(String::new(), f64::to_string);
    for (i, f) in r.frequency_hz.iter().enumerate() {
        w.write_record([
            f.to_string(),
            value(&r.x, i),
            value(&r.y, i),
            labels[i].join(" "),
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// A solve answer's line spectrum as CSV (API.md's general form): one row per line, `k` as the
/// integer coefficients on the bases joined by spaces (the header names the bases), the label,
/// the frequency, the amplitudes and the cos/sin coefficients per direction in the answer's
/// length unit (δ0), and the mean on a first row with `k` empty and frequency 0.
pub(crate) fn write_lines_csv(
    path: &std::path::Path,
    r: &crate::api::SolveResponse,
) -> anyhow::Result<()> {
    let mut w =
        ::csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    let bases: Vec<&str> = r.bases.iter().map(|b| b.name.as_str()).collect();
    w.write_record([
        format!("k[{}]", bases.join(" ")),
        "label".into(),
        "frequency_hz".into(),
        "amp_x_delta0".into(),
        "amp_y_delta0".into(),
        "x_cos".into(),
        "x_sin".into(),
        "y_cos".into(),
        "y_sin".into(),
    ])?;
    w.write_record([
        String::new(),
        "mean".into(),
        "0".into(),
        String::new(),
        String::new(),
        r.mean.x.to_string(),
        String::new(),
        r.mean.y.to_string(),
        String::new(),
    ])?;
    for l in &r.lines {
        let k: Vec<String> = l.k.iter().map(i64::to_string).collect();
        w.write_record([
            k.join(" "),
            l.label.clone(),
            l.frequency_hz.to_string(),
            l.amplitude.x.to_string(),
            l.amplitude.y.to_string(),
            l.x.cos.to_string(),
            l.x.sin.to_string(),
            l.y.cos.to_string(),
            l.y.sin.to_string(),
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// A simulated time series as CSV (`time_s,x_m,y_m`) to `path`, or to stdout without one.
pub(crate) fn write_simulate_csv(
    path: Option<&std::path::Path>,
    r: &SimulateResponse,
) -> anyhow::Result<()> {
    let mut w: Box<dyn Write> = match path {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?,
        )),
        None => Box::new(std::io::stdout().lock()),
    };
    writeln!(w, "time_s,x_m,y_m")?;
    for i in 0..r.time_s.len() {
        writeln!(w, "{:.9},{:.6e},{:.6e}", r.time_s[i], r.x_m[i], r.y_m[i])?;
    }
    Ok(())
}
