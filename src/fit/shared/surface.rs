//! The surfaces a fit moves, with their vector-Jacobian products: PHRIT (the DeformNets through
//! the hand-written reverse pass of [`crate::fit::shared::reverse`], or as the reference through the
//! training framework's autodiff; either way gradients reach θ, the bone lengths, γ and the
//! part scales) and the LBS template (closed form). Both share the blend of inference step 3,
//! `v = Σ_p w_p (R_p y_p + o_p) / Σ_p w_p`, whose derivatives with respect to the target LCS
//! (R_p, o_p) are closed form here too.
//!
//! A skeleton enters as its [`Features`]: everything the posed mesh depends on.

use burn::tensor::{Device, Tensor};
use glam::{Mat3, Vec3};

use crate::fit::shared::reverse::{self, DeformReverse};
use crate::lbs::part_scale;
use crate::model::Phrit;
use crate::model::infer::{Canonical, part_pairs};
use crate::skeleton::{NUM_BONES, NUM_PARTS, Skeleton};

/// What a posed mesh depends on, per skeleton (or its gradient, in the same layout).
#[derive(Clone, Debug, PartialEq)]
pub struct Features {
    /// θ_p per part.
    pub theta: Vec<Vec<f32>>,
    /// The 20 bone lengths (m).
    pub lengths: [f32; NUM_BONES],
    /// Per-part scale in the rest LCS ([`part_scale`]).
    pub scale: [Vec3; NUM_PARTS],
    /// Target `hand_from_lcs` rotations.
    pub rotation: [Mat3; NUM_PARTS],
    /// Target LCS origins.
    pub origin: [Vec3; NUM_PARTS],
}

impl Features {
    /// The features of `target` posed from `rest`.
    pub fn of(rest: &Skeleton, target: &Skeleton) -> Features {
        Features {
            theta: (0..NUM_PARTS).map(|p| target.theta(p)).collect(),
            lengths: target.bone_lengths(),
            scale: std::array::from_fn(|p| part_scale(p, rest, target)),
            rotation: std::array::from_fn(|p| target.lcs(p).rotation),
            origin: std::array::from_fn(|p| target.lcs(p).origin),
        }
    }

    /// All zero, shaped like `self` (a gradient accumulator).
    pub fn zeros_like(&self) -> Features {
        Features {
            theta: self.theta.iter().map(|t| vec![0.0; t.len()]).collect(),
            lengths: [0.0; NUM_BONES],
            scale: [Vec3::ZERO; NUM_PARTS],
            rotation: [Mat3::ZERO; NUM_PARTS],
            origin: [Vec3::ZERO; NUM_PARTS],
        }
    }

    /// Flattened: θ, lengths, scales, rotations (column-major), origins.
    pub fn flatten(&self) -> Vec<f32> {
        let mut v: Vec<f32> = self.theta.iter().flatten().copied().collect();
        v.extend(self.lengths);
        v.extend(self.scale.iter().flat_map(|s| s.to_array()));
        v.extend(self.rotation.iter().flat_map(|r| r.to_cols_array()));
        v.extend(self.origin.iter().flat_map(|o| o.to_array()));
        v
    }
}

/// The (vertex, part) pairs of a canonical mesh: per part, its vertices above the weight
/// threshold, their weights and canonical LCS coordinates.
struct PartPairs {
    vertex: Vec<u32>,
    weight: Vec<f32>,
    local: Vec<Vec3>,
}

/// Which model moves the surface.
enum Kind {
    Lbs,
    /// Through the training framework's autodiff (the reference).
    Phrit {
        model: Box<Phrit>,
        device: Device,
    },
    /// Through the hand-written reverse pass on the engine's weights (what fits use).
    Fast(Box<DeformReverse>),
}

/// A differentiable posed surface over one canonical mesh.
pub struct DiffSurface {
    kind: Kind,
    parts: Vec<PartPairs>,
    total: Vec<f32>,
    /// The canonical mesh's triangles (shared by every pose).
    pub triangles: Vec<[u32; 3]>,
}

/// A forward pass, kept for its backward.
pub struct Forward {
    /// Posed vertex positions (hand space, m).
    pub positions: Vec<Vec3>,
    /// Per part, the deformed LCS points of its pairs.
    y: Vec<Vec<Vec3>>,
    tape: Option<Tape>,
    fast: Option<reverse::Tape>,
}

struct Tape {
    theta: Vec<Tensor<2>>,
    gamma: Tensor<2>,
    lengths: Tensor<2>,
    x: Vec<Option<Tensor<2>>>,
    y: Vec<Option<Tensor<2>>>,
}

