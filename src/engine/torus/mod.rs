//! Multi-frequency harmonic balance on a d-torus, d = 1, 2, 3 (MODEL.md E28), for every model
//! beyond the study's form (unbalance E24, inner-race E25 and ball E26 defects, several
//! defects). The study's form keeps hb.rs (d = 1) untouched.
//!
//! - Torus angles (E27): bases VC, 1X: `τ_1 = s` (all balls alike, so the force is 2π-periodic
//!   in `s`), `τ_2` the shaft angle; with a ball defect: `τ_1` the cage angle (FTF), `τ_2` the
//!   shaft (with unbalance or inner-race pits), `τ_d = ψ − ψ0` the spin (BSF). At absolute time
//!   `s = Ωt` the torus point is `τ_i = r_i·s` (`r_i` the base frequency over VC), so a line
//!   `k` has the frequency `k·r` and the answer evaluates at absolute times as linefit.rs
//!   `LineFit::eval` does.
//! - Ansatz `X = x_0 + Σ_{k∈𝒦} x_c cos(k·τ) + x_s sin(k·τ)`, same for Y; the set and the grid:
//!   set.rs. Unknowns `2 + 4·|𝒦|`.
//! - Residual (E15 per line, frequency `ω = k·r`): `−ω² x_c + ζω x_s + F_c` and
//!   `−ω² x_s − ζω x_c + F_s`, with `F` the AFT projection (aft.rs) of the contact force plus
//!   `k̄X`, minus the unbalance, plus the load.
//! - Jacobian: exact and matrix-free: `J·v` pushes `v` through the AFT with the grid's local
//!   stiffness (E19, the derivative of the cell-averaged force), `∂R/∂z` to round-off (tested
//!   against finite differences).
//! - Linear algebra: GMRES(m) on `J·δ = −R`, right-preconditioned by the linear part plus the
//!   mean stiffness (a 4×4 block per line, 2×2 for the means), except on the [`BLOCK_PAIRS`]
//!   (line, direction) pairs whose `|k̄_d − ω²|` is smallest (the lines nearest the rotor's
//!   resonances, where the per-line block's inverse is ~1/(ζω) and the stiffness' modulation
//!   couples them most): there the exact `J` restricted to those unknowns (`F_c − iF_s =
//!   γŜ(k − j) + γ̄Ŝ(k + j)` from the stiffness' spectrum `Ŝ`, one full FFT of the grid per
//!   Newton point; equal to J·e to 4e-16) is factorised densely (LU of 128 unknowns) and
//!   solved. Built at each Newton point's first GMRES (the Richardson steps keep the per-line
//!   blocks). Measured (inner + unbalance, 4055 rpm): GMRES iterations 29 + 17 on 64×256 and
//!   10 + 42 on 128×512 became 17 + 6 and 8 + 21 (64 pairs; 32 pairs: 18 + 5, 8 + 22 but the
//!   unbalance case's truncation estimate 1.4e-6 relative from the old answer's; 128 pairs:
//!   15 + 5, 6 + 18 at a costlier LU; 256 pairs: 8 + 3, 3 + 9 but 512 unknowns' LU per Newton
//!   point made the solve 2.3× slower; a block frozen at the coarse run's first point (whole
//!   lines, 32): 41 + 38 and 8 + 22, handed on to the full grid: 32 + 46; the block in the
//!   Richardson steps too: no fewer iterations, more factorisations). A dense LU of the 1.5k–10k
//!   unknowns of the default sets would cost 0.5–300 s per factorisation; a GMRES iteration
//!   costs two d-dimensional FFTs of the grid, pruned to the set's band of orders (aft.rs).
//!   A block preconditioner with the exact d = 1 Jacobian along the cage axis (or the inner
//!   pit's direction) and the stiffness averaged over the other angles was tried and did not
//!   reduce the iterations (146 → 150–159 for inner + unbalance): the unbalance's 1X orbit
//!   (~1 δ0 here) modulates the stiffness along the shaft axis as strongly as the ball passage.
//!   Nor did the forcing term of Eisenstat and Walker (η from 1e-2 down to 1e-4): 146 → 115
//!   GMRES iterations for inner + unbalance, but 914 → 2749 for the ball pit.
//! - Precision: GMRES's products `J·v` ([`Torus::jv32`]) run in f32 (FFTs and stiffness
//!   samples; the coefficients, the linear part, the Gram–Schmidt and Newton's residual stay
//!   f64): the linear solves only need the accuracy of the forcing term (≥ 1e-4), and the answer
//!   is fixed by the f64 residual's tolerance. Relative error of the product 9.3e-10 in the max
//!   norm for random directions (test `single_precision_jv_matches_f64`; the f64 linear part
//!   dominates the high lines); measured (callgrind, inner + unbalance): the 52 products
//!   230.7 → 168.4 M instructions, GMRES iterations unchanged in four issue-11 cases, 123 → 128–129
//!   for the ball pit. The last axis's inverse FFT, the product with the stiffness and the
//!   forward FFT run fused row by row (the row stays in L1).
//! - Newton: inexact (GMRES to a relative 1e-4, or looser where that would land below a tenth
//!   of the tolerance: [`LAST_STEP`]), backtracking line search on `‖R‖₂`, stop at
//!   `‖R‖₂ ≤ TOL·max(1, w)`. The accepted trial's evaluation keeps its stiffness, so a step
//!   costs one residual, not two.
//! - Start: the study-form HB solution (hb.rs) of the model with its non-VC sources removed
//!   (its VC lines; zeros elsewhere), or `prev`'s lines matched by `k`; if Newton fails there,
//!   continuation in the strength of the new sources (pit depths and unbalance scaled 0 → 1).
//!   A cold start (no `prev`, or Newton from it failed) first runs on the coarse grid (each
//!   axis halved while the lines stay resolvable, a quarter of the points for d = 2): a few
//!   preconditioned Richardson steps `z ← z − M⁻¹R(z)` (each kept only when it lowers `‖R‖₂`;
//!   they carry the unbalance's nearly linear 1X response), then Newton to [`COARSE_TOL`];
//!   Newton on the full grid goes on from that answer to [`TOL`], so the answer is the full
//!   grid's. Measured (inner + unbalance, 4055 rpm, 2460 lines): 5 Newton steps and 146 GMRES
//!   iterations on 128×512 became 5 Richardson steps (‖R‖₂ 1.0 → 3.8e-3), 2 Newton steps on
//!   64×256 and 2 on 128×512, 98 GMRES iterations over both grids (about 45 on the coarse).
//!   The answer's grid itself is not coarsened (set.rs: what smaller grids did).
//!   Tried and not kept (inner + unbalance): the full grid's residual at the coarse answer is
//!   1.2e-2 whatever the coarse tolerance (the grids' aliasing), so a looser [`COARSE_TOL`]
//!   moves work to the full grid (1e-4: 18 coarse + 62 full-grid GMRES iterations, 1e-5:
//!   24 + 59, against 46 + 52); solving the first full-grid step to land below the tolerance
//!   (η 1e-7 or 4.8e-9 instead of 1e-4) leaves 3.3e-9 from the quadratic term, so a second
//!   step is still needed (49 + 20 or 41 + 23 full-grid iterations instead of 10 + 42).
//! - Budget: a solve's route (start, coarse run, continuation and final runs) has
//!   [`MAX_ROUTE_GMRES`] GMRES iterations; beyond it the solve falls back to the RK fit.
//! - Truncation estimate (from the force grid of the last evaluation with the stiffness when
//!   that was at the answer, by the unpruned forward FFT): the amplitude the lines just outside 𝒦 (orders up to 2·K_i, cut-off
//!   doubled) would carry under the force the AFT sees there, each through its linear response
//!   `1/|k̄_d − ω² + iζω|` with the mean stiffness; the sum over those lines (a bound on their
//!   signal's max norm).

