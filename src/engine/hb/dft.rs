//! The pruned transforms of the AFT (MODEL.md E14): the synthesis needs only the `2K + 1`
//! harmonics of the ansatz as input and the projections only the harmonics up to `2K` of the
//! force and stiffness samples as output, of `N` (1024 at the study's K = 8). Decimation in
//! time by `R = 8`: with `n = R·j + r` and `M = N/R`,
//!
//! `F[k] = Σ_r W_N^{rk} G_r[k mod M]`, `G_r = DFT_M(f[R·j + r])`, `W_N = e^{−2πi/N}`,
//!
//! so `R` transforms of length `M` (one batched call) and `R` multiply-adds per needed bin
//! replace the full transform's first radix-`R` stage; the synthesis is the same read
//! backwards (each of the `R` inverse transforms has the same `2K + 1` non-zero inputs, times
//! `W_N^{−rk}`). The decimated order `R·j + r ↦ r·M + j` is taken by the loops that pack the
//! samples into the buffer and unpack them from it, which read or write every sample anyway.
//! The results agree with the full transform to round-off (test below).

use super::C64;
use rustfft::{Fft, FftPlanner};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The decimation factor.
pub(super) const R: usize = 8;

/// Plans and twiddles of the pruned transforms for one `N`.
pub(super) struct Pruned {
    /// `M = N/R`.
    pub(super) m: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    /// `W_N^j = e^{−2πij/N}`, `j < N`.
    tw: Vec<C64>,
    /// `W_N^{rq}` at `r·QN + q` for `r < R`, `q < QN = M/2 + 1` (every bin `q ≤ 2K < M/2`).
    tr: Vec<C64>,
}

/// `QN` of [`Pruned::tr`].
fn qn(m: usize) -> usize {
    m / 2 + 1
}

impl Pruned {
    /// The shared transforms for `n` samples and `k` harmonics, when they apply: `N = R·M`
    /// with `M > 4K` (so the bins `0..=2K` and `N−2K..N` fall on distinct residues mod `M`,
    /// which lets the last stage write each bin over the one input only it reads) and
    /// `M ≥ 16`.
    pub(super) fn shared(n: usize, k: usize) -> Option<Arc<Pruned>> {
        type Cache = Mutex<(FftPlanner<f64>, HashMap<usize, Arc<Pruned>>)>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        if !n.is_multiple_of(R) || n / R <= 4 * k || n / R < 16 {
            return None;
        }
        let cache = CACHE.get_or_init(|| Mutex::new((FftPlanner::new(), HashMap::new())));
        let mut guard = cache.lock().unwrap_or_else(|e| e.into_inner());
        let (planner, map) = &mut *guard;
        if let Some(p) = map.get(&n) {
            return Some(p.clone());
        }
        let m = n / R;
        let tw: Vec<C64> = (0..n)
            .map(|j| {
                let (s, c) = (2.0 * std::f64::consts::PI * j as f64 / n as f64).sin_cos();
                C64::new(c, -s)
            })
            .collect();
        let tr = (0..R)
            .flat_map(|r| (0..qn(m)).map(move |q| (r, q)))
            .map(|(r, q)| tw[(r * q) % n])
            .collect();
        let p = Arc::new(Pruned {
            m,
            fwd: planner.plan_fft_forward(m),
            inv: planner.plan_fft_inverse(m),
            tw,
            tr,
        });
        if map.len() > 64 {
            map.clear();
        }
        map.insert(n, p.clone());
        Some(p)
    }

    /// The in-place scratch length the batched transforms need.
    pub(super) fn scratch_len(&self) -> usize {
        self.fwd
            .get_inplace_scratch_len()
            .max(self.inv.get_inplace_scratch_len())
    }

    /// `buf` holds a signal in decimated order (`buf[r·M + j] = f[R·j + r]`); leaves the bins
    /// `0..=h` (and with `negative`, `N−h..N`) of its DFT at their own indices (the other
    /// entries are left undefined). `acc` is working space. Needs `h ≤ 2K` of
    /// [`Pruned::shared`].
    #[inline]
    pub(super) fn forward(
        &self,
        buf: &mut [C64],
        scratch: &mut [C64],
        h: usize,
        negative: bool,
        acc: &mut Vec<C64>,
    ) {
        let (m, n, qn) = (self.m, buf.len(), qn(self.m));
        self.fwd.process_with_scratch(buf, scratch);
        // Bin q reads G_r[q], bin N − q reads G_r[M − q] (twiddle W_N^{−rq}), for every r:
        // one contiguous run of each G_r per sign, accumulated in `acc` (positive bins, then
        // negative ones), written back once every G_r has been read.
        acc.clear();
        acc.extend_from_slice(&buf[..=h]);
        if negative {
            acc.extend((1..=h).map(|q| buf[m - q]));
        }
        let (pos, neg) = acc.split_at_mut(h + 1);
        for r in 1..R {
            let row = &buf[r * m..(r + 1) * m];
            let t = &self.tr[r * qn..r * qn + h + 1];
            for ((a, &w), &g) in pos.iter_mut().zip(t).zip(&row[..=h]) {
                *a += w * g;
            }
            if negative {
                for (q, a) in (1..=h).zip(neg.iter_mut()) {
                    *a += t[q].conj() * row[m - q];
                }
            }
        }
        buf[..=h].copy_from_slice(pos);
        if negative {
            for (q, &a) in (1..=h).zip(neg.iter()) {
                buf[n - q] = a;
            }
        }
    }

