//! One file per subcommand group, each a `run` from its parsed arguments
//! ([`super::args`]) to the printed result: [`solve`], [`sweep`] (with `--split`),
//! [`spectrum`] (spectrum and compare), [`simulate`], [`fit`] (fit-stiffness, fit-damping),
//! [`misc`] (frequencies, resonance, health, completions). Here: the `--plot` checks they share.

pub(crate) mod attractor;
pub(crate) mod fit;
pub(crate) mod misc;
pub(crate) mod simulate;
pub(crate) mod solve;
pub(crate) mod spectrum;
pub(crate) mod sweep;

use crate::api::ModelJson;

/// `--plot FILE`: refuse an unknown extension before any computation.
pub(crate) fn check_plot_path(path: Option<&std::path::Path>) -> anyhow::Result<()> {
    if let Some(p) = path {
        crate::plot::check_path(p)?;
    }
    Ok(())
}

/// Half the radial clearance [m] of the model, for the plots' clearance circle (`None` at zero
/// clearance, without a plot, or for a model the engine rejects: the solve reports that).
pub(crate) fn plot_delta0(plot: Option<&std::path::Path>, model: &ModelJson) -> Option<f64> {
    plot?;
    let d = model.to_engine().ok()?.delta0();
    (d > 0.0).then_some(d)
}
