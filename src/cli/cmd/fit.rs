//! `bearing fit-stiffness` (K_c from a static load test, E21, with E22 beside it) and
//! `bearing fit-damping` (damping from a free decay, E23), both from CSV files.

use crate::api::ops::*;
use crate::cli::args::{FitDampingArgs, FitStiffnessArgs};
use crate::cli::csv::read_csv;
use crate::service::ops;

pub(crate) fn stiffness(args: FitStiffnessArgs) -> anyhow::Result<()> {
    let FitStiffnessArgs {
        target,
        file,
        clearance,
        rotor_weight,
        fit_clearance,
        json,
    } = args;
    let target = target.resolve()?;
    let cols = read_csv(&file, &["load_n", "displacement_m"])?;
    let req = StiffnessFitRequest {
        measurements: LoadPointJson::from_columns(&cols[0], &cols[1]),
        radial_clearance_m: clearance,
        rotor_weight_n: rotor_weight,
        fit_clearance: Some(fit_clearance),
        ..Default::default()
    };
    let r: StiffnessFitResponse = target.call("/v1/stiffness/fit", &req, ops::fit_stiffness)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("K_c = {:.5e} N/m^1.5, 95 % interval [{:.5e}, {:.5e}] from {} points, rms residual {:.3} N",
            r.contact_stiffness_n_per_m1_5, r.ci95[0], r.ci95[1], r.points, r.rms_residual_n);
        if let Some(ci) = r.clearance_ci95 {
            println!(
                "clearance = {:.4} µm, 95 % interval [{:.4}, {:.4}] µm",
                r.radial_clearance_m * 1e6,
                ci[0] * 1e6,
                ci[1] * 1e6
            );
        }
        println!(
            "empirical radial stiffness (E22) {:.4e} N/m at {:.1} N",
            r.radial_stiffness_n_per_m, r.radial_stiffness_load_n
        );
    }
    Ok(())
}

pub(crate) fn damping(args: FitDampingArgs) -> anyhow::Result<()> {
    let FitDampingArgs {
        target,
        file,
        mass,
        json,
    } = args;
    let target = target.resolve()?;
    let cols = read_csv(&file, &["time_s", "displacement_m"])?;
    let req = DampingFitRequest {
        time_s: cols[0].clone(),
        displacement_m: cols[1].clone(),
        mass_kg: Some(mass),
    };
    let r: DampingFitResponse = target.call("/v1/damping/fit", &req, ops::fit_damping)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("c = {:.4} N·s/m, 95 % interval [{:.4}, {:.4}] over {} peaks; damped frequency {:.3} Hz, damping ratio {:.5}",
            r.damping_n_s_per_m, r.ci95[0], r.ci95[1], r.peaks, r.damped_frequency_hz, r.damping_ratio);
    }
    Ok(())
}
