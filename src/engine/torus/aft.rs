//! The AFT on the d-torus (MODEL.md E28): synthesis of `(X, Y)` on the `N_1 × … × N_d` grid by a
//! d-dimensional inverse FFT, the contact force and stiffness at every grid point (E8–E10, E19
//! with the reductions of E11, E25, E26), the unbalance (E24), and the projection back on the
//! line set by a forward FFT.
//!
//! Coverage: a grid point stands for the cell `[τ_a − h_a/2, τ_a + h_a/2)` along the axis `a`
//! in which a defect passes (the cage axis for outer- and inner-race pits, the spin axis for a
//! ball pit); the point's force is split by the exact fraction of that cell the ball spends in
//! the pit, as contact.rs `Coverage` does for d = 1 (§3). Two pits covering one ball in one
//! cell add their corrections independently (exact unless both cover part of the same cell).

use super::super::contact::{ball, range};
use super::super::excitation::{wrapped, Excitation};
use super::super::model::{Nondim, Race};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftNum, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

type C64 = Complex<f64>;
type C32 = Complex<f32>;
type Plans<T> = (Arc<dyn Fft<T>>, Arc<dyn Fft<T>>);
const TAU: f64 = 2.0 * PI;
/// Padding (complex values) between the gathered lines of a strided FFT pass.
const LINE_PAD: usize = 4;

/// What a torus axis is (its angle's meaning).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Role {
    /// The cage: `θ_c = scale·τ` (`scale = 1/Nb` for the VC axis, 1 for the FTF axis).
    Cage(f64),
    /// The shaft angle `θ_s = τ`.
    Shaft,
    /// A ball's spin `ψ − ψ0 = τ`.
    Spin,
}

/// One defect's coverage of one ball at one grid point.
#[derive(Debug, Clone, Copy)]
struct Cover {
    point: u32,
    ball: u16,
    frac: f64,
    depth: f64,
}

/// The fraction of `[lo, hi]` whose wrapped distance from `c` is below `half`.
pub fn window_fraction(lo: f64, hi: f64, c: f64, half: f64) -> f64 {
    let (a, b) = (lo - c, hi - c);
    let m0 = ((a - half) / TAU).floor() as i64;
    let m1 = ((b + half) / TAU).ceil() as i64;
    let mut sum = 0.0;
    for m in m0..=m1 {
        let (p, q) = (TAU * m as f64 - half, TAU * m as f64 + half);
        sum += (q.min(b) - p.max(a)).max(0.0);
    }
    (sum / (hi - lo)).min(1.0)
}

/// The contact kernel's buffers for one run of points sharing a cage index.
#[derive(Debug, Default)]
struct Kernel {
    x: Vec<f64>,
    y: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    kxx: Vec<f64>,
    kxy: Vec<f64>,
    kyy: Vec<f64>,
}

impl Kernel {
    fn resize(&mut self, n: usize) {
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.fx,
            &mut self.fy,
            &mut self.kxx,
            &mut self.kxy,
            &mut self.kyy,
        ] {
            v.resize(n, 0.0);
        }
    }

    fn clear(&mut self, stiffness: bool) {
        self.fx.fill(0.0);
        self.fy.fill(0.0);
        if stiffness {
            self.kxx.fill(0.0);
            self.kxy.fill(0.0);
            self.kyy.fill(0.0);
        }
    }

    /// Adds one ball (direction `(c, s)`) at every point of the run: `ball` (E9, E19)
    /// without a branch (a ball out of contact adds zeros).
    #[inline(always)]
    fn ball_pass(&mut self, c: f64, s: f64, gap: f64, stiffness: bool) {
        let n = self.x.len();
        let (x, y) = (&self.x[..n], &self.y[..n]);
        let (fx, fy) = (&mut self.fx[..n], &mut self.fy[..n]);
        if stiffness {
            let (kxx, kxy, kyy) = (&mut self.kxx[..n], &mut self.kxy[..n], &mut self.kyy[..n]);
            for i in 0..n {
                let d = x[i] * c + y[i] * s - gap;
                let d = if d > 0.0 { d } else { 0.0 };
                let r = d.sqrt();
                let (q, k) = (d * r, 1.5 * r);
                fx[i] += q * c;
                fy[i] += q * s;
                kxx[i] += k * c * c;
                kxy[i] += k * c * s;
                kyy[i] += k * s * s;
            }
        } else {
            for i in 0..n {
                let d = x[i] * c + y[i] * s - gap;
                let d = if d > 0.0 { d } else { 0.0 };
                let q = d * d.sqrt();
                fx[i] += q * c;
                fy[i] += q * s;
            }
        }
    }
}