/// Gradients of a scalar with respect to a forward pass's inputs.
pub struct Backward {
    /// With respect to the skeleton features.
    pub features: Features,
    /// With respect to γ (empty for LBS).
    pub gamma: Vec<f32>,
}

impl DiffSurface {
    fn pairs(canonical: &Canonical, rest: &Skeleton) -> (Vec<PartPairs>, Vec<f32>) {
        let n = canonical.mesh.positions.len();
        let mut total = vec![0.0f32; n];
        let parts = (0..NUM_PARTS)
            .map(|p| {
                let mut pp = PartPairs {
                    vertex: Vec::new(),
                    weight: Vec::new(),
                    local: Vec::new(),
                };
                for (v, w, local) in part_pairs(canonical, rest, p) {
                    pp.vertex.push(v);
                    pp.weight.push(w);
                    pp.local.push(local);
                    total[v as usize] += w;
                }
                pp
            })
            .collect();
        (parts, total)
    }

    /// The LBS surface of `canonical` (usually the template itself).
    pub fn lbs(canonical: &Canonical, rest: &Skeleton) -> DiffSurface {
        let (parts, total) = DiffSurface::pairs(canonical, rest);
        DiffSurface {
            kind: Kind::Lbs,
            parts,
            total,
            triangles: canonical.mesh.triangles.clone(),
        }
    }

    /// The PHRIT surface of `canonical` under `model`, which must live on an autodiff
    /// `device`; its parameters are frozen.
    pub fn phrit(
        model: &Phrit,
        device: &Device,
        canonical: &Canonical,
        rest: &Skeleton,
    ) -> DiffSurface {
        use burn::module::Module;
        let (parts, total) = DiffSurface::pairs(canonical, rest);
        DiffSurface {
            kind: Kind::Phrit {
                model: Box::new(model.clone().no_grad()),
                device: device.clone(),
            },
            parts,
            total,
            triangles: canonical.mesh.triangles.clone(),
        }
    }

    /// The PHRIT surface of `canonical` under the trained `weights`, differentiated by the
    /// hand-written reverse pass ([`DeformReverse`]): the same surface and gradients as
    /// [`Self::phrit`], several times faster.
    pub fn phrit_fast(
        weights: &crate::engine::Weights,
        canonical: &Canonical,
        rest: &Skeleton,
    ) -> DiffSurface {
        let (parts, total) = DiffSurface::pairs(canonical, rest);
        DiffSurface {
            kind: Kind::Fast(Box::new(DeformReverse::new(weights))),
            parts,
            total,
            triangles: canonical.mesh.triangles.clone(),
        }
    }

    /// Whether γ matters.
    pub fn has_shape_code(&self) -> bool {
        !matches!(self.kind, Kind::Lbs)
    }

    /// Number of vertices.
    pub fn vertices(&self) -> usize {
        self.total.len()
    }

    /// Poses the surface.
    pub fn forward(&self, f: &Features, gamma: &[f32]) -> Forward {
        let mut fast = None;
        let (y, tape) = match &self.kind {
            Kind::Lbs => (self.scaled(f), None),
            Kind::Fast(deform) => {
                let (y, t) = deform.forward(&self.scaled(f), &f.theta, gamma, &f.lengths);
                fast = Some(t);
                (y, None)
            }
            Kind::Phrit { model, device } => {
                let leaf = |v: &[f32], rows: usize| {
                    Tensor::<1>::from_floats(v, device)
                        .reshape([rows, v.len() / rows.max(1)])
                        .require_grad()
                };
                let theta: Vec<Tensor<2>> = f.theta.iter().map(|t| leaf(t, 1)).collect();
                let gamma_t = leaf(gamma, 1);
                let lengths = leaf(&f.lengths, 1);
                let conds = model.conditions(&theta, gamma_t.clone(), lengths.clone());
                let mut ys = Vec::with_capacity(NUM_PARTS);
                let (mut xt, mut yt) = (Vec::new(), Vec::new());
                for (p, pp) in self.parts.iter().enumerate() {
                    let n = pp.local.len();
                    if n == 0 {
                        ys.push(Vec::new());
                        xt.push(None);
                        yt.push(None);
                        continue;
                    }
                    let flat: Vec<f32> = pp
                        .local
                        .iter()
                        .flat_map(|l| (f.scale[p] * *l).to_array())
                        .collect();
                    let x = leaf(&flat, n);
                    let y = model.deform[p].forward(x.clone(), conds[p].clone().repeat_dim(0, n));
                    let v = y
                        .clone()
                        .into_data()
                        .try_to_vec::<f32>()
                        .unwrap_or_default();
                    let mut pts: Vec<Vec3> = v.chunks_exact(3).map(Vec3::from_slice).collect();
                    pts.resize(n, Vec3::ZERO);
                    ys.push(pts);
                    xt.push(Some(x));
                    yt.push(Some(y));
                }
                (
                    ys,
                    Some(Tape {
                        theta,
                        gamma: gamma_t,
                        lengths,
                        x: xt,
                        y: yt,
                    }),
                )
            }
        };
        let mut positions = vec![Vec3::ZERO; self.total.len()];
        for (p, (pp, yp)) in self.parts.iter().zip(&y).enumerate() {
            for ((&v, &w), yk) in pp.vertex.iter().zip(&pp.weight).zip(yp) {
                positions[v as usize] += (f.rotation[p] * *yk + f.origin[p]) * w;
            }
        }
        for (v, &t) in positions.iter_mut().zip(&self.total) {
            if t > 0.0 {
                *v /= t;
            }
        }
        Forward {
            positions,
            y,
            tape,
            fast,
        }
    }

