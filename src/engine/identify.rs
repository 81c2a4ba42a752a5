//! Identification from measurements, MODEL.md §9: the Hertzian contact stiffness `K_c` (and
//! optionally the clearance) from a static load test (E21), the empirical radial stiffness
//! E22 for comparison, and the damping `c` from a free decay (E23) — each with a 95 %
//! confidence interval from a Student-t quantile (statrs, [`student_t_quantile`]): the
//! distributions come from the crate, this module holds only the fitting.
//!
//! # E21 model
//! Each of the two bearings carries `(F_r + W_r)/2`; the bottom ball and the two balls at
//! `±θ_s` carry it, so for a measured vertical displacement `δ_r`, `K_c·g(δ_r) = (F_r + W_r)/2`
//! with `g(δ) = 2·max(δ cos θ_s − δ0, 0)^{3/2}·cos θ_s + max(δ − δ0, 0)^{3/2}`
//! ([`load_zone_function`]), `δ0` half the radial clearance.
//! MODEL.md notes the study prints the first term as `(δ_s cos θ_s − P_d/2)`; this is its
//! "geometrically consistent reading" (the side balls see the projection `δ_r cos θ_s`).
//! `K_c` enters linearly: with the clearance known the least-squares fit is closed-form; with
//! [`StiffnessFitSpec::fit_clearance`] `(K_c, δ0)` are fitted jointly by Levenberg–Marquardt.
//!
//! # E22 units
//! `K_rr = 0.117e4·(F_r Z² d cos⁵β)^{1/3}` with `F_r` in N and `d` in mm gives **N/mm**: it is
//! the tangent `3F_r/(2δ_r)` of the Palmgren/Harris point-contact deflection
//! `δ_r = 4.36e-4·Q^{2/3} d^{-1/3}/cos β` \[mm, N, mm\] with the Stribeck maximum ball load
//! `Q = 5F_r/(Z cos β)`, whose constant is `1.5/(4.36e-4·5^{2/3}) = 1176.6 ≈ 0.117e4`. Read in
//! N/mm it gives ≈ 4e7 N/m at the study's 215.7 N per bearing, the order of the model's
//! vertical stiffness (≈ 5.0e7 N/m, MODEL.md §10); read in N/m it would be 1000 times too soft.
//! [`empirical_radial_stiffness`] returns N/m.
//!
//! `Z` follows MODEL.md ("balls in contact", default 3). In Stribeck's `Q = 5F_r/(Z cos β)` it
//! is the number of balls in the bearing (8 for the 6312), which would make `K_rr`
//! `(64/9)^{1/3} = 1.92` times larger; pass `balls_in_contact = 8` for that reading.
//!
//! # E23
//! See [`fit_decay`]: a (weighted) least-squares fit of `ln A_i = ln A_0 − σ t_i` over all
//! positive peaks, `c = 2Mσ`, which is E23 evaluated with every pair of peaks at once.

use super::error::{EngineError, Result};
use statrs::distribution::{Continuous, ContinuousCDF, Normal, StudentsT};
use std::f64::consts::PI;

/// Largest load accepted \[N\] (the same bound as the model's `rotor.load_n`).
pub const MAX_LOAD_N: f64 = 1e8;
/// Largest displacement accepted \[m\] (10 mm: far beyond any elastic bearing deflection).
pub const MAX_DISPLACEMENT_M: f64 = 1e-2;
/// A decay peak must rise above this fraction of the largest `|x|`, after the signal fell below
/// minus that fraction (hysteresis against noise around zero).
pub const DECAY_HYSTERESIS_RELATIVE: f64 = 1e-3;
/// A decay peak is refined over ±(period/16) samples (±22.5° of the cycle), at least ±1.
pub const DECAY_PEAK_WINDOW_DIVISOR: usize = 16;

/// One point of a static load test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadPoint {
    /// Applied vertical load `F_r` \[N\] (on the rotor, shared by the two bearings), ≥ 0.
    pub load_n: f64,
    /// Measured downward displacement of the rotor `δ_r` \[m\], ≥ 0.
    pub displacement_m: f64,
}

/// A static load test to fit `K_c` from (MODEL.md E21) and the inputs of E22.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessFitSpec {
    /// The (load, displacement) pairs: at least 2, at least 3 with `fit_clearance`.
    pub measurements: Vec<LoadPoint>,
    /// Radial clearance `2·δ0` \[m\]; with `fit_clearance` the starting value of the fit.
    pub radial_clearance_m: f64,
    /// The whole rotor's weight `W_r` \[N\] (shared by the two bearings).
    pub rotor_weight_n: f64,
    /// Angle `θ_s` of the two side balls from the bottom one \[rad\], in (0, π/2); default π/4.
    pub space_angle_rad: f64,
    /// Fit the clearance jointly with `K_c`.
    pub fit_clearance: bool,
    /// Balls in contact `Z` for E22 (default 3), 1..=64.
    pub balls_in_contact: u32,
    /// Ball diameter `d` for E22 \[m\].
    pub ball_diameter_m: f64,
    /// Contact angle `β` for E22 \[rad\], in [0, π/2).
    pub contact_angle_rad: f64,
}

impl Default for StiffnessFitSpec {
    /// No measurements; the study's 6312 otherwise: 2 µm clearance, `W_r = 44 kg·g`, `θ_s = π/4`,
    /// three balls in contact, `d = 22.02 mm`, `β = 0`.
    fn default() -> Self {
        StiffnessFitSpec {
            measurements: Vec::new(),
            radial_clearance_m: 2e-6,
            rotor_weight_n: 44.0 * super::model::GRAVITY,
            space_angle_rad: PI / 4.0,
            fit_clearance: false,
            balls_in_contact: 3,
            ball_diameter_m: 0.02202,
            contact_angle_rad: 0.0,
        }
    }
}

/// The result of [`fit_stiffness`].
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessFit {
    /// Fitted `K_c` \[N/m^1.5\].
    pub contact_stiffness_n_per_m1_5: f64,
    /// 95 % confidence interval of `K_c` \[N/m^1.5\]: `K_c ± t(0.975, n − p)·SE`, `p` the number of
    /// fitted parameters (1, or 2 with the clearance).
    pub ci95: [f64; 2],
    /// Residual per point `K_c·g(δ_r) − (F_r + W_r)/2` \[N\] (a force per bearing).
    pub residuals: Vec<f64>,
    /// Root mean square of `residuals` \[N\].
    pub rms_residual_n: f64,
    /// Radial clearance `2·δ0` \[m\]: fitted with `fit_clearance`, else the given one.
    pub radial_clearance_m: f64,
    /// 95 % confidence interval of the fitted clearance \[m\] (`None` when it was given).
    pub clearance_ci95: Option<[f64; 2]>,
    /// Empirical radial stiffness E22 \[N/m\] at [`StiffnessFit::radial_stiffness_load_n`].
    pub radial_stiffness_n_per_m: f64,
    /// The bearing load E22 is evaluated at \[N\]: the mean over the points of `(F_r + W_r)/2`,
    /// i.e. the mean measured load per bearing.
    pub radial_stiffness_load_n: f64,
    /// Number of points fitted.
    pub points: usize,
}

/// E21's load-zone function `g(δ) = 2·max(δ cos θ_s − δ0, 0)^{3/2}·cos θ_s + max(δ − δ0, 0)^{3/2}`
/// \[m^1.5\], so that `K_c·g(δ_r)` is the load carried by one bearing.
pub fn load_zone_function(displacement_m: f64, half_clearance_m: f64, space_angle_rad: f64) -> f64 {
    let c = space_angle_rad.cos();
    let side = (displacement_m * c - half_clearance_m).max(0.0);
    let bottom = (displacement_m - half_clearance_m).max(0.0);
    2.0 * side.powf(1.5) * c + bottom.powf(1.5)
}

