//! RefNet f: ℝ³ → ℝ, the signed distance field of the canonical hand (PHRIT §3.1.1).
//!
//! Design: points are scaled by `1 / scale` (0.1 m, so a hand spans about ±1), then a softplus
//! MLP (β = 100, a smooth ReLU whose gradients stay well defined) of `hidden` layers of `width`
//! maps them to a distance in those units, multiplied back to metres. Geometric initialisation
//! (Atzmon & Lipman, SAL) starts it as the SDF of a sphere, which makes the Eikonal and
//! off-surface terms well behaved from the first step. ∇ₓf comes from forward-mode tangents.

use burn::config::Config;
use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor};

use super::mlp::{TangentMlp, TangentMlpConfig, identity_tangent, normal};

/// Configuration of [`RefNet`].
#[derive(Config, Debug)]
pub struct RefNetConfig {
    /// Hidden width.
    #[config(default = 128)]
    pub width: usize,
    /// Hidden layers.
    #[config(default = 5)]
    pub hidden: usize,
    /// Length scale (m): inputs are divided by it, outputs multiplied.
    #[config(default = 0.1)]
    pub scale: f32,
    /// Radius of the initial sphere, in scaled units.
    #[config(default = 0.5)]
    pub init_radius: f32,
}

/// The canonical SDF network.
#[derive(Module, Debug)]
pub struct RefNet {
    /// The MLP (3 → 1).
    pub mlp: TangentMlp,
    /// Length scale (m).
    pub scale: f32,
}

impl RefNetConfig {
    /// Builds RefNet with geometric initialisation.
    pub fn init(&self, device: &Device) -> RefNet {
        let mut mlp = TangentMlpConfig::new(3, self.width, self.hidden, 1).init(device);
        let std = (2.0 / self.width as f64).sqrt();
        for layer in &mut mlp.layers {
            let [i, o] = layer.weight.val().dims();
            layer.weight = Param::from_tensor(normal([i, o], std, device));
            layer.bias = Some(Param::from_tensor(Tensor::zeros([o], device)));
        }
        let w_mean = (std::f64::consts::PI / self.width as f64).sqrt();
        let w = normal([self.width, 1], 1e-4, device) + w_mean;
        mlp.output.weight = Param::from_tensor(w);
        mlp.output.bias = Some(Param::from_tensor(Tensor::from_floats(
            [-self.init_radius],
            device,
        )));
        RefNet {
            mlp,
            scale: self.scale,
        }
    }
}

impl RefNet {
    /// Signed distance (m) at canonical points (m).
    ///
    /// # Shapes
    /// - `x`: `[n, 3]` → `[n, 1]`
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.mlp.forward(x / self.scale) * self.scale
    }

    /// Signed distance and its gradient ∇ₓf, by forward-mode tangents.
    ///
    /// # Shapes
    /// - `x`: `[n, 3]` → (`[n, 1]`, `[n, 3]`)
    pub fn forward_with_gradient(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let n = x.dims()[0];
        let device = x.device();
        let t = identity_tangent(n, 1.0 / self.scale, &device);
        let (d, grad) = self.mlp.forward_tangent(x / self.scale, t);
        // Output is scaled by `scale`, so ∇ = scale · ∂out/∂x.
        (d * self.scale, grad.reshape([n, 3]) * self.scale)
    }
}
