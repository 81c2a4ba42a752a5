//! Harmonic balance with alternating frequency/time (HB-AFT), MODEL.md E12–E16, and its
//! safeguarded Newton–Raphson.
//!
//! Unknowns: per direction (X then Y) `[a0, a1, b1, …, aK, bK]` in
//! `X(s) = a0 + Σ_k (a_k cos ks + b_k sin ks)`, `s = Ωt` (E13; note the **plus** sign of the
//! sine terms — the study prints `… − b sin`). The residual E15 is, for each direction and
//! coefficient, `(X'' + ζX' + f_X + k̄X)` projected onto the basis, with the load `+w` on the
//! Y mean. Forces come from the AFT (E14): one complex inverse FFT of `X + iY` gives both time
//! signals, one forward FFT of `f_x + i f_y` both force spectra.
//!
//! The Jacobian (E16) is exact: the force block for stiffness `g(s)` between basis functions
//! `φ_p` and `φ_q` is `P_p[g φ_q]`, and products of cosines and sines reduce to harmonics `k ± l`
//! of `g` — so three FFTs of the stiffness (E19) up to harmonic `2K` assemble it in `O(K²)`.

mod dft;
pub(crate) mod lu;
mod monodromy;
mod pool;

use super::contact::{Grid, Samples};
use super::model::Nondim;
use dft::{Pruned, R};
use lu::Lu;
use monodromy::monodromy_product;
use nalgebra::DMatrix;
use pool::take_buffers;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

type C64 = Complex<f64>;

/// Why Newton stopped (argmin-style explicit termination).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The residual reached the tolerance.
    Converged,
    /// The iteration cap was reached first.
    MaxIterations,
    /// The Jacobian could not be factorised.
    Singular,
    /// The iterate became non-finite or grew without bound.
    Diverged,
    /// No step along the Newton direction reduced the residual.
    Stagnated,
}

impl Termination {
    /// Stable lower-case name for the API.
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::MaxIterations => "max_iterations",
            Termination::Singular => "singular",
            Termination::Diverged => "diverged",
            Termination::Stagnated => "stagnated",
        }
    }
}

/// Newton's stopping rule and cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Stop at `‖R‖₂ ≤ tolerance · max(1, w)`.
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iterations: usize,
}

/// The result of a Newton run.
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonOutcome {
    /// Final iterate.
    pub z: Vec<f64>,
    /// Why it stopped.
    pub termination: Termination,
    /// Newton iterations taken (Jacobian factorisations).
    pub iterations: usize,
    /// `‖R(z)‖₂` at the final iterate.
    pub residual_norm: f64,
    /// For a converged run, [`Hb::truncation_estimate`] of the final iterate, from the last
    /// force evaluation (no extra work).
    pub truncation_estimate: Option<f64>,
}

impl NewtonOutcome {
    /// Whether the tolerance was met.
    pub fn converged(&self) -> bool {
        self.termination == Termination::Converged
    }
}

fn plans(n: usize) -> (Arc<dyn Fft<f64>>, Arc<dyn Fft<f64>>) {
    type Plans = (Arc<dyn Fft<f64>>, Arc<dyn Fft<f64>>);
    type Planner = Mutex<(FftPlanner<f64>, HashMap<usize, Plans>)>;
    static CACHE: OnceLock<Planner> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new((FftPlanner::new(), HashMap::new())));
    let mut guard = cache.lock().unwrap_or_else(|e| e.into_inner());
    let (planner, map) = &mut *guard;
    if let Some(p) = map.get(&n) {
        return p.clone();
    }
    let p = (planner.plan_fft_forward(n), planner.plan_fft_inverse(n));
    if map.len() > 64 {
        map.clear();
    }
    map.insert(n, p.clone());
    p
}

/// The largest full-grid residual, relative to the residual scale, from which
/// [`Hb::newton_warm`] runs plain Newton instead of the two-grid one. Set from the study's
/// defective case at 4055 rpm (`benches/solve_profile.rs`, mode `residual`): the solution 10 rpm
/// below starts at 1.7e-3 (3 plain Newton steps from there), 50 rpm below at 8.4e-3,
/// 200 rpm below at 3.3e-2 and the static equilibrium at O(1) (the two-grid start pays there).
pub const WARM_RESIDUAL: f64 = 1e-2;

/// The HB-AFT problem at one speed: `2·(2K+1)` unknowns, `N` samples.
pub struct Hb {
    nd: Nondim,
    k: usize,
    n: usize,
    grid: Grid,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    /// The pruned transforms ([`dft`]) when `N` admits them; else the full ones.
    pruned: Option<Arc<Pruned>>,
    /// The synthesis' input harmonics `Z[0..=K]` and `Z[N−1..=N−K]` (for the pruned inverse).
    spec: Vec<C64>,
    buf: Vec<C64>,
    buf2: Vec<C64>,
    scratch: Vec<C64>,
    x: Vec<f64>,
    y: Vec<f64>,
    out: Samples,
    /// `buf` holds the force FFT and `out` the stiffness of the last `residual(.., true)`
    /// (cleared when the Jacobian assembly reuses `buf`).
    fresh: bool,
    /// The `z` of the last `residual(.., true)` at the current speed (empty when the samples in
    /// `out` are not known to be `z`'s): [`Hb::monodromy`] at that `z` reuses them.
    evaluated: Vec<f64>,
    /// The factorised Jacobian the last converged Newton run held at its end (at one of its
    /// last iterates), for [`Hb::speed_slope`].
    final_lu: Option<Lu>,
}