mod aft;
pub mod set;

pub use aft::{window_fraction, Aft, Role};

use super::error::{EngineError, Result};
use super::excitation::{bases, Base, Excitation};
use super::kinematics::Frequencies;
use super::linefit::{LineFit, LineOrders};
use super::model::{Model, Nondim, Race};
use nalgebra::{DMatrix, DVector, Dyn, Matrix2, LU};
use rustfft::num_complex::Complex;

type C64 = Complex<f64>;
type C32 = Complex<f32>;

/// Newton's stopping tolerance: `‖R‖₂ ≤ TOL · max(1, w)`.
pub const TOL: f64 = 1e-10;
/// Newton iterations per run.
pub const MAX_NEWTON: usize = 30;
/// GMRES restart length.
const RESTART: usize = 60;
/// GMRES iterations per linear solve.
pub const MAX_GMRES: usize = 600;
/// Relative tolerance of each linear solve (inexact Newton).
const ETA: f64 = 1e-4;
/// A linear solve need not reduce `‖R‖₂` below this fraction of Newton's tolerance: the
/// forcing term is `max(ETA, min(0.1, LAST_STEP·tol/‖R‖₂))`.
const LAST_STEP: f64 = 0.1;
/// Newton's tolerance on the coarse grid of a cold start (relative, as [`TOL`]).
const COARSE_TOL: f64 = 1e-6;
/// (line, direction) pairs of the preconditioner's dense block ([`Torus::ensure_block`]).
const BLOCK_PAIRS: usize = 64;
/// Preconditioned Richardson steps before the coarse Newton ([`Torus::relax`]).
const RELAX_STEPS: usize = 5;
/// GMRES iterations over a whole solve (start, continuation and final runs): bounds a
/// request's cost; beyond it the solve falls back to the RK fit.
pub const MAX_ROUTE_GMRES: usize = 6000;

/// The torus problem of one model at one speed.
pub struct Torus {
    aft: Aft,
    /// The lines.
    pub k: Vec<Vec<i64>>,
    /// Their frequencies (VC units).
    pub freq: Vec<f64>,
    idx: Vec<usize>,
    nidx: Vec<usize>,
    zeta: f64,
    scale: f64,
    pos: Vec<C64>,
    buf: Vec<C64>,
    work: Vec<C64>,
    /// The Krylov products' grid and the stiffness in single precision ([`Torus::jv32`]).
    work32: Vec<C32>,
    k32: Vec<[f32; 3]>,
    k32_stale: bool,
    kmean: [f64; 3],
    /// Per line, the inverse of its 4×4 block as a complex 2×2 matrix `[[a, b], [b, c]]`
    /// acting on `(x_c + i x_s, y_c + i y_s)` ([`Torus::build_preconditioner`]).
    pre: Vec<[C64; 3]>,
    pre0: Matrix2<f64>,
    nblock: usize,
    block: Option<(Vec<usize>, LU<f64, Dyn, Dyn>)>,
    block_stale: bool,
    pre_stale: bool,
    /// The force grid (before its forward FFT) of the last `residual(.., true)`, at `force_at`.
    force_grid: Vec<C64>,
    force_at: Vec<f64>,
    /// The residual of that evaluation.
    last_r: Vec<f64>,
    /// GMRES iterations left ([`MAX_ROUTE_GMRES`] at the start).
    pub budget: usize,
}

/// The roles and rates (VC units) of `bases`.
pub fn axes(bases: &[Base], vc_hz: f64, balls: usize) -> (Vec<Role>, Vec<f64>) {
    bases
        .iter()
        .map(|b| match b.name {
            "VC" => (Role::Cage(1.0 / balls as f64), 1.0),
            "FTF" => (Role::Cage(1.0), b.hz / vc_hz),
            "1X" => (Role::Shaft, b.hz / vc_hz),
            _ => (Role::Spin, b.hz / vc_hz),
        })
        .unzip()
}

