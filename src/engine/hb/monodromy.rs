//! The monodromy matrix of an HB orbit from its AFT stiffness samples ([`super::Hb::monodromy`],
//! the variational equation of E12 with the stiffness E19), piecewise exact per sample.

use crate::engine::contact::Samples;

/// The product of the per-sample Taylor exponentials of [`Hb::monodromy`], rows of 4.
pub(super) fn monodromy_product(
    out: &Samples,
    n: usize,
    h: f64,
    zeta: f64,
    kb: f64,
) -> [[f64; 4]; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { monodromy_product_avx2(out, n, h, zeta, kb) };
        }
    }
    monodromy_product_generic(out, n, h, zeta, kb)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn monodromy_product_avx2(
    out: &Samples,
    n: usize,
    h: f64,
    zeta: f64,
    kb: f64,
) -> [[f64; 4]; 4] {
    monodromy_product_generic(out, n, h, zeta, kb)
}

/// Independent chains of [`monodromy_product_generic`]: the period is cut into this many
/// stretches, each stretch's product runs from the identity, interleaved with the others'
/// (each sample's update is a chain of dependent operations, so one chain leaves the FPU idle
/// most of the time), and the stretches' products are multiplied at the end.
const CHAINS: usize = 4;

/// The 4×4 identity, each stretch's start.
const EYE: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

#[inline(always)]
fn monodromy_product_generic(out: &Samples, n: usize, h: f64, zeta: f64, kb: f64) -> [[f64; 4]; 4] {
    let (kxx_s, kxy_s, kyy_s) = (&out.kxx[..n], &out.kxy[..n], &out.kyy[..n]);
    // Stretch c holds the samples c·len..(c + 1)·len, the last one also the remainder.
    let len = n / CHAINS;
    let mut phi = [EYE; CHAINS];
    for i in 0..len {
        for (c, p) in phi.iter_mut().enumerate() {
            let i = c * len + i;
            sample_step(p, (kxx_s[i] + kb, kxy_s[i], kyy_s[i]), h, zeta);
        }
    }
    for i in CHAINS * len..n {
        sample_step(
            &mut phi[CHAINS - 1],
            (kxx_s[i] + kb, kxy_s[i], kyy_s[i]),
            h,
            zeta,
        );
    }
    // Φ = Φ_last ⋯ Φ_1 Φ_0 (later stretches act after earlier ones).
    let mut total = phi[0];
    for p in &phi[1..] {
        let mut m = [[0.0; 4]; 4];
        for (r, row) in m.iter_mut().enumerate() {
            for (k, &a) in p[r].iter().enumerate() {
                for j in 0..4 {
                    row[j] += a * total[k][j];
                }
            }
        }
        total = m;
    }
    total
}

/// One sample's `Φ ← exp(hA)Φ` with the stiffness `(kxx + k̄, kxy, kyy)`, by Horner applied to
/// Φ itself, Φ + B(Φ + B/2(Φ + B/3(Φ + B/4·Φ))), with B = hA's structure (rows 0–1 are h·rows
/// 2–3 of the operand): 4 cheap products per sample instead of a 4×4 matrix exponential. Each
/// row is one 4-wide vector (the columns of Φ), so every line below is one vector operation.
#[inline(always)]
fn sample_step(phi: &mut [[f64; 4]; 4], (kxx, kxy, kyy): (f64, f64, f64), h: f64, zeta: f64) {
    let mut acc = *phi;
    for q in [4.0, 3.0, 2.0, 1.0] {
        let hf = h * (1.0 / q);
        let [m0, m1, m2, m3] = acc;
        for j in 0..4 {
            acc[0][j] = phi[0][j] + hf * m2[j];
            acc[1][j] = phi[1][j] + hf * m3[j];
            acc[2][j] = phi[2][j] + -hf * (kxx * m0[j] + kxy * m1[j] + zeta * m2[j]);
            acc[3][j] = phi[3][j] + -hf * (kxy * m0[j] + kyy * m1[j] + zeta * m3[j]);
        }
    }
    *phi = acc;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stretches' products multiplied together equal one chain over the whole period (the
    /// same per-sample steps, associated differently: round-off, 1e-13 of the largest entry),
    /// with a sample count that leaves a remainder for the last stretch.
    #[test]
    fn the_chained_stretches_equal_one_chain() {
        let n = 1027;
        let wave = |a: f64, f: f64, c: f64| -> Vec<f64> {
            (0..n).map(|i| c + a * (f * i as f64).sin()).collect()
        };
        let out = Samples {
            kxx: wave(3.0, 0.011, 4.0),
            kxy: wave(1.0, 0.017, 0.2),
            kyy: wave(2.0, 0.013, 6.0),
            ..Samples::default()
        };
        let (h, zeta, kb) = (std::f64::consts::TAU / n as f64, 0.05, 0.3);
        let mut one = EYE;
        for i in 0..n {
            sample_step(&mut one, (out.kxx[i] + kb, out.kxy[i], out.kyy[i]), h, zeta);
        }
        let chained = monodromy_product(&out, n, h, zeta, kb);
        let scale = one.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in chained.iter().flatten().zip(one.iter().flatten()) {
            assert!((a - b).abs() <= 1e-13 * scale, "{a} vs {b} (scale {scale})");
        }
        // The chains must differ from the identity (a real product, not an empty one).
        assert!((one[0][0] - 1.0).abs() > 0.1, "{}", one[0][0]);
    }
}