impl Hb {
    /// Sets up the problem. `harmonics` may be 0 (the period-averaged static problem);
    /// `samples` must exceed `4·harmonics + 1` (validated upstream for user input).
    pub fn new(nd: &Nondim, harmonics: usize, samples: usize) -> Hb {
        assert!(samples > 4 * harmonics + 1, "samples must exceed 4K+1");
        let (fwd, inv) = plans(samples);
        let pruned = Pruned::shared(samples, harmonics);
        let scratch_len = fwd
            .get_inplace_scratch_len()
            .max(inv.get_inplace_scratch_len())
            .max(pruned.as_ref().map_or(0, |p| p.scratch_len()));
        let b = take_buffers(samples, scratch_len);
        Hb {
            nd: *nd,
            k: harmonics,
            n: samples,
            grid: Grid::new(nd, samples),
            fwd,
            inv,
            pruned,
            spec: Vec::new(),
            buf: b.buf,
            buf2: b.buf2,
            scratch: b.scratch,
            x: b.x,
            y: b.y,
            out: b.out,
            fresh: false,
            evaluated: Vec::new(),
            final_lu: None,
        }
    }

    /// Number of unknowns, `2·(2K+1)`.
    pub fn dim(&self) -> usize {
        2 * (2 * self.k + 1)
    }

    /// Harmonics `K`.
    pub fn harmonics(&self) -> usize {
        self.k
    }

    /// The nondimensional parameters.
    pub fn nondim(&self) -> &Nondim {
        &self.nd
    }

    /// Moves the problem to another speed of the same model (`nd` must differ from the
    /// current parameters only in the speed-dependent `ζ, κ, w, k̄, Ω`).
    pub fn set_speed(&mut self, nd: &Nondim) {
        if self.nd != *nd {
            self.evaluated.clear();
        }
        self.nd = *nd;
        self.grid.set_kappa(nd.kappa);
    }

    /// `∂R/∂rpm` at `z` from `z` and its residual `r` at shaft speed `rpm`. With `Ω ∝ rpm`:
    /// `ζ ∝ 1/rpm` and `κ, w, k̄ ∝ 1/rpm²`, so the damping part scales as `−1/rpm` and the
    /// force, load and guide-bar parts as `−2/rpm`; the inertia part does not move.
    pub fn residual_speed_derivative(&self, z: &[f64], r: &[f64], rpm: f64, out: &mut [f64]) {
        let (k, per) = (self.k, 2 * self.k + 1);
        let zeta = self.nd.zeta;
        for d in [0, per] {
            out[d] = -2.0 / rpm * r[d];
            for h in 1..=k {
                let hf = h as f64;
                let (ic, is) = (d + 2 * h - 1, d + 2 * h);
                let (a, b) = (z[ic], z[is]);
                let (mass_c, mass_s) = (-hf * hf * a, -hf * hf * b);
                let (damp_c, damp_s) = (zeta * hf * b, -zeta * hf * a);
                out[ic] = -damp_c / rpm - 2.0 / rpm * (r[ic] - mass_c - damp_c);
                out[is] = -damp_s / rpm - 2.0 / rpm * (r[is] - mass_s - damp_s);
            }
        }
    }

    /// A posteriori truncation estimate of the solution `z`: the amplitude the harmonics
    /// `K+1..=2K` that the ansatz drops would have, from the force harmonics the AFT sees there
    /// and each direction's linear response `1/|k̄_d − h² + iζh|` with its mean contact
    /// stiffness `k̄_d`. Small (≲ 1e-3) where K resolves the orbit; large where a natural
    /// frequency sits above harmonic K (low speeds with a defect) — then raise `harmonics`.
    pub fn truncation_estimate(&mut self, z: &[f64]) -> f64 {
        let mut r = vec![0.0; self.dim()];
        self.residual(z, &mut r, true);
        self.truncation_from_buffers()
    }

    /// The truncation estimate of the orbit last evaluated with its stiffness (by
    /// [`Hb::monodromy`], [`Hb::newton`]'s final step, …), when the buffers still hold it.
    pub fn last_truncation_estimate(&self) -> Option<f64> {
        self.fresh.then(|| self.truncation_from_buffers())
    }

