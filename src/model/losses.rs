//! The training objective, Eq. 2-9 of the paper, one function per term. Inputs are per-point
//! tensors; each function returns the term's mean over its points as a one-element tensor.

use burn::tensor::Tensor;

/// The weights of Eq. 2, defaulting to the paper's values.
#[derive(burn::config::Config, Debug)]
pub struct LossWeights {
    /// w_S, E_SDF.
    #[config(default = 0.1)]
    pub sdf: f64,
    /// w_n, E_norm.
    #[config(default = 1.0)]
    pub norm: f64,
    /// w_c, E_cycle.
    #[config(default = 0.1)]
    pub cycle: f64,
    /// w_m, E_mano.
    #[config(default = 0.1)]
    pub mano: f64,
    /// w_r, E_regu.
    #[config(default = 1e-4)]
    pub regu: f64,
    /// w_O, E_O.
    #[config(default = 0.1)]
    pub off_surface: f64,
    /// w_I, E_IGR.
    #[config(default = 1.0)]
    pub igr: f64,
    /// α of E_O (≫ 1; per metre, as the SDF is in metres).
    #[config(default = 1000.0)]
    pub alpha: f64,
    /// The unit (m) in which the distance-valued terms E_SDF, E_cycle and E_mano are measured.
    /// Millimetres make them commensurate with the unitless E_norm under the paper's weights;
    /// in metres they are a thousand times weaker and correspondences drift.
    #[config(default = 0.001)]
    pub length_unit_m: f64,
}

/// Squared norms below this are lifted to it before the square root, whose derivative is
/// infinite at 0 (a new model's cycle error is exactly 0).
const NORM_EPS: f64 = 1e-12;

fn row_norm(x: Tensor<2>) -> Tensor<2> {
    (x.powf_scalar(2.0).sum_dim(1) + NORM_EPS).sqrt()
}

/// Per-row Euclidean distances between two point sets, safe to differentiate at 0.
///
/// # Shapes
/// - `a`, `b`: `[n, k]` → `[n]`
pub fn distances(a: Tensor<2>, b: Tensor<2>) -> Tensor<1> {
    let n = a.dims()[0];
    row_norm(a - b).reshape([n])
}

/// Eq. 3, E_SDF = ‖f(T_i⁻¹ · g_i⁻¹(x))‖: the canonical SDF at surface points pulled back
/// through the InvDeformNet.
///
/// # Shapes
/// - `sdf`: `[n, 1]` → `[1]`
pub fn loss_sdf(sdf: Tensor<2>) -> Tensor<1> {
    sdf.abs().mean()
}

/// Eq. 4, E_norm = ‖∇ₓ f(T_i⁻¹ · g_i⁻¹(x)) − N(x)‖: the pulled-back SDF's gradient, taken with
/// respect to the deformed point, against the scan normal (both in the part's deformed LCS).
///
/// # Shapes
/// - `grad`, `normals`: `[n, 3]` → `[1]`
pub fn loss_norm(grad: Tensor<2>, normals: Tensor<2>) -> Tensor<1> {
    row_norm(grad - normals).mean()
}

/// Eq. 5, E_cycle = ‖g_i(g_i⁻¹(x)) − x‖.
///
/// # Shapes
/// - `cycled`, `x`: `[n, 3]` → `[1]`
pub fn loss_cycle(cycled: Tensor<2>, x: Tensor<2>) -> Tensor<1> {
    row_norm(cycled - x).mean()
}

/// Eq. 6, E_mano = ‖g_i⁻¹(x̄) − ȳ‖: registered template vertices in the deformed LCS, pulled
/// back, against the template's vertices in the canonical LCS.
///
/// # Shapes
/// - `pulled`, `canonical`: `[n, 3]` → `[1]`
pub fn loss_mano(pulled: Tensor<2>, canonical: Tensor<2>) -> Tensor<1> {
    row_norm(pulled - canonical).mean()
}

/// Eq. 7, E_regu = ‖γ‖, averaged over the batch's codes.
///
/// # Shapes
/// - `codes`: `[b, 128]` → `[1]`
pub fn loss_regu(codes: Tensor<2>) -> Tensor<1> {
    row_norm(codes).mean()
}

/// Eq. 8, E_O = E_{x ∈ Ω∖Ω₀} exp(−α |f(x)|): off-surface points must not sit on the zero set.
///
/// # Shapes
/// - `sdf_off`: `[n, 1]` → `[1]`
pub fn loss_off_surface(sdf_off: Tensor<2>, alpha: f64) -> Tensor<1> {
    (sdf_off.abs() * (-alpha)).exp().mean()
}

/// Eq. 9, E_IGR = E_{x ∈ Ω} (‖∇f(x)‖ − 1)²: the Eikonal term.
///
/// # Shapes
/// - `grad`: `[n, 3]` → `[1]`
pub fn loss_igr(grad: Tensor<2>) -> Tensor<1> {
    (row_norm(grad) - 1.0).powf_scalar(2.0).mean()
}

/// The gradient of f(p(x)) with respect to x, where
/// `∇_y f = M ∇_p f` for the linear map `M` from the SDF's frame to `y` (Rᵀ for `p = R y + o`,
/// diag(1/s) Rᵀ for `p = R (y / s) + o`), and `y = g⁻¹(x)` has Jacobian rows `jac` (∂y/∂x_j):
/// ∂f/∂x_j = Σ_m (M ∇_p f)_m ∂y_m/∂x_j.
///
/// # Shapes
/// - `grad_p`: `[n, 3]`, `m` (per point): `[n, 3, 3]`, `jac`: `[n, 3, 3]` → `[n, 3]`
pub fn chain_gradient(grad_p: Tensor<2>, m: Tensor<3>, jac: Tensor<3>) -> Tensor<2> {
    let n = grad_p.dims()[0];
    let g_y = m.matmul(grad_p.reshape([n, 3, 1])); // [n, 3, 1]
    jac.matmul(g_y).reshape([n, 3])
}