/// The AFT evaluator of one torus grid.
pub struct Aft {
    /// Grid sizes per axis.
    pub dims: Vec<usize>,
    strides: Vec<usize>,
    /// Grid points.
    pub total: usize,
    roles: Vec<Role>,
    cage_axis: usize,
    shaft_axis: Option<usize>,
    nb: usize,
    /// `cos θ_j`, `sin θ_j` per (cage index, ball).
    trig: Vec<(f64, f64)>,
    cover: Vec<Cover>,
    /// Unbalance force per shaft index.
    unb: Vec<(f64, f64)>,
    kappa: f64,
    gap: f64,
    kbar: f64,
    load: f64,
    f64s: Ffts<f64>,
    f32s: Option<Ffts<f32>>,
    band: Option<Vec<usize>>,
    kern: Kernel,
    /// Stiffness samples of the last evaluation with stiffness (`k̄` in `kxx`).
    pub kxx: Vec<f64>,
    /// `∂f_x/∂Y`.
    pub kxy: Vec<f64>,
    /// `∂f_y/∂Y`.
    pub kyy: Vec<f64>,
}

impl Aft {
    /// The grid `dims` for the axes `roles` of `nd`'s excitation.
    pub fn new(nd: &Nondim, ex: &Excitation, roles: &[Role], dims: &[usize]) -> Aft {
        let d = dims.len();
        let mut strides = vec![1usize; d];
        for i in (0..d.saturating_sub(1)).rev() {
            strides[i] = strides[i + 1] * dims[i + 1];
        }
        let total: usize = dims.iter().product();
        let cage_axis = roles
            .iter()
            .position(|r| matches!(r, Role::Cage(_)))
            .unwrap_or(0);
        let scale = match roles[cage_axis] {
            Role::Cage(s) => s,
            _ => 1.0,
        };
        let shaft_axis = roles.iter().position(|r| *r == Role::Shaft);
        let spin_axis = roles.iter().position(|r| *r == Role::Spin);
        let nb = ex.balls;
        let nbf = nb as f64;
        let n1 = dims[cage_axis];
        let h1 = TAU / n1 as f64;
        let mut trig = Vec::with_capacity(n1 * nb);
        for i in 0..n1 {
            for j in 0..nb {
                let th = TAU * j as f64 / nbf + scale * h1 * i as f64;
                let (s, c) = th.sin_cos();
                trig.push((c, s));
            }
        }
        let angle = |axis: Option<usize>, p: usize| -> f64 {
            axis.map_or(0.0, |a| {
                TAU * ((p / strides[a]) % dims[a]) as f64 / dims[a] as f64
            })
        };
        let mut cover = Vec::new();
        for def in ex.sources() {
            let half = 0.5 * def.span;
            match def.race {
                Race::Outer | Race::Inner => {
                    // Along the cage axis: the ball's angle sweeps scale·h1 over a cell.
                    let w = 0.5 * scale * h1;
                    let lim = half + w + 1e-12;
                    // A cheap test first: cos(θ − centre) well below cos(lim) is certainly
                    // outside (the exact test below decides the rest, so the list is the same).
                    let far = if lim < 3.0 { lim.cos() - 1e-9 } else { -2.0 };
                    let centre_of = |p: usize| {
                        if def.race == Race::Outer {
                            def.center
                        } else {
                            def.center + angle(shaft_axis, p)
                        }
                    };
                    let ns = shaft_axis.map_or(1, |a| dims[a]);
                    let centre_trig: Vec<(f64, f64)> = (0..ns)
                        .map(|i| {
                            let p = shaft_axis.map_or(0, |a| i * strides[a]);
                            let (s, c) = centre_of(p).sin_cos();
                            (c, s)
                        })
                        .collect();
                    for p in 0..total {
                        let i1 = (p / strides[cage_axis]) % n1;
                        let centre = centre_of(p);
                        let (cc, cs) =
                            centre_trig[shaft_axis.map_or(0, |a| (p / strides[a]) % dims[a])];
                        for j in 0..nb {
                            let (tc, ts) = trig[i1 * nb + j];
                            if tc * cc + ts * cs < far {
                                continue;
                            }
                            let th = TAU * j as f64 / nbf + scale * h1 * i1 as f64;
                            if wrapped(th, centre).abs() > lim {
                                continue;
                            }
                            let f = window_fraction(th - w, th + w, centre, half);
                            if f > 0.0 {
                                cover.push(Cover {
                                    point: p as u32,
                                    ball: j as u16,
                                    frac: f,
                                    depth: def.depth,
                                });
                            }
                        }
                    }
                }
                Race::Ball => {
                    let a = spin_axis.unwrap_or(0);
                    let w = 0.5 * TAU / dims[a] as f64;
                    for p in 0..total {
                        let psi = def.spin_phase + angle(Some(a), p);
                        let f = window_fraction(psi - w, psi + w, 0.0, half)
                            + window_fraction(psi - w, psi + w, PI, half);
                        if f > 0.0 {
                            cover.push(Cover {
                                point: p as u32,
                                ball: def.ball as u16,
                                frac: f.min(1.0),
                                depth: def.depth,
                            });
                        }
                    }
                }
            }
        }
        let unb = match shaft_axis {
            Some(a) => (0..dims[a])
                .map(|i| {
                    let t = TAU * i as f64 / dims[a] as f64 + ex.unbalance_phase;
                    let (s, c) = t.sin_cos();
                    (ex.unbalance * c, ex.unbalance * s)
                })
                .collect(),
            None => vec![(0.0, 0.0)],
        };
        Aft {
            dims: dims.to_vec(),
            strides,
            total,
            roles: roles.to_vec(),
            cage_axis,
            shaft_axis,
            nb,
            trig,
            cover,
            unb,
            kappa: nd.kappa,
            gap: nd.gap,
            kbar: nd.kbar,
            load: nd.load,
            f64s: Ffts::new(dims),
            f32s: None,
            band: None,
            kern: Kernel::default(),
            kxx: vec![0.0; total],
            kxy: vec![0.0; total],
            kyy: vec![0.0; total],
        }
    }

