//! Block kernels: an MLP applied to a block of rows held transposed (`[width × rows]`, one
//! block row per column), so that every layer runs down the rows in vector lanes: the first
//! layer from the rows' coordinates, the hidden layers as GEMMs (the `gemm` crate in its own
//! column-major layout throughout, single-threaded inside a rayon task), the activations, and
//! the output layer with its sums in registers.

use gemm::{Parallelism, gemm};
use glam::Vec3;
use rayon::prelude::*;

use super::act::{bias_softplus_columns, first_layer_columns, output_columns};
use super::weights::Mlp;

/// Rows per block: big enough for efficient GEMMs, small enough to stay in L2.
pub const BLOCK: usize = 256;

/// The shape of a matrix product `c [m × n] = a [m × k] · b [k × n]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Product {
    /// Rows of `a` and `c`.
    pub m: usize,
    /// Columns of `a`, rows of `b`.
    pub k: usize,
    /// Columns of `b` and `c`.
    pub n: usize,
}

/// How a matrix lies in its slice: the steps, in elements, from one row to the next and from
/// one column to the next (both positive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Elements from a row to the next.
    pub row_stride: usize,
    /// Elements from a column to the next.
    pub col_stride: usize,
}

impl Layout {
    /// Row-major with `cols` columns.
    pub fn row_major(cols: usize) -> Layout {
        Layout {
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// Column-major with `rows` rows (the transpose of a row-major matrix lies so).
    pub fn col_major(rows: usize) -> Layout {
        Layout {
            row_stride: 1,
            col_stride: rows,
        }
    }

    /// Whether a `rows × cols` matrix laid out so fits in `len` elements.
    fn fits(&self, rows: usize, cols: usize, len: usize) -> bool {
        rows == 0 || cols == 0 || (rows - 1) * self.row_stride + (cols - 1) * self.col_stride < len
    }
}

/// The one matrix product of the engine and the fit's reverse pass: `c ← a·b`, or `c += a·b`
/// with `accumulate`, each matrix as its slice and [`Layout`] (the `gemm` crate,
/// single-threaded: callers run it inside rayon tasks).
///
/// # Panics
/// If a slice is shorter than its shape and layout say.
pub fn matmul(
    p: Product,
    (a, la): (&[f32], Layout),
    (b, lb): (&[f32], Layout),
    (c, lc): (&mut [f32], Layout),
    accumulate: bool,
) {
    let Product { m, k, n } = p;
    assert!(la.fits(m, k, a.len()) && lb.fits(k, n, b.len()) && lc.fits(m, n, c.len()));
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: the assert above bounds every access of the strided views.
    unsafe {
        gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            lc.col_stride as isize,
            lc.row_stride as isize,
            accumulate,
            a.as_ptr(),
            la.col_stride as isize,
            la.row_stride as isize,
            b.as_ptr(),
            lb.col_stride as isize,
            lb.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            Parallelism::None,
        );
    }
}

/// `cᵀ = (a·b)ᵀ` on transposed blocks (what `c_t` held is ignored): `a_t` `[k × m]`, `b_t`
/// `[n × k]`, `c_t` `[n × m]`, all row-major; that is, column-major `a` `[m × k]`, `b`
/// `[k × n]` and `c` `[m × n]`.
///
/// # Panics
/// If a slice is shorter than its shape says.
pub fn matmul_t(m: usize, k: usize, n: usize, a_t: &[f32], b_t: &[f32], c_t: &mut [f32]) {
    matmul(
        Product { m, k, n },
        (a_t, Layout::col_major(m)),
        (b_t, Layout::col_major(k)),
        (c_t, Layout::col_major(m)),
        false,
    );
}

/// Per-worker scratch buffers.
#[derive(Default)]
pub struct Scratch {
    /// Current activations.
    pub h: Vec<f32>,
    /// Next layer's activations.
    pub t: Vec<f32>,
}

impl Scratch {
    /// Scratch sized for blocks of an MLP of hidden width `width`.
    pub fn new(width: usize) -> Scratch {
        Scratch {
            h: vec![0.0; BLOCK * width],
            t: vec![0.0; BLOCK * width],
        }
    }
}

/// Runs `mlp` on a transposed block whose first hidden layer's activations are already in
/// `s.h` (see [`first_layer_columns`]): the remaining hidden layers, then the output layer into
/// `out_t`.
///
/// # Shapes
/// - `s.h`: `[width × rows]` (in) → `out_t`: `[d_out × rows]`
pub fn mlp_tail(mlp: &Mlp, rows: usize, s: &mut Scratch, out_t: &mut [f32]) {
    let mut width = mlp.width();
    for (layer, w_t) in mlp.layers.iter().zip(&mlp.hidden_t).skip(1) {
        let t = &mut s.t[..rows * layer.d_out];
        matmul_t(rows, width, layer.d_out, &s.h[..rows * width], w_t, t);
        bias_softplus_columns(t, &layer.bias, mlp.beta);
        std::mem::swap(&mut s.h, &mut s.t);
        width = layer.d_out;
    }
    let d_out = mlp.output.d_out;
    output_columns(
        &s.h[..rows * width],
        &mlp.output_t,
        &mlp.output.bias,
        &mut out_t[..rows * d_out],
    );
}

/// Evaluates a 3 → 1 MLP (RefNet) at points divided by `scale`, with the output multiplied
/// by `scale`, in parallel blocks.
///
/// # Shapes
/// - `points`: `[n]` → `[n]`
pub fn sdf(mlp: &Mlp, scale: f32, points: &[Vec3]) -> Vec<f32> {
    let first = &mlp.layers[0];
    let w0: Vec<f32> = first.weight.iter().map(|w| w / scale).collect();
    let width = mlp.width();
    let mut out = vec![0.0f32; points.len()];
    out.par_chunks_mut(BLOCK)
        .zip(points.par_chunks(BLOCK))
        .for_each_init(
            || (Scratch::new(width), [[0.0f32; BLOCK]; 3]),
            |(s, xyz), (o, p)| {
                let rows = p.len();
                for (r, q) in p.iter().enumerate() {
                    for k in 0..3 {
                        xyz[k][r] = q[k];
                    }
                }
                let [x, y, z] = &*xyz;
                first_layer_columns(
                    &x[..rows],
                    &y[..rows],
                    &z[..rows],
                    &w0,
                    &first.bias,
                    mlp.beta,
                    &mut s.h[..rows * width],
                );
                mlp_tail(mlp, rows, s, o);
                for v in o.iter_mut() {
                    *v *= scale;
                }
            },
        );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transposed_matmul_matches_a_plain_loop() {
        let (m, k, n) = (37usize, 11usize, 5usize);
        let a_t: Vec<f32> = (0..k * m).map(|i| (i as f32 * 0.3).sin()).collect();
        let b_t: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.7).cos()).collect();
        let mut c_t = vec![f32::NAN; n * m];
        matmul_t(m, k, n, &a_t, &b_t, &mut c_t);
        for r in 0..m {
            for o in 0..n {
                let e: f32 = (0..k).map(|j| a_t[j * m + r] * b_t[o * k + j]).sum();
                assert!((c_t[o * m + r] - e).abs() < 1e-4);
            }
        }
    }
}
