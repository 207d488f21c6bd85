//! Vectorised activations and small row kernels, compiled for AVX-512, AVX2+FMA and baseline
//! x86-64 (or any other target) and chosen at run time, so one binary is fast on the machine
//! it runs on and correct on any other.
//!
//! Softplus with sharpness β, `softplus(x) = ln(1 + e^{βx}) / β`, is evaluated as
//! `max(x, 0) + ln(1 + e^{-β|x|}) / β` with a range-reduced polynomial `exp` and a polynomial
//! `ln(1 + u)` on `[0, 1]`, both branch-free and division-free so the compiler vectorises the
//! loops. The `ln(1 + e^{-t})` term's error is divided by β, so sharp networks (β ≥ 50, the
//! DeformNets' and RefNet's 100) use shorter polynomials (degree 4 and 5, term error ≤ 2e-5)
//! and smooth ones the long ones (degree 7 and 8, ≤ 3e-7): either way the absolute error is
//! below 1e-6 (a test sweeps both).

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

/// The range reduction both `exp` kernels share, for `z ≤ 0` clamped below at -30 (so nothing
/// downstream is denormal): `z = n ln 2 + r`; returns the clamped `z`, `n` and `2ⁿ`.
#[inline(always)]
fn exp_reduce(z: f32) -> (f32, f32, f32) {
    // Adding 1.5·2²³ rounds to an integer held in the low mantissa bits: no float-to-int
    // conversion, so the loop vectorises everywhere.
    const SHIFTER: f32 = 12_582_912.0;
    let z = z.max(-30.0);
    let k = z.mul_add(std::f32::consts::LOG2_E, SHIFTER);
    let n = k - SHIFTER;
    let bits = (k
        .to_bits()
        .wrapping_sub(SHIFTER.to_bits())
        .wrapping_add(127))
        << 23;
    (z, n, f32::from_bits(bits))
}