    /// The axes' roles.
    pub fn roles(&self) -> &[Role] {
        &self.roles
    }

    /// The flat grid index of the wave vector `k` (negative entries wrap); `None` when some
    /// `|k_i| ≥ N_i/2` (the grid cannot resolve it).
    pub fn index(&self, k: &[i64]) -> Option<usize> {
        let mut p = 0;
        for (i, &ki) in k.iter().enumerate() {
            let n = self.dims[i] as i64;
            if 2 * ki.abs() >= n {
                return None;
            }
            p += (ki.rem_euclid(n) as usize) * self.strides[i];
        }
        Some(p)
    }

    /// Limits the transforms to the spectral band `|k_a| ≤ band[a]` per axis (the set's
    /// largest orders): the inverse FFT then skips the 1-D lines whose spectrum is zero, the
    /// forward FFT those whose result no line of the set reads. `None`: the full transform.
    pub fn set_band(&mut self, band: Option<Vec<usize>>) {
        self.band = band;
    }

    /// The band of [`Aft::set_band`].
    pub fn band(&self) -> Option<Vec<usize>> {
        self.band.clone()
    }

    /// The flat grid index of the wave vector `k`, every entry wrapped modulo its axis.
    pub fn wrap_index(&self, k: &[i64]) -> usize {
        k.iter()
            .enumerate()
            .map(|(i, &ki)| (ki.rem_euclid(self.dims[i] as i64) as usize) * self.strides[i])
            .sum()
    }

