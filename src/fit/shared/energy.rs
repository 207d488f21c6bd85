//! The fit's energy at one step and its gradients: robust (Huber, trimmed) bidirectional
//! point-to-surface distances, normal agreement, and the joint-limit, bone-length and shape
//! priors, differentiated through the surface and the skeleton's features.

use glam::Vec3;
use rayon::prelude::*;

use crate::fit::shared::cloud::Cloud;
use crate::fit::shared::fitter::Fitter;
use crate::fit::shared::options::{FitOptions, Task};
use crate::fit::shared::params::{self, DIM, Parameterisation, Params, shape_parameter};
use crate::fit::shared::report::Terms;
use crate::fit::shared::surface::{DiffSurface, Features};
use crate::fit::shared::visibility::visible_from;
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::model::infer::barycentric;
use crate::skeleton::Finger;
use crate::skeleton::limits::ranges;

/// Term weights (distances in mm).
const W_NORMAL: f32 = 4.0;
const W_LIMITS: f32 = 20.0;
const W_LENGTHS: f32 = 2.0;
const W_SHAPE: f32 = 0.5;
/// Model → scan pairs farther than this are ignored (mm).
const MAX_PAIR_MM: f32 = 30.0;

/// Distance queries per parallel task at least (each takes about a microsecond; smaller
/// tasks spend their time being handed out).
const QUERIES_PER_TASK: usize = 64;

/// Steps a descent refits the model's tree before building it afresh.
const REBUILD_EVERY: usize = 10;

/// A model vertex's last nearest-scan-point search: the point found, and where the vertex was
/// then and how far from the scan (m). The nearest distance moves no faster than the vertex
/// (it is 1-Lipschitz), so `distance − |p − from|` bounds it from below at the vertex's
/// new place `p`: a vertex that cannot have come within [`MAX_PAIR_MM`] is not searched.
#[derive(Clone, Copy, Debug)]
pub(in crate::fit) struct Partner {
    index: u32,
    from: Vec3,
    distance: f32,
}

impl Partner {
    /// No search yet.
    const NONE: Partner = Partner {
        index: u32::MAX,
        from: Vec3::ZERO,
        distance: 0.0,
    };

    /// The found point's index, if any.
    fn hint(&self) -> Option<usize> {
        (self.index != u32::MAX).then_some(self.index as usize)
    }

    /// Whether the scan is certainly farther than [`MAX_PAIR_MM`] from `p` (with 0.01 mm to
    /// spare against rounding), so that no search can give a pair.
    fn out_of_reach(&self, p: Vec3) -> bool {
        self.index != u32::MAX
            && (self.distance - p.distance(self.from)) * 1e3 >= MAX_PAIR_MM + 0.01
    }
}

/// Per model vertex, its last [`Partner`]: what one descent hands the next on the same surface
/// and cloud to start its searches from.
pub(in crate::fit) type Hints = Vec<Partner>;

/// The point a step evaluates: the surface and parameterisation moved on, the parameters
/// and the shape code.
#[derive(Clone, Copy)]
pub(in crate::fit) struct At<'a> {
    /// The surface posed.
    pub(in crate::fit) surface: &'a DiffSurface,
    /// What the parameters mean.
    pub(in crate::fit) param: &'a Parameterisation,
    /// The parameters.
    pub(in crate::fit) q: &'a Params,
    /// The shape code.
    pub(in crate::fit) gamma: &'a [f32],
}

/// What a descent carries from step to step to make the next one's distance queries cheaper
/// (all exact): the fitted surface's BVH, built on the first step's mesh, refitted to the
/// next [`REBUILD_EVERY`] − 1 steps' (cheaper than a new tree while the hand moves little),
/// then built again; and each vertex's [`Partner`], the next step's search hint and bound.
#[derive(Default)]
pub(in crate::fit) struct DescentCache {
    bvh: Option<Bvh>,
    age: usize,
    partners: Hints,
    /// The descent never moves the shape parameters: their Jacobian columns are not computed.
    shape_held: bool,
}