/// `e^z` for `z ≤ 0` ([`exp_reduce`], Cody-Waite `r` with `|r| ≤ ln 2 / 2`, then a degree-7
/// Taylor polynomial); relative error about 2e-7.
#[inline(always)]
fn exp_nonpositive(z: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let (z, n, scale) = exp_reduce(z);
    let r = n.mul_add(-LN2_LO, n.mul_add(-LN2_HI, z));
    let p = 1.0 / 5040.0_f32;
    let p = p.mul_add(r, 1.0 / 720.0);
    let p = p.mul_add(r, 1.0 / 120.0);
    let p = p.mul_add(r, 1.0 / 24.0);
    let p = p.mul_add(r, 1.0 / 6.0);
    let p = p.mul_add(r, 0.5);
    let p = p.mul_add(r, 1.0);
    let p = p.mul_add(r, 1.0);
    p * scale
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

/// `e^z` for `z ≤ 0` to a relative 4e-6 ([`exp_reduce`], one-constant `r`, then a degree-4
/// Chebyshev fit on `|r| ≤ ln 2 / 2`).
#[inline(always)]
fn exp_nonpositive_short(z: f32) -> f32 {
    let (z, n, scale) = exp_reduce(z);
    let r = n.mul_add(-std::f32::consts::LN_2, z);
    let p = 0.041_875_645_f32;
    let p = p.mul_add(r, 0.167_921_43);
    let p = p.mul_add(r, 0.499_993_7);
    let p = p.mul_add(r, 0.999_962_3);
    let p = p.mul_add(r, 1.0);
    p * scale
}

/// `ln(1 + u)` for `u ∈ [0, 1]`: a degree-5 Chebyshev fit, absolute error 1.2e-5.
#[inline(always)]
fn ln_1p_unit_short(u: f32) -> f32 {
    let p = 0.029_808_765_f32;
    let p = p.mul_add(u, -0.129_957_2);
    let p = p.mul_add(u, 0.283_823_2);
    let p = p.mul_add(u, -0.489_699_1);
    let p = p.mul_add(u, 0.999_166_4);
    p.mul_add(u, 1.144_709_8e-5)
}

/// Below this β the long polynomials are needed for 1e-6.
pub const SHARP_BETA: f32 = 50.0;

/// Softplus of `x` and its slope `σ(βx)`, from one shared `e^{-β|x|}` (for reverse passes,
/// which keep the slope).
#[inline(always)]
pub fn softplus_and_slope(x: f32, beta: f32) -> (f32, f32) {
    let e = exp_nonpositive(-beta * x.abs());
    let softplus = x.max(0.0) + ln_1p_unit(e) * (1.0 / beta);
    let inv = 1.0 / (1.0 + e);
    (softplus, if x >= 0.0 { inv } else { e * inv })
}

/// Fast softplus of one value (the kernels' formula for any β).
#[inline(always)]
pub fn softplus_fast(x: f32, beta: f32) -> f32 {
    x.max(0.0) + ln_1p_unit(exp_nonpositive(-beta * x.abs())) * (1.0 / beta)
}

/// Fast softplus of one value for β ≥ [`SHARP_BETA`] (`inv_beta` = 1/β).
#[inline(always)]
pub fn softplus_sharp(x: f32, beta: f32, inv_beta: f32) -> f32 {
    ln_1p_unit_short(exp_nonpositive_short(-beta * x.abs())).mul_add(inv_beta, x.max(0.0))
}

/// Softplus through the standard library (the reference the fast one is checked against).
pub fn softplus_exact(x: f32, beta: f32) -> f32 {
    let z = beta * x;
    if z > 20.0 { x } else { z.exp().ln_1p() / beta }
}

dispatched! {
    /// The first layer and its activation on a transposed block, in one pass:
    /// `h_t[j][r] = softplus(bias[j] + x[r]·w[0][j] + y[r]·w[1][j] + z[r]·w[2][j])`
    /// (`x`, `y`, `z`: the rows' coordinates, `[rows]` each; `w`: `[3 × width]`; `h_t`:
    /// `[width × rows]`).
    pub fn first_layer_columns(
        x: &[f32],
        y: &[f32],
        z: &[f32],
        w: &[f32],
        bias: &[f32],
        beta: f32,
        h_t: &mut [f32],
    ) {
        let (width, rows) = (bias.len(), x.len());
        if width == 0 || rows == 0 {
            return;
        }
        let (y, z) = (&y[..rows], &z[..rows]);
        let (w0, rest) = w.split_at(width);
        let (w1, w2) = rest.split_at(width);
        let inv = 1.0 / beta;
        let sharp = beta >= SHARP_BETA;
        for (j, col) in h_t.chunks_exact_mut(rows).take(width).enumerate() {
            let (a, b, c, d) = (w0[j], w1[j], w2[j], bias[j]);
            let lanes = col.iter_mut().zip(x).zip(y).zip(z);
            if sharp {
                for (((o, px), py), pz) in lanes {
                    let v = pz.mul_add(c, py.mul_add(b, px.mul_add(a, d)));
                    *o = softplus_sharp(v, beta, inv);
                }
            } else {
                for (((o, px), py), pz) in lanes {
                    let v = pz.mul_add(c, py.mul_add(b, px.mul_add(a, d)));
                    *o = softplus_fast(v, beta);
                }
            }
        }
    }
}

dispatched! {
    /// Bias then softplus in place over a transposed block `x_t` (`[width × rows]`, `bias`:
    /// `[width]`): `x_t[j][r] = softplus(x_t[j][r] + bias[j])`.
    pub fn bias_softplus_columns(x_t: &mut [f32], bias: &[f32], beta: f32) {
        let width = bias.len();
        if width == 0 {
            return;
        }
        let rows = x_t.len() / width;
        if rows == 0 {
            return;
        }
        let inv = 1.0 / beta;
        for (col, b) in x_t.chunks_exact_mut(rows).zip(bias) {
            if beta >= SHARP_BETA {
                for v in col.iter_mut() {
                    *v = softplus_sharp(*v + b, beta, inv);
                }
            } else {
                for v in col.iter_mut() {
                    *v = softplus_fast(*v + b, beta);
                }
            }
        }
    }
}

dispatched! {
    /// Bias, softplus and its slope over row-major rows (`z`, `slope`: `[rows × width]`,
    /// `bias`: `[width]`): `slope ← σ(β(z + bias))`, then `z ← softplus(z + bias)`. The reverse
    /// passes keep the slope.
    pub fn bias_softplus_slope_rows(z: &mut [f32], slope: &mut [f32], bias: &[f32], beta: f32) {
        let width = bias.len();
        if width == 0 {
            return;
        }
        let inv_beta = 1.0 / beta;
        for (zr, sr) in z.chunks_exact_mut(width).zip(slope.chunks_exact_mut(width)) {
            for ((v, s), b) in zr.iter_mut().zip(sr.iter_mut()).zip(bias) {
                (*v, *s) = softplus_slope(*v + b, beta, inv_beta);
            }
        }
    }
}

/// Softplus of `x` (β, `1/β`) and its slope `σ(βx)`, as [`bias_softplus_slope_rows`] has them.
#[inline(always)]
fn softplus_slope(x: f32, beta: f32, inv_beta: f32) -> (f32, f32) {
    let e = exp_nonpositive(-beta * x.abs());
    let inv = 1.0 / (1.0 + e);
    (
        x.max(0.0) + ln_1p_unit(e) * inv_beta,
        if x >= 0.0 { inv } else { e * inv },
    )
}

dispatched! {
    /// A first layer on 3D points with the softplus and its slope, fused:
    /// `h[r][o] = softplus(p_r · (rows[0][o], rows[1][o], rows[2][o]) + bias[o])` and
    /// `slope[r][o] = σ(β(…))` (`points`: `[n × 3]`, `rows`: `[3 × w]`, the layer's weight rows
    /// for the point's coordinates, `h` and `slope`: `[n × w]`).
    pub fn points_softplus_slope_rows(
        points: &[f32],
        rows: &[f32],
        bias: &[f32],
        beta: f32,
        h: &mut [f32],
        slope: &mut [f32],
    ) {
        let width = bias.len();
        if width == 0 || rows.len() < 3 * width {
            return;
        }
        let inv_beta = 1.0 / beta;
        let (w0, w1, w2) = (&rows[..width], &rows[width..2 * width], &rows[2 * width..3 * width]);
        for ((p, hr), sr) in points
            .chunks_exact(3)
            .zip(h.chunks_exact_mut(width))
            .zip(slope.chunks_exact_mut(width))
        {
            let (a, b, c) = (p[0], p[1], p[2]);
            for (((((v, s), x0), x1), x2), bo) in
                hr.iter_mut().zip(sr.iter_mut()).zip(w0).zip(w1).zip(w2).zip(bias)
            {
                let x = c.mul_add(*x2, b.mul_add(*x1, a.mul_add(*x0, *bo)));
                (*v, *s) = softplus_slope(x, beta, inv_beta);
            }
        }
    }
}

dispatched! {
    /// Folds condition values into a first-layer bias: `bias[o] += Σ_c values[c] · rows[c][o]`
    /// (`rows`: `[values.len() × bias.len()]`, the layer's weight rows for those inputs).
    pub fn fold_rows(bias: &mut [f32], rows: &[f32], values: &[f32]) {
        let width = bias.len();
        if width == 0 {
            return;
        }
        for (c, row) in values.iter().zip(rows.chunks_exact(width)) {
            for (o, w) in bias.iter_mut().zip(row) {
                *o = c.mul_add(*w, *o);
            }
        }
    }
}

dispatched! {
    /// The reverse of [`fold_rows`]: `values_grad[c] += Σ_o rows[c][o] · bias_grad[o]`
    /// (`rows`: `[values_grad.len() × bias_grad.len()]`).
    pub fn unfold_rows(values_grad: &mut [f32], rows: &[f32], bias_grad: &[f32]) {
        let width = bias_grad.len();
        if width == 0 {
            return;
        }
        for (g, row) in values_grad.iter_mut().zip(rows.chunks_exact(width)) {
            *g += lane_dot(row, bias_grad);
        }
    }
}

/// Lanes of the row-wise dot products below.
const LANES: usize = 16;

/// `Σ_i a[i]·b[i]` over [`LANES`] running sums (so it vectorises), added at the end.
#[inline(always)]
fn lane_dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let (ac, bc) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f32 = ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ac.zip(bc) {
        for ((s, x), y) in acc.iter_mut().zip(x).zip(y) {
            *s = x.mul_add(*y, *s);
        }
    }
    acc.iter().sum::<f32>() + tail
}