    /// The truncation estimate from the buffers of the last `residual(.., true)`.
    fn truncation_from_buffers(&self) -> f64 {
        let (k, n) = (self.k, self.n);
        let nf = n as f64;
        let kx = sum4(&self.out.kxx[..n]) / nf + self.nd.kbar;
        let ky = sum4(&self.out.kyy[..n]) / nf;
        // self.buf holds the FFT of fx + i fy from the residual evaluation.
        let mut worst = 0.0f64;
        for h in (k + 1)..=(2 * k).min(n / 2 - 1) {
            let g = self.buf[h];
            let gc = self.buf[n - h].conj();
            let fx = 0.5 * (g + gc);
            let fy = (g - gc) * C64::new(0.0, -0.5);
            let hf = h as f64;
            for (f, kd) in [(fx, kx), (fy, ky)] {
                let amp = 2.0 * f.norm() / nf;
                let den = (kd - hf * hf).hypot(self.nd.zeta * hf);
                worst = worst.max(amp / den.max(1e-12));
            }
        }
        worst
    }

    /// The monodromy matrix of the orbit `z` from its own AFT stiffness samples: each sample
    /// holds the local stiffness (E19) over its interval, the variational equation
    /// `Φ' = A(s)Φ`, `A = [[0, I], [−K(s) − k̄e_x e_xᵀ, −ζI]]`, is integrated exactly piece by
    /// piece with a 4th-order Taylor exponential (local error `(h‖A‖)⁵/120 ≈ 1e-12` at
    /// N = 1024). Cheap (no time integration); checked against the RK variational equations in
    /// the tests.
    pub fn monodromy(&mut self, z: &[f64]) -> nalgebra::Matrix4<f64> {
        // The orbit just converged by Newton has its samples (and force FFT) in the buffers
        // already: the same evaluation, bit for bit, is not repeated.
        let same = self.evaluated.len() == z.len()
            && self
                .evaluated
                .iter()
                .zip(z)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if !(self.fresh && same) {
            let mut r = vec![0.0; self.dim()];
            self.residual(z, &mut r, true);
        }
        let h = 2.0 * std::f64::consts::PI / self.n as f64;
        let phi = monodromy_product(&self.out, self.n, h, self.nd.zeta, self.nd.kbar);
        nalgebra::Matrix4::from_fn(|i, j| phi[i][j])
    }

    /// X and Y at the `N` samples of the ansatz `z` (E13 by one inverse FFT).
    pub fn synthesize(&mut self, z: &[f64]) -> (&[f64], &[f64]) {
        let (k, n, per) = (self.k, self.n, 2 * self.k + 1);
        // The buffers stop holding the last residual's evaluation.
        self.evaluated.clear();
        if let Some(p) = &self.pruned {
            // Z = X + iY: Z[h] = ((ax + by) + i(ay − bx))/2, Z[N − h] = ((ax − by) + i(ay + bx))/2.
            self.spec.clear();
            self.spec.push(C64::new(z[0], z[per]));
            for h in 1..=k {
                let (ax, bx) = (z[2 * h - 1], z[2 * h]);
                let (ay, by) = (z[per + 2 * h - 1], z[per + 2 * h]);
                self.spec.push(C64::new(0.5 * (ax + by), 0.5 * (ay - bx)));
            }
            for h in 1..=k {
                let (ax, bx) = (z[2 * h - 1], z[2 * h]);
                let (ay, by) = (z[per + 2 * h - 1], z[per + 2 * h]);
                self.spec.push(C64::new(0.5 * (ax - by), 0.5 * (ay + bx)));
            }
            let (pos, neg) = self.spec.split_at(k + 1);
            p.inverse(&mut self.buf, &mut self.scratch, pos, neg);
            // Decimated order: buf[r·M + j] is sample R·j + r.
            let m = p.m;
            let (x, y) = (&mut self.x[..n], &mut self.y[..n]);
            for (j, (cx, cy)) in x.chunks_exact_mut(R).zip(y.chunks_exact_mut(R)).enumerate() {
                for r in 0..R {
                    let c = self.buf[r * m + j];
                    cx[r] = c.re;
                    cy[r] = c.im;
                }
            }
            return (&self.x, &self.y);
        }
        // Every bin but the 2K + 1 written below is zero.
        self.buf[k + 1..n - k]
            .iter_mut()
            .for_each(|c| *c = C64::default());
        self.buf[0] = C64::new(z[0], z[per]);
        for h in 1..=k {
            let (ax, bx) = (z[2 * h - 1], z[2 * h]);
            let (ay, by) = (z[per + 2 * h - 1], z[per + 2 * h]);
            // X[k] = (a − ib)/2, Y[k] likewise; Z = X + iY.
            self.buf[h] = C64::new(0.5 * (ax + by), 0.5 * (ay - bx));
            self.buf[n - h] = C64::new(0.5 * (ax - by), 0.5 * (ay + bx));
        }
        self.inv
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        for (i, c) in self.buf.iter().enumerate() {
            self.x[i] = c.re;
            self.y[i] = c.im;
        }
        (&self.x, &self.y)
    }

    /// The residual E15 at `z` into `r`; with `jac`, also the exact Jacobian.
    pub fn evaluate(&mut self, z: &[f64], r: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        self.residual(z, r, jac.is_some());
        if let Some(j) = jac {
            self.assemble_jacobian(j);
        }
    }