    /// Zeroes what an inverse [`Aft::fft`] reads of a spectrum: the band's box (every axis in
    /// the band), or all of `data` without a band. The inverse writes zeros for the indices
    /// outside the band along the axis of each pass instead of reading them.
    pub fn zero_spectrum<E: Copy + Default>(&self, data: &mut [E]) {
        let Some(band) = &self.band else {
            data.fill(E::default());
            return;
        };
        let d = self.dims.len();
        let lists: Vec<Vec<usize>> = (0..d)
            .map(|a| {
                (0..self.dims[a])
                    .filter(|&j| j.min(self.dims[a] - j) <= band[a])
                    .collect()
            })
            .collect();
        let last = d - 1;
        let mut ctr = vec![0usize; last];
        loop {
            let base: usize = (0..last).map(|a| lists[a][ctr[a]] * self.strides[a]).sum();
            for &j in &lists[last] {
                data[base + j] = E::default();
            }
            let mut a = last;
            loop {
                if a == 0 {
                    return;
                }
                a -= 1;
                ctr[a] += 1;
                if ctr[a] < lists[a].len() {
                    break;
                }
                ctr[a] = 0;
            }
        }
    }

    /// In-place d-dimensional FFT (unnormalised), forward or inverse. The inverse runs the
    /// axes in order and skips a 1-D line when an axis still to come is outside the band there
    /// (its input is zero); the forward runs them in reverse and skips a line when an axis
    /// already done is outside the band (its output is never read). With a band the forward
    /// result is exact only inside the band.
    pub fn fft(&mut self, data: &mut [C64], inverse: bool) {
        let g = Layout {
            dims: &self.dims,
            strides: &self.strides,
            total: self.total,
            band: self.band.as_deref(),
        };
        fft_nd(&g, &mut self.f64s, data, inverse);
    }

    /// `J·v`'s grid work in single precision (the Krylov products of GMRES, whose accuracy
    /// need only match the inexact Newton's forcing term; the f32 plans are made on first
    /// use): the inverse transform of the spectrum `data`, the product with the stiffness `k`
    /// (`[kxx, kxy, kyy]` per point), the forward transform ([`convolve_nd`]).
    pub fn convolve32(&mut self, data: &mut [C32], k: &[[f32; 3]]) {
        let g = Layout {
            dims: &self.dims,
            strides: &self.strides,
            total: self.total,
            band: self.band.as_deref(),
        };
        let f = self.f32s.get_or_insert_with(|| Ffts::new(g.dims));
        convolve_nd(&g, f, data, k);
    }

