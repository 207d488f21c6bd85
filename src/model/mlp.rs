//! A softplus MLP that carries forward-mode tangents: alongside each activation it propagates
//! the derivatives with respect to (some of) its inputs as explicit tensor ops, so that input
//! Jacobians such as ∇ₓf train with ordinary first-order reverse-mode autodiff (burn has no
//! double backward).
//!
//! Tangent convention: a tangent tensor has shape `[n, k, d]`, where row `j` holds the
//! derivative of the `d` activations with respect to input coordinate `j` (`k` of them).

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::{sigmoid, softplus};
use burn::tensor::{Device, Distribution, Tensor};

/// Configuration of a [`TangentMlp`].
#[derive(Config, Debug)]
pub struct TangentMlpConfig {
    /// Input width.
    pub d_input: usize,
    /// Hidden width.
    pub width: usize,
    /// Number of hidden layers (each a linear map and a softplus).
    pub hidden: usize,
    /// Output width.
    pub d_output: usize,
    /// Softplus sharpness β (100 approximates ReLU while staying smooth).
    #[config(default = 100.0)]
    pub beta: f64,
    /// Start with a zero output layer, so the network initially outputs 0.
    #[config(default = false)]
    pub zero_output: bool,
}

/// A softplus MLP with tangent propagation.
#[derive(Module, Debug)]
pub struct TangentMlp {
    /// Hidden layers.
    pub layers: Vec<Linear>,
    /// Output layer.
    pub output: Linear,
    /// Softplus β.
    pub beta: f64,
}

impl TangentMlpConfig {
    /// Builds the network.
    pub fn init(&self, device: &Device) -> TangentMlp {
        let mut layers = Vec::with_capacity(self.hidden);
        let mut d = self.d_input;
        for _ in 0..self.hidden {
            layers.push(LinearConfig::new(d, self.width).init(device));
            d = self.width;
        }
        let mut output = LinearConfig::new(d, self.d_output).init(device);
        if self.zero_output {
            output.weight = Param::from_tensor(Tensor::zeros([d, self.d_output], device));
            output.bias = Some(Param::from_tensor(Tensor::zeros([self.d_output], device)));
        }
        TangentMlp {
            layers,
            output,
            beta: self.beta,
        }
    }
}

/// `t · W` for a tangent `[n, k, d_in]` and weights `[d_in, d_out]`.
pub fn tangent_linear(t: Tensor<3>, weight: Tensor<2>) -> Tensor<3> {
    let [n, k, d] = t.dims();
    let d_out = weight.dims()[1];
    t.reshape([n * k, d]).matmul(weight).reshape([n, k, d_out])
}

/// Softplus with its tangent: `σ(β h) ⊙ t`.
pub fn softplus_tangent(h: Tensor<2>, t: Tensor<3>, beta: f64) -> (Tensor<2>, Tensor<3>) {
    let slope = sigmoid(h.clone() * beta).unsqueeze_dim::<3>(1);
    (softplus(h, beta), t * slope)
}

impl TangentMlp {
    /// Plain forward pass.
    ///
    /// # Shapes
    /// - `x`: `[n, d_input]` → `[n, d_output]`
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let mut h = x;
        for layer in &self.layers {
            h = softplus(layer.forward(h), self.beta);
        }
        self.output.forward(h)
    }

    /// Forward pass with tangents for the first `k` input columns, whose tangent rows are
    /// given (`t_in`: `[n, k, k]`, usually a scaled identity). Other input columns have zero
    /// tangent.
    ///
    /// # Shapes
    /// - `x`: `[n, d_input]`, `t_in`: `[n, k, k]` → (`[n, d_output]`, `[n, k, d_output]`)
    pub fn forward_tangent(&self, x: Tensor<2>, t_in: Tensor<3>) -> (Tensor<2>, Tensor<3>) {
        let k = t_in.dims()[1];
        let mut h = x;
        let mut t = t_in;
        for (i, layer) in self.layers.iter().enumerate() {
            let w = layer.weight.val();
            // Only the first k input rows of the first layer see the tangent.
            let w_t = if i == 0 { w.clone().narrow(0, 0, k) } else { w };
            let pre = layer.forward(h);
            let t_pre = tangent_linear(t, w_t);
            (h, t) = softplus_tangent(pre, t_pre, self.beta);
        }
        let w = self.output.weight.val();
        let w_t = if self.layers.is_empty() {
            w.narrow(0, 0, k)
        } else {
            w
        };
        (self.output.forward(h), tangent_linear(t, w_t))
    }
}

/// A tensor of `n` stacked copies of `scale · I₃` (`[n, 3, 3]`): the tangent of scaled
/// coordinates with respect to the coordinates.
pub fn identity_tangent(n: usize, scale: f32, device: &Device) -> Tensor<3> {
    let eye = Tensor::<2>::from_floats(
        [[scale, 0.0, 0.0], [0.0, scale, 0.0], [0.0, 0.0, scale]],
        device,
    );
    eye.unsqueeze_dim::<3>(0).repeat_dim(0, n)
}

/// Standard-normal initialised tensor (for tests and latent codes).
pub fn normal<const D: usize>(shape: [usize; D], std: f64, device: &Device) -> Tensor<D> {
    Tensor::random(shape, Distribution::Normal(0.0, std), device)
}