    /// The residual at `z`; with `stiffness`, also keeps the local stiffness samples for a
    /// following [`Hb::assemble_jacobian`].
    fn residual(&mut self, z: &[f64], r: &mut [f64], stiffness: bool) {
        let (k, n, per) = (self.k, self.n, 2 * self.k + 1);
        let nf = n as f64;
        self.synthesize(z);
        self.grid.eval(&self.x, &self.y, &mut self.out, stiffness);
        self.fresh = stiffness;
        self.evaluated.clear();
        if stiffness {
            self.evaluated.extend_from_slice(z);
        }
        // Forces: FFT of fx + i fy (with the stiffness, up to harmonic 2K for the truncation
        // estimate).
        if let Some(p) = &self.pruned {
            let m = p.m;
            let (fx, fy) = (&self.out.fx[..n], &self.out.fy[..n]);
            for (j, (cx, cy)) in fx.chunks_exact(R).zip(fy.chunks_exact(R)).enumerate() {
                for r in 0..R {
                    self.buf[r * m + j] = C64::new(cx[r], cy[r]);
                }
            }
            let h = if stiffness { 2 * k } else { k };
            p.forward(&mut self.buf, &mut self.scratch, h, true, &mut self.spec);
        } else {
            for i in 0..n {
                self.buf[i] = C64::new(self.out.fx[i], self.out.fy[i]);
            }
            self.fwd
                .process_with_scratch(&mut self.buf, &mut self.scratch);
        }
        let (zeta, kbar) = (self.nd.zeta, self.nd.kbar);
        for h in 0..=k {
            let g = self.buf[h];
            let gc = if h == 0 {
                g.conj()
            } else {
                self.buf[n - h].conj()
            };
            let fxk = 0.5 * (g + gc);
            let fyk = (g - gc) * C64::new(0.0, -0.5);
            if h == 0 {
                r[0] = fxk.re / nf + kbar * z[0];
                r[per] = fyk.re / nf + self.nd.load;
                continue;
            }
            let hf = h as f64;
            let (ic, is) = (2 * h - 1, 2 * h);
            for (d, f, kb) in [(0, fxk, kbar), (per, fyk, 0.0)] {
                let (a, b) = (z[d + ic], z[d + is]);
                r[d + ic] = 2.0 * f.re / nf + (kb - hf * hf) * a + zeta * hf * b;
                r[d + is] = -2.0 * f.im / nf + (kb - hf * hf) * b - zeta * hf * a;
            }
        }
    }

