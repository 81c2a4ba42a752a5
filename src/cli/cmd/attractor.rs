//! `bearing attractor` (one speed: class, λ1, second frequency, the Poincaré section; with
//! `--multistart N` every distinct attractor and which starts reached it) and `bearing
//! bifurcation` (the diagram over a speed grid, streamed, with a progress bar, `--csv` and
//! `--plot`). MODEL.md §12.

use super::check_plot_path;
use crate::api::attractor::*;
use crate::cli::args::{AttractorArgs, BifurcationArgs};
use crate::cli::progress::{on_interrupt_cancel, progress_bar, INTERRUPTED};
use crate::cli::target::Target;
use crate::service::attractor as service;
use anyhow::{bail, Context};
use std::io::Write;
use std::sync::atomic::Ordering;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn describe(a: &AttractorJson) -> String {
    let mut s = format!("{:.1} rpm: {}", a.speed_rpm, a.class);
    if let Some(p) = a.period {
        s += &format!(", p = {p}");
    }
    s += &format!(
        ", λ1 = {} ± {} 1/s",
        opt(a.lyapunov_per_s, 3),
        opt(a.lyapunov_spread, 3)
    );
    if let Some(f2) = a.second_frequency_hz {
        s += &format!(", f2 = {f2:.3} Hz (VC {:.3} Hz)", a.forcing_frequency_hz);
    }
    if let Some(r) = &a.reason {
        s += &format!(" — {r}");
    }
    s
}

pub(crate) fn attractor(args: AttractorArgs) -> anyhow::Result<()> {
    let AttractorArgs {
        target,
        rpm,
        model,
        multistart,
        seed,
        json,
        plot,
    } = args;
    let target = target.resolve()?;
    check_plot_path(plot.as_deref())?;
    let req = AttractorRequest {
        model: Some(model.load()?),
        speed_rpm: Some(rpm),
        multistart: multistart.map(|n| MultistartJson {
            count: Some(n),
            size: None,
            seed: Some(seed),
        }),
        ..Default::default()
    };
    let r: AttractorResponse = target.call("/v1/attractor", &req, service::attractor)?;
    if let Some(path) = &plot {
        crate::plot::attractor::attractor(path, &r.attractor)?;
        eprintln!("wrote {}", path.display());
    }
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!("{}", describe(&r.attractor));
    println!(
        "transient {} periods, period defect {} δ0 (tolerance {:.1e})",
        r.attractor.transient_periods,
        opt(r.attractor.period_defect, 3),
        r.attractor.tolerance
    );
    for (i, q) in r.attractor.poincare.iter().take(8).enumerate() {
        println!(
            "  P{i}: x {:+.6} x' {:+.6} y {:+.6} y' {:+.6}",
            q[0], q[1], q[2], q[3]
        );
    }
    for (i, f) in r.attractors.iter().enumerate() {
        let starts: Vec<String> = f
            .starts
            .iter()
            .map(|s| match s.index {
                Some(k) => format!("{} #{k}", s.kind),
                None => s.kind.clone(),
            })
            .collect();
        println!(
            "attractor {}: {} (reached from {})",
            i + 1,
            describe(&f.attractor),
            starts.join(", ")
        );
    }
    Ok(())
}

fn csv_line(p: &BifurcationPointJson) -> String {
    let a = &p.attractor;
    let pts: Vec<String> = a
        .poincare
        .iter()
        .map(|q| format!("{} {} {} {}", q[0], q[1], q[2], q[3]))
        .collect();
    format!(
        "{},{},{},{},{},{},{},\"{}\"",
        a.speed_rpm,
        p.direction,
        a.class,
        a.period.map_or(String::new(), |v| v.to_string()),
        a.lyapunov_per_s.map_or(String::new(), |v| v.to_string()),
        a.lyapunov_spread.map_or(String::new(), |v| v.to_string()),
        a.second_frequency_hz
            .map_or(String::new(), |v| v.to_string()),
        pts.join(";")
    )
}

pub(crate) fn bifurcation(args: BifurcationArgs) -> anyhow::Result<()> {
    let BifurcationArgs {
        target,
        from,
        to,
        step,
        model,
        direction,
        points,
        plot,
        csv,
        progress,
        json,
    } = args;
    let target = target.resolve()?;
    check_plot_path(plot.as_deref())?;
    let req = BifurcationRequest {
        model: Some(model.load()?),
        from_rpm: Some(from),
        to_rpm: Some(to),
        step_rpm: Some(step),
        direction: Some(direction),
        max_points_per_speed: Some(points),
        ..Default::default()
    };
    let spec = service::bifurcation_spec(&req)?;
    let passes = if spec.direction == crate::engine::sweep::Direction::UpDown {
        2
    } else {
        1
    };
    let bar = progress_bar((spec.grid().len() * passes) as u64, progress);
    on_interrupt_cancel();
    let mut all = Vec::new();
    let out = std::io::stdout();
    let mut on_point = |p: BifurcationPointJson| {
        bar.inc(1);
        bar.set_message(format!(
            "{:.0} rpm {}",
            p.attractor.speed_rpm, p.attractor.class
        ));
        if json {
            let _ = writeln!(
                out.lock(),
                "{}",
                serde_json::to_string(&p).unwrap_or_default()
            );
        } else {
            bar.suspend(|| println!("{:5} {}", p.direction, describe(&p.attractor)));
        }
        all.push(p);
    };
    let summary = match &target {
        Target::Local => service::bifurcation(&req, &mut |p| {
            on_point(p);
            !INTERRUPTED.load(Ordering::Relaxed)
        })?,
        Target::Remote(r) => r.bifurcation(&req, &mut on_point)?,
    };
    bar.finish_and_clear();
    if INTERRUPTED.load(Ordering::Relaxed) {
        bail!("interrupted after {} speeds", all.len());
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&BifurcationSummaryLine {
                summary: summary.clone()
            })?
        );
    } else {
        println!(
            "{} speeds: {} periodic, {} quasi-periodic, {} chaotic, {} unknown",
            summary.points,
            summary.periodic,
            summary.quasi_periodic,
            summary.chaotic,
            summary.unknown
        );
        for h in &summary.hysteresis {
            println!(
                "hysteresis at {:.1} rpm: up {}, down {} (sections {:.3} δ0 apart)",
                h.speed_rpm, h.up, h.down, h.distance
            );
        }
    }
    if let Some(path) = &csv {
        let mut f = std::fs::File::create(path).with_context(|| path.display().to_string())?;
        writeln!(
            f,
            "speed_rpm,direction,class,period,lyapunov_per_s,lyapunov_spread,second_frequency_hz,poincare_x_xd_y_yd"
        )?;
        for p in &all {
            writeln!(f, "{}", csv_line(p))?;
        }
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &plot {
        crate::plot::attractor::bifurcation(path, &all)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
