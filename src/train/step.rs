//! One evaluation of the objective (Eq. 2) on a batch, with every term reported.

use burn::tensor::{Device, Int, Tensor};

use super::batch::Batch;
use crate::model::Phrit;
use crate::model::losses::*;
use crate::skeleton::NUM_PARTS;
use crate::template::Template;

/// The loss terms of one step (unweighted means, E_mano per registration vertex, see
/// [`Batch::mano_norm`]; E_SDF, E_cycle and E_mano in the configured length unit, mm by
/// default) and the weighted total.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct LossValues {
    /// E_SDF.
    pub sdf: f32,
    /// E_norm.
    pub norm: f32,
    /// E_cycle.
    pub cycle: f32,
    /// E_mano.
    pub mano: f32,
    /// E_regu.
    pub regu: f32,
    /// E_O.
    pub off_surface: f32,
    /// E_IGR.
    pub igr: f32,
    /// Σ w · E.
    pub total: f32,
}

fn tensor2(rows: &[[f32; 3]], device: &Device) -> Tensor<2> {
    let flat: Vec<f32> = rows.iter().flatten().copied().collect();
    Tensor::<1>::from_floats(flat.as_slice(), device).reshape([rows.len(), 3])
}

fn ints(v: &[i32], device: &Device) -> Tensor<1, Int> {
    Tensor::<1, Int>::from_ints(v, device)
}

/// The value of a one-element tensor (NaN when it cannot be read).
pub fn scalar(t: &Tensor<1>) -> f32 {
    t.to_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN)
}

/// The canonical SDF at deformed points, f(T_i⁻¹ · s⁻¹ · g_i⁻¹(x)), and its gradient with
/// respect to x (the quantities of Eq. 3 and 4), with y = g_i⁻¹(x). `rot_t` is the canonical
/// LCS rotation as the matrix Rᵀ (row-vector form: `p = (y / s) Rᵀ + o`), `scale` the baseline's part
/// scale per point.
///
/// # Shapes
/// - `x`, `scale`: `[n, 3]`, `cond`: `[n, c]`, `rot_t`: `[3, 3]`, `origin`: `[1, 3]`
/// - → (`[n, 1]`, `[n, 3]`, `[n, 3]`)
pub fn sdf_through_inverse(
    model: &Phrit,
    part: usize,
    x: Tensor<2>,
    cond: Tensor<2>,
    scale: Tensor<2>,
    rot_t: Tensor<2>,
    origin: Tensor<2>,
) -> (Tensor<2>, Tensor<2>, Tensor<2>) {
    let n = x.dims()[0];
    let (y, jac) = model.inverse[part].forward_with_jacobian(x, cond);
    // Undo the baseline's part scale, then leave the canonical LCS: p = R (y / s) + o.
    let p_world = (y.clone() / scale.clone()).matmul(rot_t.clone()) + origin;
    let (sdf, grad_p) = model.refnet.forward_with_gradient(p_world);
    // ∇_y f = diag(1/s) Rᵀ ∇_p f.
    let m = rot_t.unsqueeze_dim::<3>(0).repeat_dim(0, n) / scale.reshape([n, 3, 1]);
    (sdf, chain_gradient(grad_p, m, jac), y)
}

