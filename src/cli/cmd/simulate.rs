//! `bearing simulate`: an RK time series at a sample rate, as CSV (to a file or stdout), JSON
//! or a plot.

use super::{check_plot_path, plot_delta0};
use crate::api::ops::*;
use crate::cli::args::SimulateArgs;
use crate::cli::csv::write_simulate_csv;
use crate::service::ops;

pub(crate) fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let SimulateArgs {
        target,
        rpm,
        model,
        sample_rate,
        duration,
        start,
        csv,
        json,
        plot,
    } = args;
    let target = target.resolve()?;
    check_plot_path(plot.as_deref())?;
    let model = model.load()?;
    let delta0 = plot_delta0(plot.as_deref(), &model);
    let req = SimulateRequest {
        model: Some(model),
        speed_rpm: Some(rpm),
        sample_rate_hz: Some(sample_rate),
        duration_s: Some(duration),
        start: Some(start),
        ..Default::default()
    };
    let r: SimulateResponse = target.call("/v1/simulate", &req, ops::simulate)?;
    if let Some(path) = &plot {
        crate::plot::simulate(path, &r, rpm, delta0)?;
        eprintln!("wrote {}", path.display());
    }
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    write_simulate_csv(csv.as_deref(), &r)
}