    /// Each part's canonical LCS points scaled by its part scale: the DeformNets' input.
    fn scaled(&self, f: &Features) -> Vec<Vec<Vec3>> {
        self.parts
            .iter()
            .enumerate()
            .map(|(p, pp)| pp.local.iter().map(|l| f.scale[p] * *l).collect())
            .collect()
    }

    /// Pulls `dv` (∂E/∂positions) back to the features and γ of `forward`, which it consumes.
    pub fn backward(&self, f: &Features, forward: Forward, dv: &[Vec3]) -> Backward {
        let mut g = f.zeros_like();
        // dy per part, and the closed-form target-LCS gradients.
        let dy: Vec<Vec<Vec3>> = self
            .parts
            .iter()
            .zip(&forward.y)
            .enumerate()
            .map(|(p, (pp, yp))| {
                let rt = f.rotation[p].transpose();
                pp.vertex
                    .iter()
                    .zip(&pp.weight)
                    .zip(yp)
                    .map(|((&v, &w), yk)| {
                        let t = self.total[v as usize];
                        let gv = dv[v as usize] * if t > 0.0 { w / t } else { w };
                        g.origin[p] += gv;
                        g.rotation[p] += Mat3::from_cols(gv * yk.x, gv * yk.y, gv * yk.z);
                        rt * gv
                    })
                    .collect()
            })
            .collect();
        let mut gamma = Vec::new();
        if let (Kind::Fast(deform), Some(tape)) = (&self.kind, &forward.fast) {
            let r = deform.backward(tape, &dy, &f.theta);
            g.theta = r.theta;
            g.lengths = r.lengths;
            for (p, (pp, d)) in self.parts.iter().zip(&r.points).enumerate() {
                for (l, dk) in pp.local.iter().zip(d) {
                    g.scale[p] += *dk * *l;
                }
            }
            return Backward {
                features: g,
                gamma: r.gamma,
            };
        }
        match (&self.kind, forward.tape) {
            (Kind::Phrit { device, .. }, Some(tape)) => {
                let mut loss: Option<Tensor<1>> = None;
                for (yt, d) in tape.y.iter().zip(&dy) {
                    let Some(yt) = yt else { continue };
                    let flat: Vec<f32> = d.iter().flat_map(|v| v.to_array()).collect();
                    let gt =
                        Tensor::<1>::from_floats(flat.as_slice(), device).reshape([d.len(), 3]);
                    let term = (yt.clone() * gt).sum();
                    loss = Some(match loss {
                        Some(l) => l + term,
                        None => term,
                    });
                }
                if let Some(loss) = loss {
                    let grads = loss.backward();
                    let vec = |t: &Tensor<2>| {
                        t.grad(&grads)
                            .and_then(|g| g.into_data().try_to_vec::<f32>().ok())
                            .unwrap_or_default()
                    };
                    for (o, t) in g.theta.iter_mut().zip(&tape.theta) {
                        let v = vec(t);
                        if v.len() == o.len() {
                            o.copy_from_slice(&v);
                        }
                    }
                    let v = vec(&tape.lengths);
                    if v.len() == NUM_BONES {
                        g.lengths.copy_from_slice(&v);
                    }
                    gamma = vec(&tape.gamma);
                    for (p, x) in tape.x.iter().enumerate() {
                        let Some(x) = x else { continue };
                        let v = vec(x);
                        for (d, l) in v.chunks_exact(3).zip(&self.parts[p].local) {
                            g.scale[p] += Vec3::from_slice(d) * *l;
                        }
                    }
                }
            }
            _ => {
                for (p, (pp, d)) in self.parts.iter().zip(&dy).enumerate() {
                    for (l, dk) in pp.local.iter().zip(d) {
                        g.scale[p] += *dk * *l;
                    }
                }
            }
        }
        Backward { features: g, gamma }
    }
}
