//! The DeformNets' forward pass with a hand-written reverse pass, for fitting: the same
//! networks as the training framework's (PHRIT §3.1.2: per part, stages `y ← y + s·g(y/s, c)`
//! of softplus MLPs on the point and the part's condition `c = θ_p ⊕ γ ⊕ F_g ⊕ L_p`), run
//! on the fast engine's plain weights in parallel blocks of rows: `gemm` for the square hidden
//! layers, row-wise kernels (`engine::act`) for the three-wide point input and output, where a
//! GEMM would spend its time packing.
//!
//! The condition is the same for every row of a part, so it enters each stage's first layer as
//! a bias, and its gradient is that layer's weight rows times the sum over the part's rows of
//! the first pre-activation's gradient: one small product per part and stage
//! ([`DeformReverse::backward`]). Only input gradients are needed (the weights are frozen), so
//! the tape holds each layer's softplus slope and nothing else. The bone encoder `F_g` is
//! differentiated by [`mlp_vjp`].

use glam::Vec3;
use rayon::prelude::*;

use crate::engine::act::{
    bias_softplus_slope_rows, columns3_into_rows, fold_rows, points_softplus_slope_rows,
    rows_dot_columns3, softplus_and_slope, unfold_rows,
};
use crate::engine::kernel::{Layout, Product, matmul};
use crate::engine::{Mlp, Weights};
use crate::model::phrit::LENGTH_UNIT_M;
use crate::skeleton::topology::{part_bone, theta_dim};
use crate::skeleton::{NUM_BONES, NUM_PARTS};

/// Rows per block of the parallel passes.
const BLOCK: usize = 256;

/// One block's forward record: per stage and hidden layer, the softplus slopes `[rows × w]`.
pub struct BlockTape {
    part: usize,
    start: usize,
    slopes: Vec<Vec<Vec<f32>>>,
}

/// A forward pass's record for [`DeformReverse::backward`].
pub struct Tape {
    blocks: Vec<BlockTape>,
    /// The bone encoder's input (lengths in [`LENGTH_UNIT_M`]).
    lengths: Vec<f32>,
}

/// Gradients with respect to the inputs of [`DeformReverse::forward`].
pub struct Gradients {
    /// Per part, with respect to θ_p.
    pub theta: Vec<Vec<f32>>,
    /// With respect to γ.
    pub gamma: Vec<f32>,
    /// With respect to the 20 bone lengths (m).
    pub lengths: [f32; NUM_BONES],
    /// Per part, with respect to each input point.
    pub points: Vec<Vec<Vec3>>,
}

/// The DeformNets of a trained model, for forward and reverse passes.
pub struct DeformReverse {
    weights: Weights,
}

/// A vector-Jacobian product through `mlp` at input `x`: `(∂mlp/∂x)ᵀ · dout`.
pub fn mlp_vjp(mlp: &Mlp, x: &[f32], dout: &[f32]) -> Vec<f32> {
    let mut h = x.to_vec();
    let mut slopes = Vec::new();
    for layer in &mlp.layers {
        let z = layer.forward(&h);
        let (a, s): (Vec<f32>, Vec<f32>) =
            z.iter().map(|&v| softplus_and_slope(v, mlp.beta)).unzip();
        slopes.push(s);
        h = a;
    }
    // Back through the output layer, then each hidden layer.
    let back = |l: &crate::engine::Dense, d: &[f32]| -> Vec<f32> {
        (0..l.d_in)
            .map(|i| {
                l.weight[i * l.d_out..(i + 1) * l.d_out]
                    .iter()
                    .zip(d)
                    .map(|(w, g)| w * g)
                    .sum()
            })
            .collect()
    };
    let mut d = back(&mlp.output, dout);
    for (layer, s) in mlp.layers.iter().zip(&slopes).rev() {
        let dz: Vec<f32> = d.iter().zip(s).map(|(g, s)| g * s).collect();
        d = back(layer, &dz);
    }
    d
}

impl DeformReverse {
    /// The DeformNets of `weights`.
    pub fn new(weights: &Weights) -> DeformReverse {
        DeformReverse {
            weights: weights.clone(),
        }
    }

    /// The shape-code width.
    pub fn latent(&self) -> usize {
        self.weights.latent()
    }