dispatched! {
    /// Row-major rows times three columns: `out[r][j] = bias[j] + Σ_i rows[r][i] · columns[j][i]`
    /// (`rows`: `[n × w]`, `columns`: `[3 × w]`, a layer's three-wide weights read as their
    /// transpose, `out`: `[n × 3]`). A GEMM this thin spends its time packing.
    pub fn rows_dot_columns3(rows: &[f32], columns: &[f32], bias: &[f32; 3], out: &mut [f32]) {
        let w = columns.len() / 3;
        if w == 0 {
            return;
        }
        let (c0, c1, c2) = (&columns[..w], &columns[w..2 * w], &columns[2 * w..3 * w]);
        for (row, o) in rows.chunks_exact(w).zip(out.chunks_exact_mut(3)) {
            o[0] = bias[0] + lane_dot(row, c0);
            o[1] = bias[1] + lane_dot(row, c1);
            o[2] = bias[2] + lane_dot(row, c2);
        }
    }
}

dispatched! {
    /// The reverse of [`rows_dot_columns3`] through a softplus:
    /// `out[r][i] = slope[r][i] · Σ_j g[r][j] · columns[j][i]` (`g`: `[n × 3]`, `columns`:
    /// `[3 × w]`, `slope` and `out`: `[n × w]`).
    pub fn columns3_into_rows(g: &[f32], columns: &[f32], slope: &[f32], out: &mut [f32]) {
        let w = columns.len() / 3;
        if w == 0 {
            return;
        }
        let (c0, c1, c2) = (&columns[..w], &columns[w..2 * w], &columns[2 * w..3 * w]);
        for ((gr, sr), or) in g
            .chunks_exact(3)
            .zip(slope.chunks_exact(w))
            .zip(out.chunks_exact_mut(w))
        {
            let (g0, g1, g2) = (gr[0], gr[1], gr[2]);
            for ((((o, s), a), b), c) in or.iter_mut().zip(sr).zip(c0).zip(c1).zip(c2) {
                *o = g2.mul_add(*c, g1.mul_add(*b, g0 * a)) * s;
            }
        }
    }
}

