//! `bearing solve`: the periodic steady state at one speed (HB-AFT E6–E12, or the RK and
//! shooting references), with `--repeat` timing, `--json`, `--csv` (one row per line) and
//! `--plot` (a several-base answer from its lines over `--window-periods` VC periods).

use super::{check_plot_path, plot_delta0};
use crate::api::{SolveRequest, SolveResponse};
use crate::cli::args::SolveArgs;
use crate::cli::table::print_solution;
use crate::service;
use anyhow::bail;
use std::time::Instant;

pub(crate) fn run(args: SolveArgs) -> anyhow::Result<()> {
    let SolveArgs {
        target,
        rpm,
        model,
        harmonics,
        samples,
        period,
        truncation_tolerance,
        method,
        stability,
        repeat,
        json,
        plot,
        window_periods,
        csv,
    } = args;
    let target = target.resolve()?;
    check_plot_path(plot.as_deref())?;
    if !(window_periods.is_finite() && (1.0..=1000.0).contains(&window_periods)) {
        bail!("--window-periods: must be in 1..=1000 VC periods, got {window_periods}");
    }
    let model = model.load()?;
    let delta0 = plot_delta0(plot.as_deref(), &model);
    // The length unit: δ0, or at zero clearance (W/K_c)^(2/3) (engine model.rs).
    let unit = match model.to_engine() {
        Ok(m) if m.delta0() == 0.0 => "L = (W/K_c)^(2/3)",
        _ => "δ0",
    };
    let req = SolveRequest {
        model: Some(model),
        speed_rpm: Some(rpm),
        harmonics,
        samples,
        period,
        truncation_tolerance,
        method,
        stability: Some(stability),
        ..Default::default()
    };
    let run = |req: &SolveRequest| -> anyhow::Result<SolveResponse> {
        target.call("/v1/solve", req, service::solve)
    };
    let resp = run(&req)?;
    let timing = match repeat {
        Some(0) => bail!("--repeat: must be >= 1"),
        Some(n) => {
            let mut times = Vec::with_capacity(n);
            for _ in 0..n {
                let t = Instant::now();
                std::hint::black_box(run(&req)?);
                times.push(t.elapsed().as_secs_f64() * 1e6);
            }
            times.sort_by(|a, b| a.total_cmp(b));
            Some((times[n / 2], times[0], n))
        }
        None => None,
    };
    if json {
        let mut v = serde_json::to_value(&resp)?;
        if let Some((med, min, runs)) = timing {
            v["timing"] = serde_json::json!({"median_us": med, "min_us": min, "runs": runs});
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_solution(&resp, unit);
        if let Some((med, min, runs)) = timing {
            println!("\ntiming: median {med:.1} µs, min {min:.1} µs over {runs} cold solves");
        }
    }
    if let Some(path) = &csv {
        crate::cli::csv::write_lines_csv(path, &resp)?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &plot {
        if resp.bases.len() > 1 {
            crate::plot::solve_lines(path, &resp, delta0, window_periods)?;
        } else {
            crate::plot::solve(path, &resp, delta0)?;
        }
        eprintln!("wrote {}", path.display());
    }
    if !resp.converged {
        std::process::exit(2);
    }
    Ok(())
}