impl Torus {
    /// The problem for `nd` (its excitation), the axes `roles`, lines `k` with frequencies
    /// `freq`, on the grid `dims`. Every line must be resolvable on the grid.
    pub fn new(
        nd: &Nondim,
        ex: &Excitation,
        roles: &[Role],
        k: Vec<Vec<i64>>,
        freq: Vec<f64>,
        dims: &[usize],
    ) -> Torus {
        let mut aft = Aft::new(nd, ex, roles, dims);
        let band: Vec<usize> = (0..dims.len())
            .map(|a| {
                k.iter()
                    .map(|k| k[a].unsigned_abs() as usize)
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        aft.set_band(Some(band));
        let idx: Vec<usize> = k.iter().map(|k| aft.index(k).unwrap_or(0)).collect();
        let nidx: Vec<usize> = k
            .iter()
            .map(|k| {
                let m: Vec<i64> = k.iter().map(|v| -v).collect();
                aft.index(&m).unwrap_or(0)
            })
            .collect();
        let total = aft.total;
        let l = k.len();
        Torus {
            aft,
            k,
            freq,
            idx,
            nidx,
            zeta: nd.zeta,
            scale: nd.residual_scale(),
            pos: vec![C64::default(); total],
            buf: vec![C64::default(); total],
            work: vec![C64::default(); total],
            work32: Vec::new(),
            k32: Vec::new(),
            k32_stale: true,
            kmean: [0.0; 3],
            pre: vec![[C64::new(1.0, 0.0), C64::default(), C64::new(1.0, 0.0)]; l],
            pre0: Matrix2::identity(),
            nblock: BLOCK_PAIRS,
            block: None,
            block_stale: false,
            pre_stale: false,
            force_grid: vec![C64::default(); total],
            force_at: Vec::new(),
            last_r: Vec::new(),
            budget: MAX_ROUTE_GMRES,
        }
    }

    /// Sets the GMRES budget of the next runs to [`MAX_ROUTE_GMRES`]` − used`.
    pub fn set_used(&mut self, used: usize) {
        self.budget = MAX_ROUTE_GMRES.saturating_sub(used);
    }

    /// Unknowns: `2 + 4·lines`.
    pub fn dim(&self) -> usize {
        2 + 4 * self.k.len()
    }

    /// Grid sizes.
    pub fn grid(&self) -> &[usize] {
        &self.aft.dims
    }

    /// Writes `(X + iY)` of the coefficients `z` at every grid point into `out`.
    fn synth(&mut self, z: &[f64], which: bool) {
        let out = if which { &mut self.pos } else { &mut self.work };
        self.aft.zero_spectrum(out);
        out[0] = C64::new(z[0], z[1]);
        for (l, (&i, &ni)) in self.idx.iter().zip(&self.nidx).enumerate() {
            let (p, q) = Self::line_spectrum(&z[2 + 4 * l..6 + 4 * l]);
            out[i] += p;
            out[ni] += q;
        }
        let mut data = std::mem::take(out);
        self.aft.fft(&mut data, true);
        if which {
            self.pos = data;
        } else {
            self.work = data;
        }
    }

    /// The spectrum of `X + iY` at a line's wave vector `k` and at `−k` from its coefficients
    /// `[x_c, x_s, y_c, y_s]` (the synthesis' inputs).
    #[inline]
    fn line_spectrum(c: &[f64]) -> (C64, C64) {
        let a = C64::new(0.5 * c[0], -0.5 * c[1]);
        let b = C64::new(0.5 * c[2], -0.5 * c[3]);
        (a + C64::new(-b.im, b.re), a.conj() + C64::new(b.im, b.re))
    }

    /// `J·v`'s coefficients from the forward FFT `spec` of the stiffness times the synthesis
    /// of `v` (the contact part), plus the linear part of each line.
    fn jv_from_spectrum(&self, spec: impl Fn(usize) -> C64, v: &[f64], out: &mut [f64]) {
        let total = self.aft.total as f64;
        let g0 = spec(0);
        out[0] = g0.re / total;
        out[1] = g0.im / total;
        for l in 0..self.k.len() {
            let f = Self::project(&[spec(self.idx[l]), spec(self.nidx[l])], 0, 1, total);
            let rr = &mut out[2 + 4 * l..6 + 4 * l];
            rr.copy_from_slice(&f);
            Self::linear(self.freq[l], self.zeta, &v[2 + 4 * l..6 + 4 * l], rr);
        }
    }

    /// `[F_xc, F_xs, F_yc, F_ys]` of line `l` from a forward FFT `g` of `fx + i fy`.
    #[inline]
    fn project(g: &[C64], i: usize, ni: usize, total: f64) -> [f64; 4] {
        let c = g[i] / total;
        let cm = g[ni].conj() / total;
        let cx = 0.5 * (c + cm);
        let cy = (c - cm) * C64::new(0.0, -0.5);
        [2.0 * cx.re, -2.0 * cx.im, 2.0 * cy.re, -2.0 * cy.im]
    }

    /// Adds the linear part of line `l` (frequency `w`) applied to `c` into `r`.
    #[inline]
    fn linear(w: f64, zeta: f64, c: &[f64], r: &mut [f64]) {
        let (w2, zw) = (w * w, zeta * w);
        r[0] += -w2 * c[0] + zw * c[1];
        r[1] += -w2 * c[1] - zw * c[0];
        r[2] += -w2 * c[2] + zw * c[3];
        r[3] += -w2 * c[3] - zw * c[2];
    }

    /// The residual `R(z)` into `r`; with `stiffness`, the grid's stiffness is kept for
    /// [`Torus::jv`] and the preconditioner is rebuilt.
    pub fn residual(&mut self, z: &[f64], r: &mut [f64], stiffness: bool) {
        self.synth(z, true);
        self.aft.force(&self.pos, &mut self.buf, stiffness);
        self.aft.cover_with(&self.pos, &mut self.buf, stiffness);
        if stiffness {
            self.force_grid.copy_from_slice(&self.buf);
            self.force_at.clear();
            self.force_at.extend_from_slice(z);
        }
        let mut b = std::mem::take(&mut self.buf);
        self.aft.fft(&mut b, false);
        self.buf = b;
        let total = self.aft.total as f64;
        r[0] = self.buf[0].re / total;
        r[1] = self.buf[0].im / total;
        for l in 0..self.k.len() {
            let f = Self::project(&self.buf, self.idx[l], self.nidx[l], total);
            let rr = &mut r[2 + 4 * l..6 + 4 * l];
            rr.copy_from_slice(&f);
            Self::linear(self.freq[l], self.zeta, &z[2 + 4 * l..6 + 4 * l], rr);
        }
        if stiffness {
            let n = total;
            self.kmean = [
                self.aft.kxx.iter().sum::<f64>() / n,
                self.aft.kxy.iter().sum::<f64>() / n,
                self.aft.kyy.iter().sum::<f64>() / n,
            ];
            self.pre_stale = true;
            self.block_stale = true;
            self.k32_stale = true;
            self.last_r.clear();
            self.last_r.extend_from_slice(r);
        }
    }

    /// The stiffness' Fourier coefficients, packed (`kxx + i kyy`, `kxy`; unnormalised), exact
    /// at the grid indices with `|q_a| ≤ reach[a]` on every axis.
    fn stiffness_spectrum(&mut self, reach: Vec<usize>) -> (Vec<C64>, Vec<C64>) {
        let total = self.aft.total;
        let mut c1: Vec<C64> = (0..total)
            .map(|p| C64::new(self.aft.kxx[p], self.aft.kyy[p]))
            .collect();
        let mut c2: Vec<C64> = self.aft.kxy.iter().map(|&v| C64::new(v, 0.0)).collect();
        let band = self.aft.band();
        self.aft.set_band(Some(reach));
        self.aft.fft(&mut c1, false);
        self.aft.fft(&mut c2, false);
        self.aft.set_band(band);
        (c1, c2)
    }

    /// The dense block of `J` on the `nblock` (line, direction) pairs nearest the mean
    /// stiffness' resonance in their direction (each pair: the line's cos and sin unknowns).
    fn ensure_block(&mut self) {
        if !self.block_stale {
            return;
        }
        self.block_stale = false;
        let n = self.nblock.min(2 * self.k.len());
        if n == 0 {
            self.block = None;
            return;
        }
        let [kx, _, ky] = self.kmean;
        let dist = |p: usize| {
            let w = self.freq[p / 2];
            ([kx, ky][p % 2] - w * w).abs()
        };
        let mut pairs: Vec<usize> = (0..2 * self.k.len()).collect();
        if n < pairs.len() {
            pairs.select_nth_unstable_by(n - 1, |&a, &b| {
                dist(a).total_cmp(&dist(b)).then(a.cmp(&b))
            });
            pairs.truncate(n);
        }
        pairs.sort_unstable();
        // The block reads the spectrum at `k_r ± k_c` only: |q_a| ≤ 2·max |k_a| over its lines
        // (the forward FFT pruned to that band is exact there, with the same operations).
        let d = self.aft.dims.len();
        let reach: Vec<usize> = (0..d)
            .map(|a| {
                2 * pairs
                    .iter()
                    .map(|&p| self.k[p / 2][a].unsigned_abs() as usize)
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let (c1, c2) = self.stiffness_spectrum(reach);
        let tf = self.aft.total as f64;
        let aft = &self.aft;
        // Ŝxx, Ŝxy or Ŝyy (f = 0, 1, 2) at `q` (d ≤ 3 entries, the rest zero).
        let spec = |q: [i64; 3], f: usize| -> C64 {
            let i = aft.wrap_index(&q[..d]);
            if f == 1 {
                return c2[i] / tf;
            }
            let ni = aft.wrap_index(&[-q[0], -q[1], -q[2]][..d]);
            let (a, b) = (c1[i], c1[ni].conj());
            if f == 0 {
                (a + b) / (2.0 * tf)
            } else {
                (a - b) * C64::new(0.0, -0.5) / tf
            }
        };
        let k3 = |l: usize| -> [i64; 3] {
            let mut a = [0i64; 3];
            a[..d].copy_from_slice(&self.k[l]);
            a
        };
        let mut m = DMatrix::<f64>::zeros(2 * n, 2 * n);
        for (r, &pr) in pairs.iter().enumerate() {
            let (lr, dr) = (pr / 2, pr % 2);
            for (c, &pc) in pairs.iter().enumerate() {
                let (lc, dc) = (pc / 2, pc % 2);
                let (kr, kc) = (k3(lr), k3(lc));
                let qm = [kr[0] - kc[0], kr[1] - kc[1], kr[2] - kc[2]];
                let qp = [kr[0] + kc[0], kr[1] + kc[1], kr[2] + kc[2]];
                let f = dr + dc;
                // F_c − i F_s = γ Ŝ(k − j) + γ̄ Ŝ(k + j), γ = g_c − i g_s.
                let (a, b) = (spec(qm, f), spec(qp, f));
                let (i0, j0) = (2 * r, 2 * c);
                m[(i0, j0)] += a.re + b.re;
                m[(i0, j0 + 1)] += a.im - b.im;
                m[(i0 + 1, j0)] += -(a.im + b.im);
                m[(i0 + 1, j0 + 1)] += a.re - b.re;
            }
            let w = self.freq[lr];
            let (w2, zw) = (w * w, self.zeta * w);
            let i0 = 2 * r;
            m[(i0, i0)] -= w2;
            m[(i0, i0 + 1)] += zw;
            m[(i0 + 1, i0 + 1)] -= w2;
            m[(i0 + 1, i0)] -= zw;
        }
        let offs: Vec<usize> = pairs
            .iter()
            .map(|&p| 2 + 4 * (p / 2) + 2 * (p % 2))
            .collect();
        self.block = Some((offs, m.lu()));
    }

    fn build_preconditioner(&mut self) {
        let [a, b, c] = self.kmean;
        self.pre0 = Matrix2::new(a, b, b, c)
            .try_inverse()
            .unwrap_or_else(Matrix2::identity);
        // The line's block `[[a − ω², ζω, b, 0], [−ζω, a − ω², 0, b], [b, 0, c − ω², ζω],
        // [0, b, −ζω, c − ω²]]` on `(x_c, x_s, y_c, y_s)` is, on `X = x_c + i x_s` and
        // `Y = y_c + i y_s`, the complex symmetric `[[p, b], [b, q]]` with `p = a − ω² − iζω`,
        // `q = c − ω² − iζω`: its inverse is `[[q, −b], [−b, p]] / (pq − b²)`.
        for (l, &w) in self.freq.iter().enumerate() {
            let (w2, zw) = (w * w, self.zeta * w);
            let p = C64::new(a - w2, -zw);
            let q = C64::new(c - w2, -zw);
            let det = p * q - b * b;
            self.pre[l] = if det.norm_sqr() > 0.0 && det.is_finite() {
                let inv = det.inv();
                [q * inv, -b * inv, p * inv]
            } else {
                [C64::new(1.0, 0.0), C64::default(), C64::new(1.0, 0.0)]
            };
        }
    }

    /// `J·v` at the point of the last `residual(.., true)`.
    pub fn jv(&mut self, v: &[f64], out: &mut [f64]) {
        self.synth(v, false);
        for (w, ((&a, &b), &c)) in self
            .work
            .iter_mut()
            .zip(self.aft.kxx.iter().zip(&self.aft.kxy).zip(&self.aft.kyy))
        {
            let (dx, dy) = (w.re, w.im);
            *w = C64::new(a * dx + b * dy, b * dx + c * dy);
        }
        let mut w = std::mem::take(&mut self.work);
        self.aft.fft(&mut w, false);
        self.jv_from_spectrum(|i| w[i], v, out);
        self.work = w;
    }

    /// [`Torus::jv`] in single precision (f32 FFTs and stiffness; the coefficients in and
    /// out and the linear part in f64): GMRES's Krylov products, whose accuracy need only
    /// match the inexact Newton's forcing term (Newton's residual stays f64).
    pub fn jv32(&mut self, v: &[f64], out: &mut [f64]) {
        let total = self.aft.total;
        if self.k32_stale {
            self.k32_stale = false;
            self.k32.clear();
            self.k32.extend(
                self.aft
                    .kxx
                    .iter()
                    .zip(&self.aft.kxy)
                    .zip(&self.aft.kyy)
                    .map(|((&a, &b), &c)| [a as f32, b as f32, c as f32]),
            );
        }
        let mut w = std::mem::take(&mut self.work32);
        w.resize(total, C32::default());
        self.aft.zero_spectrum(&mut w);
        w[0] = C32::new(v[0] as f32, v[1] as f32);
        for (l, (&i, &ni)) in self.idx.iter().zip(&self.nidx).enumerate() {
            let (p, q) = Self::line_spectrum(&v[2 + 4 * l..6 + 4 * l]);
            w[i] += C32::new(p.re as f32, p.im as f32);
            w[ni] += C32::new(q.re as f32, q.im as f32);
        }
        self.aft.convolve32(&mut w, &self.k32);
        self.jv_from_spectrum(|i| C64::new(f64::from(w[i].re), f64::from(w[i].im)), v, out);
        self.work32 = w;
    }

    /// Rebuilds what the stiffness of the last `residual(.., true)` changed: the per-line
    /// blocks, and with `block` the dense block ([`Torus::ensure_block`]).
    fn ensure_pre(&mut self, block: bool) {
        if self.pre_stale {
            self.pre_stale = false;
            self.build_preconditioner();
        }
        if block {
            self.ensure_block();
        }
    }

    fn precondition(&self, v: &[f64], out: &mut [f64], block: bool) {
        let m = self.pre0 * nalgebra::Vector2::new(v[0], v[1]);
        out[0] = m[0];
        out[1] = m[1];
        for (l, p) in self.pre.iter().enumerate() {
            let s = &v[2 + 4 * l..6 + 4 * l];
            let (x, y) = (C64::new(s[0], s[1]), C64::new(s[2], s[3]));
            let (rx, ry) = (p[0] * x + p[1] * y, p[1] * x + p[2] * y);
            out[2 + 4 * l..6 + 4 * l].copy_from_slice(&[rx.re, rx.im, ry.re, ry.im]);
        }
        if let Some((offs, lu)) = self.block.as_ref().filter(|_| block) {
            let rhs =
                DVector::from_iterator(2 * offs.len(), offs.iter().flat_map(|&o| [v[o], v[o + 1]]));
            if let Some(x) = lu.solve(&rhs) {
                for (i, &o) in offs.iter().enumerate() {
                    out[o..o + 2].copy_from_slice(&x.as_slice()[2 * i..2 * i + 2]);
                }
            }
        }
    }

    /// Solves `J·x = b` by right-preconditioned GMRES(m) to `‖b − Jx‖ ≤ eta·‖b‖`; returns the
    /// GMRES iterations and whether it met the tolerance.
    fn gmres(&mut self, b: &[f64], x: &mut [f64], eta: f64) -> (usize, bool) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports the features the function is compiled for.
                return unsafe { self.gmres_avx2(b, x, eta) };
            }
        }
        self.gmres_generic(b, x, eta)
    }

    /// [`Torus::gmres`] compiled for AVX2: the Gram–Schmidt's dot products (four partial
    /// sums, one lane each) and updates four lanes wide; no FMA, so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn gmres_avx2(&mut self, b: &[f64], x: &mut [f64], eta: f64) -> (usize, bool) {
        self.gmres_generic(b, x, eta)
    }