/// Rows per register tile of [`output_columns`].
const TILE: usize = 64;

/// [`output_columns`] for `D` outputs over rows `r0..r0 + n` (`n ≤ TILE`): `D × TILE` sums
/// held in registers while the columns of `h_t` stream past.
#[inline(always)]
fn output_tile<const D: usize>(
    h_t: &[f32],
    rows: usize,
    w_t: &[f32],
    bias: &[f32],
    r0: usize,
    n: usize,
    out_t: &mut [f32],
) {
    let width = w_t.len() / D;
    let mut acc = [[0.0f32; TILE]; D];
    for j in 0..width {
        let col = &h_t[j * rows + r0..j * rows + r0 + n];
        for (o, a) in acc.iter_mut().enumerate() {
            let w = w_t[o * width + j];
            for (s, h) in a.iter_mut().zip(col) {
                *s = h.mul_add(w, *s);
            }
        }
    }
    for (o, a) in acc.iter().enumerate() {
        for (dst, s) in out_t[o * rows + r0..o * rows + r0 + n].iter_mut().zip(a) {
            *dst = bias[o] + s;
        }
    }
}

dispatched! {
    /// The output layer on a transposed block:
    /// `out_t[o][r] = bias[o] + Σ_j w_t[o][j] · h_t[j][r]` (`h_t`: `[width × rows]`, `w_t`:
    /// `[d_out × width]`, `out_t`: `[d_out × rows]`), 64 rows at a time with the sums in
    /// registers and no horizontal reductions.
    pub fn output_columns(h_t: &[f32], w_t: &[f32], bias: &[f32], out_t: &mut [f32]) {
        let d_out = bias.len();
        if d_out == 0 {
            return;
        }
        let rows = out_t.len() / d_out;
        let width = w_t.len() / d_out;
        if rows == 0 || h_t.len() < width * rows {
            return;
        }
        for r0 in (0..rows).step_by(TILE) {
            let n = TILE.min(rows - r0);
            match d_out {
                1 => output_tile::<1>(h_t, rows, w_t, bias, r0, n, out_t),
                3 => output_tile::<3>(h_t, rows, w_t, bias, r0, n, out_t),
                _ => {
                    for o in 0..d_out {
                        for r in r0..r0 + n {
                            let s: f32 = (0..width)
                                .map(|j| h_t[j * rows + r] * w_t[o * width + j])
                                .sum();
                            out_t[o * rows + r] = bias[o] + s;
                        }
                    }
                }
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
            bias_softplus_columns(&mut fast, &[0.0], beta);
            for (x, f) in xs.iter().zip(&fast) {
                let e = (softplus_exact(*x, beta) - f).abs();
                worst = worst.max(e);
            }
            assert!(worst <= 1e-6, "β={beta}: error {worst}");
        }
        // The sharp kernel is only chosen for β ≥ SHARP_BETA: check it at that β too.
        let beta = SHARP_BETA;
        let xs: Vec<f32> = (0..100_001).map(|i| (i as f32 / 1e5 - 0.5) * 0.8).collect();
        let mut fast = xs.clone();
        bias_softplus_columns(&mut fast, &[0.0], beta);
        for (x, f) in xs.iter().zip(&fast) {
            let e = (softplus_exact(*x, beta) - f).abs();
            assert!(e <= 1e-6, "β={beta}, x={x}: error {e}");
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
    fn the_fused_first_layer_matches_the_layer_then_the_softplus() {
        let (n, width) = (6usize, LANES + 3);
        let points: Vec<f32> = (0..n * 3).map(|i| (i as f32 * 0.41).sin() * 0.5).collect();
        let rows: Vec<f32> = (0..3 * width).map(|i| (i as f32 * 0.17).cos()).collect();
        let bias: Vec<f32> = (0..width).map(|o| o as f32 * 0.05 - 0.4).collect();
        let (mut h, mut slope) = (vec![0.0; n * width], vec![0.0; n * width]);
        points_softplus_slope_rows(&points, &rows, &bias, 100.0, &mut h, &mut slope);
        let mut z: Vec<f32> = (0..n * width)
            .map(|k| {
                let (r, o) = (k / width, k % width);
                (0..3)
                    .map(|c| points[r * 3 + c] * rows[c * width + o])
                    .sum()
            })
            .collect();
        let mut s = vec![0.0; n * width];
        bias_softplus_slope_rows(&mut z, &mut s, &bias, 100.0);
        for k in 0..n * width {
            assert!(
                (h[k] - z[k]).abs() <= 1e-5 && (slope[k] - s[k]).abs() <= 1e-4,
                "{k}"
            );
        }
    }

    #[test]
    fn unfold_rows_is_the_transpose_of_fold_rows() {
        // ⟨fold(v), g⟩ = ⟨v, unfold(g)⟩ for a linear fold from zero.
        let (n, width) = (9usize, LANES + 5);
        let rows: Vec<f32> = (0..n * width).map(|i| (i as f32 * 0.23).sin()).collect();
        let v: Vec<f32> = (0..n).map(|c| c as f32 * 0.3 - 1.0).collect();
        let g: Vec<f32> = (0..width).map(|o| (o as f32 * 0.7).cos()).collect();
        let mut folded = vec![0.0; width];
        fold_rows(&mut folded, &rows, &v);
        let mut unfolded = vec![1.0; n];
        unfold_rows(&mut unfolded, &rows, &g);
        let lhs: f32 = folded.iter().zip(&g).map(|(a, b)| a * b).sum();
        let rhs: f32 = v.iter().zip(&unfolded).map(|(a, b)| a * (b - 1.0)).sum();
        assert!(
            (lhs - rhs).abs() <= 1e-4 * lhs.abs().max(1.0),
            "{lhs} vs {rhs}"
        );
    }

    #[test]
    fn three_column_products_match_plain_loops() {
        // A width with a remainder past the lanes, and rows of varied sign.
        let (n, w) = (5usize, 2 * LANES + 7);
        let rows: Vec<f32> = (0..n * w).map(|i| (i as f32 * 0.37).sin()).collect();
        let columns: Vec<f32> = (0..3 * w).map(|i| (i as f32 * 0.11).cos()).collect();
        let bias = [0.5, -0.25, 2.0];
        let mut out = vec![0.0; n * 3];
        rows_dot_columns3(&rows, &columns, &bias, &mut out);
        for r in 0..n {
            for j in 0..3 {
                let e = bias[j]
                    + (0..w)
                        .map(|i| rows[r * w + i] * columns[j * w + i])
                        .sum::<f32>();
                assert!((out[r * 3 + j] - e).abs() <= 1e-5, "row {r}, column {j}");
            }
        }
        let g: Vec<f32> = (0..n * 3).map(|i| i as f32 * 0.3 - 2.0).collect();
        let slope: Vec<f32> = (0..n * w).map(|i| (i % 5) as f32 * 0.2).collect();
        let mut back = vec![0.0; n * w];
        columns3_into_rows(&g, &columns, &slope, &mut back);
        for r in 0..n {
            for i in 0..w {
                let e = slope[r * w + i]
                    * (0..3)
                        .map(|j| g[r * 3 + j] * columns[j * w + i])
                        .sum::<f32>();
                assert!((back[r * w + i] - e).abs() <= 1e-5, "row {r}, input {i}");
            }
        }
    }

    #[test]
    fn fold_rows_matches_a_plain_loop() {
        let (n, width) = (7usize, 19usize);
        let rows: Vec<f32> = (0..n * width).map(|i| (i as f32 * 0.29).sin()).collect();
        let values: Vec<f32> = (0..n).map(|c| c as f32 * 0.5 - 1.0).collect();
        let start: Vec<f32> = (0..width).map(|o| o as f32 * 0.01).collect();
        let mut b = start.clone();
        fold_rows(&mut b, &rows, &values);
        for o in 0..width {
            let e = start[o] + (0..n).map(|c| values[c] * rows[c * width + o]).sum::<f32>();
            assert!((b[o] - e).abs() < 1e-5, "{o}: {} vs {e}", b[o]);
        }
    }

    #[test]
    fn column_kernels_match_plain_loops() {
        // A block that is not a multiple of the 64-row tile, a width not a multiple of 16.
        let (rows, width) = (70usize, 13usize);
        let pts: Vec<[f32; 3]> = (0..rows)
            .map(|r| [r as f32 * 0.001, -0.002 * r as f32, 0.005])
            .collect();
        let [x, y, z] = [0, 1, 2].map(|k| pts.iter().map(|p| p[k]).collect::<Vec<f32>>());
        let w: Vec<f32> = (0..3 * width).map(|i| (i as f32 * 0.37).sin()).collect();
        let bias: Vec<f32> = (0..width).map(|j| j as f32 * 0.001 - 0.01).collect();
        for beta in [1.0f32, 100.0] {
            let mut h_t = vec![0.0; width * rows];
            first_layer_columns(&x, &y, &z, &w, &bias, beta, &mut h_t);
            for r in 0..rows {
                for j in 0..width {
                    let pre = bias[j] + (0..3).map(|k| pts[r][k] * w[k * width + j]).sum::<f32>();
                    let e = softplus_exact(pre, beta);
                    assert!((h_t[j * rows + r] - e).abs() < 2e-6, "β={beta}");
                }
            }
            let mut b_t: Vec<f32> = (0..width * rows)
                .map(|i| (i as f32 * 0.07).cos() * 0.1)
                .collect();
            let plain: Vec<f32> = b_t
                .iter()
                .enumerate()
                .map(|(i, v)| softplus_exact(v + bias[i / rows], beta))
                .collect();
            bias_softplus_columns(&mut b_t, &bias, beta);
            for (a, e) in b_t.iter().zip(&plain) {
                assert!((a - e).abs() < 2e-6, "β={beta}: {a} vs {e}");
            }
        }
        let h_t: Vec<f32> = (0..width * rows).map(|i| (i as f32 * 0.13).cos()).collect();
        for d_out in [1usize, 3, 2] {
            let w_t: Vec<f32> = (0..d_out * width)
                .map(|i| (i as f32 * 0.11).sin())
                .collect();
            let b: Vec<f32> = (0..d_out).map(|o| o as f32 * 0.25 - 0.5).collect();
            let mut out_t = vec![0.0; d_out * rows];
            output_columns(&h_t, &w_t, &b, &mut out_t);
            for o in 0..d_out {
                for r in 0..rows {
                    let e = b[o]
                        + (0..width)
                            .map(|j| h_t[j * rows + r] * w_t[o * width + j])
                            .sum::<f32>();
                    let got = out_t[o * rows + r];
                    assert!((got - e).abs() < 1e-4, "{d_out} outputs: {got} vs {e}");
                }
            }
        }
    }
}
