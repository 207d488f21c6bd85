//! The fast inference engine for the per-frame path (§3.3), separate from the training
//! framework and reading the same safetensors weights: LCS, θ and β from the keypoints, the
//! DeformNets on every (vertex, part) pair above the weight threshold, the LCS transform, the
//! blend and normals.
//!
//! What does not change per frame is precomputed once ([`Engine::new`]): the (vertex, part)
//! pairs, their canonical LCS coordinates and blend weights, and each net's first-layer point
//! rows. Per frame, each part's condition (θ_p ⊕ γ ⊕ F_g ⊕ L_p) is folded into its first-layer
//! bias once, so a pair's first layer costs three multiply-adds per unit; the hidden layers
//! run as GEMMs on blocks of pairs in parallel.

pub mod act;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod kernel;
pub mod model;
pub mod view;
pub mod weights;

use std::cell::RefCell;
use std::sync::{Arc, Mutex};

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use crate::geometry::TriMesh;
use crate::lbs::part_scale;
use crate::model::infer::{Canonical, part_pairs};
use crate::model::phrit::LENGTH_UNIT_M;
use crate::skeleton::topology::{part_bone, theta_dim};
use crate::skeleton::{NUM_PARTS, Skeleton};
use kernel::{BLOCK, Scratch, mlp_tail};
pub use model::{LoadedModel, ModelFolder};
pub use view::RenderEngine;
pub use weights::{Dense, Mlp, Weights};

/// Marching-cubes resolution of the default canonical mesh.
pub const DEFAULT_RESOLUTION: usize = 160;
/// Resolution of the studio's drag level of detail.
pub const DRAG_RESOLUTION: usize = 64;

/// Errors of the engine.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A weights or config file could not be read or used.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// An input had the wrong size or non-finite values.
    #[error("{0}")]
    Input(String),
}

/// A block of pairs of one part.
#[derive(Clone, Debug)]
struct Block {
    part: usize,
    start: usize,
    end: usize,
}

/// Per-frame state of one part.
struct PartFrame {
    /// Per stage: the first layer's bias with the condition folded in.
    first_bias: Vec<Vec<f32>>,
    /// The part scale applied in the rest LCS (lbs::part_scale).
    scale: Vec3,
    /// Target `hand_from_lcs` rotation and origin.
    rotation: Mat3,
    origin: Vec3,
}

/// The shape code folded into every first-layer bias, kept while γ is unchanged (γ is 128 of
/// a first layer's ~150 condition inputs, and changes only when the user reshapes the hand).
struct GammaFold {
    gamma: Vec<f32>,
    /// Per part and stage: the first layer's bias plus its γ rows times γ.
    bias: Vec<Vec<Vec<f32>>>,
}

/// Per-thread buffers of the block jobs, kept across frames.
#[derive(Default)]
struct BlockScratch {
    mlp: Scratch,
    /// The block's points, `[3 × BLOCK]`: one coordinate array each.
    xyz: Vec<f32>,
    /// A stage's deformation, `[3 × rows]`.
    d: Vec<f32>,
}

impl BlockScratch {
    /// Grows the buffers for hidden width `width`.
    fn ensure(&mut self, width: usize) {
        if self.mlp.h.len() < BLOCK * width {
            self.mlp = Scratch::new(width);
        }
        if self.xyz.is_empty() {
            self.xyz = vec![0.0; 3 * BLOCK];
            self.d = vec![0.0; 3 * BLOCK];
        }
    }
}

thread_local! {
    static BLOCK_SCRATCH: RefCell<BlockScratch> = RefCell::new(BlockScratch::default());
}

/// A posed mesh: positions and normals in hand space.
#[derive(Clone, Debug)]
pub struct Posed {
    /// Vertex positions (m).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
}