impl DescentCache {
    /// A cache whose first nearest-point searches start from `hints` (see
    /// [`crate::fit::shared::optimise::Descent::hints`]; ignored unless there is one per vertex).
    /// With `shape_held`, the descent never moves the shape parameters.
    pub(in crate::fit) fn with_hints(hints: Hints, shape_held: bool) -> DescentCache {
        DescentCache {
            partners: hints,
            shape_held,
            ..DescentCache::default()
        }
    }

    /// The last step's partner per vertex.
    pub(in crate::fit) fn into_hints(self) -> Hints {
        self.partners
    }

    /// The tree over the mesh (`positions`, `triangles`), refitted or rebuilt.
    fn update(&mut self, positions: &[Vec3], triangles: &[[u32; 3]]) -> &Bvh {
        let fresh = self.age.is_multiple_of(REBUILD_EVERY);
        self.age += 1;
        let refitted = !fresh && self.bvh.as_mut().is_some_and(|b| b.refit(positions));
        if !refitted {
            self.bvh = Some(Bvh::new(TriMesh {
                positions: positions.to_vec(),
                triangles: triangles.to_vec(),
            }));
        }
        self.bvh.as_ref().expect("the tree was just set")
    }
}

/// A model vertex's scan partner: its index, the distance (mm) and the normals' dot product.
type Pair = (usize, f32, f32);

/// One evaluated step: energy and gradients.
pub(in crate::fit) struct Evaluation {
    pub(in crate::fit) terms: Terms,
    pub(in crate::fit) dq: Params,
    pub(in crate::fit) dgamma: Vec<f32>,
}

fn huber(d: f32, delta: f32) -> (f32, f32) {
    if d <= delta {
        (0.5 * d * d, d)
    } else {
        (delta * (d - 0.5 * delta), delta)
    }
}

/// The value below which a fraction `keep` of `values` lies.
fn quantile(values: &[f32], keep: f32) -> f32 {
    if values.is_empty() {
        return f32::INFINITY;
    }
    let mut v = values.to_vec();
    let k = ((v.len() as f32 * keep.clamp(0.0, 1.0)) as usize).min(v.len() - 1);
    v.select_nth_unstable_by(k, f32::total_cmp);
    v[k]
}

/// Pulls ∂E/∂(vertex normals) back to the positions (area-weighted normals, as
/// [`crate::geometry::vertex_normals`]).
fn normals_backward(positions: &[Vec3], triangles: &[[u32; 3]], dn: &[Vec3], out: &mut [Vec3]) {
    let mut raw = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let face = (b - a).cross(c - a);
        for &i in t {
            raw[i as usize] += face;
        }
    }
    // ∂E/∂raw = (I − n nᵀ) ∂E/∂n / |raw|.
    let draw: Vec<Vec3> = raw
        .iter()
        .zip(dn)
        .map(|(r, g)| {
            let len = r.length();
            if len < 1e-20 {
                return Vec3::ZERO;
            }
            let n = *r / len;
            (*g - n * n.dot(*g)) / len
        })
        .collect();
    for t in triangles {
        let [ia, ib, ic] = t.map(|i| i as usize);
        let h = draw[ia] + draw[ib] + draw[ic];
        if h == Vec3::ZERO {
            continue;
        }
        let (a, b, c) = (positions[ia], positions[ib], positions[ic]);
        let db = (c - a).cross(h);
        let dc = h.cross(b - a);
        out[ib] += db;
        out[ic] += dc;
        out[ia] -= db + dc;
    }
}

/// The joint-limit prior and its gradient on the angle parameters.
fn limit_prior(q: &Params, grad: &mut Params) -> f32 {
    let mut e = 0.0;
    for f in Finger::ALL {
        for level in 0..3 {
            let (_, flex, abd) = ranges(f, level);
            for (k, range) in [(0usize, flex), (1, abd)] {
                let Some((lo, hi)) = range else { continue };
                let i = params::angle_index(f.index(), level) + k;
                let (lo, hi) = (lo.to_radians(), hi.to_radians());
                let excess = if q[i] < lo {
                    q[i] - lo
                } else if q[i] > hi {
                    q[i] - hi
                } else {
                    0.0
                };
                e += W_LIMITS * excess * excess;
                grad[i] += 2.0 * W_LIMITS * excess;
            }
        }
    }
    e
}

