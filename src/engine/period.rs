//! Period-ν orbits (MODEL.md E30): HB with the fundamental `Ω/ν`, and the branch switch at a
//! period doubling.
//!
//! A period-ν orbit is solved by the ordinary HB ([`super::hb::Hb`]) on the system
//! [`Nondim::with_period`] returns: time `s = Ωt/ν`, the balls advancing `ν·2π/Nb` per period,
//! `ζ, κ, w, k̄` scaled by `ν, ν², ν², ν²`. Its monodromy over one period of `s` is the
//! period-ν map's (ν VC periods), whose eigenvalues are the multipliers of the period-ν orbit.
//!
//! At a period doubling (a multiplier of the period-ν orbit through −1) the period-2ν orbit is
//! started from the period-ν orbit pushed along the Floquet eigenvector of that multiplier, a
//! short time integration of the period-2ν map from there (the unstable direction carries the
//! state onto the doubled orbit), and HB Newton at `Ω/2ν` with twice the harmonics and samples
//! of the parent. A period-2ν orbit whose harmonics of odd order (the `VC/2ν`, `3VC/2ν`, … of
//! [`subharmonic_amplitude`]) vanish is the parent itself embedded ([`embed`]) — where the
//! doubled branch merges back — and is not accepted as a doubled orbit.

use super::hb::{Hb, NewtonOptions};
use super::model::{Nondim, MAX_HARMONICS, MAX_PERIOD, MAX_SAMPLES};
use super::rk::{self, RkOptions};
use super::solve::{stability_from_monodromy, state_at_zero, Stability};
use nalgebra::{Matrix4, Vector4};

/// The half-harmonic amplitude (relative to `1 + ` the largest harmonic amplitude) below which a
/// period-2ν orbit is its parent embedded: HB converges to 1e-12 relative, so a genuine doubled
/// orbit's odd harmonics are many orders above it even a few rpm from the bifurcation (they grow
/// like the square root of the distance to it).
pub const MERGED_RELATIVE: f64 = 1e-6;

/// A period-`factor·ν` coefficient vector (`factor·k` harmonics) of the period-ν orbit `z`
/// (`k` harmonics): harmonic `h` of `Ω/ν` is harmonic `factor·h` of `Ω/(factor·ν)`, the others
/// are zero. It solves the period-`factor·ν` HB exactly when `z` solves the period-ν one.
pub fn embed(z: &[f64], k: usize, factor: usize) -> Vec<f64> {
    let (per, k2) = (2 * k + 1, factor * k);
    let per2 = 2 * k2 + 1;
    let mut out = vec![0.0; 2 * per2];
    for d in 0..2 {
        out[d * per2] = z[d * per];
        for h in 1..=k {
            out[d * per2 + 2 * factor * h - 1] = z[d * per + 2 * h - 1];
            out[d * per2 + 2 * factor * h] = z[d * per + 2 * h];
        }
    }
    out
}

/// The largest amplitude of the harmonics of `z` (`k` harmonics) whose order is not a multiple
/// of `factor`, and the largest amplitude of all: for `factor = 2` on a period-2ν orbit, the
/// half-harmonics `VC/2ν, 3VC/2ν, …` that a period-ν orbit does not have.
pub fn subharmonic_amplitude(z: &[f64], k: usize, factor: usize) -> (f64, f64) {
    let per = 2 * k + 1;
    let (mut sub, mut all) = (0.0f64, 0.0f64);
    for d in 0..2 {
        for h in 1..=k {
            let a = z[d * per + 2 * h - 1].hypot(z[d * per + 2 * h]);
            all = all.max(a);
            if !h.is_multiple_of(factor) {
                sub = sub.max(a);
            }
        }
    }
    (sub, all)
}

/// Whether the period-2ν orbit `z` (`k` harmonics) is its period-ν parent embedded (its odd
/// harmonics below [`MERGED_RELATIVE`]).
pub fn is_merged(z: &[f64], k: usize) -> bool {
    let (sub, all) = subharmonic_amplitude(z, k, 2);
    sub <= MERGED_RELATIVE * (1.0 + all)
}

