//! Vectorised activations and small row kernels, compiled for AVX-512, AVX2+FMA and baseline
//! x86-64 (or any other target) and chosen at run time, so one binary is fast on the machine
//! it runs on and correct on any other.
//!
//! Softplus with sharpness β, `softplus(x) = ln(1 + e^{βx}) / β`, is evaluated as
//! `max(x, 0) + ln(1 + e^{-β|x|}) / β` with a range-reduced polynomial `exp` and a polynomial
//! `ln(1 + u)` on `[0, 1]`, both branch-free and division-free so the compiler vectorises the loops; its
//! absolute error is below 1e-6 (a test sweeps it).

use std::sync::OnceLock;

/// Instruction-set level picked at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Baseline code for the build target.
    Generic,
    /// x86-64 with AVX2 and FMA.
    Avx2,
    /// x86-64 with AVX-512F/VL.
    Avx512,
}

/// The best instruction set this CPU supports (detected once).
pub fn isa() -> Isa {
    static ISA: OnceLock<Isa> = OnceLock::new();
    *ISA.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::env::var_os("PHRIT_ENGINE_GENERIC").is_some() {
                return Isa::Generic;
            }
            if is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512vl")
                && is_x86_feature_detected!("fma")
            {
                return Isa::Avx512;
            }
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Generic
    })
}

/// Defines a public function whose body is compiled three times (AVX-512, AVX2+FMA, baseline)
/// and dispatched on [`isa`].
macro_rules! dispatched {
    ($(#[$meta:meta])* pub fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        pub fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                unsafe fn v4($($arg: $ty),*) { body($($arg),*) }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn v3($($arg: $ty),*) { body($($arg),*) }
                match isa() {
                    // SAFETY: the CPU supports the features these versions were compiled for.
                    Isa::Avx512 => return unsafe { v4($($arg),*) },
                    Isa::Avx2 => return unsafe { v3($($arg),*) },
                    Isa::Generic => {}
                }
            }
            body($($arg),*)
        }
    };
}

/// `e^z` for `z ≤ 0` (clamped below at -30, so nothing downstream is denormal): Cody-Waite reduction `z = n ln 2 + r`,
/// `|r| ≤ ln 2 / 2`, then a degree-7 Taylor polynomial; relative error about 2e-7.
#[inline(always)]
fn exp_nonpositive(z: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Adding 1.5·2²³ rounds to an integer held in the low mantissa bits: no float-to-int
    // conversion, so the loop vectorises everywhere.
    const SHIFTER: f32 = 12_582_912.0;
    let z = z.max(-30.0);
    let k = z.mul_add(std::f32::consts::LOG2_E, SHIFTER);
    let n = k - SHIFTER;
    let r = n.mul_add(-LN2_LO, n.mul_add(-LN2_HI, z));
    let p = 1.0 / 5040.0_f32;
    let p = p.mul_add(r, 1.0 / 720.0);
    let p = p.mul_add(r, 1.0 / 120.0);
    let p = p.mul_add(r, 1.0 / 24.0);
    let p = p.mul_add(r, 1.0 / 6.0);
    let p = p.mul_add(r, 0.5);
    let p = p.mul_add(r, 1.0);
    let p = p.mul_add(r, 1.0);
    let bits = (k
        .to_bits()
        .wrapping_sub(SHIFTER.to_bits())
        .wrapping_add(127))
        << 23;
    p * f32::from_bits(bits)
}

/// `ln(1 + u)` for `u ∈ [0, 1]`: a degree-8 Chebyshev fit (no division), absolute error
/// 2e-7 in f32.
#[inline(always)]
fn ln_1p_unit(u: f32) -> f32 {
    let p = -6.074_752_5e-3_f32;
    let p = p.mul_add(u, 3.441_791_2e-2);
    let p = p.mul_add(u, -9.231_231e-2);
    let p = p.mul_add(u, 1.647_818_9e-1);
    let p = p.mul_add(u, -2.391_897_2e-1);
    let p = p.mul_add(u, 3.313_336_6e-1);
    let p = p.mul_add(u, -4.998_011e-1);
    let p = p.mul_add(u, 9.999_914e-1);
    p.mul_add(u, 9.099_033e-8)
}

/// Fast softplus of one value (the kernels' formula).
#[inline(always)]
pub fn softplus_fast(x: f32, beta: f32) -> f32 {
    x.max(0.0) + ln_1p_unit(exp_nonpositive(-beta * x.abs())) * (1.0 / beta)
}

/// Softplus through the standard library (the reference the fast one is checked against).
pub fn softplus_exact(x: f32, beta: f32) -> f32 {
    let z = beta * x;
    if z > 20.0 { x } else { z.exp().ln_1p() / beta }
}

