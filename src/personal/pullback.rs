//! Carrying a scan into canonical space: each point through its part's InvDeformNet under the
//! fitted pose and shape code, then out of the part's scaled rest LCS (the inverse of the
//! map [`crate::model::infer::pose`] applies), with the Jacobian that E_norm (Eq. 4) needs to
//! compare the canonical SDF's gradient with the scan's normal.

use burn::tensor::{Device, Tensor};
use glam::{Mat3, Vec3};

use crate::lbs::part_scale;
use crate::model::Phrit;
use crate::skeleton::{NUM_PARTS, Skeleton};

/// Scan points in canonical space, ready for the canonical SDF's refinement.
#[derive(Clone, Debug, Default)]
pub struct CanonicalPoints {
    /// Canonical positions p = R (g⁻¹(x) / s) + o (m, the template's rest space).
    pub points: Vec<Vec3>,
    /// Per point, the matrix `M` with ∇ₓf = M ∇ₚf (deformed-LCS gradient from the canonical
    /// one; Jacobian rows of g⁻¹ times diag(1/s) Rᵀ), row-major.
    pub to_deformed: Vec<[f32; 9]>,
    /// The scan's unit normal in the part's deformed LCS.
    pub normals: Vec<Vec3>,
}

impl CanonicalPoints {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Appends `other`.
    pub fn extend(&mut self, other: CanonicalPoints) {
        self.points.extend(other.points);
        self.to_deformed.extend(other.to_deformed);
        self.normals.extend(other.normals);
    }
}

/// A scan's points to carry into canonical space: positions (hand space, right hand), unit
/// normals, and each point's part (below [`NUM_PARTS`]).
#[derive(Clone, Copy, Debug)]
pub struct ScanPoints<'a> {
    /// Positions.
    pub points: &'a [Vec3],
    /// Unit normals, one per point.
    pub normals: &'a [Vec3],
    /// Parts, one per point.
    pub parts: &'a [usize],
}

fn floats(values: &[f32], rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::<1>::from_floats(values, device).reshape([rows, cols])
}

fn to_vec(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

/// Carries `scan`'s points into canonical space, in their order, through `model`'s InvDeformNets, for the hand posed as
/// `target` with shape code `gamma`. `rest` is the template's rest skeleton.
///
/// # Shapes
/// - `scan`: n points; `gamma`: the model's latent width → n points
pub fn pull_back(
    model: &Phrit,
    rest: &Skeleton,
    target: &Skeleton,
    gamma: &[f32],
    scan: ScanPoints,
    device: &Device,
) -> CanonicalPoints {
    let ScanPoints {
        points,
        normals,
        parts,
    } = scan;
    let theta: Vec<Tensor<2>> = (0..NUM_PARTS)
        .map(|p| {
            let t = target.theta(p);
            floats(&t, 1, t.len(), device)
        })
        .collect();
    let g = floats(gamma, 1, gamma.len(), device);
    let lengths = floats(&target.bone_lengths(), 1, 20, device);
    let conds = model.conditions(&theta, g, lengths);
    let n = points.len();
    let mut out = CanonicalPoints {
        points: vec![Vec3::ZERO; n],
        to_deformed: vec![[0.0; 9]; n],
        normals: vec![Vec3::ZERO; n],
    };
    for (p, cond) in conds.iter().enumerate() {
        let idx: Vec<usize> = (0..points.len()).filter(|&i| parts[i] == p).collect();
        if idx.is_empty() {
            continue;
        }
        let (deformed, canonical) = (target.lcs(p), rest.lcs(p));
        let s = part_scale(p, rest, target);
        let inv_rot = deformed.rotation.transpose();
        for chunk in idx.chunks(16_384) {
            let flat: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| (inv_rot * (points[i] - deformed.origin)).to_array())
                .collect();
            let x = floats(&flat, chunk.len(), 3, device);
            let c = cond.clone().repeat_dim(0, chunk.len());
            let (y, jac) = model.inverse[p].forward_with_jacobian(x, c);
            let y = to_vec(y);
            let jac = jac.into_data().try_to_vec::<f32>().unwrap_or_default();
            // ∂p/∂y = R diag(1/s): ∇_y f = diag(1/s) Rᵀ ∇_p f.
            let m = Mat3::from_diagonal(s.recip()) * canonical.rotation.transpose();
            for (k, &i) in chunk.iter().enumerate() {
                let yk = Vec3::new(y[3 * k], y[3 * k + 1], y[3 * k + 2]);
                out.points[i] = canonical.rotation * (yk / s) + canonical.origin;
                // Rows of `jac` are ∂y/∂x_j; ∇_x f = J_rows · ∇_y f = J_rows · m · ∇_p f.
                let j = &jac[9 * k..9 * k + 9];
                let rows =
                    Mat3::from_cols_array(&[j[0], j[3], j[6], j[1], j[4], j[7], j[2], j[5], j[8]]);
                let total = rows * m;
                let c = total.to_cols_array();
                out.to_deformed[i] = [c[0], c[3], c[6], c[1], c[4], c[7], c[2], c[5], c[8]];
                out.normals[i] = inv_rot * normals[i];
            }
        }
    }
    out
}