    /// The exact Jacobian from the stiffness samples of the last `residual(.., true)`.
    fn assemble_jacobian(&mut self, j: &mut DMatrix<f64>) {
        self.fresh = false;
        let (k, n, per) = (self.k, self.n, 2 * self.k + 1);
        let nf = n as f64;
        let (zeta, kbar) = (self.nd.zeta, self.nd.kbar);
        // Stiffness harmonics C_m = mean(g cos ms), S_m = mean(g sin ms), m = 0..=2K.
        if let Some(p) = &self.pruned {
            let m = p.m;
            let (kxx, kyy, kxy) = (&self.out.kxx[..n], &self.out.kyy[..n], &self.out.kxy[..n]);
            let rows = kxx
                .chunks_exact(R)
                .zip(kyy.chunks_exact(R))
                .zip(kxy.chunks_exact(R));
            for (j, ((a, b), c)) in rows.enumerate() {
                for r in 0..R {
                    self.buf[r * m + j] = C64::new(a[r], b[r]);
                    self.buf2[r * m + j] = C64::new(c[r], 0.0);
                }
            }
            p.forward(
                &mut self.buf,
                &mut self.scratch,
                2 * k,
                true,
                &mut self.spec,
            );
            p.forward(
                &mut self.buf2,
                &mut self.scratch,
                2 * k,
                false,
                &mut self.spec,
            );
        } else {
            for i in 0..n {
                self.buf[i] = C64::new(self.out.kxx[i], self.out.kyy[i]);
                self.buf2[i] = C64::new(self.out.kxy[i], 0.0);
            }
            self.fwd
                .process_with_scratch(&mut self.buf, &mut self.scratch);
            self.fwd
                .process_with_scratch(&mut self.buf2, &mut self.scratch);
        }
        let m_max = 2 * k;
        let mut cxx = vec![0.0; m_max + 1];
        let mut sxx = vec![0.0; m_max + 1];
        let mut cyy = vec![0.0; m_max + 1];
        let mut syy = vec![0.0; m_max + 1];
        let mut cxy = vec![0.0; m_max + 1];
        let mut sxy = vec![0.0; m_max + 1];
        for m in 0..=m_max {
            let g = self.buf[m];
            let gc = if m == 0 {
                g.conj()
            } else {
                self.buf[n - m].conj()
            };
            let a = 0.5 * (g + gc);
            let b = (g - gc) * C64::new(0.0, -0.5);
            cxx[m] = a.re / nf;
            sxx[m] = -a.im / nf;
            cyy[m] = b.re / nf;
            syy[m] = -b.im / nf;
            cxy[m] = self.buf2[m].re / nf;
            sxy[m] = -self.buf2[m].im / nf;
        }
        let dim = 2 * per;
        let js = j.as_mut_slice();
        let blocks: [(usize, usize, &[f64], &[f64]); 4] = [
            (0, 0, &cxx, &sxx),
            (0, per, &cxy, &sxy),
            (per, 0, &cxy, &sxy),
            (per, per, &cyy, &syy),
        ];
        for (ro, co, cc, ss) in blocks {
            // c(m) = C_|m|, s(m) = sign(m)·S_|m|; rows p = cos k / sin k (weight 2 for k > 0),
            // columns q = cos l / sin l. Column-major: entry (row, col) at col·dim + row.
            for l in 0..=k {
                for kk in 0..=k {
                    let w = if kk == 0 { 1.0 } else { 2.0 };
                    let diff = kk.abs_diff(l);
                    let (c_sum, c_diff) = (cc[kk + l], cc[diff]);
                    let (s_sum, s_diff) = (ss[kk + l], ss[diff]);
                    // sign(k − l)·S_|k−l| (0 at k = l)
                    let s_kl = match kk.cmp(&l) {
                        std::cmp::Ordering::Greater => s_diff,
                        std::cmp::Ordering::Less => -s_diff,
                        std::cmp::Ordering::Equal => 0.0,
                    };
                    let row_c = ro + if kk == 0 { 0 } else { 2 * kk - 1 };
                    let col_c = co + if l == 0 { 0 } else { 2 * l - 1 };
                    js[col_c * dim + row_c] = w * 0.5 * (c_diff + c_sum);
                    if l > 0 {
                        // (cos k, sin l): s(l + k) + s(l − k)
                        js[(col_c + 1) * dim + row_c] = w * 0.5 * (s_sum - s_kl);
                    }
                    if kk > 0 {
                        // (sin k, cos l): s(k + l) + s(k − l)
                        js[col_c * dim + row_c + 1] = w * 0.5 * (s_sum + s_kl);
                        if l > 0 {
                            // (sin k, sin l): c(k − l) − c(k + l)
                            js[(col_c + 1) * dim + row_c + 1] = w * 0.5 * (c_diff - c_sum);
                        }
                    }
                }
            }
        }
        // Linear part: X'' + ζX' (+ k̄X on the X rows).
        for d in [0, per] {
            let kb = if d == 0 { kbar } else { 0.0 };
            j[(d, d)] += kb;
            for h in 1..=k {
                let hf = h as f64;
                let (ic, is) = (d + 2 * h - 1, d + 2 * h);
                j[(ic, ic)] += kb - hf * hf;
                j[(ic, is)] += zeta * hf;
                j[(is, is)] += kb - hf * hf;
                j[(is, ic)] -= zeta * hf;
            }
        }
    }

    /// `‖R(z)‖₂`.
    pub fn residual_norm(&mut self, z: &[f64]) -> f64 {
        let mut r = vec![0.0; self.dim()];
        self.evaluate(z, &mut r, None);
        norm(&r)
    }

    /// Safeguarded Newton–Raphson from `z0` (E16): exact Jacobian, backtracking line search on
    /// `‖R‖₂` (Armijo, halving down to 2⁻²⁰), explicit termination reasons.
    pub fn newton(&mut self, z0: &[f64], opts: &NewtonOptions) -> NewtonOutcome {
        self.newton_seeded(z0, opts, None, None)
    }

    /// The coarse grid of [`Hb::newton_two_grid`]: `N/4` samples when that still exceeds
    /// `max(4K + 1, 63)` (the same harmonics, a quarter of the work per evaluation).
    fn coarse_samples(&self) -> Option<usize> {
        let nc = self.n / 4;
        (self.n.is_multiple_of(4) && nc > (4 * self.k + 1).max(63)).then_some(nc)
    }