dispatched! {
    /// Softplus in place over a slice.
    pub fn softplus_inplace(x: &mut [f32], beta: f32) {
        for v in x.iter_mut() {
            *v = softplus_fast(*v, beta);
        }
    }
}

dispatched! {
    /// First-layer pre-activations of a block from 3-d points:
    /// `h[r] = bias + Σ_k points[r][k] · w[k]` (`w`: `[3 × width]`, `h`: `[rows × width]`).
    pub fn rank3_layer(points: &[[f32; 3]], w: &[f32], bias: &[f32], h: &mut [f32]) {
        let width = bias.len();
        let (w0, rest) = w.split_at(width);
        let (w1, w2) = rest.split_at(width);
        for (p, row) in points.iter().zip(h.chunks_exact_mut(width)) {
            for j in 0..width {
                row[j] = p[2].mul_add(w2[j], p[1].mul_add(w1[j], p[0].mul_add(w0[j], bias[j])));
            }
        }
    }
}

dispatched! {
    /// Output layer by row dot products: `out[r][o] = bias[o] + h[r] · w_t[o]`
    /// (`w_t`: `[d_out × width]`, `h`: `[rows × width]`, `out`: `[rows × d_out]`).
    pub fn output_layer(h: &[f32], w_t: &[f32], bias: &[f32], out: &mut [f32]) {
        let d_out = bias.len();
        let width = w_t.len() / d_out.max(1);
        for (row, o) in h.chunks_exact(width).zip(out.chunks_exact_mut(d_out)) {
            for (k, col) in w_t.chunks_exact(width).enumerate() {
                let mut acc = [0.0f32; 8];
                let mut chunks = row.chunks_exact(8).zip(col.chunks_exact(8));
                for (a, b) in &mut chunks {
                    for i in 0..8 {
                        acc[i] = a[i].mul_add(b[i], acc[i]);
                    }
                }
                let tail = width - width % 8;
                let mut s: f32 = acc.iter().sum();
                for i in tail..width {
                    s = row[i].mul_add(col[i], s);
                }
                o[k] = bias[k] + s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_softplus_matches_the_standard_library() {
        for beta in [1.0f32, 100.0] {
            let mut worst = 0.0f32;
            let n = 200_001;
            let xs: Vec<f32> = (0..n)
                .map(|i| (i as f32 / (n - 1) as f32 - 0.5) * 2.0 * 30.0 / beta)
                .collect();
            let mut fast = xs.clone();
            softplus_inplace(&mut fast, beta);
            for (x, f) in xs.iter().zip(&fast) {
                let e = (softplus_exact(*x, beta) - f).abs();
                worst = worst.max(e);
            }
            assert!(worst <= 1e-6, "β={beta}: error {worst}");
        }
    }

    #[test]
    fn exp_is_accurate_over_its_range() {
        for i in 0..10_000 {
            let z = -(i as f32) * 0.003;
            let (a, b) = (exp_nonpositive(z), z.exp());
            assert!((a - b).abs() <= 3e-7 * b + 1e-38, "z={z}: {a} vs {b}");
        }
    }

    #[test]
    fn row_kernels_match_plain_loops() {
        let width = 13;
        let points = [[0.1f32, -0.2, 0.3], [1.0, 2.0, -3.0]];
        let w: Vec<f32> = (0..3 * width).map(|i| (i as f32 * 0.37).sin()).collect();
        let bias: Vec<f32> = (0..width).map(|i| i as f32 * 0.1).collect();
        let mut h = vec![0.0; 2 * width];
        rank3_layer(&points, &w, &bias, &mut h);
        for r in 0..2 {
            for j in 0..width {
                let e = bias[j] + (0..3).map(|k| points[r][k] * w[k * width + j]).sum::<f32>();
                assert!((h[r * width + j] - e).abs() < 1e-5);
            }
        }
        let w_t: Vec<f32> = (0..3 * width).map(|i| (i as f32 * 0.11).cos()).collect();
        let b3 = [0.5, -0.5, 0.25];
        let mut out = vec![0.0; 6];
        output_layer(&h, &w_t, &b3, &mut out);
        for r in 0..2 {
            for o in 0..3 {
                let e = b3[o]
                    + (0..width)
                        .map(|j| h[r * width + j] * w_t[o * width + j])
                        .sum::<f32>();
                assert!(
                    (out[r * 3 + o] - e).abs() < 1e-4,
                    "{} vs {e}",
                    out[r * 3 + o]
                );
            }
        }
    }
}