/// `∂g/∂δ0` of [`load_zone_function`].
fn load_zone_d_clearance(displacement_m: f64, half_clearance_m: f64, space_angle_rad: f64) -> f64 {
    let c = space_angle_rad.cos();
    let side = (displacement_m * c - half_clearance_m).max(0.0);
    let bottom = (displacement_m - half_clearance_m).max(0.0);
    -3.0 * side.sqrt() * c - 1.5 * bottom.sqrt()
}

/// The empirical radial stiffness E22 \[N/m\] of a bearing carrying the radial load `load_n` \[N\]
/// with `balls_in_contact` balls `Z` of diameter `ball_diameter_m` at contact angle
/// `contact_angle_rad`: `1e3 · 0.117e4 · (F_r Z² d_mm cos⁵β)^{1/3}` (the formula gives N/mm with
/// `d` in mm; see the module docs for that reading).
pub fn empirical_radial_stiffness(
    load_n: f64,
    balls_in_contact: u32,
    ball_diameter_m: f64,
    contact_angle_rad: f64,
) -> f64 {
    let z = f64::from(balls_in_contact);
    let d_mm = ball_diameter_m * 1e3;
    let k_n_per_mm = 0.117e4 * (load_n * z * z * d_mm * contact_angle_rad.cos().powi(5)).cbrt();
    k_n_per_mm * 1e3
}