/// The scan → model term over the sampled scan points: their closest surface points
/// (`bvh` over the mesh `(pos, tris)`), trimmed, Huber; its gradient is added to `dv`.
fn scan_to_model(
    cloud: &Cloud,
    samples: &[usize],
    opts: &FitOptions,
    bvh: &Bvh,
    (pos, tris): (&[Vec3], &[[u32; 3]]),
    dv: &mut [Vec3],
) -> f32 {
    let hits: Vec<Option<(u32, Vec3, Vec3)>> = samples
        .par_iter()
        .with_min_len(QUERIES_PER_TASK)
        .map(|&i| {
            let s = cloud.points[i];
            let c = bvh.closest_point(s)?;
            Some((c.triangle, c.point, s))
        })
        .collect();
    let d: Vec<f32> = hits
        .iter()
        .flatten()
        .map(|(_, c, s)| c.distance(*s) * 1e3)
        .collect();
    let cut = quantile(&d, 1.0 - opts.trim);
    let kept: Vec<&(u32, Vec3, Vec3)> = hits
        .iter()
        .flatten()
        .filter(|(_, c, s)| c.distance(*s) * 1e3 <= cut)
        .collect();
    let n = kept.len().max(1) as f32;
    let mut term = 0.0;
    for (t, c, s) in kept {
        let r = (*c - *s) * 1e3;
        let dist = r.length();
        let (rho, drho) = huber(dist, opts.huber_mm);
        term += rho / n;
        if dist > 1e-9 {
            let g = r / dist * drho / n * 1e3;
            let tri = tris[*t as usize];
            let [a, b, cc] = tri.map(|i| pos[i as usize]);
            let w = barycentric(*c, a, b, cc);
            for (k, &vi) in tri.iter().enumerate() {
                dv[vi as usize] += g * w[k];
            }
        }
    }
    term
}

impl Fitter {
    /// ∂features/∂q by forward differences (the skeleton maths is cheap, the network is not;
    /// one evaluation per parameter, half what central differences cost, with errors far
    /// below a step's sampling noise), backward where the step forward leaves the valid region.
    /// `base` is the features at `q`, flattened, as the caller already has them. With
    /// `shape_held`, the shape parameters' columns ([`shape_parameter`]) are left zero: a
    /// descent that never moves them has no use for them.
    pub(in crate::fit) fn feature_jacobian(
        &self,
        param: &Parameterisation,
        q: &Params,
        base: &[f32],
        shape_held: bool,
    ) -> Vec<Vec<f32>> {
        let feats = |q: &Params| -> Option<Vec<f32>> {
            let s = param.skeleton(q).ok()?;
            Some(Features::of(&self.rest, &s).flatten())
        };
        let h = 1e-3f32;
        (0..DIM)
            .into_par_iter()
            .map(|j| {
                if shape_held && shape_parameter(j) {
                    return vec![0.0; base.len()];
                }
                let mut qp = *q;
                qp[j] += h;
                if let Some(a) = feats(&qp) {
                    return a.iter().zip(base).map(|(x, y)| (x - y) / h).collect();
                }
                qp[j] = q[j] - h;
                match feats(&qp) {
                    Some(b) => base.iter().zip(&b).map(|(x, y)| (x - y) / h).collect(),
                    None => vec![0.0; base.len()],
                }
            })
            .collect()
    }