    /// [`Hb::newton`] in two grids, for a start far from the solution (a cold or a warm
    /// start): Newton on `N/4` samples first (each evaluation a quarter of the cost), then
    /// chord steps on the full grid with the coarse solution's factorised Jacobian, which
    /// refresh to the full Jacobian as soon as one fails to halve the residual. The answer is
    /// the full grid's, to the same tolerance: the coarse grid only supplies the start and an
    /// approximate Jacobian (its stiffness harmonics up to 2K alias from harmonics near N/4,
    /// a ~1e-3 relative error, so each chord step cuts the residual ~1000-fold). If the coarse
    /// run fails, plain Newton from `z0`. `iterations` counts both grids' steps.
    pub fn newton_two_grid(&mut self, z0: &[f64], opts: &NewtonOptions) -> NewtonOutcome {
        let Some(nc) = self.coarse_samples() else {
            return self.newton(z0, opts);
        };
        let mut coarse = Hb::new(&self.nd, self.k, nc);
        let copts = NewtonOptions {
            tolerance: opts.tolerance.max(1e-10),
            max_iterations: opts.max_iterations,
        };
        let (c, _) = coarse.newton_core(z0, &copts, None, None);
        if !c.converged() || c.iterations >= opts.max_iterations || !coarse.fresh {
            return self.newton(z0, opts);
        }
        // The seed: the coarse Jacobian at `c.z`. (The coarse run's last factorisation, at
        // the iterate before `c.z`, would save an assembly and an LU, but moves the fine
        // iterate by ~1e-11 and with it the ill-conditioned shooting reference of
        // engine_robustness's 10 rpm, 50 µm, 1 mm case.)
        let dim = self.dim();
        let mut jac = DMatrix::<f64>::zeros(dim, dim);
        coarse.assemble_jacobian(&mut jac);
        let mut lu = Lu::default();
        lu.factor(&jac);
        if !lu.is_invertible() {
            return self.newton(z0, opts);
        }
        let fine = NewtonOptions {
            tolerance: opts.tolerance,
            max_iterations: opts.max_iterations - c.iterations,
        };
        let mut o = self.newton_seeded(&c.z, &fine, Some(lu), None);
        o.iterations += c.iterations;
        o
    }

    /// [`Hb::newton`] from a start that may already be near the solution (a warm start from a
    /// neighbouring speed): when the full grid's residual there is at most
    /// [`WARM_RESIDUAL`]·scale, plain Newton from it, reusing that evaluation (a handful of
    /// quadratically converging steps, where the coarse stage would only add its own);
    /// otherwise [`Hb::newton_two_grid`].
    pub fn newton_warm(&mut self, z0: &[f64], opts: &NewtonOptions) -> NewtonOutcome {
        match self.newton_if_near(z0, opts) {
            Some(o) => o,
            None => self.newton_two_grid(z0, opts),
        }
    }

    /// Plain Newton from `z0`, reusing its full-grid evaluation, when `z0` is finite and its
    /// residual is within [`WARM_RESIDUAL`]·scale; `None` (nothing solved) otherwise.
    fn newton_if_near(&mut self, z0: &[f64], opts: &NewtonOptions) -> Option<NewtonOutcome> {
        if z0.len() != self.dim() || z0.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut r = vec![0.0; self.dim()];
        self.residual(z0, &mut r, true);
        (norm(&r) <= WARM_RESIDUAL * self.nd.residual_scale())
            .then(|| self.newton_seeded(z0, opts, None, Some(r)))
    }

    /// [`Hb::newton_warm`] from `predicted` (a neighbour's orbit moved along its speed slope,
    /// [`Hb::speed_slope`]) when its full-grid residual is within [`WARM_RESIDUAL`]·scale,
    /// reusing that evaluation; otherwise [`Hb::newton_warm`] from `plain` (the neighbour's
    /// orbit itself: near a fold the slope is steep and its first-order step overshoots).
    pub fn newton_predicted(
        &mut self,
        predicted: &[f64],
        plain: &[f64],
        opts: &NewtonOptions,
    ) -> NewtonOutcome {
        match self.newton_if_near(predicted, opts) {
            Some(o) => o,
            None => self.newton_warm(plain, opts),
        }
    }

    /// [`Hb::newton`], optionally starting with `seed`, a factorised approximation of the
    /// Jacobian near `z0` (chord steps while each cuts the residual tenfold), and with `r0`,
    /// the residual at `z0` when the buffers hold its evaluation with stiffness.
    fn newton_seeded(
        &mut self,
        z0: &[f64],
        opts: &NewtonOptions,
        seed: Option<Lu>,
        r0: Option<Vec<f64>>,
    ) -> NewtonOutcome {
        let (o, lu) = self.newton_core(z0, opts, seed, r0);
        self.final_lu = lu;
        o
    }

    /// `dz/drpm` at the orbit `z` the last Newton run converged to at speed `rpm` (the
    /// implicit function theorem on `R(z, rpm) = 0`: `J·dz = −∂R/∂rpm·drpm`), from the
    /// factorisation that run held at its end: the Jacobian at one of its last iterates, or
    /// after a two-grid start the coarse grid's (~1e-3 relative aliasing), so the slope is good
    /// to ~1e-4 – 1e-3 of its size (tests/engine_speed_slope.rs), which is all a neighbour's
    /// predictor needs: at 10 rpm its error is below the second-order term it leaves. One
    /// back-substitution, no assembly; `None` without a factorisation (a run that ended at
    /// its start, or did not converge).
    pub fn speed_slope(&self, z: &[f64], rpm: f64) -> Option<Vec<f64>> {
        let lu = self.final_lu.as_ref()?;
        if z.len() != self.dim() {
            return None;
        }
        // At a converged orbit R ≈ 0 (≤ the tolerance), so ∂R/∂rpm is its linear part's.
        let zero = vec![0.0; z.len()];
        let mut d = vec![0.0; z.len()];
        self.residual_speed_derivative(z, &zero, rpm, &mut d);
        if !lu.solve_mut(&mut d) || d.iter().any(|v| !v.is_finite()) {
            return None;
        }
        d.iter_mut().for_each(|v| *v = -*v);
        Some(d)
    }