    /// Part `p`'s condition `θ_p ⊕ γ ⊕ F_g ⊕ L_p` (the model's `conditions`).
    fn condition(p: usize, theta: &[f32], gamma: &[f32], fg: &[f32], lengths: &[f32]) -> Vec<f32> {
        let mut c = theta.to_vec();
        c.extend_from_slice(gamma);
        c.extend_from_slice(fg);
        if p == 0 {
            c.extend_from_slice(&lengths[..5]);
        } else {
            c.push(lengths[part_bone(p)]);
        }
        c
    }

    /// Deforms each part's points `x[p]` (its LCS, m) under θ, γ and the bone lengths (m);
    /// returns the deformed points and the tape for [`Self::backward`].
    ///
    /// # Shapes
    /// - `x`: per part `[n_p]`, `theta`: per part `[theta_dim(p)]`, `gamma`: `[latent]` →
    ///   per part `[n_p]`
    pub fn forward(
        &self,
        x: &[Vec<Vec3>],
        theta: &[Vec<f32>],
        gamma: &[f32],
        lengths: &[f32; NUM_BONES],
    ) -> (Vec<Vec<Vec3>>, Tape) {
        let w = &self.weights;
        let units: Vec<f32> = lengths.iter().map(|l| l / LENGTH_UNIT_M).collect();
        let fg = w.bones.forward(&units);
        // Per part and stage, the first layer's bias with the condition folded in.
        let biases: Vec<Vec<Vec<f32>>> = (0..NUM_PARTS)
            .into_par_iter()
            .map(|p| {
                let c = Self::condition(p, &theta[p], gamma, &fg, &units);
                w.deform[p]
                    .iter()
                    .map(|m| {
                        let l = &m.layers[0];
                        let mut b = l.bias.clone();
                        fold_rows(&mut b, &l.weight[3 * l.d_out..], &c);
                        b
                    })
                    .collect()
            })
            .collect();
        let blocks: Vec<(usize, usize, usize)> = (0..NUM_PARTS)
            .flat_map(|p| {
                let n = x[p].len();
                (0..n)
                    .step_by(BLOCK)
                    .map(move |s| (p, s, (s + BLOCK).min(n)))
            })
            .collect();
        let scale = w.deform_scale;
        let results: Vec<(Vec<Vec3>, BlockTape)> = blocks
            .par_iter()
            .map_init(Scratch::default, |buf, &(p, start, end)| {
                let rows = end - start;
                let mut y: Vec<Vec3> = x[p][start..end].to_vec();
                let mut slopes = Vec::with_capacity(w.deform[p].len());
                for (m, bias) in w.deform[p].iter().zip(&biases[p]) {
                    let (h, s) = stage_forward(m, bias, scale, &y, rows, buf);
                    for (yk, d) in y.iter_mut().zip(h.chunks_exact(3)) {
                        *yk += Vec3::from_slice(d) * scale;
                    }
                    slopes.push(s);
                }
                (
                    y,
                    BlockTape {
                        part: p,
                        start,
                        slopes,
                    },
                )
            })
            .collect();
        let mut out: Vec<Vec<Vec3>> = x.iter().map(|xp| vec![Vec3::ZERO; xp.len()]).collect();
        let mut tapes = Vec::with_capacity(results.len());
        for (y, t) in results {
            out[t.part][t.start..t.start + y.len()].copy_from_slice(&y);
            tapes.push(t);
        }
        (
            out,
            Tape {
                blocks: tapes,
                lengths: units,
            },
        )
    }