    /// The total force `f + k̄X e_x − u(τ) + w e_y` (the left side of E12 minus its right side,
    /// without inertia and damping; pits excluded, see [`Aft::cover_with`]) at every grid point
    /// of `(x, y)` packed as `x + iy` in `xy`, written into `out` as `fx + i fy`; with
    /// `stiffness`, also `kxx` (with `k̄`), `kxy`, `kyy`.
    pub fn force(&mut self, xy: &[C64], out: &mut [C64], stiffness: bool) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { self.force_avx2(xy, out, stiffness) };
                return;
            }
        }
        self.force_generic(xy, out, stiffness);
    }

    /// [`Aft::force`] compiled for AVX2 (four lanes of f64 in the kernel's loops; no FMA, so
    /// the same operations on every value and the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn force_avx2(&mut self, xy: &[C64], out: &mut [C64], stiffness: bool) {
        self.force_generic(xy, out, stiffness);
    }

    #[inline(always)]
    fn force_generic(&mut self, xy: &[C64], out: &mut [C64], stiffness: bool) {
        let nb = self.nb;
        let (gap, kap, kbar, load) = (self.gap, self.kappa, self.kbar, self.load);
        let (sc, nc) = (self.strides[self.cage_axis], self.dims[self.cage_axis]);
        let shaft = self.shaft_axis.map(|a| (self.strides[a], self.dims[a]));
        let outer = self.total / (sc * nc);
        // The points of one cage index come in runs of `sc` (the cage axis's stride): each
        // ball's direction is constant along a run, so the kernel runs ball by ball down the
        // run in structure-of-arrays form (vector instructions), summing the balls in the same
        // order as a point-by-point pass (the same results).
        let mut kr = std::mem::take(&mut self.kern);
        kr.resize(sc);
        for o in 0..outer {
            for i1 in 0..nc {
                let p0 = (o * nc + i1) * sc;
                for (i, v) in xy[p0..p0 + sc].iter().enumerate() {
                    kr.x[i] = v.re;
                    kr.y[i] = v.im;
                }
                kr.clear(stiffness);
                // The run's bounding box bounds each ball's `X cos θ + Y sin θ` (its direction is
                // constant along the run): a ball surely out of contact at every point of the
                // run would add only zeros, so it is skipped (the same results).
                let (xlo, xhi) = range(&kr.x);
                let (ylo, yhi) = range(&kr.y);
                let boxed =
                    xlo.is_finite() && xhi.is_finite() && ylo.is_finite() && yhi.is_finite();
                for &(c, s) in &self.trig[i1 * nb..(i1 + 1) * nb] {
                    if boxed {
                        let hi = if c >= 0.0 { xhi * c } else { xlo * c }
                            + if s >= 0.0 { yhi * s } else { ylo * s };
                        // A margin far above the bound's round-off.
                        let margin = 1e-9 * (1.0 + hi.abs() + gap.abs());
                        if hi < gap - margin {
                            continue;
                        }
                    }
                    kr.ball_pass(c, s, gap, stiffness);
                }
                for (i, v) in out[p0..p0 + sc].iter_mut().enumerate() {
                    let p = p0 + i;
                    let (ux, uy) = match shaft {
                        Some((st, n)) => self.unb[(p / st) % n],
                        None => (0.0, 0.0),
                    };
                    *v = C64::new(
                        kap * kr.fx[i] + kbar * kr.x[i] - ux,
                        kap * kr.fy[i] + load - uy,
                    );
                }
                if stiffness {
                    for i in 0..sc {
                        self.kxx[p0 + i] = kap * kr.kxx[i] + kbar;
                        self.kxy[p0 + i] = kap * kr.kxy[i];
                        self.kyy[p0 + i] = kap * kr.kyy[i];
                    }
                }
            }
        }
        self.kern = kr;
    }

    /// The pit corrections `frac·(Q(d − depth) − Q(d))` at the covered points of the positions
    /// `pos` (`x + iy`), added to `out` (and to the stiffness with `stiffness`).
    pub fn cover_with(&mut self, pos: &[C64], out: &mut [C64], stiffness: bool) {
        let nb = self.nb;
        let (sc, nc) = (self.strides[self.cage_axis], self.dims[self.cage_axis]);
        for cv in &self.cover {
            let p = cv.point as usize;
            let i1 = (p / sc) % nc;
            let (c, s) = self.trig[i1 * nb + cv.ball as usize];
            let d = pos[p].re * c + pos[p].im * s - self.gap;
            let (q1, k1) = ball(d);
            let (q2, k2) = ball(d - cv.depth);
            let dq = self.kappa * cv.frac * (q2 - q1);
            out[p] += C64::new(dq * c, dq * s);
            if stiffness {
                let dk = self.kappa * cv.frac * (k2 - k1);
                self.kxx[p] += dk * c * c;
                self.kxy[p] += dk * c * s;
                self.kyy[p] += dk * s * s;
            }
        }
    }
}