/// The per-frame engine for one canonical mesh.
pub struct Engine {
    weights: Weights,
    rest: Skeleton,
    canonical: Canonical,
    /// Per part and stage: first-layer point rows divided by the length scale, `[3 × width]`.
    first_points: Vec<Vec<Vec<f32>>>,
    /// Pairs sorted by part: vertex, weight, canonical LCS coordinates (m).
    pair_vertex: Vec<u32>,
    pair_weight: Vec<f32>,
    pair_local: Vec<Vec3>,
    blocks: Vec<Block>,
    /// Per vertex: its pairs (CSR) and their total weight.
    vertex_offsets: Vec<u32>,
    vertex_pairs: Vec<u32>,
    vertex_total: Vec<f32>,
    /// The hidden width of the widest DeformNet.
    width: usize,
    /// The last shape code's fold into the first-layer biases.
    gamma_fold: Mutex<Option<Arc<GammaFold>>>,
}

impl Engine {
    /// Prepares the engine for `canonical`, whose rest pose is the template's `rest`.
    pub fn new(
        weights: Weights,
        rest: &Skeleton,
        canonical: Canonical,
    ) -> Result<Engine, EngineError> {
        if weights.deform.len() != NUM_PARTS
            || weights
                .deform
                .iter()
                .flatten()
                .any(|m| m.layers.is_empty() || m.output.d_out != 3 || m.layers[0].d_in < 3)
        {
            return Err(EngineError::Input(
                "the model needs 16 DeformNets with at least one hidden layer".into(),
            ));
        }
        // Every first layer takes the point, then θ_p ⊕ γ ⊕ F_g ⊕ L_p.
        let (latent, features) = (weights.latent(), weights.bones.output.d_out);
        for (p, stages) in weights.deform.iter().enumerate() {
            let lengths = if p == 0 { 5 } else { 1 };
            let want = 3 + theta_dim(p) + latent + features + lengths;
            let wrong = |m: &&Mlp| {
                let l = &m.layers[0];
                l.d_in != want || l.weight.len() != l.d_in * l.d_out || l.bias.len() != l.d_out
            };
            if let Some(m) = stages.iter().find(wrong) {
                return Err(EngineError::Input(format!(
                    "part {p}'s DeformNet takes {} inputs; point, θ, γ, F_g and bone lengths \
                     make {want}",
                    m.layers[0].d_in
                )));
            }
        }
        let n = canonical.mesh.positions.len();
        if canonical.weights.len() != n {
            return Err(EngineError::Input(format!(
                "canonical mesh has {n} vertices but {} weights",
                canonical.weights.len()
            )));
        }
        let first_points = weights
            .deform
            .iter()
            .map(|stages| {
                stages
                    .iter()
                    .map(|m| {
                        let l = &m.layers[0];
                        l.weight[..3 * l.d_out]
                            .iter()
                            .map(|w| w / weights.deform_scale)
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let mut pair_vertex = Vec::new();
        let mut pair_weight = Vec::new();
        let mut pair_local = Vec::new();
        let mut blocks = Vec::new();
        for p in 0..NUM_PARTS {
            let start = pair_vertex.len();
            for (v, w, local) in part_pairs(&canonical, rest, p) {
                pair_vertex.push(v);
                pair_weight.push(w);
                pair_local.push(local);
            }
            let end = pair_vertex.len();
            for s in (start..end).step_by(BLOCK) {
                blocks.push(Block {
                    part: p,
                    start: s,
                    end: (s + BLOCK).min(end),
                });
            }
        }
        let mut count = vec![0u32; n + 1];
        for &v in &pair_vertex {
            count[v as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut vertex_pairs = vec![0u32; pair_vertex.len()];
        let mut vertex_total = vec![0.0f32; n];
        for (k, &v) in pair_vertex.iter().enumerate() {
            vertex_pairs[fill[v as usize] as usize] = k as u32;
            fill[v as usize] += 1;
            vertex_total[v as usize] += pair_weight[k];
        }
        let width = weights
            .deform
            .iter()
            .flatten()
            .map(|m| m.layers.iter().map(|l| l.d_out).max().unwrap_or(0))
            .max()
            .unwrap_or(0);
        Ok(Engine {
            weights,
            rest: rest.clone(),
            canonical,
            first_points,
            pair_vertex,
            pair_weight,
            pair_local,
            blocks,
            vertex_offsets: count,
            vertex_pairs,
            vertex_total,
            width,
            gamma_fold: Mutex::new(None),
        })
    }

    /// The model's weights.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// The canonical mesh this engine deforms.
    pub fn canonical(&self) -> &Canonical {
        &self.canonical
    }

    /// Number of (vertex, part) pairs evaluated per frame.
    pub fn pairs(&self) -> usize {
        self.pair_vertex.len()
    }

    /// FLOPs the DeformNets need per frame (2 per multiply-add; the condition columns of the
    /// first layers are folded in once per part and not counted).
    pub fn flops_per_frame(&self) -> u64 {
        let mut total = 0u64;
        for b in &self.blocks {
            let rows = (b.end - b.start) as u64;
            for m in &self.weights.deform[b.part] {
                let folded = ((m.layers[0].d_in - 3) * m.layers[0].d_out) as u64 * 2;
                total += rows * (m.flops_per_row() - folded);
            }
        }
        total
    }

    /// The first-layer biases with `gamma` folded in: the cached fold when γ is unchanged.
    fn gamma_fold(&self, gamma: &[f32]) -> Arc<GammaFold> {
        let mut cache = self.gamma_fold.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(f) = cache.as_ref().filter(|f| f.gamma == gamma) {
            return Arc::clone(f);
        }
        let latent = gamma.len();
        let bias = self
            .weights
            .deform
            .iter()
            .enumerate()
            .map(|(p, stages)| {
                let rows = 3 + theta_dim(p);
                stages
                    .iter()
                    .map(|m| {
                        let l = &m.layers[0];
                        let mut b = l.bias.clone();
                        let w = &l.weight[rows * l.d_out..(rows + latent) * l.d_out];
                        act::fold_rows(&mut b, w, gamma);
                        b
                    })
                    .collect()
            })
            .collect();
        let fold = Arc::new(GammaFold {
            gamma: gamma.to_vec(),
            bias,
        });
        *cache = Some(Arc::clone(&fold));
        fold
    }

    /// Per-part frame state: conditions folded into first-layer biases, scales and target LCS.
    fn part_frames(&self, target: &Skeleton, gamma: &[f32]) -> Result<Vec<PartFrame>, EngineError> {
        let latent = self.weights.latent();
        if gamma.len() != latent {
            return Err(EngineError::Input(format!(
                "shape code has {} values, the model expects {latent}",
                gamma.len()
            )));
        }
        if gamma.iter().any(|g| !g.is_finite()) {
            return Err(EngineError::Input(
                "shape code has non-finite values".into(),
            ));
        }
        let lengths: Vec<f32> = target
            .bone_lengths()
            .iter()
            .map(|l| l / LENGTH_UNIT_M)
            .collect();
        let fg = self.weights.bones.forward(&lengths);
        let fold = self.gamma_fold(gamma);
        Ok((0..NUM_PARTS)
            .map(|p| {
                // The condition is θ_p ⊕ γ ⊕ F_g ⊕ L_p; γ is already in `fold`.
                let theta = target.theta(p);
                let mut tail = fg.clone();
                if p == 0 {
                    tail.extend_from_slice(&lengths[..5]);
                } else {
                    tail.push(lengths[part_bone(p)]);
                }
                let first_bias = self.weights.deform[p]
                    .iter()
                    .zip(&fold.bias[p])
                    .map(|(m, folded)| {
                        let l = &m.layers[0];
                        let mut b = folded.clone();
                        let (theta_rows, rest) =
                            l.weight[3 * l.d_out..].split_at(theta.len() * l.d_out);
                        act::fold_rows(&mut b, theta_rows, &theta);
                        act::fold_rows(&mut b, &rest[latent * l.d_out..], &tail);
                        b
                    })
                    .collect();
                let t = target.lcs(p);
                PartFrame {
                    first_bias,
                    scale: part_scale(p, &self.rest, target),
                    rotation: t.rotation,
                    origin: t.origin,
                }
            })
            .collect())
    }

    /// Deformed vertex positions on `target` with shape code `gamma` (hand space).
    pub fn pose_positions(
        &self,
        target: &Skeleton,
        gamma: &[f32],
    ) -> Result<Vec<Vec3>, EngineError> {
        let frames = self.part_frames(target, gamma)?;
        let scale = self.weights.deform_scale;
        let mut contrib = vec![Vec3::ZERO; self.pair_vertex.len()];
        let mut jobs = Vec::with_capacity(self.blocks.len());
        let mut rest: &mut [Vec3] = &mut contrib;
        for b in &self.blocks {
            let (head, tail) = rest.split_at_mut(b.end - b.start);
            jobs.push((b, head));
            rest = tail;
        }
        jobs.into_par_iter().for_each(|(b, out)| {
            BLOCK_SCRATCH.with_borrow_mut(|bs| {
                bs.ensure(self.width);
                let BlockScratch { mlp: s, xyz, d } = bs;
                let f = &frames[b.part];
                let rows = b.end - b.start;
                let (x, yz) = xyz.split_at_mut(BLOCK);
                let (y, z) = yz.split_at_mut(BLOCK);
                let (x, y, z) = (&mut x[..rows], &mut y[..rows], &mut z[..rows]);
                // The block's points, one coordinate array each (the kernels work down rows).
                for (r, l) in self.pair_local[b.start..b.end].iter().enumerate() {
                    let q = f.scale * *l;
                    (x[r], y[r], z[r]) = (q.x, q.y, q.z);
                }
                for (stage, m) in self.weights.deform[b.part].iter().enumerate() {
                    let w = m.width();
                    act::first_layer_columns(
                        x,
                        y,
                        z,
                        &self.first_points[b.part][stage],
                        &f.first_bias[stage],
                        m.beta,
                        &mut s.h[..rows * w],
                    );
                    // The stage's deformation, `[3 × rows]`: the skip connection adds it.
                    let d = &mut d[..3 * rows];
                    mlp_tail(m, rows, s, d);
                    let (dx, dyz) = d.split_at(rows);
                    let (dy, dz) = dyz.split_at(rows);
                    for (c, dc) in [(&mut *x, dx), (&mut *y, dy), (&mut *z, dz)] {
                        for (v, dv) in c.iter_mut().zip(dc) {
                            *v += scale * dv;
                        }
                    }
                }
                for (r, (o, w)) in out
                    .iter_mut()
                    .zip(&self.pair_weight[b.start..b.end])
                    .enumerate()
                {
                    let p = Vec3::new(x[r], y[r], z[r]);
                    *o = (f.rotation * p + f.origin) * *w;
                }
            })
        });
        Ok((0..self.canonical.mesh.positions.len())
            .into_par_iter()
            .map(|v| {
                let (a, e) = (
                    self.vertex_offsets[v] as usize,
                    self.vertex_offsets[v + 1] as usize,
                );
                let sum: Vec3 = self.vertex_pairs[a..e]
                    .iter()
                    .map(|&k| contrib[k as usize])
                    .sum();
                let t = self.vertex_total[v];
                if t > 0.0 { sum / t } else { sum }
            })
            .collect())
    }

    /// Deformed mesh with normals on `target` with shape code `gamma` (hand space).
    pub fn pose(&self, target: &Skeleton, gamma: &[f32]) -> Result<Posed, EngineError> {
        let positions = self.pose_positions(target, gamma)?;
        let normals = crate::geometry::vertex_normals(&positions, &self.canonical.mesh.triangles);
        Ok(Posed { positions, normals })
    }

    /// The posed mesh as a [`TriMesh`].
    pub fn pose_mesh(&self, target: &Skeleton, gamma: &[f32]) -> Result<TriMesh, EngineError> {
        Ok(TriMesh {
            positions: self.pose_positions(target, gamma)?,
            triangles: self.canonical.mesh.triangles.clone(),
        })
    }
}

/// RefNet's signed distance (m) at canonical points (m), by the fast kernels.
pub fn refnet_sdf(weights: &Weights, points: &[Vec3]) -> Vec<f32> {
    kernel::sdf(&weights.refnet, weights.refnet_scale, points)
}

/// Extracts the canonical mesh from RefNet with the fast kernels (narrow band, coarse to fine)
/// and upsamples the template's weights onto it.
pub fn extract_canonical(
    weights: &Weights,
    template: &crate::template::Template,
    resolution: usize,
) -> Canonical {
    let mut sdf = |pts: &[Vec3]| refnet_sdf(weights, pts);
    Canonical::from_sdf(template, resolution, &mut sdf)
}
