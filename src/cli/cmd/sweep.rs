//! `bearing sweep`: a run-up / run-down by arclength continuation, each point printed as it
//! arrives (a table row or an NDJSON line) under a progress bar, Ctrl-C keeping the points so
//! far; and `--split N`, the speed range cut into chunks swept concurrently on servers and
//! merged with every seam checked ([`split_sweep`]).

use super::check_plot_path;
use crate::api::ops::*;
use crate::api::{SolveRequest, SolveResponse};
use crate::cli::args::{SweepArgs, TargetArgs};
use crate::cli::csv::write_sweep_csv;
use crate::cli::progress::{on_interrupt_cancel, progress_bar, INTERRUPTED};
use crate::cli::table::{cell, print_summary};
use crate::cli::target::{Remote, Target};
use crate::service::ops;
use anyhow::bail;
use std::io::Write;

pub(crate) fn run(args: SweepArgs) -> anyhow::Result<()> {
    let SweepArgs {
        target,
        from,
        to,
        step,
        direction,
        model,
        harmonics,
        period,
        truncation_tolerance,
        json,
        csv,
        progress,
        split,
        plot,
        threads,
    } = args;
    check_plot_path(plot.as_deref())?;
    let passes = if direction == "up_down" { 2 } else { 1 };
    let req = SweepRequest {
        model: Some(model.load()?),
        from_rpm: Some(from),
        to_rpm: Some(to),
        step_rpm: Some(step),
        direction: Some(direction),
        harmonics,
        period,
        truncation_tolerance,
        ..Default::default()
    };
    if split > 1 {
        return run_split(&target, &req, split, json, csv.as_deref(), plot.as_deref());
    }
    let target = target.resolve()?;
    let per_pass = if step > 0.0 && to > from {
        ((to - from) / step + 1e-9).floor() as u64 + 1
    } else {
        0
    };
    let bar = progress_bar(per_pass * passes, progress);
    let mut points = Vec::new();
    let stdout = std::io::stdout();
    let cancel = &INTERRUPTED;
    on_interrupt_cancel();
    if !json {
        println!(
            "{:>9} {:>4} {:>5} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "rpm", "pass", "conv", "stable", "|X1|", "|Y1|", "|X2|", "|Y2|", "max|mu|"
        );
    }
    let mut on_point = |p: SweepPointJson| {
        bar.inc(1);
        bar.set_message(format!("{:.1} rpm ({})", p.speed_rpm, p.direction));
        // The bar is cleared while a line is written, then redrawn below it.
        bar.suspend(|| {
            let mut out = stdout.lock();
            if json {
                let _ = writeln!(out, "{}", serde_json::to_string(&p).unwrap_or_default());
            } else {
                // A missing value (no converged answer: no multiplier) is a `-`, not NaN.
                let a = |v: &Vec<f64>, i: usize| cell(v.get(i).copied(), 8, 4);
                let _ = writeln!(
                    out,
                    "{:>9.1} {:>4} {:>5} {:>6} {} {} {} {} {}{}",
                    p.speed_rpm,
                    p.direction,
                    p.converged,
                    p.stable.map_or("-".to_string(), |s| s.to_string()),
                    a(&p.amplitude.x, 0),
                    a(&p.amplitude.y, 0),
                    a(&p.amplitude.x, 1),
                    a(&p.amplitude.y, 1),
                    cell(p.max_floquet_multiplier, 8, 4),
                    match (&p.instability, &p.reason) {
                        (Some(i), _) => format!("  unstable: {i}"),
                        (None, Some(r)) => format!("  {r}"),
                        _ => String::new(),
                    } + &if p.period > 1 {
                        format!("  period {} (harmonics of VC/{})", p.period, p.period)
                    } else {
                        String::new()
                    } + &p.multi_base.as_deref().map_or(String::new(), |m| {
                        // A multi-base point: the columns above are the VC harmonics of its
                        // lines; the whole signal's RMS, E29's exponent and the largest line.
                        let top = m.lines.iter().max_by(|a, b| {
                            a.amplitude
                                .x
                                .max(a.amplitude.y)
                                .total_cmp(&b.amplitude.x.max(b.amplitude.y))
                        });
                        format!(
                            "  rms {:.4}/{:.4}{}{}",
                            m.rms.x,
                            m.rms.y,
                            m.lyapunov_per_s.map_or(String::new(), |l| format!(
                                "  λ1 {l:.3} /s ({})",
                                m.verdict.as_deref().unwrap_or("-")
                            )),
                            top.map_or(String::new(), |l| format!(
                                "  largest {} {:.4}",
                                l.label,
                                l.amplitude.x.max(l.amplitude.y)
                            ))
                        )
                    }) + &p.attractor.as_ref().map_or(String::new(), |a| {
                        format!(
                            "  attractor: {}{}",
                            a.class,
                            a.lyapunov_per_s
                                .map_or(String::new(), |l| format!(" (λ1 {l:.3} /s)"))
                        )
                    })
                );
            }
        });
        points.push(p);
    };
    let summary = match &target {
        Target::Local => {
            let threads = threads.map_or_else(
                || std::thread::available_parallelism().map_or(1, |n| n.get()),
                usize::from,
            );
            ops::sweep(&req, &mut on_point, cancel, threads).map_err(anyhow::Error::from)
        }
        Target::Remote(r) => r.sweep(&req, &mut on_point),
    };
    bar.finish_and_clear();
    if cancel.load(std::sync::atomic::Ordering::Relaxed) {
        // Ctrl-C: keep what has arrived.
        if let Some(path) = &csv {
            write_sweep_csv(path, &points)?;
        }
        eprintln!(
            "interrupted: {} points kept{}",
            points.len(),
            csv.as_ref()
                .map_or(String::new(), |p| format!(" in {}", p.display()))
        );
        std::process::exit(130);
    }
    let summary = summary?;
    if json {
        println!(
            "{}",
            serde_json::to_string(&SweepSummaryLine {
                summary: summary.clone()
            })?
        );
    } else {
        print_summary(&summary);
    }
    if let Some(path) = csv {
        write_sweep_csv(&path, &points)?;
        eprintln!("wrote {} rows to {}", points.len(), path.display());
    }
    if let Some(path) = &plot {
        crate::plot::sweep(path, &points, &summary)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// `sweep --split N`: the chunks on the servers ([`split_sweep`]), its seam reports on stderr,
/// then the points (short rows or NDJSON), the summary, the CSV and the plot.
fn run_split(
    target: &TargetArgs,
    req: &SweepRequest,
    split: usize,
    json: bool,
    csv: Option<&std::path::Path>,
    plot: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let Some(servers) = target.server.clone().filter(|_| !target.local) else {
        bail!("--split: needs --server URL[,URL…] (the chunks run on servers)");
    };
    let (points, summary, reports) = split_sweep(&servers, req, split)?;
    let summary_for_plot = summary.clone();
    for r in &reports {
        eprintln!("{r}");
    }
    if json {
        for p in &points {
            println!("{}", serde_json::to_string(p)?);
        }
        println!("{}", serde_json::to_string(&SweepSummaryLine { summary })?);
    } else {
        for p in &points {
            println!(
                "{:>9.1} {:>4} {:>5} {:>6}",
                p.speed_rpm,
                p.direction,
                p.converged,
                p.stable.map_or("-".to_string(), |s| s.to_string())
            );
        }
        print_summary(&summary);
    }
    if let Some(path) = csv {
        write_sweep_csv(path, &points)?;
    }
    if let Some(path) = plot {
        crate::plot::sweep(path, &points, &summary_for_plot)?;
    }
    Ok(())
}

/// `bearing sweep --split N`: N contiguous chunks of the grid, swept concurrently on the
/// servers (round-robin), merged in speed order. Each chunk after the first starts from a cold
/// solve at its first speed, so every seam is checked: the first point of a chunk is re-solved
/// from the last point of the chunk before it (`initial_guess`); when the two orbits differ
/// (another branch: the cold start landed elsewhere), the two chunks are swept again as one,
/// sequentially, which is what a single run-up would have done. Returns the points, the merged
/// summary and one line per chunk/seam for stderr.
fn split_sweep(
    servers: &str,
    req: &SweepRequest,
    split: usize,
) -> anyhow::Result<(Vec<SweepPointJson>, SweepSummaryJson, Vec<String>)> {
    let remotes: Vec<Remote> = servers
        .split(',')
        .map(|u| Remote::new(u.trim()))
        .collect::<anyhow::Result<_>>()?;
    let (from, to, step) = (
        req.from_rpm.unwrap_or(0.0),
        req.to_rpm.unwrap_or(0.0),
        req.step_rpm.unwrap_or(0.0),
    );
    let dir = req.direction.clone().unwrap_or_else(|| "up".into());
    if dir == "up_down" {
        bail!("--split: use --direction up or down (an up_down pass must run in one piece)");
    }
    if !(step > 0.0 && to > from && from > 0.0) {
        bail!("--split: needs 0 < from < to and step > 0");
    }
    // A multi-base sweep's summary (its line resonances against each line's median over the
    // pass, its RMS jumps between neighbours) is a property of the whole pass, and its seams
    // cannot be re-solved from the previous chunk (`initial_guess` is a d = 1 orbit): merged
    // chunks would lose or invent resonances, so it runs in one piece.
    if let Some(m) = req.model.as_ref() {
        if !m.to_engine()?.is_study_form() {
            bail!("--split: a multi-base model (unbalance, inner-race or ball pits, several pits) sweeps in one piece: its line resonances and RMS jumps are taken over the whole pass; drop --split");
        }
    }
    let n = ((to - from) / step + 1e-9).floor() as usize + 1;
    let split = split.min(n.div_ceil(2)).max(1);
    // Chunk k: grid indices [k·n/split, (k+1)·n/split), in the pass's own order.
    let mut ranges: Vec<(usize, usize)> = (0..split)
        .map(|k| (k * n / split, (k + 1) * n / split))
        .collect();
    if dir == "down" {
        ranges.reverse();
    }
    let speed = |i: usize| from + i as f64 * step;
    let chunk_req = |(i0, i1): (usize, usize)| SweepRequest {
        from_rpm: Some(speed(i0)),
        to_rpm: Some(speed(i1 - 1)),
        ..req.clone()
    };
    let run =
        |k: usize, r: &SweepRequest| -> anyhow::Result<(Vec<SweepPointJson>, SweepSummaryJson)> {
            let mut pts = Vec::new();
            let s = remotes[k % remotes.len()].sweep(r, &mut |p| pts.push(p))?;
            Ok((pts, s))
        };
    let results: Vec<anyhow::Result<(Vec<SweepPointJson>, SweepSummaryJson)>> =
        std::thread::scope(|sc| {
            let handles: Vec<_> = ranges
                .iter()
                .enumerate()
                .map(|(k, &rg)| {
                    let r = chunk_req(rg);
                    let run = &run;
                    sc.spawn(move || run(k, &r))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("a chunk's thread panicked")))
                })
                .collect()
        });
    let mut chunks: Vec<((usize, usize), Vec<SweepPointJson>, SweepSummaryJson)> = Vec::new();
    for (rg, r) in ranges.iter().zip(results) {
        let (p, s) = r?;
        chunks.push((*rg, p, s));
    }
    let mut reports = Vec::new();
    let mut k = 1;
    while k < chunks.len() {
        let last = chunks[k - 1].1.last().cloned();
        let first = chunks[k].1.first().cloned();
        let joined = match (last, first) {
            (Some(a), Some(b)) if a.converged && b.converged => {
                let warm: SolveResponse = remotes[0].post(
                    "/v1/solve",
                    &SolveRequest {
                        model: req.model.clone(),
                        speed_rpm: Some(b.speed_rpm),
                        harmonics: req.harmonics,
                        truncation_tolerance: req.truncation_tolerance,
                        initial_guess: Some(a.coefficients.clone()),
                        ..Default::default()
                    },
                )?;
                let dist = warm
                    .coefficients
                    .to_vector()
                    .iter()
                    .zip(b.coefficients.to_vector())
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                reports.push(format!("seam at {:.1} rpm: continuation from the previous chunk differs from the chunk's cold start by {dist:.2e}", b.speed_rpm));
                warm.converged && dist <= 1e-6
            }
            _ => false,
        };
        if joined {
            k += 1;
            continue;
        }
        // Different branches (or a failed end): sweep the two chunks again as one.
        let rg = match dir.as_str() {
            "down" => (chunks[k].0 .0, chunks[k - 1].0 .1),
            _ => (chunks[k - 1].0 .0, chunks[k].0 .1),
        };
        reports.push(format!(
            "seam at chunk {k}: not on the same branch; re-sweeping {:.1}..{:.1} rpm in one piece",
            speed(rg.0),
            speed(rg.1 - 1)
        ));
        let (p, s) = run(k - 1, &chunk_req(rg))?;
        chunks.splice(k - 1..=k, [(rg, p, s)]);
        k = k.max(2) - 1;
    }
    let mut points = Vec::new();
    let mut summary = SweepSummaryJson::default();
    for (i, (_, p, s)) in chunks.into_iter().enumerate() {
        points.extend(p);
        if i == 0 {
            summary.linear_estimates = s.linear_estimates.clone();
        }
        summary.resonances.extend(s.resonances);
        summary.jumps.extend(s.jumps);
        summary.folds.extend(s.folds);
        summary.period_switches.extend(s.period_switches);
        summary.continuation_steps += s.continuation_steps;
        summary.failed_points += s.failed_points;
    }
    summary.points = points.len();
    Ok((points, summary, reports))
}
