//! The engine's copy of a trained model: plain row-major `f32` matrices read straight from the
//! training framework's `model.safetensors` (or taken from an in-memory burn model), laid out
//! for the kernels (output layers transposed, first-layer point rows pre-divided by the length
//! scale).

use std::path::Path;

use safetensors::{Dtype, SafeTensors};

use super::EngineError;
use crate::model::mlp::TangentMlp;
use crate::model::{Phrit, PhritConfig};
use crate::skeleton::{NUM_BONES, NUM_PARTS};

/// A dense layer `y = x·W + b`.
#[derive(Clone, Debug)]
pub struct Dense {
    /// Input width.
    pub d_in: usize,
    /// Output width.
    pub d_out: usize,
    /// `W`, row-major `[d_in × d_out]`.
    pub weight: Vec<f32>,
    /// `b`, `[d_out]`.
    pub bias: Vec<f32>,
}

impl Dense {
    /// `x·W + b` for one input vector.
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut y = self.bias.clone();
        for (xi, row) in x.iter().zip(self.weight.chunks_exact(self.d_out)) {
            for (o, w) in y.iter_mut().zip(row) {
                *o += xi * w;
            }
        }
        y
    }
}

/// A softplus MLP (hidden layers, then a linear output layer).
#[derive(Clone, Debug)]
pub struct Mlp {
    /// Hidden layers.
    pub layers: Vec<Dense>,
    /// Output layer.
    pub output: Dense,
    /// Each hidden layer's weights transposed, `[d_out × d_in]` (the kernels work on
    /// transposed blocks, see [`super::kernel`]).
    pub hidden_t: Vec<Vec<f32>>,
    /// The output weights transposed, `[d_out × d_in]`.
    pub output_t: Vec<f32>,
    /// Softplus sharpness β.
    pub beta: f32,
}

/// `W` `[d_in × d_out]` row-major → `Wᵀ` `[d_out × d_in]` row-major.
fn transposed(l: &Dense) -> Vec<f32> {
    let mut t = vec![0.0; l.weight.len()];
    for i in 0..l.d_in {
        for o in 0..l.d_out {
            t[o * l.d_in + i] = l.weight[i * l.d_out + o];
        }
    }
    t
}

impl Mlp {
    /// Builds an MLP from its layers.
    pub fn new(layers: Vec<Dense>, output: Dense, beta: f32) -> Mlp {
        Mlp {
            hidden_t: layers.iter().map(transposed).collect(),
            output_t: transposed(&output),
            layers,
            output,
            beta,
        }
    }

    /// Hidden width (of the first layer).
    pub fn width(&self) -> usize {
        self.layers.first().map_or(self.output.d_in, |l| l.d_out)
    }

    /// Forward pass for one input vector (exact softplus; for per-frame conditioning).
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut h = x.to_vec();
        for layer in &self.layers {
            h = layer.forward(&h);
            for v in &mut h {
                *v = super::act::softplus_exact(*v, self.beta);
            }
        }
        self.output.forward(&h)
    }

    /// Multiply-adds per input row, counted as 2 FLOPs each.
    pub fn flops_per_row(&self) -> u64 {
        let macs: usize = self
            .layers
            .iter()
            .chain(std::iter::once(&self.output))
            .map(|l| l.d_in * l.d_out)
            .sum();
        2 * macs as u64
    }
}

/// A trained PHRIT model in the engine's layout.
#[derive(Clone, Debug)]
pub struct Weights {
    /// RefNet f (3 → 1, on points divided by `refnet_scale`).
    pub refnet: Mlp,
    /// RefNet's length scale (m).
    pub refnet_scale: f32,
    /// DeformNets: per part, the stages in order.
    pub deform: Vec<Vec<Mlp>>,
    /// InvDeformNets, same layout.
    pub inverse: Vec<Vec<Mlp>>,
    /// DeformNet length scale (m).
    pub deform_scale: f32,
    /// The global bone encoder (20 lengths → F_g).
    pub bones: Mlp,
    /// Shape codes γ, one per training identity.
    pub codes: Vec<Vec<f32>>,
}