/// The grid's shape and band, as the transforms read them.
struct Layout<'a> {
    dims: &'a [usize],
    strides: &'a [usize],
    total: usize,
    band: Option<&'a [usize]>,
}

impl Layout<'_> {
    /// Whether index `j` of axis `a` lies in the band.
    #[inline]
    fn in_band(&self, a: usize, j: usize) -> bool {
        match self.band {
            Some(b) => j.min(self.dims[a] - j) <= b[a],
            None => true,
        }
    }

    /// The indices `lo..hi` of axis `a` outside the band (an inverse transform's zero input
    /// there), when there are any.
    #[inline]
    fn outside_band(&self, a: usize) -> Option<(usize, usize)> {
        let n = self.dims[a];
        match self.band {
            Some(b) if 2 * b[a] + 1 < n => Some((b[a] + 1, n - b[a])),
            _ => None,
        }
    }
}

/// The 1-D plans of every axis in one precision, with their buffers.
struct Ffts<T: FftNum> {
    plans: Vec<Plans<T>>,
    scratch: Vec<Complex<T>>,
    line: Vec<Complex<T>>,
}

impl<T: FftNum> Ffts<T> {
    fn new(dims: &[usize]) -> Ffts<T> {
        let mut planner = FftPlanner::new();
        let plans: Vec<Plans<T>> = dims
            .iter()
            .map(|&n| (planner.plan_fft_forward(n), planner.plan_fft_inverse(n)))
            .collect();
        let scratch_len = plans
            .iter()
            .map(|(f, i)| f.get_inplace_scratch_len().max(i.get_inplace_scratch_len()))
            .max()
            .unwrap_or(0);
        let maxn = dims.iter().copied().max().unwrap_or(1);
        let nil = Complex::new(T::zero(), T::zero());
        Ffts {
            plans,
            scratch: vec![nil; scratch_len],
            line: vec![nil; (maxn + LINE_PAD) * 64],
        }
    }
}

/// [`Aft::fft`] on the layout `g` with the plans `f`.
fn fft_nd<T: FftNum>(g: &Layout, f: &mut Ffts<T>, data: &mut [Complex<T>], inverse: bool) {
    let d = g.dims.len();
    let order: Vec<usize> = if inverse {
        (0..d).collect()
    } else {
        (0..d).rev().collect()
    };
    for (step, &a) in order.iter().enumerate() {
        // The axes whose band restricts the lines of this pass.
        let others = if inverse {
            &order[step + 1..]
        } else {
            &order[..step]
        };
        fft_pass(g, f, data, inverse, a, others);
    }
}