    #[inline(always)]
    fn gmres_generic(&mut self, b: &[f64], x: &mut [f64], eta: f64) -> (usize, bool) {
        self.ensure_pre(true);
        let n = b.len();
        let bn = norm(b);
        x.fill(0.0);
        if bn == 0.0 {
            return (0, true);
        }
        let target = eta * bn;
        let mut its = 0;
        let mut r = b.to_vec();
        let mut tmp = vec![0.0; n];
        let mut tmp2 = vec![0.0; n];
        loop {
            let beta = norm(&r);
            if beta <= target {
                return (its, true);
            }
            if its >= MAX_GMRES.min(self.budget) {
                return (its, false);
            }
            let m = RESTART;
            let mut v: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
            v.push(r.iter().map(|a| a / beta).collect());
            let mut h = vec![vec![0.0; m]; m + 1];
            let (mut cs, mut sn) = (vec![0.0; m], vec![0.0; m]);
            let mut g = vec![0.0; m + 1];
            g[0] = beta;
            let mut used = 0;
            let mut met = false;
            for j in 0..m {
                self.precondition(&v[j], &mut tmp, true);
                self.jv32(&tmp, &mut tmp2);
                its += 1;
                let mut w = tmp2.clone();
                for (i, vi) in v.iter().enumerate() {
                    let hij = dot(&w, vi);
                    h[i][j] = hij;
                    for (a, b) in w.iter_mut().zip(vi) {
                        *a -= hij * b;
                    }
                }
                let wn = norm(&w);
                h[j + 1][j] = wn;
                for i in 0..j {
                    let t = cs[i] * h[i][j] + sn[i] * h[i + 1][j];
                    h[i + 1][j] = -sn[i] * h[i][j] + cs[i] * h[i + 1][j];
                    h[i][j] = t;
                }
                let d = h[j][j].hypot(h[j + 1][j]);
                if d == 0.0 {
                    used = j;
                    break;
                }
                cs[j] = h[j][j] / d;
                sn[j] = h[j + 1][j] / d;
                h[j][j] = d;
                h[j + 1][j] = 0.0;
                g[j + 1] = -sn[j] * g[j];
                g[j] *= cs[j];
                used = j + 1;
                met = g[j + 1].abs() <= target;
                if met || its >= MAX_GMRES.min(self.budget) || wn == 0.0 {
                    break;
                }
                v.push(w.iter().map(|a| a / wn).collect());
            }
            // y = H⁻¹ g (upper triangular), x += M⁻¹ V y.
            let mut y = vec![0.0; used];
            for i in (0..used).rev() {
                let mut s = g[i];
                for (jj, yj) in y.iter().enumerate().skip(i + 1) {
                    s -= h[i][jj] * yj;
                }
                y[i] = s / h[i][i];
            }
            tmp.fill(0.0);
            for (vi, yi) in v.iter().zip(&y) {
                for (a, b) in tmp.iter_mut().zip(vi) {
                    *a += yi * b;
                }
            }
            self.precondition(&tmp, &mut tmp2, true);
            for (a, b) in x.iter_mut().zip(&tmp2) {
                *a += b;
            }
            // The Givens estimate met the tolerance: it is the true residual to round-off
            // (right preconditioning), so the check would cost a J·v for nothing.
            if met {
                return (its, true);
            }
            // True residual for the restart.
            let mut rn = vec![0.0; n];
            // jv needs the stiffness of the Newton point, which residual() did not change.
            self.jv32(x, &mut rn);
            for (ri, (bi, ji)) in r.iter_mut().zip(b.iter().zip(&rn)) {
                *ri = bi - ji;
            }
            if used == 0 {
                return (its, norm(&r) <= target);
            }
        }
    }