impl Weights {
    /// Reads a model directory written by `phrit train` (`config.json`, `model.safetensors`).
    pub fn load(dir: &Path) -> Result<Weights, EngineError> {
        let config_path = dir.join("config.json");
        let weights_path = dir.join("model.safetensors");
        let config = std::fs::read(&config_path).map_err(|e| file_err(&config_path, e))?;
        let bytes = std::fs::read(&weights_path).map_err(|e| file_err(&weights_path, e))?;
        Weights::from_bytes(&config, &config_path, &bytes, &weights_path)
    }

    /// Parses a model's `config.json` text (its `"model"` entry).
    pub fn parse_config(text: &[u8], path: &Path) -> Result<PhritConfig, EngineError> {
        let value: serde_json::Value =
            serde_json::from_slice(text).map_err(|e| file_err(path, e))?;
        value
            .get("model")
            .cloned()
            .ok_or_else(|| file_err(path, "no \"model\" entry"))
            .and_then(|m| serde_json::from_value(m).map_err(|e| file_err(path, e)))
    }

    /// Builds the weights from a config file's and a safetensors file's contents (the paths
    /// name them in errors).
    pub fn from_bytes(
        config: &[u8],
        config_path: &Path,
        safetensors: &[u8],
        weights_path: &Path,
    ) -> Result<Weights, EngineError> {
        let config = Weights::parse_config(config, config_path)?;
        Weights::from_safetensors(safetensors, weights_path, &config)
    }

    /// Reads `model.safetensors` for a model of the given configuration.
    pub fn load_safetensors(path: &Path, config: &PhritConfig) -> Result<Weights, EngineError> {
        let bytes = std::fs::read(path).map_err(|e| file_err(path, e))?;
        Weights::from_safetensors(&bytes, path, config)
    }

    /// Parses safetensors bytes for a model of the given configuration.
    pub fn from_safetensors(
        bytes: &[u8],
        path: &Path,
        config: &PhritConfig,
    ) -> Result<Weights, EngineError> {
        let st = SafeTensors::deserialize(bytes).map_err(|e| file_err(path, e))?;
        let get = |name: &str, shape: &[usize]| -> Result<Vec<f32>, EngineError> {
            let view = st
                .tensor(name)
                .map_err(|_| file_err(path, format!("missing tensor {name}")))?;
            if view.dtype() != Dtype::F32 {
                return Err(file_err(
                    path,
                    format!("{name}: dtype {:?}, expected F32", view.dtype()),
                ));
            }
            if view.shape() != shape {
                return Err(file_err(
                    path,
                    format!("{name}: shape {:?}, expected {shape:?}", view.shape()),
                ));
            }
            let v: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if v.iter().any(|x| !x.is_finite()) {
                return Err(file_err(path, format!("{name}: non-finite values")));
            }
            Ok(v)
        };
        let dense = |prefix: &str, d_in: usize, d_out: usize| -> Result<Dense, EngineError> {
            Ok(Dense {
                d_in,
                d_out,
                weight: get(&format!("{prefix}.weight"), &[d_in, d_out])?,
                bias: get(&format!("{prefix}.bias"), &[d_out])?,
            })
        };
        let mlp = |prefix: &str,
                   d_in: usize,
                   width: usize,
                   hidden: usize,
                   d_out: usize,
                   beta: f32|
         -> Result<Mlp, EngineError> {
            let mut layers = Vec::with_capacity(hidden);
            let mut d = d_in;
            for i in 0..hidden {
                layers.push(dense(&format!("{prefix}.layers.{i}"), d, width)?);
                d = width;
            }
            Ok(Mlp::new(
                layers,
                dense(&format!("{prefix}.output"), d, d_out)?,
                beta,
            ))
        };
        let r = &config.refnet;
        let refnet = mlp("refnet.mlp", 3, r.width, r.hidden, 1, SOFTPLUS_BETA)?;
        let (stages, hidden) = config.deform_layout();
        let nets = |kind: &str| -> Result<Vec<Vec<Mlp>>, EngineError> {
            (0..NUM_PARTS)
                .map(|p| {
                    let c = crate::model::phrit::condition_width(
                        p,
                        config.latent,
                        config.bone_features,
                    );
                    (0..stages)
                        .map(|s| {
                            mlp(
                                &format!("{kind}.{p}.stages.{s}"),
                                3 + c,
                                config.deform_width,
                                hidden,
                                3,
                                SOFTPLUS_BETA,
                            )
                        })
                        .collect()
                })
                .collect()
        };
        let deform = nets("deform")?;
        let inverse = nets("inverse")?;
        let bones = mlp(
            "bones",
            NUM_BONES,
            BONE_ENCODER_WIDTH,
            1,
            config.bone_features,
            1.0,
        )?;
        let rows = config.identities.max(1);
        let flat = get("codes", &[rows, config.latent])?;
        let codes = flat
            .chunks_exact(config.latent)
            .map(<[f32]>::to_vec)
            .collect();
        Ok(Weights {
            refnet,
            refnet_scale: r.scale,
            deform,
            inverse,
            deform_scale: r.scale,
            bones,
            codes,
        })
    }