    /// Pulls `dy` (per part, ∂E/∂ deformed points) back through the pass `tape` recorded.
    pub fn backward(&self, tape: &Tape, dy: &[Vec<Vec3>], theta: &[Vec<f32>]) -> Gradients {
        let w = &self.weights;
        let scale = w.deform_scale;
        // Per block: ∂E/∂ input points, and per stage ∂E/∂ the first layer's bias.
        let results: Vec<(Vec<Vec3>, Vec<Vec<f32>>)> = tape
            .blocks
            .par_iter()
            .map_init(Scratch::default, |buf, b| {
                let rows = b
                    .slopes
                    .first()
                    .map_or(0, |s| s[0].len() / w.deform[b.part][0].width());
                let mut g: Vec<Vec3> = dy[b.part][b.start..b.start + rows].to_vec();
                let mut dbias = vec![Vec::new(); b.slopes.len()];
                for (k, (m, slopes)) in w.deform[b.part].iter().zip(&b.slopes).enumerate().rev() {
                    let (dx, db) = stage_backward(m, slopes, scale, &g, rows, buf);
                    for (gk, d) in g.iter_mut().zip(dx) {
                        *gk += d;
                    }
                    dbias[k] = db;
                }
                (g, dbias)
            })
            .collect();
        let latent = self.latent();
        let mut points: Vec<Vec<Vec3>> = dy.iter().map(|d| vec![Vec3::ZERO; d.len()]).collect();
        // Per part and stage, the bias gradient summed over the part's blocks.
        let mut dbias: Vec<Vec<Vec<f32>>> = (0..NUM_PARTS)
            .map(|p| w.deform[p].iter().map(|m| vec![0.0; m.width()]).collect())
            .collect();
        for (b, (g, db)) in tape.blocks.iter().zip(results) {
            points[b.part][b.start..b.start + g.len()].copy_from_slice(&g);
            for (sum, db) in dbias[b.part].iter_mut().zip(&db) {
                for (s, v) in sum.iter_mut().zip(db) {
                    *s += v;
                }
            }
        }
        // The condition's rows of each stage's first layer times its bias gradient.
        let dcond: Vec<Vec<f32>> = (0..NUM_PARTS)
            .into_par_iter()
            .map(|p| {
                let n = theta_dim(p) + latent + w.bones.output.d_out + if p == 0 { 5 } else { 1 };
                let mut dc = vec![0.0f32; n];
                for (m, db) in w.deform[p].iter().zip(&dbias[p]) {
                    let l = &m.layers[0];
                    unfold_rows(&mut dc, &l.weight[3 * l.d_out..], db);
                }
                dc
            })
            .collect();
        let mut grads = Gradients {
            theta: Vec::with_capacity(NUM_PARTS),
            gamma: vec![0.0; latent],
            lengths: [0.0; NUM_BONES],
            points,
        };
        let nf = w.bones.output.d_out;
        let mut dfg = vec![0.0f32; nf];
        let mut dunits = [0.0f32; NUM_BONES];
        for (p, dc) in dcond.iter().enumerate() {
            let t = theta[p].len();
            grads.theta.push(dc[..t].to_vec());
            for (o, d) in grads.gamma.iter_mut().zip(&dc[t..t + latent]) {
                *o += d;
            }
            for (o, d) in dfg.iter_mut().zip(&dc[t + latent..t + latent + nf]) {
                *o += d;
            }
            let local = &dc[t + latent + nf..];
            if p == 0 {
                for (o, d) in dunits[..5].iter_mut().zip(local) {
                    *o += d;
                }
            } else {
                dunits[part_bone(p)] += local[0];
            }
        }
        for (o, d) in dunits
            .iter_mut()
            .zip(mlp_vjp(&w.bones, &tape.lengths, &dfg))
        {
            *o += d;
        }
        for (o, d) in grads.lengths.iter_mut().zip(dunits) {
            *o = d / LENGTH_UNIT_M;
        }
        grads
    }
}

/// Two reusable `[rows × w]` buffers of a block's passes (a layer's input and output).
#[derive(Default)]
struct Scratch {
    a: Vec<f32>,
    b: Vec<f32>,
}

/// The first `n` values of `buf`, grown (never shrunk) to hold them: what a pass overwrites.
fn scratch(buf: &mut Vec<f32>, n: usize) -> &mut [f32] {
    if buf.len() < n {
        buf.resize(n, 0.0);
    }
    &mut buf[..n]
}

