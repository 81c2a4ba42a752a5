//! `bearing spectrum` (the steady state's line spectrum or a measured signal's, peaks labelled
//! by the characteristic frequencies E1–E5) and `bearing compare` (healthy vs defective at
//! VC = BPFO and 2VC).

use super::check_plot_path;
use crate::api::ops::*;
use crate::cli::args::{CompareArgs, SpectrumArgs};
use crate::cli::csv::{read_csv, write_spectrum_csv};
use crate::service::ops;

pub(crate) fn spectrum(args: SpectrumArgs) -> anyhow::Result<()> {
    let SpectrumArgs {
        target,
        rpm,
        model,
        signal,
        sample_rate,
        window,
        json,
        plot,
        csv,
    } = args;
    let target = target.resolve()?;
    check_plot_path(plot.as_deref())?;
    let signal = match signal {
        Some(path) => {
            let cols = read_csv(&path, &["x", "y"])?;
            Some(SignalJson {
                sample_rate_hz: sample_rate.unwrap_or(f64::NAN),
                x: cols[0].clone(),
                y: cols[1].clone(),
            })
        }
        None => None,
    };
    let req = SpectrumRequest {
        model: Some(model.load()?),
        speed_rpm: Some(rpm),
        signal,
        window,
        ..Default::default()
    };
    let r: SpectrumResponse = target.call("/v1/spectrum", &req, ops::spectrum)?;
    if let Some(path) = &csv {
        write_spectrum_csv(path, &r)?;
        eprintln!("wrote {} rows to {}", r.frequency_hz.len(), path.display());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "{} spectrum at {rpm} rpm (resolution {:.4} Hz, amplitudes in {})",
            r.source, r.resolution_hz, r.units
        );
        println!("{:>10} {:>4} {:>10}  label", "f [Hz]", "dir", "amplitude");
        for p in &r.peaks {
            println!(
                "{:>10.3} {:>4} {:>10.4}  {}",
                p.frequency_hz,
                p.direction,
                p.amplitude,
                p.label.as_deref().unwrap_or("-")
            );
        }
    }
    if let Some(path) = &plot {
        let title = format!("{} spectrum at {rpm} rpm", r.source);
        crate::plot::spectrum(path, &r, &title)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

pub(crate) fn compare(args: CompareArgs) -> anyhow::Result<()> {
    let CompareArgs {
        target,
        rpm,
        model,
        json,
        plot,
        max_lines,
    } = args;
    let target = target.resolve()?;
    check_plot_path(plot.as_deref())?;
    if let Some(models) = model.named_models()? {
        return compare_models(&target, models, rpm, max_lines, json, plot.as_deref());
    }
    if max_lines.is_some() {
        anyhow::bail!("--max-lines: applies to a comparison of several --model");
    }
    let req = CompareRequest {
        model: Some(model.load()?),
        speed_rpm: Some(rpm),
        ..Default::default()
    };
    let r: CompareResponse = target.call("/v1/compare", &req, ops::compare)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "healthy vs defective at {rpm} rpm (VC = BPFO = {:.3} Hz), amplitudes in µm",
            r.fundamental_hz
        );
        println!(
            "{:<4} {:<11} {:>10} {:>10} {:>8}",
            "dir", "line", "healthy", "defective", "ratio"
        );
        for (d, c) in [("x", &r.x), ("y", &r.y)] {
            for h in [&c.basic, &c.second].into_iter().flatten() {
                println!(
                    "{d:<4} {:<11} {:>10.4} {:>10.4} {:>8.2}",
                    h.label,
                    h.healthy_m * 1e6,
                    h.defective_m * 1e6,
                    h.ratio.unwrap_or(f64::NAN)
                );
            }
        }
    }
    if let Some(path) = &plot {
        crate::plot::compare(path, &r)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// `bearing compare --model A --model B ...`: the general form, per model its telling lines.
fn compare_models(
    target: &crate::cli::target::Target,
    models: Vec<(String, crate::api::ModelJson)>,
    rpm: f64,
    max_lines: Option<usize>,
    json: bool,
    plot: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let req = CompareRequest {
        models: Some(
            models
                .into_iter()
                .map(|(name, m)| crate::api::ops::NamedModelJson {
                    name,
                    model: Some(m),
                })
                .collect(),
        ),
        speed_rpm: Some(rpm),
        max_lines,
        ..Default::default()
    };
    let r: CompareResponse = target.call("/v1/compare", &req, ops::compare)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "{} models at {rpm} rpm; a line tells a model when ≥ {:e} δ0 and ≥ {}× every other \
             model's at its frequency (absent: ∞)",
            r.models.len(),
            r.floor,
            r.ratio
        );
        for m in &r.models {
            let bases: Vec<&str> = m.bases.iter().map(|b| b.name.as_str()).collect();
            println!(
                "\n{} (bases {}, {}{}): {} telling line(s)",
                m.name,
                bases.join(", "),
                m.route,
                if m.converged { "" } else { ", NOT CONVERGED" },
                m.telling_total
            );
            if !m.telling.is_empty() {
                println!(
                    "  {:<20} {:>10} {:>3} {:>11} {:>11} {:>9}  closest",
                    "line", "Hz", "dir", "amp [δ0]", "others", "ratio"
                );
            }
            for t in &m.telling {
                let ratio = t.ratio.map_or("∞".to_string(), |q| format!("{q:.1}"));
                println!(
                    "  {:<20} {:>10.3} {:>3} {:>11.3e} {:>11.3e} {:>9}  {}",
                    t.label,
                    t.frequency_hz,
                    t.direction,
                    t.amplitude,
                    t.others_amplitude,
                    ratio,
                    t.closest_model.as_deref().unwrap_or("-")
                );
            }
        }
    }
    if let Some(path) = plot {
        crate::plot::compare_models(path, &r)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