    /// Copies an in-memory burn model.
    pub fn from_model(model: &Phrit) -> Weights {
        let nets = |nets: &[crate::model::DeformNet]| {
            nets.iter()
                .map(|n| n.stages.iter().map(mlp_from_burn).collect())
                .collect()
        };
        let codes = model.codes.val();
        let latent = codes.dims()[1];
        let flat = tensor_vec(codes);
        Weights {
            refnet: mlp_from_burn(&model.refnet.mlp),
            refnet_scale: model.refnet.scale,
            deform: nets(&model.deform),
            inverse: nets(&model.inverse),
            deform_scale: model.deform.first().map_or(model.refnet.scale, |n| n.scale),
            bones: mlp_from_burn(&model.bones),
            codes: flat.chunks_exact(latent).map(<[f32]>::to_vec).collect(),
        }
    }

    /// The mean training shape code.
    pub fn mean_code(&self) -> Vec<f32> {
        let n = self.codes.len().max(1) as f32;
        let d = self.codes.first().map_or(0, Vec::len);
        (0..d)
            .map(|j| self.codes.iter().map(|c| c[j]).sum::<f32>() / n)
            .collect()
    }

    /// Shape-code width.
    pub fn latent(&self) -> usize {
        self.codes.first().map_or(0, Vec::len)
    }
}

/// Softplus β of RefNet and the DeformNets (as in [`crate::model::mlp::TangentMlpConfig`]).
pub const SOFTPLUS_BETA: f32 = 100.0;
/// Hidden width of the bone encoder (as built by [`PhritConfig::init`]).
pub const BONE_ENCODER_WIDTH: usize = 64;

fn tensor_vec<const D: usize>(t: burn::tensor::Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

fn dense_from_burn(l: &burn::nn::Linear) -> Dense {
    let w = l.weight.val();
    let [d_in, d_out] = w.dims();
    Dense {
        d_in,
        d_out,
        weight: tensor_vec(w),
        bias: l
            .bias
            .as_ref()
            .map_or_else(|| vec![0.0; d_out], |b| tensor_vec(b.val())),
    }
}

fn mlp_from_burn(m: &TangentMlp) -> Mlp {
    Mlp::new(
        m.layers.iter().map(dense_from_burn).collect(),
        dense_from_burn(&m.output),
        m.beta as f32,
    )
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> EngineError {
    EngineError::File(crate::files::FileError::invalid(
        path.display(),
        e.to_string(),
    ))
}