    /// Fills `buf` with the inverse DFT (unnormalised, like rustfft's) of the spectrum whose
    /// only non-zero bins are `spec[k]` at `k` and `spec_neg[k − 1]` at `N − k`, in decimated
    /// order (`buf[r·M + j]` is sample `R·j + r`). Needs `K < M/4`.
    pub(super) fn inverse(
        &self,
        buf: &mut [C64],
        scratch: &mut [C64],
        spec: &[C64],
        spec_neg: &[C64],
    ) {
        let (m, n) = (self.m, buf.len());
        buf.fill(C64::default());
        for r in 0..R {
            let row = &mut buf[r * m..(r + 1) * m];
            // W_N^{−rk} = conj(W_N^{rk}) for bin k, W_N^{rk} for bin N − k.
            let mut idx = 0;
            row[0] = spec[0];
            for (kk, (&p, &q)) in spec[1..].iter().zip(spec_neg).enumerate() {
                idx += r;
                if idx >= n {
                    idx -= n;
                }
                let w = self.tw[idx];
                row[kk + 1] = p * w.conj();
                row[m - kk - 1] = q * w;
            }
        }
        self.inv.process_with_scratch(buf, scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pruned forward bins and inverse samples agree with rustfft's full transforms to
    /// round-off: both sum the same N terms with twiddles accurate to an ulp, so the error is
    /// ~log2(N)·1e-16 of the signal's ℓ1 size; 1e-12 of it leaves a 100-fold margin and a
    /// wrong bin or index would miss by O(1).
    #[test]
    fn pruned_transforms_match_the_full_ones() {
        let (n, k) = (1024, 8);
        let p = Pruned::shared(n, k).expect("applies at N = 1024, K = 8");
        assert!(Pruned::shared(1020, 8).is_none());
        let mut planner = FftPlanner::<f64>::new();
        let (full_f, full_i) = (planner.plan_fft_forward(n), planner.plan_fft_inverse(n));
        let mut scratch = vec![C64::default(); p.scratch_len().max(n)];
        let sig: Vec<C64> = (0..n)
            .map(|i| {
                let t = i as f64;
                C64::new((0.37 * t).sin() + 0.1 * t / n as f64, (0.011 * t * t).cos())
            })
            .collect();
        let l1: f64 = sig.iter().map(|c| c.norm()).sum();
        let mut full = sig.clone();
        full_f.process(&mut full);
        let mut dec = vec![C64::default(); n];
        for (i, &s) in sig.iter().enumerate() {
            dec[(i % R) * p.m + i / R] = s;
        }
        p.forward(&mut dec, &mut scratch, 2 * k, true, &mut Vec::new());
        for b in (0..=2 * k).chain(n - 2 * k..n) {
            assert!((dec[b] - full[b]).norm() <= 1e-12 * l1, "bin {b}");
        }
        // Inverse: a spectrum with bins 0..=K and N−K..N.
        let spec: Vec<C64> = (0..=k)
            .map(|h| C64::new(1.0 / (1.0 + h as f64), 0.3 * h as f64))
            .collect();
        let neg: Vec<C64> = (1..=k)
            .map(|h| C64::new(-0.2 * h as f64, 1.0 / (2.0 + h as f64)))
            .collect();
        let mut full = vec![C64::default(); n];
        full[..=k].copy_from_slice(&spec);
        for h in 1..=k {
            full[n - h] = neg[h - 1];
        }
        let l1: f64 = full.iter().map(|c| c.norm()).sum();
        full_i.process(&mut full);
        p.inverse(&mut dec, &mut scratch, &spec, &neg);
        for i in 0..n {
            let d = dec[(i % R) * p.m + i / R];
            assert!((d - full[i]).norm() <= 1e-12 * l1, "sample {i}");
        }
    }
}