    /// Safeguarded inexact Newton from `z0`.
    pub fn newton(&mut self, z0: &[f64], max_iterations: usize) -> Outcome {
        self.newton_to(z0, max_iterations, TOL)
    }

    /// [`Torus::newton`] to `‖R‖₂ ≤ tol·max(1, w)`.
    pub fn newton_to(&mut self, z0: &[f64], max_iterations: usize, tol: f64) -> Outcome {
        let dim = self.dim();
        let tol = tol * self.scale;

        let mut z = z0.to_vec();
        let mut r = vec![0.0; dim];
        let mut rt = vec![0.0; dim];
        let mut dz = vec![0.0; dim];
        let mut zt = vec![0.0; dim];
        let mut gm = 0;
        if self.force_at == z && self.last_r.len() == dim {
            // The last evaluation with the stiffness was at the start (a Richardson step's
            // accepted point): its residual and stiffness, not a second evaluation.
            r.copy_from_slice(&self.last_r);
        } else {
            self.residual(&z, &mut r, true);
        }
        let mut rn = norm(&r);
        let mut it = 0;
        let bound = 1e6;
        loop {
            if !rn.is_finite() {
                return Outcome::fail(z, it, gm, rn, "the residual is not finite".into());
            }
            if rn <= tol {
                return Outcome {
                    z,
                    converged: true,
                    iterations: it,
                    gmres: gm,
                    residual_norm: rn,
                    reason: None,
                };
            }
            if it >= max_iterations {
                return Outcome::fail(
                    z,
                    it,
                    gm,
                    rn,
                    format!(
                        "torus Newton reached {max_iterations} iterations at ‖R‖ = {rn:.3e} (tolerance {tol:.1e})"
                    ),
                );
            }
            if super::cancel::requested() {
                return Outcome::fail(z, it, gm, rn, "cancelled".into());
            }
            if self.budget == 0 {
                return Outcome::fail(
                    z,
                    it,
                    gm,
                    rn,
                    format!(
                        "torus Newton used its {MAX_ROUTE_GMRES} GMRES iterations at ‖R‖ = {rn:.3e} (tolerance {tol:.1e})"
                    ),
                );
            }
            it += 1;
            let neg: Vec<f64> = r.iter().map(|v| -v).collect();
            // A step from near the tolerance needs only land below it: ETA·‖R‖ would
            // over-solve the last step (measured, inner + unbalance: its 41 GMRES iterations
            // become 26 for a final ‖R‖ still below TOL/10).
            let eta = ETA.max((LAST_STEP * tol / rn).min(0.1));
            let (g, _) = self.gmres(&neg, &mut dz, eta);
            gm += g;
            self.budget = self.budget.saturating_sub(g);
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..20 {
                for ((a, b), c) in zt.iter_mut().zip(&z).zip(&dz) {
                    *a = b + alpha * c;
                }
                if zt.iter().any(|v| !v.is_finite() || v.abs() > bound) {
                    alpha *= 0.5;
                    continue;
                }
                // With the stiffness: the accepted trial is the last one evaluated, so its
                // stiffness is the next step's without evaluating the point again.
                self.residual(&zt, &mut rt, true);
                let rtn = norm(&rt);
                if rtn.is_finite() && rtn <= (1.0 - 1e-4 * alpha) * rn {
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                // Restore the stiffness of z for the caller's truncation estimate.
                self.residual(&z, &mut r, true);
                return Outcome::fail(
                    z,
                    it,
                    gm,
                    rn,
                    format!(
                        "torus Newton's line search stalled at ‖R‖ = {rn:.3e} (tolerance {tol:.1e})"
                    ),
                );
            }
            std::mem::swap(&mut z, &mut zt);
            std::mem::swap(&mut r, &mut rt);
            rn = norm(&r);
        }
    }

    /// Up to `steps` preconditioned Richardson steps `z ← z − M⁻¹R(z)`, each kept only when
    /// it lowers `‖R‖₂`.
    pub fn relax(&mut self, z: &mut [f64], steps: usize) {
        let n = self.dim();
        let mut r = vec![0.0; n];
        let mut d = vec![0.0; n];
        let mut zt = vec![0.0; n];
        self.residual(z, &mut r, true);
        let mut rn = norm(&r);
        for _ in 0..steps {
            self.ensure_pre(false);
            self.precondition(&r, &mut d, false);
            for ((a, b), c) in zt.iter_mut().zip(z.iter()).zip(&d) {
                *a = b - c;
            }
            self.residual(&zt, &mut r, true);
            let rt = norm(&r);
            if rt.partial_cmp(&rn) != Some(std::cmp::Ordering::Less) {
                break;
            }
            z.copy_from_slice(&zt);
            rn = rt;
        }
    }

    /// The truncation estimate of the module doc at the point of the last
    /// `residual(.., true)` (its force FFT is still in the buffer).
    pub fn truncation_estimate(&self, rates: &[f64], orders: &LineOrders) -> f64 {
        let big = LineOrders {
            orders: orders.orders.iter().map(|o| 2 * o.max(&1)).collect(),
            cutoff_vc: 2.0 * orders.cutoff_vc,
        };
        // The set's lines by grid index (`index` is one-to-one on resolvable vectors).
        let mut inset = vec![false; self.aft.total];
        for &i in &self.idx {
            inset[i] = true;
        }
        let total = self.aft.total as f64;
        let [kx, _, ky] = self.kmean;
        let mut sum = 0.0;
        for k in super::linefit::line_set(rates, &big) {
            let Some(i) = self.aft.index(&k) else {
                continue;
            };
            if inset[i] {
                continue;
            }
            let m: Vec<i64> = k.iter().map(|v| -v).collect();
            let Some(ni) = self.aft.index(&m) else {
                continue;
            };
            let w: f64 = k.iter().zip(rates).map(|(&a, &r)| a as f64 * r).sum();
            let f = Self::project(&self.buf, i, ni, total);
            for (amp, kd) in [(f[0].hypot(f[1]), kx), (f[2].hypot(f[3]), ky)] {
                let den = (kd - w * w).hypot(self.zeta * w);
                sum += amp / den.max(1e-12);
            }
        }
        sum
    }
}

#[inline(always)]
fn norm(v: &[f64]) -> f64 {
    dot(v, v).sqrt()
}

/// In four partial sums (vector instructions; one chain of additions is latency-bound).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            s[i] += x[i] * y[i];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// A Newton run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Final iterate.
    pub z: Vec<f64>,
    /// Whether `‖R‖₂ ≤ TOL·max(1, w)`.
    pub converged: bool,
    /// Newton iterations.
    pub iterations: usize,
    /// GMRES iterations over the run.
    pub gmres: usize,
    /// `‖R‖₂` at the end.
    pub residual_norm: f64,
    /// Why it failed.
    pub reason: Option<String>,
}