    /// Energy and gradient at `at` against the task's cloud using `samples` of its points;
    /// `cache` is the descent's [`DescentCache`] (where its shape is held, the shape
    /// parameters' gradient is not computed).
    pub(in crate::fit) fn evaluate(
        &self,
        at: At,
        task: &Task,
        samples: &[usize],
        cache: &mut DescentCache,
    ) -> Option<Evaluation> {
        let At {
            surface,
            param,
            q,
            gamma,
        } = at;
        let Task { cloud, opts, .. } = *task;
        let shape_held = cache.shape_held;
        let skel = param.skeleton(q).ok()?;
        let feats = Features::of(&self.rest, &skel);
        let fwd = surface.forward(&feats, gamma);
        let pos = fwd.positions.clone();
        if pos.iter().any(|p| !p.is_finite()) {
            return None;
        }
        let tris = &surface.triangles;
        let normals = crate::geometry::vertex_normals(&pos, tris);
        let mut dv = vec![Vec3::ZERO; pos.len()];
        let mut terms = Terms::default();

        // Scan → model: closest surface points, trimmed, Huber.
        if cache.partners.len() != pos.len() {
            cache.partners = vec![Partner::NONE; pos.len()];
        }
        let hints = std::mem::take(&mut cache.partners);
        let bvh = cache.update(&pos, tris);
        // One-sided evidence: only the surface its camera sees is asked to lie on it.
        let seen = opts
            .viewpoint
            .map(|eye| visible_from(&pos, &normals, bvh, eye));
        terms.scan_to_model = scan_to_model(cloud, samples, opts, bvh, (&pos, tris), &mut dv);

        // Model → scan: nearest scan points, normal-gated, trimmed, Huber; normal agreement.
        let (partners, pairs): (Hints, Vec<Option<Pair>>) = pos
            .par_iter()
            .zip(&normals)
            .zip(&hints)
            .enumerate()
            .with_min_len(QUERIES_PER_TASK)
            .map(|(v, ((p, nv), &hint))| {
                if *nv == Vec3::ZERO
                    || !v.is_multiple_of(opts.model_stride.max(1))
                    || seen.as_ref().is_some_and(|s| !s[v])
                    || hint.out_of_reach(*p)
                {
                    return (hint, None);
                }
                let (j, d2) = cloud.nearest_from(*p, hint.hint());
                let dot = nv.dot(cloud.normals[j]);
                let agree = if cloud.oriented { dot } else { dot.abs() };
                let distance = d2.sqrt();
                let dist = distance * 1e3;
                let pair = (agree > 0.0 && dist < MAX_PAIR_MM).then_some((j, dist, dot));
                let found = Partner {
                    index: j as u32,
                    from: *p,
                    distance,
                };
                (found, pair)
            })
            .unzip();
        cache.partners = partners;
        let dists: Vec<f32> = pairs.iter().flatten().map(|p| p.1).collect();
        let cut = quantile(&dists, 1.0 - opts.trim_model);
        let count = dists.iter().filter(|&&d| d <= cut).count().max(1) as f32;
        let mut dn = vec![Vec3::ZERO; pos.len()];
        for (v, pair) in pairs.iter().enumerate() {
            let Some((j, dist, dot)) = *pair else {
                continue;
            };
            if dist > cut {
                continue;
            }
            let (rho, drho) = huber(dist, opts.huber_mm);
            terms.model_to_scan += rho / count;
            if dist > 1e-9 {
                let r = (pos[v] - cloud.points[j]) * 1e3;
                dv[v] += r / dist * drho / count * 1e3;
            }
            let sign = if cloud.oriented { 1.0 } else { dot.signum() };
            terms.normal += W_NORMAL * (1.0 - sign * dot) / count;
            dn[v] -= cloud.normals[j] * (W_NORMAL * sign / count);
        }
        normals_backward(&pos, tris, &dn, &mut dv);

        // Back through the surface, then the skeleton.
        let back = surface.backward(&feats, fwd, &dv);
        let jac = self.feature_jacobian(param, q, &feats.flatten(), shape_held);
        let gflat = back.features.flatten();
        let mut dq = [0.0f32; DIM];
        for (o, col) in dq.iter_mut().zip(&jac) {
            *o = col.iter().zip(&gflat).map(|(a, b)| a * b).sum();
        }
        terms.limits = limit_prior(q, &mut dq);
        for (i, g) in dq.iter_mut().enumerate().skip(params::PALM_WIDTH) {
            if i < params::ANGLES {
                terms.lengths += W_LENGTHS * q[i] * q[i];
                *g += 2.0 * W_LENGTHS * q[i];
            }
        }
        let mut dgamma = back.gamma;
        if !dgamma.is_empty() {
            let scale = W_SHAPE / gamma.len().max(1) as f32;
            for ((g, x), m) in dgamma.iter_mut().zip(gamma).zip(&self.mean_gamma) {
                terms.shape += scale * (x - m) * (x - m);
                *g += 2.0 * scale * (x - m);
            }
        }
        Some(Evaluation { terms, dq, dgamma })
    }
}