/// The 1-D transforms of [`fft_nd`] along axis `a`, skipping the lines outside the band of
/// the axes `others`.
fn fft_pass<T: FftNum>(
    g: &Layout,
    f: &mut Ffts<T>,
    data: &mut [Complex<T>],
    inverse: bool,
    a: usize,
    others: &[usize],
) {
    let nil = Complex::new(T::zero(), T::zero());
    let n = g.dims[a];
    let plan = if inverse {
        f.plans[a].1.clone()
    } else {
        f.plans[a].0.clone()
    };
    let stride = g.strides[a];
    let outer = g.total / (n * stride);
    // The inverse's input along axis `a` is zero outside the band: written, not read
    // (so a synthesis zeroes only the band's box, [`Aft::zero_spectrum`]).
    let zero = if inverse { g.outside_band(a) } else { None };
    // A line is (o, r): base o·n·stride + r, r < stride.
    let keep = |p: usize| -> bool {
        g.band.is_none()
            || others
                .iter()
                .all(|&b| g.in_band(b, (p / g.strides[b]) % g.dims[b]))
    };
    if stride == 1 {
        for o in 0..outer {
            let base = o * n;
            if keep(base) {
                if let Some((lo, hi)) = zero {
                    data[base + lo..base + hi].fill(nil);
                }
                plan.process_with_scratch(&mut data[base..base + n], &mut f.scratch);
            }
        }
        return;
    }
    // Batches of up to 64 lines along axis a, gathered contiguously (read and written
    // along rows of the grid, so both sides of the copy stream through memory). The
    // lines lie LINE_PAD apart beyond their length: at a power-of-two stride the 64
    // write streams of the gather would share two L1 sets and evict each other.
    let batch = 64usize;
    let ls = n + LINE_PAD;
    let mut rs: Vec<usize> = Vec::with_capacity(stride);
    for o in 0..outer {
        let base = o * n * stride;
        rs.clear();
        rs.extend((0..stride).filter(|&r| keep(base + r)));
        for chunk in rs.chunks(batch) {
            let cnt = chunk.len();
            let buf = &mut f.line[..cnt * ls];
            for i in 0..n {
                if zero.is_some_and(|(lo, hi)| i >= lo && i < hi) {
                    for b in 0..cnt {
                        buf[b * ls + i] = nil;
                    }
                    continue;
                }
                let row = base + i * stride;
                for (b, &r) in chunk.iter().enumerate() {
                    buf[b * ls + i] = data[row + r];
                }
            }
            for line in buf.chunks_exact_mut(ls) {
                plan.process_with_scratch(&mut line[..n], &mut f.scratch);
            }
            for i in 0..n {
                let row = base + i * stride;
                for (b, &r) in chunk.iter().enumerate() {
                    data[row + r] = buf[b * ls + i];
                }
            }
        }
    }
}

/// The Krylov product's grid work in single precision: the inverse transform of `data`, the
/// product with the stiffness `k` (`[kxx, kxy, kyy]` per point) and the forward transform,
/// as [`fft_nd`] inverse, the product, [`fft_nd`] forward, with the last axis's inverse and
/// forward transforms and the product fused row by row (the row stays in L1; one sweep of
/// the grid fewer each way). The last axis has stride 1.
fn convolve_nd(g: &Layout, f: &mut Ffts<f32>, data: &mut [C32], k: &[[f32; 3]]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { convolve_avx2(g, f, data, k) };
            return;
        }
    }
    convolve_generic(g, f, data, k);
}

/// [`convolve_nd`] compiled for AVX2 (the product eight lanes of f32 wide; no FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn convolve_avx2(g: &Layout, f: &mut Ffts<f32>, data: &mut [C32], k: &[[f32; 3]]) {
    convolve_generic(g, f, data, k);
}

#[inline(always)]
fn convolve_generic(g: &Layout, f: &mut Ffts<f32>, data: &mut [C32], k: &[[f32; 3]]) {
    let d = g.dims.len();
    let last = d - 1;
    let order: Vec<usize> = (0..d).collect();
    for a in 0..last {
        fft_pass(g, f, data, true, a, &order[a + 1..]);
    }
    let n = g.dims[last];
    let (fwd, inv) = (f.plans[last].0.clone(), f.plans[last].1.clone());
    let zero = g.outside_band(last);
    let nil = C32::new(0.0, 0.0);
    for (row, kr) in data.chunks_exact_mut(n).zip(k.chunks_exact(n)) {
        if let Some((lo, hi)) = zero {
            row[lo..hi].fill(nil);
        }
        inv.process_with_scratch(row, &mut f.scratch);
        for (w, k) in row.iter_mut().zip(kr) {
            let (dx, dy) = (w.re, w.im);
            *w = C32::new(k[0] * dx + k[1] * dy, k[1] * dx + k[2] * dy);
        }
        fwd.process_with_scratch(row, &mut f.scratch);
    }
    for a in (0..last).rev() {
        fft_pass(g, f, data, false, a, &order[a + 1..]);
    }
}