fn in_range(field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64> {
    if !v.is_finite() {
        return Err(EngineError::invalid(
            field,
            format!("must be a finite number, got {v}"),
        ));
    }
    if v < lo {
        return Err(EngineError::invalid(
            field,
            format!("must be >= {lo}, got {v}"),
        ));
    }
    if v > hi {
        return Err(EngineError::invalid(
            field,
            format!("must be <= {hi} {unit}, got {v}"),
        ));
    }
    Ok(v)
}

impl StiffnessFitSpec {
    /// Checks every input; field names are the request's (`measurements[3].load_n`).
    pub fn validate(&self) -> Result<()> {
        let min_points = if self.fit_clearance { 3 } else { 2 };
        if self.measurements.len() < min_points {
            return Err(EngineError::invalid(
                "measurements",
                format!(
                    "must have at least {min_points} points{}, got {}",
                    if self.fit_clearance {
                        " when fitting the clearance"
                    } else {
                        ""
                    },
                    self.measurements.len()
                ),
            ));
        }
        for (i, p) in self.measurements.iter().enumerate() {
            in_range(
                &format!("measurements[{i}].load_n"),
                p.load_n,
                0.0,
                MAX_LOAD_N,
                "N",
            )?;
            in_range(
                &format!("measurements[{i}].displacement_m"),
                p.displacement_m,
                0.0,
                MAX_DISPLACEMENT_M,
                "m",
            )?;
        }
        in_range(
            "radial_clearance_m",
            self.radial_clearance_m,
            0.0,
            1e-3,
            "m",
        )?;
        in_range("rotor_weight_n", self.rotor_weight_n, 0.0, MAX_LOAD_N, "N")?;
        let a = self.space_angle_rad;
        if !(a.is_finite() && a > 0.0 && a < PI / 2.0) {
            return Err(EngineError::invalid(
                "space_angle_rad",
                format!("must be in (0, pi/2), got {a}"),
            ));
        }
        if !(1..=64).contains(&self.balls_in_contact) {
            return Err(EngineError::invalid(
                "balls_in_contact",
                format!("must be in 1..=64, got {}", self.balls_in_contact),
            ));
        }
        let d = in_range("ball_diameter_m", self.ball_diameter_m, 0.0, 1.0, "m")?;
        if d <= 0.0 {
            return Err(EngineError::invalid(
                "ball_diameter_m",
                format!("must be > 0, got {d}"),
            ));
        }
        let b = self.contact_angle_rad;
        if !(b.is_finite() && (0.0..PI / 2.0).contains(&b)) {
            return Err(EngineError::invalid(
                "contact_angle_rad",
                format!("must be in [0, pi/2), got {b}"),
            ));
        }
        Ok(())
    }
}

/// Closed-form least squares of `K·g_i ≈ y_i`: `(K, Σg²)`, `None` when every `g_i` is zero.
fn linear_stiffness(g: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let sgg: f64 = g.iter().map(|v| v * v).sum();
    if sgg.is_nan() || sgg <= 0.0 {
        return None;
    }
    let sgy: f64 = g.iter().zip(y).map(|(a, b)| a * b).sum();
    Some((sgy / sgg, sgg))
}

fn sum_sq(v: &[f64]) -> f64 {
    v.iter().map(|r| r * r).sum()
}

/// Fits `K_c` (and with `fit_clearance` the clearance) to a static load test, MODEL.md E21.
///
/// Residuals are forces per bearing, `r_i = K_c·g(δ_i) − (F_i + W_r)/2` \[N\], minimised in the
/// least-squares sense. With the clearance given, `K_c = Σ g_i y_i / Σ g_i²`, its standard error
/// `SE = s/√Σg²` with `s² = Σr²/(n − 1)`. With `fit_clearance`, `(K_c, δ0)` minimise `Σr²` by
/// Levenberg–Marquardt (scaled parameters; started from the best of a 64-point scan of `δ0`
/// with `K_c` profiled out in closed form, and the given clearance), `δ0 ≥ 0` enforced; the
/// covariance is `s²(JᵀJ)⁻¹` with `s² = Σr²/(n − 2)`. The intervals are `± t(0.975, dof)·SE`.
/// They assume residuals of one size at every load: with a load error proportional to the load
/// (e.g. 1 % of reading) the pooled variance under-weights the high loads that dominate `K_c`,
/// and the nominal 95 % interval covers the truth about 86 % of the time (simulated).
/// E22 is evaluated at the mean load per bearing `mean((F_i + W_r)/2)`.
///
/// Errors (`InvalidInput`): fewer than 2 points (3 with `fit_clearance`), a non-finite or
/// negative load or displacement (`measurements[i].load_n`, `measurements[i].displacement_m`),
/// the other fields out of range, every point inside the clearance (`g = 0` everywhere) or no
/// load at all (`measurements`), and with `fit_clearance` data that cannot separate `K_c` from
/// the clearance (`measurements`).
pub fn fit_stiffness(spec: &StiffnessFitSpec) -> Result<StiffnessFit> {
    spec.validate()?;
    let theta = spec.space_angle_rad;
    let w = spec.rotor_weight_n;
    let delta: Vec<f64> = spec.measurements.iter().map(|p| p.displacement_m).collect();
    let y: Vec<f64> = spec
        .measurements
        .iter()
        .map(|p| 0.5 * (p.load_n + w))
        .collect();
    let n = y.len();
    if y.iter().all(|v| *v <= 0.0) {
        return Err(EngineError::invalid(
            "measurements",
            "carry no load: every (load_n + rotor_weight_n)/2 is 0",
        ));
    }
    let d0_given = 0.5 * spec.radial_clearance_m;
    let g_at = |d0: f64| -> Vec<f64> {
        delta
            .iter()
            .map(|d| load_zone_function(*d, d0, theta))
            .collect()
    };
    let residuals_at =
        |k: f64, g: &[f64]| -> Vec<f64> { g.iter().zip(&y).map(|(gi, yi)| k * gi - yi).collect() };

    let (k, d0, se_k, se_d0, residuals, dof) = if !spec.fit_clearance {
        let g = g_at(d0_given);
        let Some((k, sgg)) = linear_stiffness(&g, &y) else {
            let max_d = delta.iter().copied().fold(0.0, f64::max);
            return Err(EngineError::invalid(
                "measurements",
                format!(
                    "every point lies inside the clearance (the largest displacement, {max_d} m, \
                     must exceed delta0 = radial_clearance_m/2 = {d0_given} m): g = 0 everywhere, \
                     nothing to fit"
                ),
            ));
        };
        let r = residuals_at(k, &g);
        let dof = n - 1;
        let s2 = sum_sq(&r) / dof as f64;
        (k, d0_given, (s2 / sgg).sqrt(), None, r, dof)
    } else {
        let (k, d0, se_k, se_d0) = fit_with_clearance(&delta, &y, theta, d0_given)?;
        let r = residuals_at(k, &g_at(d0));
        (k, d0, se_k, Some(se_d0), r, n - 2)
    };
    if !(k.is_finite() && k > 0.0) {
        return Err(EngineError::Numerical(format!(
            "the fitted contact stiffness is not a positive number ({k})"
        )));
    }
    let t = student_t_quantile(0.975, dof as f64);
    let mean_load = y.iter().sum::<f64>() / n as f64;
    let fit = StiffnessFit {
        contact_stiffness_n_per_m1_5: k,
        ci95: [k - t * se_k, k + t * se_k],
        rms_residual_n: (sum_sq(&residuals) / n as f64).sqrt(),
        residuals,
        radial_clearance_m: 2.0 * d0,
        clearance_ci95: se_d0.map(|s| [2.0 * (d0 - t * s), 2.0 * (d0 + t * s)]),
        radial_stiffness_n_per_m: empirical_radial_stiffness(
            mean_load,
            spec.balls_in_contact,
            spec.ball_diameter_m,
            spec.contact_angle_rad,
        ),
        radial_stiffness_load_n: mean_load,
        points: n,
    };
    // Extreme (valid) data can overflow a derived figure; say so rather than answer `null`.
    let derived = [
        fit.rms_residual_n,
        fit.radial_stiffness_n_per_m,
        fit.radial_stiffness_load_n,
    ];
    if !(fit.ci95.iter().chain(&fit.residuals).chain(&derived))
        .chain(fit.clearance_ci95.iter().flatten())
        .all(|v| v.is_finite())
    {
        return Err(EngineError::Numerical(
            "the stiffness fit overflowed on these data (a derived figure is not finite)".into(),
        ));
    }
    Ok(fit)
}

/// Joint `(K_c, δ0)` by Levenberg–Marquardt: returns `(K, δ0, SE_K, SE_δ0)`.
fn fit_with_clearance(
    delta: &[f64],
    y: &[f64],
    theta: f64,
    d0_start: f64,
) -> Result<(f64, f64, f64, f64)> {
    let n = y.len();
    let d_scale = delta.iter().copied().fold(0.0, f64::max);
    // Profile cost with K in closed form, for the starting point.
    let profile = |d0: f64| -> Option<(f64, f64)> {
        let g: Vec<f64> = delta
            .iter()
            .map(|d| load_zone_function(*d, d0, theta))
            .collect();
        let (k, _) = linear_stiffness(&g, y)?;
        let cost: f64 = g.iter().zip(y).map(|(gi, yi)| (k * gi - yi).powi(2)).sum();
        (k > 0.0 && cost.is_finite()).then_some((k, cost))
    };
    let mut start: Option<(f64, f64, f64)> = None;
    let candidates = std::iter::once(d0_start).chain((0..64).map(|j| j as f64 * d_scale / 64.0));
    for d0 in candidates {
        if let Some((k, cost)) = profile(d0) {
            if start.is_none_or(|(_, _, c)| cost < c) {
                start = Some((k, d0, cost));
            }
        }
    }
    let Some((k0, d00, _)) = start else {
        return Err(EngineError::invalid(
            "measurements",
            "every displacement is 0: g = 0 for every clearance, nothing to fit",
        ));
    };
    // Scaled parameters u = (K/K0, δ0/D), D the largest displacement.
    let k_scale = k0;
    let eval = |u: [f64; 2]| -> (Vec<f64>, Vec<[f64; 2]>) {
        let (k, d0) = (u[0] * k_scale, u[1] * d_scale);
        let mut r = Vec::with_capacity(n);
        let mut jac = Vec::with_capacity(n);
        for (d, yi) in delta.iter().zip(y) {
            let g = load_zone_function(*d, d0, theta);
            r.push(k * g - yi);
            jac.push([
                k_scale * g,
                d_scale * k * load_zone_d_clearance(*d, d0, theta),
            ]);
        }
        (r, jac)
    };
    let normal = |r: &[f64], jac: &[[f64; 2]]| -> ([[f64; 2]; 2], [f64; 2]) {
        let mut a = [[0.0; 2]; 2];
        let mut b = [0.0; 2];
        for (ri, [j0, j1]) in r.iter().zip(jac) {
            b[0] += j0 * ri;
            b[1] += j1 * ri;
            a[0][0] += j0 * j0;
            a[0][1] += j0 * j1;
            a[1][1] += j1 * j1;
        }
        a[1][0] = a[0][1];
        (a, b)
    };
    let mut u = [1.0, d00 / d_scale];
    let (mut r, mut jac) = eval(u);
    let mut cost = sum_sq(&r);
    let mut lambda = 1e-3;
    for _ in 0..500 {
        if cost == 0.0 {
            break;
        }
        let (a, b) = normal(&r, &jac);
        let mut accepted = false;
        let mut step_small = false;
        while lambda <= 1e16 {
            let m00 = a[0][0] * (1.0 + lambda);
            let m11 = a[1][1] * (1.0 + lambda);
            let det = m00 * m11 - a[0][1] * a[1][0];
            if !(det.is_finite() && det > 0.0) {
                lambda *= 10.0;
                continue;
            }
            let du = [
                -(m11 * b[0] - a[0][1] * b[1]) / det,
                -(m00 * b[1] - a[1][0] * b[0]) / det,
            ];
            let trial = [u[0] + du[0], (u[1] + du[1]).max(0.0)];
            let moved = (trial[0] - u[0]).abs().max((trial[1] - u[1]).abs());
            if trial[0] > 0.0 {
                let (rt, jt) = eval(trial);
                let ct = sum_sq(&rt);
                if ct.is_finite() && ct < cost {
                    u = trial;
                    r = rt;
                    jac = jt;
                    cost = ct;
                    lambda = (lambda / 10.0).max(1e-12);
                    accepted = true;
                    step_small = moved <= 1e-14 * (1.0 + u[0].abs().max(u[1].abs()));
                    break;
                }
            }
            if moved <= 1e-15 {
                break;
            }
            lambda *= 10.0;
        }
        if !accepted || step_small {
            break;
        }
    }
    let (a, _) = normal(&r, &jac);
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if !(det.is_finite() && det > 1e-12 * a[0][0] * a[1][1]) {
        return Err(EngineError::invalid(
            "measurements",
            "cannot separate the contact stiffness from the clearance (need displacements that \
             differ, outside the clearance)",
        ));
    }
    let s2 = cost / (n - 2) as f64;
    let cov00 = s2 * a[1][1] / det;
    let cov11 = s2 * a[0][0] / det;
    Ok((
        u[0] * k_scale,
        u[1] * d_scale,
        cov00.sqrt() * k_scale,
        cov11.sqrt() * d_scale,
    ))
}

/// A free decay to fit the damping from (MODEL.md E23).
#[derive(Debug, Clone, PartialEq)]
pub struct DecayFitSpec {
    /// Sample times \[s\], strictly increasing (need not be uniform).
    pub time_s: Vec<f64>,
    /// Displacement from the equilibrium position \[m\] at each time (the fit uses the positive
    /// peaks, so an offset from equilibrium biases it: remove it first).
    pub displacement_m: Vec<f64>,
    /// The vibrating mass `M` \[kg\] (for the study: `m` = 22 kg per bearing).
    pub mass_kg: f64,
}

impl DecayFitSpec {
    /// The checks of [`fit_decay`] that need no peak search (lengths, finite and increasing
    /// times, finite displacements, the mass), on their own so that a caller can make them
    /// before queueing the work.
    pub fn validate(&self) -> Result<()> {
        let (t, x) = (&self.time_s, &self.displacement_m);
        if t.len() < 3 {
            return Err(EngineError::invalid(
                "time_s",
                format!("must have at least 3 samples, got {}", t.len()),
            ));
        }
        if x.len() != t.len() {
            return Err(EngineError::invalid(
                "displacement_m",
                format!(
                    "must have the same length as time_s ({}), got {}",
                    t.len(),
                    x.len()
                ),
            ));
        }
        for (field, v) in [("time_s", t), ("displacement_m", x)] {
            if let Some((i, s)) = v.iter().enumerate().find(|(_, s)| !s.is_finite()) {
                return Err(EngineError::invalid(
                    field,
                    format!("must contain only finite numbers, got {s} at index {i}"),
                ));
            }
        }
        if let Some(i) = (1..t.len()).find(|&i| t[i] <= t[i - 1]) {
            return Err(EngineError::invalid(
                "time_s",
                format!(
                    "must be strictly increasing, got time_s[{i}] = {} <= time_s[{}] = {}",
                    t[i],
                    i - 1,
                    t[i - 1]
                ),
            ));
        }
        let m = self.mass_kg;
        if !(m.is_finite() && m > 0.0) {
            return Err(EngineError::invalid(
                "mass_kg",
                format!("must be a finite number > 0, got {m}"),
            ));
        }
        Ok(())
    }
}

/// The result of [`fit_decay`].
#[derive(Debug, Clone, PartialEq)]
pub struct DecayFit {
    /// Damping `c = 2Mσ` \[N·s/m\].
    pub damping_n_s_per_m: f64,
    /// 95 % confidence interval of `c` \[N·s/m\], from the slope's standard error and
    /// `t(0.975, peaks − 2)`.
    pub ci95: [f64; 2],
    /// Decay rate `σ` \[1/s\] of the envelope `e^{−σt}`.
    pub decay_rate_per_s: f64,
    /// Damped frequency `ω_d/2π` \[Hz\] from the mean spacing of the peaks.
    pub damped_frequency_hz: f64,
    /// Damping ratio `ζ = σ/ω_n`, `ω_n = √(ω_d² + σ²)`.
    pub damping_ratio: f64,
    /// Number of peaks fitted.
    pub peaks: usize,
    /// Root mean square (unweighted) of the residuals of `ln A_i` (dimensionless).
    pub rms_log_residual: f64,
}

/// Vertex `(t, x)` of the least-squares parabola through the points `(t_i, x_i)` (at least
/// three; through exactly three it is the interpolating parabola), clamped to their span; the
/// point `centre` itself when the parabola is not concave.
fn parabola_vertex(t: &[f64], x: &[f64], centre: usize) -> (f64, f64) {
    let fallback = (t[centre], x[centre]);
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let (tc, half) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
    if half.is_nan() || half <= 0.0 {
        return fallback;
    }
    // Normal equations in u = (t − tc)/half ∈ [−1, 1] (well conditioned).
    let mut su = [0.0f64; 5];
    let mut sxu = [0.0f64; 3];
    for (ti, xi) in t.iter().zip(x) {
        let u = (ti - tc) / half;
        let mut p = 1.0;
        for (k, acc) in su.iter_mut().enumerate() {
            *acc += p;
            if k < 3 {
                sxu[k] += xi * p;
            }
            p *= u;
        }
    }
    let a = nalgebra::Matrix3::new(
        su[0], su[1], su[2], su[1], su[2], su[3], su[2], su[3], su[4],
    );
    let Some(c) = a
        .lu()
        .solve(&nalgebra::Vector3::new(sxu[0], sxu[1], sxu[2]))
    else {
        return fallback;
    };
    let (c0, c1, c2) = (c[0], c[1], c[2]);
    if !(c2 < 0.0 && c0.is_finite() && c1.is_finite()) {
        return fallback;
    }
    let u = (-c1 / (2.0 * c2)).clamp(-1.0, 1.0);
    (tc + u * half, c0 + c1 * u + c2 * u * u)
}

/// The crest sample (largest `x`) of each complete positive excursion: an excursion starts when
/// the signal rises above `+h` after having been below `−h` and ends when it falls below `−h`
/// again (`h` = [`DECAY_HYSTERESIS_RELATIVE`] of the largest `|x|`); excursions cut by the ends
/// of the record are dropped.
fn crest_indices(x: &[f64]) -> Vec<usize> {
    let h = DECAY_HYSTERESIS_RELATIVE * x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut crests = Vec::new();
    let mut was_negative = false;
    let mut current: Option<usize> = None; // crest of the open positive excursion
    for (i, &v) in x.iter().enumerate() {
        if v < -h {
            if let Some(j) = current.take() {
                crests.push(j);
            }
            was_negative = true;
        } else if v > h && was_negative {
            match current {
                Some(j) if x[j] >= v => {}
                _ => current = Some(i),
            }
        }
    }
    crests
}

/// The positive peaks `(t, A)` of a decay, one per complete positive excursion
/// ([`crest_indices`]), each refined by parabolic interpolation: the least-squares parabola
/// through the crest sample and `m` samples on either side, `m = max(1, P/`
/// [`DECAY_PEAK_WINDOW_DIVISOR`]`)` with `P` the median crest spacing in samples. With fewer than
/// 32 samples per period that is the three-point parabola; with more it spans ±22.5° of the
/// cycle, which averages measurement noise instead of picking the largest noisy sample (a
/// bias that grows as the peaks decay and would flatten the fitted slope).
fn decay_peaks(t: &[f64], x: &[f64]) -> Vec<(f64, f64)> {
    let crests = crest_indices(x);
    let mut spacing: Vec<usize> = crests.windows(2).map(|w| w[1] - w[0]).collect();
    spacing.sort_unstable();
    let period = spacing.get(spacing.len() / 2).copied().unwrap_or(0);
    let m = (period / DECAY_PEAK_WINDOW_DIVISOR).max(1);
    crests
        .into_iter()
        .map(|j| {
            let lo = j.saturating_sub(m);
            let hi = (j + m).min(x.len() - 1);
            parabola_vertex(&t[lo..=hi], &x[lo..=hi], j - lo)
        })
        .collect()
}

/// Fits the damping to a free decay, MODEL.md E23.
///
/// The positive peaks `(t_i, A_i)` (one per complete positive excursion, with
/// [`DECAY_HYSTERESIS_RELATIVE`] against noise; each refined by parabolic interpolation, see
/// [`DECAY_PEAK_WINDOW_DIVISOR`]) are fitted by least squares with `ln A_i = ln A_0 − σ t_i`,
/// weighted by `A_i²` (the inverse variance of `ln A_i` when the displacement noise has a
/// constant size, as for a probe; unweighted, the noisy late peaks dominate the slope's error
/// and the interval covered the truth in only 80 % of simulated decays instead of 95 %); the
/// damped frequency is `ω_d = 2π(N − 1)/(t_N − t_1)` (the mean peak spacing), and
/// `c = 2Mσ`, `ζ = σ/√(ω_d² + σ²)`.
///
/// This is E23 with every pair of peaks at once: for a viscously damped oscillator,
/// `x = A e^{−σt} cos(ω_d t + φ)` with `σ = c/(2M)`, successive peaks are `T_d = 2π/ω_d` apart
/// and `A_i/A_{i+n} = e^{σ n T_d}`, so `(Mω_d/(nπ))·ln(A_i/A_{i+n}) = (Mω_d/(nπ))·σ n 2π/ω_d =
/// 2Mσ = c`. (Reading E23's `ω` as `ω_n` instead changes `c` by `1/√(1 − ζ²)`, 1 + 5e-6 for the
/// study's ζ ≈ 0.0024.) The slope of the fit is the least-squares combination of all the
/// `ln(A_i/A_{i+n})/(t_{i+n} − t_i)`.
///
/// The confidence interval is `2M(σ ± t(0.975, N − 2)·SE_σ)`, `SE_σ² = s²/Σw_i(t_i − t̄)²`,
/// `s² = Σw_i res_i²/(N − 2)`, `t̄` the weighted mean time. A growing oscillation gives a negative damping (reported as is).
///
/// Errors (`InvalidInput`): `time_s` with fewer than 3 samples, non-finite or not strictly
/// increasing; `displacement_m` of a different length, non-finite, or with fewer than 3
/// complete positive peaks; `mass_kg` not a positive finite number.
pub fn fit_decay(spec: &DecayFitSpec) -> Result<DecayFit> {
    spec.validate()?;
    let (t, x, m) = (&spec.time_s, &spec.displacement_m, spec.mass_kg);
    let peaks = decay_peaks(t, x);
    let np = peaks.len();
    if np < 3 {
        return Err(EngineError::invalid(
            "displacement_m",
            format!(
                "must contain at least 3 complete positive peaks (an oscillation about zero), \
                 found {np}"
            ),
        ));
    }
    let tp: Vec<f64> = peaks.iter().map(|p| p.0).collect();
    let la: Vec<f64> = peaks.iter().map(|p| p.1.ln()).collect();
    // Weights A_i² (normalised): var(ln A) = var(A)/A² for a peak height A with noise of
    // constant size, so the late, small peaks get the small weight they deserve.
    let a_max = peaks.iter().fold(0.0f64, |m, p| m.max(p.1));
    let w: Vec<f64> = peaks.iter().map(|p| (p.1 / a_max).powi(2)).collect();
    let nf = np as f64;
    let sw: f64 = w.iter().sum();
    let t_mean = w.iter().zip(&tp).map(|(wi, v)| wi * v).sum::<f64>() / sw;
    let l_mean = w.iter().zip(&la).map(|(wi, v)| wi * v).sum::<f64>() / sw;
    let sxx: f64 = w
        .iter()
        .zip(&tp)
        .map(|(wi, v)| wi * (v - t_mean).powi(2))
        .sum();
    let sxy: f64 = w
        .iter()
        .zip(tp.iter().zip(&la))
        .map(|(wi, (a, b))| wi * (a - t_mean) * (b - l_mean))
        .sum();
    let slope = sxy / sxx;
    let intercept = l_mean - slope * t_mean;
    let res: Vec<f64> = tp
        .iter()
        .zip(&la)
        .map(|(a, b)| b - (intercept + slope * a))
        .collect();
    let ss = sum_sq(&res);
    let wss: f64 = w.iter().zip(&res).map(|(wi, r)| wi * r * r).sum();
    let se = (wss / (nf - 2.0) / sxx).sqrt();
    let sigma = -slope;
    let span = tp[np - 1] - tp[0];
    let omega_d = 2.0 * PI * (nf - 1.0) / span;
    let omega_n = omega_d.hypot(sigma);
    let tq = student_t_quantile(0.975, nf - 2.0);
    let c = 2.0 * m * sigma;
    let half = 2.0 * m * tq * se;
    let finite = [c, half, sigma, omega_d, omega_n, ss]
        .iter()
        .all(|v| v.is_finite());
    if !finite || omega_n == 0.0 {
        return Err(EngineError::Numerical(
            "the decay fit produced a non-finite result".to_string(),
        ));
    }
    Ok(DecayFit {
        damping_n_s_per_m: c,
        ci95: [c - half, c + half],
        decay_rate_per_s: sigma,
        damped_frequency_hz: omega_d / (2.0 * PI),
        damping_ratio: sigma / omega_n,
        peaks: np,
        rms_log_residual: (ss / nf).sqrt(),
    })
}

/// The distribution of Student's t with `dof` degrees of freedom (statrs), `None` when `dof`
/// is NaN or not positive. Infinite `dof` is the standard normal (statrs' limit).
fn students_t(dof: f64) -> Option<StudentsT> {
    StudentsT::new(0.0, 1.0, dof).ok()
}

/// Student's t cumulative distribution `P(T ≤ t)` with `dof > 0` degrees of freedom (NaN for
/// invalid arguments); statrs' `StudentsT` (the regularised incomplete beta function).
pub fn student_t_cdf(t: f64, dof: f64) -> f64 {
    match students_t(dof) {
        Some(d) if !t.is_nan() => d.cdf(t),
        _ => f64::NAN,
    }
}

/// Quantile `t_p` of Student's t distribution with `dof > 0` degrees of freedom:
/// `P(T ≤ t_p) = p`. NaN when `p ∉ (0, 1)` or `dof` is not positive (like `f64::ln` of a
/// negative number); infinite `dof` is statrs' normal quantile.
///
/// statrs' `inverse_cdf`, then at most four Newton steps on statrs' own CDF and density:
/// its inverse incomplete beta (AS 109) is good to ~3e-10 relative up to 10⁴ degrees of freedom
/// but drifts beyond (1.2e-4 off at 10⁶, measured against `1.959966357`; its CDF at its own
/// answer was 1.2e-7 off for ν = 0.5, p = 0.9999), while the CDF is exact to round-off, so the
/// polish makes every case exact to ~1e-13 relative. Two steps suffice from 1e-4 (quadratic
/// convergence); four leave a margin.
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    if p.is_nan() || p <= 0.0 || p >= 1.0 {
        return f64::NAN;
    }
    let Some(d) = students_t(dof) else {
        return f64::NAN;
    };
    if dof.is_infinite() {
        // statrs' inverse incomplete beta does not return for an infinite shape parameter;
        // the limit is the normal quantile (the inverse complementary error function).
        return Normal::standard().inverse_cdf(p);
    }
    let mut t = d.inverse_cdf(p);
    for _ in 0..4 {
        let (f, dens) = (d.cdf(t) - p, d.pdf(t));
        if !(t.is_finite() && dens > 0.0 && dens.is_finite()) || f == 0.0 {
            break;
        }
        let step = f / dens;
        t -= step;
        if step.abs() <= 1e-15 * t.abs().max(1e-300) {
            break;
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64* with Box–Muller: a deterministic standard-normal source for the tests.
    struct Gauss {
        state: u64,
        spare: Option<f64>,
    }

    impl Gauss {
        fn new(seed: u64) -> Self {
            Gauss {
                state: seed.max(1),
                spare: None,
            }
        }
        fn uniform(&mut self) -> f64 {
            self.state ^= self.state >> 12;
            self.state ^= self.state << 25;
            self.state ^= self.state >> 27;
            let v = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
            // 53 random bits in (0, 1).
            ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            if let Some(s) = self.spare.take() {
                return s;
            }
            let (u1, u2) = (self.uniform(), self.uniform());
            let r = (-2.0 * u1.ln()).sqrt();
            self.spare = Some(r * (2.0 * PI * u2).sin());
            r * (2.0 * PI * u2).cos()
        }
    }

    const KC: f64 = 7.26e9;
    const CLEARANCE: f64 = 2e-6;
    const WR: f64 = 431.49;

    /// `δ_r` with `K_c g(δ_r) = (F + W_r)/2` by bisection (the forward model inverted
    /// independently of the fit), to round-off.
    fn displacement_for(load: f64, kc: f64, d0: f64) -> f64 {
        let target = 0.5 * (load + WR) / kc;
        let (mut lo, mut hi) = (d0, 1e-2);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if load_zone_function(mid, d0, PI / 4.0) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Loads 500..5000 N in 10 steps; `noise` multiplies each recorded load by `1 + noise·N(0,1)`.
    fn load_test(noise: f64, seed: u64) -> StiffnessFitSpec {
        let mut rng = Gauss::new(seed);
        let measurements = (1..=10)
            .map(|i| {
                let f = 500.0 * i as f64;
                LoadPoint {
                    load_n: f * (1.0 + noise * rng.normal()),
                    displacement_m: displacement_for(f, KC, CLEARANCE / 2.0),
                }
            })
            .collect();
        StiffnessFitSpec {
            measurements,
            radial_clearance_m: CLEARANCE,
            rotor_weight_n: WR,
            ..StiffnessFitSpec::default()
        }
    }

    /// As [`load_test`] with additive noise `noise_n·N(0,1)` \[N\] on the recorded loads.
    fn load_test_additive(noise_n: f64, seed: u64) -> StiffnessFitSpec {
        let mut spec = load_test(0.0, seed);
        let mut rng = Gauss::new(seed);
        for p in &mut spec.measurements {
            p.load_n += noise_n * rng.normal();
        }
        spec
    }

    #[test]
    fn t_quantiles_match_tables() {
        // Reference values to 10 significant digits (standard tables / R's qt); the
        // implementation is exact up to round-off, so 1e-9 relative.
        let cases = [
            (0.975, 1.0, 12.706_204_74),
            (0.975, 2.0, 4.302_652_730),
            (0.975, 3.0, 3.182_446_305),
            (0.975, 5.0, 2.570_581_836),
            (0.975, 8.0, 2.306_004_135),
            (0.975, 10.0, 2.228_138_852),
            (0.975, 30.0, 2.042_272_456),
            (0.975, 120.0, 1.979_930_405),
            (0.995, 3.0, 5.840_909_310),
            (0.95, 8.0, 1.859_548_038),
            (0.999, 4.0, 7.173_182_219),
        ];
        for (p, dof, want) in cases {
            let got = student_t_quantile(p, dof);
            assert!(
                (got / want - 1.0).abs() < 1e-9,
                "t({p}, {dof}) = {got}, want {want}"
            );
            assert!((student_t_quantile(1.0 - p, dof) + got).abs() < 1e-9 * want);
        }
        // The brief's three, at the precision quoted there.
        assert!((student_t_quantile(0.975, 1.0) - 12.706).abs() < 5e-4);
        assert!((student_t_quantile(0.975, 5.0) - 2.5706).abs() < 5e-5);
        assert!((student_t_quantile(0.975, 30.0) - 2.0423).abs() < 5e-5);
        // Large dof tends to the normal 1.959963985 (+ (z³+z)/(4ν) = 2.4e-6 at ν = 1e6).
        assert!((student_t_quantile(0.975, 1e6) - 1.959_966_357).abs() < 1e-8);
        assert!((student_t_quantile(0.975, f64::INFINITY) - 1.959_963_985).abs() < 1e-8);
        // Round trip through the CDF for non-integer and small dof, both tails.
        for dof in [0.5, 1.5, 3.7, 17.0, 250.0] {
            for p in [0.001, 0.2, 0.6, 0.975, 0.9999] {
                let t = student_t_quantile(p, dof);
                assert!(
                    (student_t_cdf(t, dof) - p).abs() < 1e-12,
                    "dof {dof} p {p}: t {t}"
                );
            }
        }
        assert_eq!(student_t_quantile(0.5, 4.0), 0.0);
        for (p, dof) in [
            (0.0, 3.0),
            (1.0, 3.0),
            (f64::NAN, 3.0),
            (0.9, 0.0),
            (0.9, -2.0),
            (0.9, f64::NAN),
        ] {
            assert!(student_t_quantile(p, dof).is_nan());
        }
    }

    #[test]
    fn noise_free_load_test_recovers_kc() {
        // Displacements from the forward model inverted to round-off: the closed-form fit must
        // give K_c back to 1e-9 relative (the bisection's 1e-16 in δ, times 1.5, is far below).
        let fit = fit_stiffness(&load_test(0.0, 1)).unwrap();
        let rel = fit.contact_stiffness_n_per_m1_5 / KC - 1.0;
        eprintln!(
            "noise-free: K_c = {:.10e} (rel {rel:.2e}), rms {:.2e} N",
            fit.contact_stiffness_n_per_m1_5, fit.rms_residual_n
        );
        assert!(rel.abs() < 1e-9, "{fit:?}");
        assert!(fit.rms_residual_n < 1e-9 * 2700.0);
        assert_eq!(fit.points, 10);
        assert_eq!(fit.clearance_ci95, None);
        assert_eq!(fit.radial_clearance_m, CLEARANCE);
    }

    #[test]
    fn noisy_load_test_recovers_kc_within_one_percent() {
        // 1 % multiplicative Gaussian noise on the recorded loads (fixed seed). The estimate's
        // standard error is ~0.4 % (0.5 % per point on (F+W)/2, 10 points weighted towards the
        // high loads), so 1 % is a > 2σ bound; the 95 % interval must contain the truth.
        let spec = load_test(0.01, 0x5eed_2024);
        let fit = fit_stiffness(&spec).unwrap();
        let k = fit.contact_stiffness_n_per_m1_5;
        eprintln!(
            "noisy: K_c = {k:.5e} (rel {:.3e}), ci95 [{:.5e}, {:.5e}], rms {:.3} N, K_rr {:.4e} N/m at {:.1} N",
            k / KC - 1.0, fit.ci95[0], fit.ci95[1], fit.rms_residual_n, fit.radial_stiffness_n_per_m, fit.radial_stiffness_load_n
        );
        assert!((k / KC - 1.0).abs() < 0.01, "{fit:?}");
        assert!(fit.ci95[0] < KC && KC < fit.ci95[1], "{fit:?}");
        // The residuals are the forces the brief defines: recompute one independently.
        let p = spec.measurements[4];
        let r = k * load_zone_function(p.displacement_m, 1e-6, PI / 4.0) - 0.5 * (p.load_n + WR);
        assert!((fit.residuals[4] - r).abs() < 1e-9 * 1500.0);
        let rms = (fit.residuals.iter().map(|v| v * v).sum::<f64>() / 10.0).sqrt();
        assert!((fit.rms_residual_n - rms).abs() < 1e-12 * rms);
        // E22 at the mean load per bearing, mean((F + W)/2).
        let mean: f64 = spec
            .measurements
            .iter()
            .map(|p| 0.5 * (p.load_n + WR))
            .sum::<f64>()
            / 10.0;
        assert!((fit.radial_stiffness_load_n - mean).abs() < 1e-9 * mean);
    }

    #[test]
    fn ci_coverage_over_many_seeds() {
        // The interval's honesty, not one lucky seed. With additive noise of constant size on
        // the loads (the assumption behind "standard error from the residual variance") the
        // truth must fall inside in 95 % ± 3σ of binomial scatter over 400 tests
        // (σ = √(0.95·0.05/400) = 1.1 %): 91.7 %..98.3 %.
        let coverage = |multiplicative: bool| {
            let inside = (1..=400u64)
                .filter(|seed| {
                    let spec = if multiplicative {
                        load_test(0.01, seed * 7919)
                    } else {
                        load_test_additive(20.0, seed * 7919)
                    };
                    let fit = fit_stiffness(&spec).unwrap();
                    fit.ci95[0] < KC && KC < fit.ci95[1]
                })
                .count();
            inside as f64 / 400.0
        };
        let additive = coverage(false);
        let multiplicative = coverage(true);
        eprintln!("CI coverage over 400 seeds: additive {additive:.4}, 1 % multiplicative {multiplicative:.4}");
        assert!((0.917..=0.983).contains(&additive), "{additive}");
        // Multiplicative noise is heteroscedastic: the pooled residual variance under-weights
        // the noisier high loads, which also dominate K_c, so the interval under-covers
        // (measured 86 %). Pinned loosely so that a regression shows; documented on the fit.
        assert!((0.80..=0.95).contains(&multiplicative), "{multiplicative}");
    }

    #[test]
    fn clearance_fit_recovers_both_on_noise_free_data() {
        // Started from a wrong clearance (0.5 µm instead of 2 µm): LM must land on the exact
        // parameters. The problem is well conditioned enough for 1e-7 relative on both (the
        // displacements are exact to ~1e-16, the clearance effect is ~10 % of δ_r).
        let mut spec = load_test(0.0, 1);
        spec.fit_clearance = true;
        spec.radial_clearance_m = 0.5e-6;
        let fit = fit_stiffness(&spec).unwrap();
        eprintln!(
            "clearance fit: K_c {:.10e}, clearance {:.10e} m, ci {:?}",
            fit.contact_stiffness_n_per_m1_5, fit.radial_clearance_m, fit.clearance_ci95
        );
        assert!(
            (fit.contact_stiffness_n_per_m1_5 / KC - 1.0).abs() < 1e-7,
            "{fit:?}"
        );
        assert!(
            (fit.radial_clearance_m / CLEARANCE - 1.0).abs() < 1e-7,
            "{fit:?}"
        );
        let ci = fit.clearance_ci95.unwrap();
        assert!(ci[0] <= fit.radial_clearance_m && fit.radial_clearance_m <= ci[1]);

        // With 1 % noise both intervals contain the truth (the clearance one is wide: the
        // clearance is a small effect at these loads).
        let mut spec = load_test(0.01, 0x5eed_2024);
        spec.fit_clearance = true;
        let fit = fit_stiffness(&spec).unwrap();
        let ci = fit.clearance_ci95.unwrap();
        eprintln!(
            "noisy clearance fit: K_c {:.5e} ci {:?}; clearance {:.4e} ci {:?}",
            fit.contact_stiffness_n_per_m1_5, fit.ci95, fit.radial_clearance_m, ci
        );
        assert!(fit.ci95[0] < KC && KC < fit.ci95[1], "{fit:?}");
        assert!(ci[0] < CLEARANCE && CLEARANCE < ci[1], "{fit:?}");
    }

    #[test]
    fn empirical_radial_stiffness_units_and_palmgren_derivation() {
        // Independent check of the N/mm reading: E22 must equal the tangent 3F/(2δ_r) of the
        // Harris/Palmgren deflection δ_r = 4.36e-4 Q^{2/3} d^{-1/3} / cos β [mm], Q = 5F/(Z cos β),
        // whose constant is 1176.6 against E22's rounded 1170: 0.6 % apart, so 1 %.
        for (f, z, d, beta) in [(215.7463, 3u32, 0.02202, 0.0), (2000.0, 8, 0.01, 0.2)] {
            let q = 5.0 * f / (f64::from(z) * f64::cos(beta));
            let delta_mm = 4.36e-4 * q.powf(2.0 / 3.0) / (d * 1e3f64).cbrt() / f64::cos(beta);
            let tangent = 1.5 * f / (delta_mm * 1e-3);
            let k = empirical_radial_stiffness(f, z, d, beta);
            assert!((k / tangent - 1.0).abs() < 0.01, "{k} vs {tangent}");
        }
        // At the study's 215.7 N per bearing: 4.09e7 N/m, the order of MODEL.md's vertical
        // ≈ 5.0e7 N/m; hand value 1170·(215.7463·9·22.02)^{1/3}·1e3.
        let k = empirical_radial_stiffness(215.7463, 3, 0.02202, 0.0);
        let hand = 1170.0 * (215.7463f64 * 9.0 * 22.02).cbrt() * 1e3;
        assert!((k - hand).abs() < 1e-9 * hand);
        assert!((k - 4.09e7).abs() < 0.01e7, "{k}");
    }

    #[test]
    fn stiffness_bad_input_names_the_field() {
        let ok = load_test(0.0, 1);
        let err = |s: &StiffnessFitSpec| fit_stiffness(s).unwrap_err();
        let mut s = ok.clone();
        s.measurements.truncate(1);
        let e = err(&s);
        assert_eq!(e.field(), Some("measurements"));
        assert!(e.to_string().contains("at least 2 points, got 1"), "{e}");
        let mut s = ok.clone();
        s.measurements.truncate(2);
        s.fit_clearance = true;
        assert!(
            err(&s).to_string().contains("at least 3 points"),
            "{}",
            err(&s)
        );
        let mut s = ok.clone();
        s.measurements[3].load_n = -1.0;
        let e = err(&s);
        assert_eq!(e.field(), Some("measurements[3].load_n"));
        assert!(e.to_string().contains("must be >= 0, got -1"), "{e}");
        let mut s = ok.clone();
        s.measurements[7].displacement_m = f64::NAN;
        assert_eq!(err(&s).field(), Some("measurements[7].displacement_m"));
        let mut s = ok.clone();
        s.measurements[0].load_n = f64::INFINITY;
        assert_eq!(err(&s).field(), Some("measurements[0].load_n"));
        // Every point inside the clearance.
        let mut s = ok.clone();
        for p in &mut s.measurements {
            p.displacement_m = 0.9e-6;
        }
        let e = err(&s);
        assert_eq!(e.field(), Some("measurements"));
        assert!(e.to_string().contains("inside the clearance"), "{e}");
        // No load at all.
        let mut s = ok.clone();
        s.rotor_weight_n = 0.0;
        for p in &mut s.measurements {
            p.load_n = 0.0;
        }
        assert_eq!(err(&s).field(), Some("measurements"));
        // Clearance fit with a single distinct displacement cannot separate K_c and δ0.
        let mut s = ok.clone();
        s.fit_clearance = true;
        for p in &mut s.measurements {
            p.displacement_m = 2e-5;
            p.load_n = 1000.0;
        }
        assert_eq!(err(&s).field(), Some("measurements"));
        type Edit = fn(&mut StiffnessFitSpec);
        let cases: [(&str, Edit); 7] = [
            ("radial_clearance_m", |s| s.radial_clearance_m = -1e-6),
            ("rotor_weight_n", |s| s.rotor_weight_n = f64::NAN),
            ("space_angle_rad", |s| s.space_angle_rad = PI / 2.0),
            ("space_angle_rad", |s| s.space_angle_rad = 0.0),
            ("balls_in_contact", |s| s.balls_in_contact = 0),
            ("ball_diameter_m", |s| s.ball_diameter_m = 0.0),
            ("contact_angle_rad", |s| s.contact_angle_rad = -0.1),
        ];
        for (field, f) in cases {
            let mut s = ok.clone();
            f(&mut s);
            assert_eq!(err(&s).field(), Some(field));
        }
    }

    const M: f64 = 22.0;
    const C_TRUE: f64 = 200.0;

    /// `x(t) = A e^{−σt} cos(ω_d t)` with σ = c/(2M), ω_n = 2π·150 Hz, at 16384 Hz for 1 s, plus
    /// `noise·A·N(0,1)`.
    fn decay(noise: f64, seed: u64) -> (DecayFitSpec, f64, f64) {
        let sigma = C_TRUE / (2.0 * M);
        let wn = 2.0 * PI * 150.0;
        let wd = (wn * wn - sigma * sigma).sqrt();
        let mut rng = Gauss::new(seed);
        let n = 16384;
        let a = 5e-6;
        let time_s: Vec<f64> = (0..n).map(|i| i as f64 / 16384.0).collect();
        let displacement_m = time_s
            .iter()
            .map(|t| a * (-sigma * t).exp() * (wd * t).cos() + noise * a * rng.normal())
            .collect();
        (
            DecayFitSpec {
                time_s,
                displacement_m,
                mass_kg: M,
            },
            wd,
            sigma / wn,
        )
    }

    #[test]
    fn decay_fit_recovers_damping() {
        // Noise-free: the peaks of A e^{−σt} cos(ω_d t) are exactly T_d apart and their heights
        // exactly e^{−σ T_d} apart (the phase shift of the peaks is the same for all), so the
        // only error is the peak interpolation's: the least-squares parabola over ±6 samples
        // (±20° of the 109-sample cycle) misses the cosine's quartic term by ≈ 5e-5, nearly the
        // same at every peak (a constant factor, which cancels in the slope); what varies with
        // the sub-sample phase is ~3e-6 (the rms of the ln residuals) and acts like noise.
        // Hence 1e-4 on c and ζ (far inside the brief's 2 %), 1e-6 relative on ω_d, and the
        // interval (about as wide as that scatter) must contain the truth.
        let (spec, wd, zeta) = decay(0.0, 0);
        let fit = fit_decay(&spec).unwrap();
        eprintln!(
            "decay: c = {:.6} (ci {:?}), f_d = {:.6} Hz (true {:.6}), zeta {:.6e} (true {:.6e}), {} peaks, rms ln {:.2e}",
            fit.damping_n_s_per_m, fit.ci95, fit.damped_frequency_hz, wd / (2.0 * PI), fit.damping_ratio, zeta, fit.peaks, fit.rms_log_residual
        );
        assert!(
            (fit.damping_n_s_per_m / C_TRUE - 1.0).abs() < 1e-4,
            "{fit:?}"
        );
        assert!(fit.ci95[0] <= C_TRUE && C_TRUE <= fit.ci95[1], "{fit:?}");
        assert!(
            (fit.damped_frequency_hz / (wd / (2.0 * PI)) - 1.0).abs() < 1e-6,
            "{fit:?}"
        );
        assert!((fit.damping_ratio / zeta - 1.0).abs() < 1e-4, "{fit:?}");
        assert!((fit.decay_rate_per_s - C_TRUE / (2.0 * M)).abs() < 1e-4 * C_TRUE / (2.0 * M));
        // 150 cycles in 1 s; the first (cut at t = 0) and possibly the last are dropped.
        assert!((148..=150).contains(&fit.peaks), "{}", fit.peaks);

        // Noise of 1e-4 of the initial amplitude (1 % of the last peaks): the estimate stays
        // within 2 % and the interval contains the truth.
        let (spec, _, _) = decay(1e-4, 99);
        let fit = fit_decay(&spec).unwrap();
        eprintln!(
            "noisy decay: c = {:.4} ci {:?}, {} peaks",
            fit.damping_n_s_per_m, fit.ci95, fit.peaks
        );
        assert!(
            (fit.damping_n_s_per_m / C_TRUE - 1.0).abs() < 0.02,
            "{fit:?}"
        );
        assert!(fit.ci95[0] < C_TRUE && C_TRUE < fit.ci95[1], "{fit:?}");
    }

    #[test]
    fn decay_ci_coverage_over_many_seeds() {
        // As for K_c: with noise of 1e-4 of the initial amplitude the interval must contain the
        // truth in 95 % ± 3σ of 200 tests (σ = 1.5 %): 90.4 %..99.6 %.
        let inside = (1..=200u64)
            .filter(|seed| {
                let fit = fit_decay(&decay(1e-4, seed * 104_729).0).unwrap();
                fit.ci95[0] < C_TRUE && C_TRUE < fit.ci95[1]
            })
            .count();
        let cover = inside as f64 / 200.0;
        eprintln!("decay CI coverage over 200 seeds: {cover:.3}");
        assert!((0.904..=0.996).contains(&cover), "{cover}");
    }

    #[test]
    fn decay_bad_input_names_the_field() {
        let (ok, _, _) = decay(0.0, 0);
        let err = |s: &DecayFitSpec| fit_decay(s).unwrap_err();
        let e = err(&DecayFitSpec {
            time_s: vec![],
            displacement_m: vec![],
            mass_kg: M,
        });
        assert_eq!(e.field(), Some("time_s"));
        let mut s = ok.clone();
        s.displacement_m.pop();
        let e = err(&s);
        assert_eq!(e.field(), Some("displacement_m"));
        assert!(
            e.to_string()
                .contains("same length as time_s (16384), got 16383"),
            "{e}"
        );
        let mut s = ok.clone();
        s.time_s[10] = s.time_s[9];
        let e = err(&s);
        assert_eq!(e.field(), Some("time_s"));
        assert!(e.to_string().contains("strictly increasing"), "{e}");
        let mut s = ok.clone();
        s.time_s[3] = f64::NAN;
        assert_eq!(err(&s).field(), Some("time_s"));
        let mut s = ok.clone();
        s.displacement_m[3] = f64::NEG_INFINITY;
        assert_eq!(err(&s).field(), Some("displacement_m"));
        for m in [0.0, -1.0, f64::NAN] {
            let mut s = ok.clone();
            s.mass_kg = m;
            assert_eq!(err(&s).field(), Some("mass_kg"));
        }
        // Two cycles only: too few complete peaks.
        let mut s = ok.clone();
        s.time_s.truncate(250);
        s.displacement_m.truncate(250);
        let e = err(&s);
        assert_eq!(e.field(), Some("displacement_m"));
        assert!(e.to_string().contains("at least 3"), "{e}");
        // No oscillation at all.
        let s = DecayFitSpec {
            time_s: vec![0.0, 1.0, 2.0, 3.0],
            displacement_m: vec![1.0; 4],
            mass_kg: M,
        };
        assert_eq!(err(&s).field(), Some("displacement_m"));
    }
}
