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

#[inline(always)]
fn monodromy_product_generic(out: &Samples, n: usize, h: f64, zeta: f64, kb: f64) -> [[f64; 4]; 4] {
    // Φ ← exp(hA)Φ by Horner applied to Φ itself, Φ + B(Φ + B/2(Φ + B/3(Φ + B/4·Φ))),
    // with B = hA's structure (rows 0–1 are h·rows 2–3 of the operand): 4 cheap products
    // per sample instead of 4×4 matrix exponentials. Each row is one 4-wide vector (the
    // columns of Φ), so every line below is one vector operation.
    let mut phi = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let (kxx_s, kxy_s, kyy_s) = (&out.kxx[..n], &out.kxy[..n], &out.kyy[..n]);
    for i in 0..n {
        let (kxx, kxy, kyy) = (kxx_s[i] + kb, kxy_s[i], kyy_s[i]);
        let mut acc = phi;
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
        phi = acc;
    }
    phi
}