    /// [`Hb::newton_seeded`], with the factorisation it held at the end (an invertible one of
    /// the Jacobian at one of its iterates; `None` if it factorised none).
    fn newton_core(
        &mut self,
        z0: &[f64],
        opts: &NewtonOptions,
        seed: Option<Lu>,
        r0: Option<Vec<f64>>,
    ) -> (NewtonOutcome, Option<Lu>) {
        let dim = self.dim();
        let scale = self.nd.residual_scale();
        let tol = opts.tolerance * scale;
        let mut z = z0.to_vec();
        let mut r_try = vec![0.0; dim];
        let mut z_try = vec![0.0; dim];
        let mut step = vec![0.0; dim];
        let mut jac = DMatrix::<f64>::zeros(dim, dim);
        let done = |z: Vec<f64>, t, it, rn| NewtonOutcome {
            z,
            termination: t,
            iterations: it,
            residual_norm: rn,
            truncation_estimate: None,
        };
        if z.iter().any(|v| !v.is_finite()) {
            return (done(z, Termination::Diverged, 0, f64::INFINITY), None);
        }
        let mut r = match r0 {
            Some(r) if r.len() == dim && self.fresh => r,
            _ => {
                let mut r = vec![0.0; dim];
                self.residual(&z, &mut r, true);
                r
            }
        };
        let mut rn = norm(&r);
        let seeded = seed.is_some();
        if rn > tol && !seeded {
            self.assemble_jacobian(&mut jac);
        }
        let bound = 1e6 * (1.0 + self.nd.gap + self.nd.load / self.nd.kappa.max(1e-300));
        // Shamanskii-style reuse: after a step that cut the residual a thousandfold the
        // factorised Jacobian is kept for the next step (a back-substitution instead of an
        // assembly and an LU); a reused step that fails the line search refreshes it.
        let mut have_lu = seeded;
        let mut lu = seed.unwrap_or_default();
        let mut reused = seeded;
        // A seed (a coarse grid's Jacobian) is kept while it cuts the residual tenfold.
        let keep = if seeded { 0.1 } else { 1e-3 };
        let mut it = 0;
        loop {
            if !rn.is_finite() {
                return (done(z, Termination::Diverged, it, rn), None);
            }
            if rn <= tol {
                let te = self.fresh.then(|| self.truncation_from_buffers());
                let mut o = done(z, Termination::Converged, it, rn);
                o.truncation_estimate = te;
                return (o, have_lu.then(|| std::mem::take(&mut lu)));
            }
            if it == opts.max_iterations || super::cancel::requested() {
                return (done(z, Termination::MaxIterations, it, rn), None);
            }
            if !have_lu {
                lu.factor(&jac);
                if !lu.is_invertible() {
                    return (done(z, Termination::Singular, it, rn), None);
                }
                have_lu = true;
                reused = false;
            }
            step.copy_from_slice(&r);
            let solved = lu.solve_mut(&mut step);
            if !solved || step.iter().any(|v| !v.is_finite()) {
                return (done(z, Termination::Singular, it, rn), None);
            }
            let znorm = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let snorm = step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            // Cap wild steps (a trust radius in the max norm).
            let cap = 10.0 * (1.0 + znorm + self.nd.gap);
            let mut alpha = if snorm > cap { cap / snorm } else { 1.0 };
            let mut accepted = false;
            let tries = if reused { 1 } else { 21 };
            for _ in 0..tries {
                for i in 0..dim {
                    z_try[i] = z[i] - alpha * step[i];
                }
                // The trial keeps its stiffness samples: an accepted trial (nearly all) then
                // costs one force evaluation per iteration, and the Jacobian is only
                // assembled when another iteration follows.
                self.residual(&z_try, &mut r_try, true);
                let rt = norm(&r_try);
                let need = if reused { 0.5 } else { 1.0 - 1e-4 * alpha };
                if rt.is_finite() && rt <= need * rn {
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted && reused {
                // The kept factorisation is stale: refresh it at z and retry.
                self.residual(&z, &mut r, true);
                self.assemble_jacobian(&mut jac);
                have_lu = false;
                continue;
            }
            it += 1;
            if !accepted {
                // At the round-off floor a tiny residual cannot decrease further.
                let t = if rn <= 1e3 * tol {
                    Termination::Converged
                } else {
                    Termination::Stagnated
                };
                return (done(z, t, it, rn), None);
            }
            std::mem::swap(&mut z, &mut z_try);
            std::mem::swap(&mut r, &mut r_try);
            let old = rn;
            rn = norm(&r);
            if z.iter().any(|v| v.abs() > bound) {
                return (done(z, Termination::Diverged, it, rn), None);
            }
            if rn > tol && it < opts.max_iterations {
                if rn <= keep * old {
                    reused = true;
                } else {
                    self.assemble_jacobian(&mut jac);
                    have_lu = false;
                }
            }
        }
    }
}

/// `Σ v` in four interleaved partial sums (which vectorise; a single running sum is a chain
/// of dependent additions), added pairwise at the end.
fn sum4(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            acc[l] += c[l];
        }
    }
    let tail: f64 = chunks.remainder().iter().sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Projects one period of `n` equally spaced samples onto `k` harmonics (E14):
/// `[a0, a1, b1, …, ak, bk]` with `a0 = mean`, `a_h = (2/n)Σ x cos`, `b_h = (2/n)Σ x sin`.
/// Needs `n > 2k`.
pub fn project(x: &[f64], k: usize) -> Vec<f64> {
    let n = x.len();
    assert!(n > 2 * k, "project: need more samples than 2k");
    let (fwd, _) = plans(n);
    let mut buf: Vec<C64> = x.iter().map(|&v| C64::new(v, 0.0)).collect();
    fwd.process(&mut buf);
    let nf = n as f64;
    let mut out = vec![0.0; 2 * k + 1];
    out[0] = buf[0].re / nf;
    for h in 1..=k {
        out[2 * h - 1] = 2.0 * buf[h].re / nf;
        out[2 * h] = -2.0 * buf[h].im / nf;
    }
    out
}

/// Embeds coefficients computed with `k_from` harmonics into a vector for `k_to` harmonics
/// (truncating or padding with zeros).
pub fn resize_coefficients(z: &[f64], k_from: usize, k_to: usize) -> Vec<f64> {
    let (pf, pt) = (2 * k_from + 1, 2 * k_to + 1);
    let mut out = vec![0.0; 2 * pt];
    for d in 0..2 {
        for i in 0..pf.min(pt) {
            out[d * pt + i] = z[d * pf + i];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::Model;

    /// The two-grid Newton answers the full grid's problem: from the static equilibrium
    /// (a cold start) and from the 10 rpm neighbour (a warm one), defective and healthy, it
    /// converges to the same orbit as plain Newton. Both meet ‖R‖ ≤ 1e-12·scale on the full
    /// grid; with ‖J⁻¹‖ up to ~1e3 near the resonances two such iterates differ by at most
    /// ~2e-9 of the residual scale in coefficient units, so 1e-8 of the largest coefficient
    /// (≥ 1) bounds it; a different orbit would differ by O(0.1).
    #[test]
    fn two_grid_newton_lands_on_the_full_grid_solution() {
        use crate::engine::solve::static_equilibrium;
        let opts = NewtonOptions {
            tolerance: 1e-12,
            max_iterations: 50,
        };
        for (model, rpm) in [
            (Model::study_defective(), 4055.0),
            (Model::study_defective(), 2345.0),
            (Model::default(), 3000.0),
        ] {
            let nd = Nondim::new(&model, rpm);
            let st = static_equilibrium(&nd, 1024);
            let z0 = resize_coefficients(&st.z, 0, 8);
            let mut hb = Hb::new(&nd, 8, 1024);
            assert_eq!(hb.coarse_samples(), Some(256));
            let plain = hb.newton(&z0, &opts);
            let two = hb.newton_two_grid(&z0, &opts);
            let neighbour = Nondim::new(&model, rpm - 10.0);
            let prev = Hb::new(&neighbour, 8, 1024).newton(&z0, &opts);
            let warm = hb.newton_two_grid(&prev.z, &opts);
            if !plain.converged() {
                continue;
            }
            let zmax = plain.z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for o in [&two, &warm] {
                assert!(o.converged(), "{rpm}: {:?}", o.termination);
                assert!(o.residual_norm <= 1e-12 * nd.residual_scale());
                assert!(hb.residual_norm(&o.z) <= 1e-12 * nd.residual_scale());
                let d =
                    o.z.iter()
                        .zip(&plain.z)
                        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(d <= 1e-8 * zmax, "{rpm}: {d}");
                assert!(o.truncation_estimate.is_some());
            }
        }
    }

    #[test]
    fn synthesis_matches_the_series() {
        let nd = Nondim::new(&Model::default(), 3000.0);
        let mut hb = Hb::new(&nd, 3, 64);
        let z = [
            0.1, 0.2, -0.3, 0.0, 0.4, 0.05, -0.06, -7.0, 0.5, 0.6, -0.7, 0.8, 0.9, -1.0,
        ];
        let (x, y) = hb.synthesize(&z);
        let (x, y) = (x.to_vec(), y.to_vec());
        for i in 0..64 {
            let s = 2.0 * std::f64::consts::PI * i as f64 / 64.0;
            let series = |o: usize| {
                let mut v = z[o];
                for h in 1..=3 {
                    let hf = h as f64;
                    v += z[o + 2 * h - 1] * (hf * s).cos() + z[o + 2 * h] * (hf * s).sin();
                }
                v
            };
            assert!((x[i] - series(0)).abs() < 1e-13);
            assert!((y[i] - series(7)).abs() < 1e-13);
        }
    }
}
