//! Block kernels: an MLP applied to a block of rows, with its hidden layers as GEMMs (the
//! `gemm` crate, single-threaded inside a rayon task) and its activations vectorised.

use gemm::{Parallelism, gemm};
use glam::Vec3;
use rayon::prelude::*;

use super::act::{output_layer, rank3_layer, softplus_inplace};
use super::weights::Mlp;

/// Rows per block: big enough for efficient GEMMs, small enough to stay in L2.
pub const BLOCK: usize = 256;

/// `c += a·b`, all row-major: `a` `[m × k]`, `b` `[k × n]`, `c` `[m × n]`.
///
/// # Panics
/// If a slice is shorter than its shape says.
pub fn matmul_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: the asserts above bound every access of the strided views below.
    unsafe {
        gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            true,
            a.as_ptr(),
            1,
            k as isize,
            b.as_ptr(),
            1,
            n as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            Parallelism::None,
        );
    }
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

/// Runs `mlp` on a block whose first-layer pre-activations are already in `s.h`
/// (`[rows × width]`): activation, the remaining hidden layers, and the output layer into `out`.
///
/// # Shapes
/// - `s.h`: `[rows × width]` (in) → `out`: `[rows × d_out]`
pub fn mlp_tail(mlp: &Mlp, rows: usize, s: &mut Scratch, out: &mut [f32]) {
    let mut width = mlp.width();
    softplus_inplace(&mut s.h[..rows * width], mlp.beta);
    for layer in mlp.layers.iter().skip(1) {
        let t = &mut s.t[..rows * layer.d_out];
        for row in t.chunks_exact_mut(layer.d_out) {
            row.copy_from_slice(&layer.bias);
        }
        matmul_acc(
            rows,
            width,
            layer.d_out,
            &s.h[..rows * width],
            &layer.weight,
            t,
        );
        softplus_inplace(t, mlp.beta);
        std::mem::swap(&mut s.h, &mut s.t);
        width = layer.d_out;
    }
    let d_out = mlp.output.d_out;
    output_layer(
        &s.h[..rows * width],
        &mlp.output_t,
        &mlp.output.bias,
        &mut out[..rows * d_out],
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
            || Scratch::new(width),
            |s, (o, p)| {
                let pts: Vec<[f32; 3]> = p.iter().map(|v| v.to_array()).collect();
                rank3_layer(&pts, &w0, &first.bias, &mut s.h[..p.len() * width]);
                mlp_tail(mlp, p.len(), s, o);
                for v in o.iter_mut() {
                    *v *= scale;
                }
            },
        );
    out
}