/// One stage's MLP on a block of points `y` (m): returns its output `[rows × 3]` (to be
/// scaled by `scale` and added) and each hidden layer's softplus slopes `[rows × w]`.
fn stage_forward(
    m: &Mlp,
    bias: &[f32],
    scale: f32,
    y: &[Vec3],
    rows: usize,
    buf: &mut Scratch,
) -> (Vec<f32>, Vec<Vec<f32>>) {
    let first = &m.layers[0];
    let width = first.d_out;
    let inv = 1.0 / scale;
    let points: Vec<f32> = y.iter().flat_map(|p| (*p * inv).to_array()).collect();
    let mut slopes = Vec::with_capacity(m.layers.len());
    // The first layer on the point, with the bias (holding the condition).
    let mut s = vec![0.0f32; rows * width];
    points_softplus_slope_rows(
        &points,
        &first.weight[..3 * width],
        bias,
        m.beta,
        scratch(&mut buf.a, rows * width),
        &mut s,
    );
    slopes.push(s);
    let mut d_in = width;
    for layer in &m.layers[1..] {
        let d = layer.d_out;
        let z = scratch(&mut buf.b, rows * d);
        matmul(
            Product {
                m: rows,
                k: layer.d_in,
                n: d,
            },
            (&buf.a[..rows * d_in], Layout::row_major(layer.d_in)),
            (&layer.weight, Layout::row_major(d)),
            (z, Layout::row_major(d)),
            false,
        );
        let mut s = vec![0.0f32; rows * d];
        bias_softplus_slope_rows(z, &mut s, &layer.bias, m.beta);
        slopes.push(s);
        std::mem::swap(&mut buf.a, &mut buf.b);
        d_in = d;
    }
    let out = &m.output;
    let mut o = vec![0.0f32; rows * 3];
    let bias = [out.bias[0], out.bias[1], out.bias[2]];
    rows_dot_columns3(&buf.a[..rows * d_in], &m.output_t, &bias, &mut o);
    (o, slopes)
}

/// The reverse of [`stage_forward`] for `g` = ∂E/∂ the stage's output point: returns ∂E/∂ its
/// input point through the MLP (the skip connection's identity is the caller's) and ∂E/∂ the
/// first layer's bias (summed over rows).
fn stage_backward(
    m: &Mlp,
    slopes: &[Vec<f32>],
    scale: f32,
    g: &[Vec3],
    rows: usize,
    buf: &mut Scratch,
) -> (Vec<Vec3>, Vec<f32>) {
    let out = &m.output;
    // ∂E/∂ the MLP's output: the stage adds it times `scale`; through the output layer and
    // the last hidden layer's softplus.
    let dout: Vec<f32> = g.iter().flat_map(|v| (*v * scale).to_array()).collect();
    let last = m.layers.len() - 1;
    let mut n = out.d_in;
    columns3_into_rows(
        &dout,
        &m.output_t,
        &slopes[last],
        scratch(&mut buf.a, rows * n),
    );
    for (k, layer) in m.layers.iter().enumerate().skip(1).rev() {
        let d = &mut buf.a[..rows * n];
        if k < last {
            for (dv, s) in d.iter_mut().zip(&slopes[k]) {
                *dv *= s;
            }
        }
        let prev = scratch(&mut buf.b, rows * layer.d_in);
        // The layer's weight [d_in × d_out] read as its transpose.
        matmul(
            Product {
                m: rows,
                k: layer.d_out,
                n: layer.d_in,
            },
            (&buf.a[..rows * n], Layout::row_major(layer.d_out)),
            (&layer.weight, Layout::col_major(layer.d_out)),
            (prev, Layout::row_major(layer.d_in)),
            false,
        );
        std::mem::swap(&mut buf.a, &mut buf.b);
        n = layer.d_in;
    }
    let d = &mut buf.a[..rows * n];
    if last > 0 {
        for (dv, s) in d.iter_mut().zip(&slopes[0]) {
            *dv *= s;
        }
    }
    let first = &m.layers[0];
    let width = first.d_out;
    // ∂E/∂bias: the column sums; ∂E/∂point: d · (the point rows)ᵀ / scale.
    let mut dbias = vec![0.0f32; width];
    for dr in d.chunks_exact(width) {
        for (b, v) in dbias.iter_mut().zip(dr) {
            *b += v;
        }
    }
    let mut dp = vec![0.0f32; rows * 3];
    rows_dot_columns3(d, &first.weight[..3 * width], &[0.0; 3], &mut dp);
    let inv = 1.0 / scale;
    let dx = dp
        .chunks_exact(3)
        .map(|v| Vec3::from_slice(v) * inv)
        .collect();
    (dx, dbias)
}