impl Outcome {
    fn fail(z: Vec<f64>, it: usize, gm: usize, rn: f64, reason: String) -> Outcome {
        Outcome {
            z,
            converged: false,
            iterations: it,
            gmres: gm,
            residual_norm: rn,
            reason: Some(reason),
        }
    }
}

/// Options of [`solve`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TorusOptions {
    /// The request's harmonics `K` (the defaults scale with it).
    pub harmonics: usize,
    /// Per-base orders (replacing the defaults).
    pub orders: Option<Vec<i64>>,
    /// Cut-off in VC units (replacing the default).
    pub cutoff_vc: Option<f64>,
    /// Add the resonance band (set.rs).
    pub band: bool,
}

/// A torus answer.
#[derive(Debug, Clone, PartialEq)]
pub struct TorusSolution {
    /// The bases.
    pub bases: Vec<Base>,
    /// The lines (`residual_rms` 0: an HB solution has no fit residual).
    pub lines: LineFit,
    /// Newton met the tolerance.
    pub converged: bool,
    /// Newton iterations of the final run.
    pub iterations: usize,
    /// Over the route.
    pub total_iterations: usize,
    /// GMRES iterations over the route.
    pub gmres_iterations: usize,
    /// `‖R‖₂`.
    pub residual_norm: f64,
    /// The truncation estimate (units of `L`).
    pub truncation_estimate: f64,
    /// Whether continuation in the sources' strength was needed.
    pub continued: bool,
    /// Why Newton failed.
    pub reason: Option<String>,
    /// Grid sizes.
    pub grid: Vec<usize>,
}