/// Moves the canonical points of one scan so that the model's own forward posing (blended
/// over parts, as [`crate::engine::Engine`] poses a mesh) takes them onto the scan points
/// they came from, rather than only the InvDeformNet's part: `steps` Newton steps
/// p ← p − (∂p/∂x)(g(p) − x), with ∂p/∂x from [`CanonicalPoints::to_deformed`]. Returns the
/// mean distance |g(p) − x| (m) before the first step and after the last.
///
/// # Shapes
/// - `canonical`: n points pulled back from `scan` (n)
pub fn correct_cycle(
    weights: &crate::engine::Weights,
    template: &crate::template::Template,
    target: &Skeleton,
    gamma: &[f32],
    canonical: &mut CanonicalPoints,
    scan: ScanPoints,
    steps: usize,
) -> Result<(f32, f32), crate::engine::EngineError> {
    let (points, parts) = (scan.points, scan.parts);
    let forward = |c: &CanonicalPoints| -> Result<Vec<Vec3>, crate::engine::EngineError> {
        let mesh = crate::geometry::TriMesh {
            positions: c.points.clone(),
            triangles: Vec::new(),
        };
        let skin = crate::model::infer::upsample_weights(template, &mesh.positions);
        let engine = crate::engine::Engine::new(
            weights.clone(),
            &template.rest,
            crate::model::infer::Canonical {
                mesh,
                weights: skin,
            },
        )?;
        engine.pose_positions(target, gamma)
    };
    let mean = |posed: &[Vec3]| {
        posed
            .iter()
            .zip(points)
            .map(|(a, b)| a.distance(*b))
            .sum::<f32>()
            / points.len().max(1) as f32
    };
    let mut posed = forward(canonical)?;
    let first = mean(&posed);
    let frames: Vec<Mat3> = (0..NUM_PARTS)
        .map(|p| target.lcs(p).rotation.transpose())
        .collect();
    for _ in 0..steps {
        for (i, p) in canonical.points.iter_mut().enumerate() {
            let e = frames[parts[i]] * (posed[i] - points[i]);
            let m = &canonical.to_deformed[i];
            // ∂p/∂x = Mᵀ (M is row-major, ∇ₓf = M ∇ₚf).
            let dp = Vec3::new(
                m[0] * e.x + m[3] * e.y + m[6] * e.z,
                m[1] * e.x + m[4] * e.y + m[7] * e.z,
                m[2] * e.x + m[5] * e.y + m[8] * e.z,
            );
            if dp.is_finite() {
                *p -= dp;
            }
        }
        posed = forward(canonical)?;
    }
    Ok((first, mean(&posed)))
}
