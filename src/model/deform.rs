//! DeformNets g_i and InvDeformNets g_i⁻¹ with deformation skip connections (PHRIT §3.1.2,
//! Fig. 3c): g = g⁰ ∘ g¹ ∘ … ∘ gᴺ, where each stage takes the previous stage's output point and
//! the part's condition (θ_i, β_i) and predicts a further displacement. Points enter and leave
//! in the part's LCS (m). Output layers start at zero, so a new network is the identity and the
//! whole model starts as the LBS baseline. `--no-skip` (Table 6) is one stage of the same total
//! depth.

use burn::config::Config;
use burn::module::Module;
use burn::tensor::{Device, Tensor};

use super::mlp::{TangentMlp, TangentMlpConfig, identity_tangent};

/// Configuration of a [`DeformNet`].
#[derive(Config, Debug)]
pub struct DeformNetConfig {
    /// Width of the condition vector (θ_i ⊕ β_i).
    pub d_condition: usize,
    /// Number of stages (skip connections + 1).
    #[config(default = 3)]
    pub stages: usize,
    /// Hidden layers per stage.
    #[config(default = 2)]
    pub hidden: usize,
    /// Hidden width.
    #[config(default = 128)]
    pub width: usize,
    /// Length scale (m).
    #[config(default = 0.1)]
    pub scale: f32,
}

/// A part's deformation network (or its inverse: same form).
#[derive(Module, Debug)]
pub struct DeformNet {
    /// The stages, applied in order.
    pub stages: Vec<TangentMlp>,
    /// Length scale (m).
    pub scale: f32,
}

impl DeformNetConfig {
    /// Builds an identity-initialised network.
    pub fn init(&self, device: &Device) -> DeformNet {
        let stages = (0..self.stages.max(1))
            .map(|_| {
                TangentMlpConfig::new(3 + self.d_condition, self.width, self.hidden, 3)
                    .with_zero_output(true)
                    .init(device)
            })
            .collect();
        DeformNet {
            stages,
            scale: self.scale,
        }
    }
}

impl DeformNet {
    /// Deforms points under a condition.
    ///
    /// # Shapes
    /// - `y`: `[n, 3]` (m, part LCS), `condition`: `[n, d_condition]` → `[n, 3]`
    pub fn forward(&self, y: Tensor<2>, condition: Tensor<2>) -> Tensor<2> {
        let mut y = y;
        for stage in &self.stages {
            let input = Tensor::cat(vec![y.clone() / self.scale, condition.clone()], 1);
            y = y + stage.forward(input) * self.scale;
        }
        y
    }

    /// Deforms points and returns the Jacobian rows ∂y_out/∂y_in (row j: derivative with
    /// respect to input coordinate j).
    ///
    /// # Shapes
    /// - `y`: `[n, 3]`, `condition`: `[n, c]` → (`[n, 3]`, `[n, 3, 3]`)
    pub fn forward_with_jacobian(
        &self,
        y: Tensor<2>,
        condition: Tensor<2>,
    ) -> (Tensor<2>, Tensor<3>) {
        let n = y.dims()[0];
        let device = y.device();
        let mut y = y;
        let mut jac = identity_tangent(n, 1.0, &device);
        for stage in &self.stages {
            let input = Tensor::cat(vec![y.clone() / self.scale, condition.clone()], 1);
            let (delta, t_delta) = stage.forward_tangent(input, jac.clone() / self.scale);
            y = y + delta * self.scale;
            jac = jac + t_delta * self.scale;
        }
        (y, jac)
    }
}