/// The set of `model` at `kin` under `o`: (orders, lines, freq, rates, roles, grid, bases).
#[allow(clippy::type_complexity)]
fn layout(
    model: &Model,
    kin: &Frequencies,
    nd: &Nondim,
    o: &TorusOptions,
) -> Result<(
    LineOrders,
    Vec<Vec<i64>>,
    Vec<f64>,
    Vec<f64>,
    Vec<Role>,
    Vec<usize>,
    Vec<Base>,
)> {
    let b = bases(model, kin);
    let names: Vec<&str> = b.iter().map(|b| b.name).collect();
    let inner = model.all_defects().any(|d| d.race == Race::Inner);
    let outer = model.all_defects().any(|d| d.race == Race::Outer);
    let mut orders = set::default_orders(
        &names,
        model.bearing.balls,
        o.harmonics,
        inner,
        outer,
        kin.bpfi_hz / kin.vc_hz,
    );
    if let Some(ord) = &o.orders {
        if ord.len() != b.len() {
            return Err(EngineError::invalid(
                "line_orders",
                format!(
                    "must hold one order per base ({}): {}, got {}",
                    names.join(", "),
                    b.len(),
                    ord.len()
                ),
            ));
        }
        orders.orders = ord.clone();
    }
    if let Some(c) = o.cutoff_vc {
        orders.cutoff_vc = c;
    }
    // The enumeration of the box costs Π(2K_i + 1): bound it before enumerating.
    let cells: f64 = orders
        .orders
        .iter()
        .map(|&k| 2.0 * k.max(0) as f64 + 1.0)
        .product();
    if cells > set::MAX_BOX_CELLS as f64 {
        return Err(EngineError::Numerical(format!(
            "options: the torus line set's box {:?} spans {cells:.0} vectors, more than the limit \
             {} (reduce line_orders)",
            orders.orders,
            set::MAX_BOX_CELLS
        )));
    }
    let (roles, rates) = axes(&b, kin.vc_hz, nd.balls);
    let naturals = if o.band {
        natural_frequencies(nd)
    } else {
        Vec::new()
    };
    let spec = set::SetSpec {
        orders: orders.clone(),
        naturals,
    };
    let (k, freq) = set::lines(&rates, &spec);
    if k.len() > set::MAX_TORUS_LINES {
        return Err(EngineError::Numerical(format!(
            "options: the torus line set has {} lines, more than the limit {} (reduce \
             line_orders or line_cutoff_vc)",
            k.len(),
            set::MAX_TORUS_LINES
        )));
    }
    let dims = set::grid(b.len(), &k);
    let pts: usize = dims.iter().product();
    if pts > set::MAX_TORUS_GRID {
        return Err(EngineError::Numerical(format!(
            "options: the torus grid {dims:?} has {pts} points, more than the limit {} (reduce \
             line_orders)",
            set::MAX_TORUS_GRID
        )));
    }
    Ok((orders, k, freq, rates, roles, dims, b))
}

/// The natural frequencies (VC units) of the linearisation at the static equilibrium: the
/// square roots of the mean horizontal (with `k̄`) and vertical contact stiffness (E17–E18).
pub fn natural_frequencies(nd: &Nondim) -> Vec<f64> {
    let st = super::solve::static_equilibrium(nd, 256);
    let n = 256;
    let grid = super::contact::Grid::new(nd, n);
    let x = vec![st.z[0]; n];
    let y = vec![st.z[1]; n];
    let mut out = super::contact::Samples::new(n);
    grid.eval(&x, &y, &mut out, true);
    let kx = out.kxx.iter().sum::<f64>() / n as f64 + nd.kbar;
    let ky = out.kyy.iter().sum::<f64>() / n as f64;
    [kx, ky]
        .into_iter()
        .filter(|k| *k > 0.0)
        .map(f64::sqrt)
        .collect()
}

/// The model with its non-VC sources (unbalance, inner-race and ball pits) scaled by `t`.
fn scaled(model: &Model, t: f64) -> Model {
    let mut m = model.clone();
    m.rotor.unbalance_kg_m *= t;
    let scale = |d: &mut super::model::Defect| {
        if d.race != Race::Outer {
            d.depth_m *= t;
        }
    };
    if let Some(d) = m.defect.as_mut() {
        scale(d);
    }
    for d in m.defects.iter_mut() {
        scale(d);
    }
    m
}

/// The start from the study-form HB solution of the model without its non-VC sources: its
/// mean and VC harmonics placed on the lines `h·e_VC` (`h·Nb·e_FTF` with a ball defect).
fn start_from_d1(model: &Model, rpm: f64, o: &TorusOptions, t: &Torus, b: &[Base]) -> Vec<f64> {
    let mut reduced = model.clone();
    reduced.rotor.unbalance_kg_m = 0.0;
    let outer: Vec<_> = model
        .all_defects()
        .filter(|d| d.race == Race::Outer)
        .cloned()
        .collect();
    reduced.defects.clear();
    reduced.defect = None;
    let mut z = vec![0.0; t.dim()];
    if outer.len() <= 1 {
        reduced.defect = outer.into_iter().next();
        let mut spec = super::solve::SolveSpec::new(reduced, rpm);
        spec.options.harmonics = o.harmonics.max(1);
        spec.options.samples = spec.options.samples.max(4 * o.harmonics + 2);
        if let Ok(sol) = super::solve::solve(&spec, None) {
            if sol.converged {
                let vc_k: Vec<i64> = b
                    .iter()
                    .map(|b| match b.name {
                        "VC" => 1,
                        "FTF" => i64::from(model.bearing.balls),
                        _ => 0,
                    })
                    .collect();
                let (x0, xc, xs) = sol.direction(0);
                let (y0, yc, ys) = sol.direction(1);
                z[0] = x0;
                z[1] = y0;
                for h in 0..sol.harmonics {
                    let target: Vec<i64> = vc_k.iter().map(|a| a * (h as i64 + 1)).collect();
                    if let Some(l) = t.k.iter().position(|k| *k == target) {
                        z[2 + 4 * l..6 + 4 * l].copy_from_slice(&[xc[h], xs[h], yc[h], ys[h]]);
                    }
                }
                return z;
            }
        }
    }
    let nd = Nondim::new(model, rpm);
    let st = super::solve::static_equilibrium(&nd, 256);
    z[0] = st.z[0];
    z[1] = st.z[1];
    z
}