/// The real eigenvector of `m` for its real eigenvalue `lambda` (the null vector of
/// `m − λI`: the right-singular vector of its smallest singular value), unit length.
pub fn floquet_eigenvector(m: &Matrix4<f64>, lambda: f64) -> Option<Vector4<f64>> {
    let a = m - Matrix4::identity() * lambda;
    let svd = a.svd(false, true);
    let vt = svd.v_t?;
    let (i, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let v: Vector4<f64> = vt.row(i).transpose();
    let n = v.norm();
    (n.is_finite() && n > 0.0).then(|| v / n)
}

/// A period-2ν orbit found from its period-ν parent.
#[derive(Debug, Clone, PartialEq)]
pub struct Doubled {
    /// HB coefficients, `k` harmonics of `Ω/2ν`.
    pub z: Vec<f64>,
    /// Newton iterations of the final solve.
    pub iterations: usize,
    /// Its residual norm.
    pub residual_norm: f64,
    /// Multipliers of the period-2ν map.
    pub stability: Option<Stability>,
    /// The HB truncation estimate of the orbit.
    pub truncation_estimate: Option<f64>,
    /// Periods of the period-2ν map integrated to reach it (0: Newton from a guess).
    pub periods_integrated: usize,
}

/// Periods of the period-2ν map the start integrates at most (each is 2ν VC periods). Starting
/// a distance 1e-2 from the parent along a direction with multiplier `λ ≈ −1.1` per parent
/// period, `λ² ≈ 1.2` per doubled period, the departure to O(1) takes ~40 periods; the approach
/// to the doubled orbit with multipliers ≈ 0.9 to within Newton's basin ~100 more.
pub const DOUBLING_PERIODS: usize = 400;

/// HB on the period-2ν system `hb` (built on `parent.with_period(2)`, `2k` harmonics) from
/// `guess`; the orbit with its stability, or `None` when Newton fails or the orbit is the
/// parent (merged, [`is_merged`]).
pub fn solve_doubled(hb: &mut Hb, guess: &[f64], opts: &NewtonOptions) -> Option<Doubled> {
    let o = hb.newton(guess, opts);
    finish_doubled(hb, o)
}

/// Newton iterations a trial of [`double_from_parent`] gets before it must show progress.
/// Newton from a transient's projection that lands converges in 5–8 iterations at every level
/// (ν = 2…16, K = 16…128, the defective sweep's 1070–1100 rpm cascade); the failing tries there
/// ran 23–50 iterations (stagnating or at the cap) with their residual only 25× lower, each
/// iteration an LU of up to 514×514. A trial that has not converged after 12 goes on only if
/// it has cut its residual by [`TRIAL_PROGRESS`]; otherwise the integration goes on and the
/// next trial starts from a state 20 periods further along.
pub const TRIAL_ITERATIONS: usize = 12;

/// The residual reduction (final / start) after [`TRIAL_ITERATIONS`] that lets a trial run to
/// the full iteration cap: three orders, where a converging Newton is in its fast phase and a
/// failing one in its slow globalised descent.
pub const TRIAL_PROGRESS: f64 = 1e-3;

/// [`solve_doubled`] as a trial of the start from the parent: at most [`TRIAL_ITERATIONS`]
/// Newton iterations, then the rest of `opts.max_iterations` only when the residual fell by
/// [`TRIAL_PROGRESS`].
pub fn try_doubled(hb: &mut Hb, guess: &[f64], opts: &NewtonOptions) -> Option<Doubled> {
    if opts.max_iterations <= TRIAL_ITERATIONS {
        return solve_doubled(hb, guess, opts);
    }
    let r0 = hb.residual_norm(guess);
    let first = NewtonOptions {
        tolerance: opts.tolerance,
        max_iterations: TRIAL_ITERATIONS,
    };
    let o = hb.newton(guess, &first);
    if o.converged() {
        return finish_doubled(hb, o);
    }
    // False for a non-finite residual too.
    let progressed = o.residual_norm <= TRIAL_PROGRESS * r0;
    if o.termination != super::hb::Termination::MaxIterations || !progressed {
        return None;
    }
    let rest = NewtonOptions {
        tolerance: opts.tolerance,
        max_iterations: opts.max_iterations - o.iterations,
    };
    let mut o2 = hb.newton(&o.z, &rest);
    o2.iterations += o.iterations;
    finish_doubled(hb, o2)
}

/// The doubled orbit of a Newton outcome on the period-2ν problem `hb`, with its stability;
/// `None` when Newton failed or the orbit is the parent embedded.
fn finish_doubled(hb: &mut Hb, o: super::hb::NewtonOutcome) -> Option<Doubled> {
    if !o.converged() || is_merged(&o.z, hb.harmonics()) {
        return None;
    }
    let stability = stability_from_monodromy(&hb.monodromy(&o.z));
    let truncation_estimate = hb.last_truncation_estimate();
    Some(Doubled {
        z: o.z,
        iterations: o.iterations,
        residual_norm: o.residual_norm,
        stability,
        truncation_estimate,
        periods_integrated: 0,
    })
}

/// The period-2ν orbit born where the period-ν orbit `z` (`k` harmonics, system `nd`) lost
/// stability through −1 (`lambda`, the real multiplier below −1, of monodromy `m`): the
/// start along the eigenvector, up to [`DOUBLING_PERIODS`] periods of the doubled map, then
/// [`try_doubled`] on `hb` (the period-2ν problem, `2k` harmonics). Tried every 20 periods
/// from the last period's projection; accepted once Newton converges on a non-merged orbit.
pub fn double_from_parent(
    nd: &Nondim,
    z: &[f64],
    k: usize,
    m: &Matrix4<f64>,
    lambda: f64,
    hb: &mut Hb,
    opts: &NewtonOptions,
) -> Option<Doubled> {
    if nd.period * 2 > MAX_PERIOD {
        return None;
    }
    let nd2 = nd.with_period(2);
    let k2 = hb.harmonics();
    let n_out = (4 * k2 + 2).max(256);
    let v = floquet_eigenvector(m, lambda)?;
    let mut st = state_at_zero(z, k);
    // 1e-2 (units of L) along the unstable direction: far above the integrator's error, far
    // inside the region where the linearisation holds (the doubled orbits' half-harmonics are
    // O(0.1–10)), and large enough that a multiplier barely beyond −1 leaves within the budget.
    let size = v
        .iter()
        .take(2)
        .fold(0.0f64, |a, b| a.max(b.abs()))
        .max(1e-3);
    for i in 0..4 {
        st[i] += 1e-2 * v[i] / size;
    }
    // Velocities per unit of the doubled time s₂ = s/2 are twice the parent's.
    st[2] *= 2.0;
    st[3] *= 2.0;
    let mut it = rk::Integrator::new(
        &nd2,
        RkOptions {
            rtol: 1e-8,
            atol: 1e-10,
        },
    );
    let mut y = [0.0; 20];
    y[..4].copy_from_slice(&st);
    let mut periods = 0;
    while periods < DOUBLING_PERIODS {
        for _ in 0..20 {
            it.period(&mut y, 4, None)?;
        }
        periods += 20;
        if super::cancel::requested() {
            return None;
        }
        let mut probe = y;
        let samples = it.period(&mut probe, 4, Some(n_out))?;
        let xs: Vec<f64> = samples.iter().map(|q| q[0]).collect();
        let ys: Vec<f64> = samples.iter().map(|q| q[1]).collect();
        let mut proj = super::hb::project(&xs, k2);
        proj.extend(super::hb::project(&ys, k2));
        if let Some(mut d) = try_doubled(hb, &proj, opts) {
            d.periods_integrated = periods;
            return Some(d);
        }
    }
    None
}

/// The harmonics and samples of the period-2ν problem of a period-ν one with `k`, `n`: both
/// doubled (the same resolution per VC period), `None` beyond the engine's limits.
pub fn doubled_size(k: usize, n: usize) -> Option<(usize, usize)> {
    let (k2, n2) = (2 * k, 2 * n);
    (k2 <= MAX_HARMONICS && n2 <= MAX_SAMPLES).then_some((k2, n2))
}

/// Labels harmonic `h` of a period-`nu` orbit's fundamental `VC/ν` when it is not a harmonic of
/// VC: `VC/2`, `3VC/2`, `VC/3`, `2VC/3`, … (the fraction reduced); `None` for `h` a multiple of
/// `nu` (those are `(h/ν)·VC`, labelled like a period-1 line).
pub fn fractional_label(h: usize, nu: usize) -> Option<String> {
    if nu <= 1 || h.is_multiple_of(nu) {
        return None;
    }
    let g = gcd(h, nu);
    let (p, q) = (h / g, nu / g);
    Some(if p == 1 {
        format!("VC/{q}")
    } else {
        format!("{p}VC/{q}")
    })
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fractional_labels_are_reduced() {
        assert_eq!(fractional_label(1, 2).as_deref(), Some("VC/2"));
        assert_eq!(fractional_label(3, 2).as_deref(), Some("3VC/2"));
        assert_eq!(fractional_label(2, 2), None);
        assert_eq!(fractional_label(1, 3).as_deref(), Some("VC/3"));
        assert_eq!(fractional_label(2, 4).as_deref(), Some("VC/2"));
        assert_eq!(fractional_label(6, 4).as_deref(), Some("3VC/2"));
        assert_eq!(fractional_label(5, 1), None);
    }

    #[test]
    fn the_eigenvector_solves_the_eigenproblem() {
        let m = Matrix4::new(
            -1.2, 0.3, 0.0, 0.1, 0.2, 0.5, 0.1, 0.0, 0.0, 0.1, 0.3, 0.2, 0.1, 0.0, 0.2, 0.4,
        );
        let ev = rk::floquet_multipliers(&m).unwrap();
        let lam = ev.iter().find(|c| c.re < -1.0).unwrap().re;
        let v = floquet_eigenvector(&m, lam).unwrap();
        assert!((m * v - v * lam).norm() < 1e-12);
    }
}