/// Computes the objective. The template's rest LCS define the canonical frames. Terms without
/// points in the batch are zero.
pub fn objective(
    model: &Phrit,
    template: &Template,
    batch: &Batch,
    weights: &LossWeights,
    device: &Device,
) -> (Tensor<1>, LossValues) {
    let b = batch.lengths.len();
    let theta: Vec<Tensor<2>> = (0..NUM_PARTS)
        .map(|p| {
            let dim = batch.theta[p].first().map_or(0, |r| r.len());
            let flat: Vec<f32> = batch.theta[p].iter().flatten().copied().collect();
            Tensor::<1>::from_floats(flat.as_slice(), device).reshape([b, dim])
        })
        .collect();
    let lengths_flat: Vec<f32> = batch.lengths.iter().flatten().copied().collect();
    let lengths = Tensor::<1>::from_floats(lengths_flat.as_slice(), device).reshape([b, 20]);
    let gamma = model.codes.val().select(0, ints(&batch.codes, device));
    let conds = model.conditions(&theta, gamma.clone(), lengths);

    let mut sdf_terms = Vec::new();
    let mut norm_terms = Vec::new();
    let mut cycle_terms = Vec::new();
    let mut mano_terms = Vec::new();
    for (p, part) in batch.parts.iter().enumerate() {
        let lcs = template.rest.lcs(p);
        let r = lcs.rotation.to_cols_array(); // column-major: r[3c + k] = R[k][c]
        // Rows of Rᵀ are R's columns; `p_world = y Rᵀ + o` uses the row-vector form.
        let rot_rows = Tensor::<1>::from_floats(
            [r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]],
            device,
        )
        .reshape([3, 3]); // row c = column c of R, so y · this = (R y)ᵀ
        let origin = Tensor::<1>::from_floats(lcs.origin.to_array(), device).unsqueeze_dim::<2>(0);
        if !part.x.is_empty() {
            let n = part.x.len();
            let x = tensor2(&part.x, device);
            let normals = tensor2(&part.normals, device);
            let cond = conds[p].clone().select(0, ints(&part.scan, device));
            let scale = tensor2(&part.scale, device);
            let (sdf, grad_x, y) = sdf_through_inverse(
                model,
                p,
                x.clone(),
                cond.clone(),
                scale,
                rot_rows.clone(),
                origin.clone(),
            );
            sdf_terms.push(sdf.abs().reshape([n]));
            norm_terms.push(distances(grad_x, normals));
            let cycled = model.deform[p].forward(y, cond);
            cycle_terms.push(distances(cycled, x));
        }
        if !part.reg_x.is_empty() {
            let cond = conds[p].clone().select(0, ints(&part.reg_scan, device));
            let pulled = model.inverse[p].forward(tensor2(&part.reg_x, device), cond);
            let target = tensor2(&part.reg_y, device);
            mano_terms.push(distances(pulled, target));
        }
    }
    let mean = |v: Vec<Tensor<1>>| -> Tensor<1> {
        if v.is_empty() {
            Tensor::zeros([1], device)
        } else {
            Tensor::cat(v, 0).mean()
        }
    };
    // Distance-valued terms in `length_unit_m` units (mm by default).
    let unit = 1.0 / weights.length_unit_m;
    let e_sdf = mean(sdf_terms) * unit;
    let e_norm = mean(norm_terms);
    let e_cycle = mean(cycle_terms) * unit;
    // Eq. 2 sums E_mano over correspondences: normalised by the registration's size.
    let e_mano = if mano_terms.is_empty() {
        Tensor::zeros([1], device)
    } else {
        Tensor::cat(mano_terms, 0).sum() * (unit / batch.mano_norm.max(1) as f64)
    };
    let e_regu = loss_regu(gamma);
    let e_igr = if batch.domain.is_empty() {
        Tensor::zeros([1], device)
    } else {
        let (_, grad_domain) = model
            .refnet
            .forward_with_gradient(tensor2(&batch.domain, device));
        loss_igr(grad_domain)
    };
    let e_off = if batch.off_surface.is_empty() {
        Tensor::zeros([1], device)
    } else {
        loss_off_surface(
            model.refnet.forward(tensor2(&batch.off_surface, device)),
            weights.alpha,
        )
    };
    let total = e_sdf.clone() * weights.sdf
        + e_norm.clone() * weights.norm
        + e_cycle.clone() * weights.cycle
        + e_mano.clone() * weights.mano
        + e_regu.clone() * weights.regu
        + e_off.clone() * weights.off_surface
        + e_igr.clone() * weights.igr;
    let values = LossValues {
        sdf: scalar(&e_sdf),
        norm: scalar(&e_norm),
        cycle: scalar(&e_cycle),
        mano: scalar(&e_mano),
        regu: scalar(&e_regu),
        off_surface: scalar(&e_off),
        igr: scalar(&e_igr),
        total: scalar(&total),
    };
    (total, values)
}