/// The coefficients of `prev` matched to the lines of `t` by `k`.
fn start_from_prev(prev: &LineFit, t: &Torus) -> Vec<f64> {
    let mut z = vec![0.0; t.dim()];
    z[0] = prev.mean[0];
    z[1] = prev.mean[1];
    let map: std::collections::HashMap<&Vec<i64>, usize> =
        prev.k.iter().enumerate().map(|(i, k)| (k, i)).collect();
    for (l, k) in t.k.iter().enumerate() {
        if let Some(&i) = map.get(k) {
            z[2 + 4 * l..6 + 4 * l].copy_from_slice(&prev.coef[i]);
        }
    }
    z
}

/// The grid of a cold start's first Newton run: each axis of `dims` halved while the lines
/// stay resolvable (`N > 2·max|k|`).
fn coarse_dims(dims: &[usize], k: &[Vec<i64>]) -> Vec<usize> {
    dims.iter()
        .enumerate()
        .map(|(a, &n)| {
            let m = k.iter().map(|k| k[a].unsigned_abs()).max().unwrap_or(0) as usize;
            if n / 2 > 2 * m {
                n / 2
            } else {
                n
            }
        })
        .collect()
}

/// A cold start's first run (module doc, Start): [`Torus::relax`] and Newton to
/// [`COARSE_TOL`] on the coarse grid ([`coarse_dims`]) from `z0`; its answer when it
/// converged, else `z0` (with the run's iterations either way).
fn coarse_start(nd: &Nondim, roles: &[Role], t: &Torus, z0: &[f64]) -> (Vec<f64>, Outcome) {
    let dims = coarse_dims(t.grid(), &t.k);
    let none = Outcome {
        z: z0.to_vec(),
        converged: false,
        iterations: 0,
        gmres: 0,
        residual_norm: f64::NAN,
        reason: None,
    };
    if dims == t.grid() {
        return (z0.to_vec(), none);
    }
    let mut tc = Torus::new(
        nd,
        &nd.excitation,
        roles,
        t.k.clone(),
        t.freq.clone(),
        &dims,
    );
    tc.budget = t.budget;
    let mut z = z0.to_vec();
    tc.relax(&mut z, RELAX_STEPS);
    let r = tc.newton_to(&z, MAX_NEWTON, COARSE_TOL);
    if r.converged {
        (r.z.clone(), r)
    } else {
        (z0.to_vec(), r)
    }
}

/// The torus HB of `model` (valid, not in the study's form) at `rpm`. `Err` only when the set
/// exceeds the limits (422 naming the figure) or the run is cancelled; a Newton failure is an
/// answer with `converged: false` and its `reason`.
pub fn solve(
    model: &Model,
    rpm: f64,
    o: &TorusOptions,
    prev: Option<&LineFit>,
) -> Result<TorusSolution> {
    let kin = Frequencies::new(&model.bearing, rpm);
    let nd = Nondim::new(model, rpm);
    let (orders, k, freq, rates, roles, dims, b) = layout(model, &kin, &nd, o)?;
    let mut t = Torus::new(&nd, &nd.excitation, &roles, k, freq, &dims);
    let mut total = 0;
    let mut gmres = 0;
    let mut continued = false;
    let mut out = None;
    if let Some(p) = prev {
        let z0 = start_from_prev(p, &t);
        let r = t.newton(&z0, MAX_NEWTON);
        total += r.iterations;
        gmres += r.gmres;
        if r.converged {
            out = Some(r);
        }
    }
    let z_start = start_from_d1(model, rpm, o, &t, &b);
    if out.is_none() {
        let (z0, c) = coarse_start(&nd, &roles, &t, &z_start);
        total += c.iterations;
        gmres += c.gmres;
        t.set_used(gmres);
        let r = t.newton(&z0, MAX_NEWTON);
        total += r.iterations;
        gmres += r.gmres;
        out = Some(r);
    }
    let mut r =
        out.unwrap_or_else(|| Outcome::fail(z_start.clone(), 0, 0, f64::NAN, String::new()));
    if !r.converged {
        super::cancel::check()?;
        // Continuation in the strength of the non-VC sources.
        let first_reason = r.reason.clone();
        let (mut s, mut ds) = (0.0f64, 0.25f64);
        let mut z = z_start;
        let mut steps = 0;
        let mut ok = true;
        while s < 1.0 {
            steps += 1;
            if steps > 40 || ds < 1e-3 || super::cancel::requested() {
                ok = false;
                break;
            }
            let s_new = (s + ds).min(1.0);
            let m = scaled(model, s_new);
            let ndm = Nondim::new(&m, rpm);
            let mut tm = Torus::new(
                &ndm,
                &ndm.excitation,
                &roles,
                t.k.clone(),
                t.freq.clone(),
                &dims,
            );
            tm.set_used(gmres);
            if tm.budget == 0 {
                ok = false;
                break;
            }
            let rr = tm.newton(&z, MAX_NEWTON);
            total += rr.iterations;
            gmres += rr.gmres;
            if rr.converged {
                z = rr.z;
                s = s_new;
                ds *= 1.5;
            } else {
                ds *= 0.5;
            }
        }
        continued = true;
        t.set_used(gmres);
        r = if ok {
            let rr = t.newton(&z, MAX_NEWTON);
            total += rr.iterations;
            gmres += rr.gmres;
            rr
        } else {
            Outcome::fail(
                z,
                r.iterations,
                r.gmres,
                r.residual_norm,
                format!(
                    "{}; continuation in the sources' strength stopped at {s:.3} of 1",
                    first_reason.unwrap_or_default()
                ),
            )
        };
    }
    super::cancel::check()?;
    // The estimate reads lines outside the set: the force of the final point by the full FFT.
    t.aft.set_band(None);
    if t.force_at == r.z {
        // The last evaluation with the stiffness was at the answer: its force grid, unpruned.
        let mut g = t.force_grid.clone();
        t.aft.fft(&mut g, false);
        t.buf = g;
    } else {
        let mut rr = vec![0.0; t.dim()];
        t.residual(&r.z, &mut rr, true);
    }
    let te = t.truncation_estimate(&rates, &orders);
    let coef: Vec<[f64; 4]> = (0..t.k.len())
        .map(|l| {
            [
                r.z[2 + 4 * l],
                r.z[3 + 4 * l],
                r.z[4 + 4 * l],
                r.z[5 + 4 * l],
            ]
        })
        .collect();
    Ok(TorusSolution {
        bases: b,
        lines: LineFit {
            k: t.k.clone(),
            freq: t.freq.clone(),
            mean: [r.z[0], r.z[1]],
            coef,
            residual_rms: 0.0,
        },
        converged: r.converged,
        iterations: r.iterations,
        total_iterations: total,
        gmres_iterations: gmres,
        residual_norm: r.residual_norm,
        truncation_estimate: te,
        continued,
        reason: r.reason,
        grid: dims,
    })
}
