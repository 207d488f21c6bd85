//! The assembled PHRIT model: RefNet, 16 DeformNets and 16 InvDeformNets, the global bone
//! encoder and the per-identity shape codes γ (auto-decoded), with the conditioning
//! β_i = γ ⊕ F_g ⊕ L_i and θ_i of each part (§3.1.2).

use burn::config::Config;
use burn::module::{Module, ModuleMapper, Param, ParamId};
use burn::tensor::{Device, Tensor};

use super::deform::{DeformNet, DeformNetConfig};
use super::mlp::{TangentMlp, TangentMlpConfig, normal};
use super::refnet::{RefNet, RefNetConfig};
use crate::skeleton::topology::{part_bone, theta_dim};
use crate::skeleton::{NUM_BONES, NUM_PARTS};

/// Lengths enter the networks in units of this many metres.
pub const LENGTH_UNIT_M: f32 = 0.1;

/// Configuration of [`Phrit`].
#[derive(Config, Debug)]
pub struct PhritConfig {
    /// The canonical SDF.
    pub refnet: RefNetConfig,
    /// Hidden width of the DeformNets.
    #[config(default = 96)]
    pub deform_width: usize,
    /// Hidden layers per DeformNet stage.
    #[config(default = 2)]
    pub deform_hidden: usize,
    /// DeformNet stages (skip connections + 1).
    #[config(default = 3)]
    pub deform_stages: usize,
    /// Ablation `--no-skip`: one stage with the same total depth.
    #[config(default = false)]
    pub no_skip: bool,
    /// Shape-code width (γ ∈ ℝ¹²⁸ in the paper).
    #[config(default = 128)]
    pub latent: usize,
    /// Global bone-feature width (F_g ∈ ℝ¹⁶).
    #[config(default = 16)]
    pub bone_features: usize,
    /// Number of training identities (rows of γ).
    pub identities: usize,
}

/// Width of part `p`'s condition vector θ_p ⊕ γ ⊕ F_g ⊕ L_p.
pub fn condition_width(p: usize, latent: usize, bone_features: usize) -> usize {
    theta_dim(p) + latent + bone_features + if p == 0 { 5 } else { 1 }
}

/// The PHRIT model.
#[derive(Module, Debug)]
pub struct Phrit {
    /// RefNet f.
    pub refnet: RefNet,
    /// DeformNets g_i (canonical LCS → deformed LCS).
    pub deform: Vec<DeformNet>,
    /// InvDeformNets g_i⁻¹ (deformed LCS → canonical LCS).
    pub inverse: Vec<DeformNet>,
    /// The global bone encoder (20 lengths → F_g).
    pub bones: TangentMlp,
    /// Shape codes γ, one row per training identity.
    pub codes: Param<Tensor<2>>,
}

/// Gives every parameter a stable id (its visit order), so that optimiser state saved in one
/// run matches the parameters of the next. It also draws every lazily initialised parameter
/// now, so that a seeded [`PhritConfig::init`] takes all its random numbers at once (burn would
/// otherwise draw each one at first use, after another thread's draws).
struct StableIds(u64);

impl ModuleMapper for StableIds {
    fn map_float<const D: usize>(&mut self, mut param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let _ = &*param;
        param.id = ParamId::from(self.0);
        self.0 += 1;
        param
    }
}

impl PhritConfig {
    /// (stages, hidden layers per stage) of every DeformNet: `--no-skip` folds the stages into
    /// one of the same total depth.
    pub fn deform_layout(&self) -> (usize, usize) {
        if self.no_skip {
            (
                1,
                self.deform_hidden * self.deform_stages + self.deform_stages - 1,
            )
        } else {
            (self.deform_stages.max(1), self.deform_hidden)
        }
    }

    /// Builds the model (DeformNets start as the identity).
    pub fn init(&self, device: &Device) -> Phrit {
        let (stages, hidden) = self.deform_layout();
        let net = |p: usize| {
            DeformNetConfig::new(condition_width(p, self.latent, self.bone_features))
                .with_stages(stages)
                .with_hidden(hidden)
                .with_width(self.deform_width)
                .with_scale(self.refnet.scale)
                .init(device)
        };
        let model = Phrit {
            refnet: self.refnet.init(device),
            deform: (0..NUM_PARTS).map(net).collect(),
            inverse: (0..NUM_PARTS).map(net).collect(),
            bones: TangentMlpConfig::new(NUM_BONES, 64, 1, self.bone_features)
                .with_beta(1.0)
                .init(device),
            codes: Param::from_tensor(normal([self.identities.max(1), self.latent], 0.01, device)),
        };
        model.with_stable_ids()
    }
}

impl Phrit {
    /// Re-assigns parameter ids in visit order (see `StableIds`).
    pub fn with_stable_ids(self) -> Phrit {
        self.map(&mut StableIds(1))
    }

    /// Part conditions for a batch of skeletons: θ_p ⊕ γ ⊕ F_g ⊕ L_p.
    ///
    /// # Shapes
    /// - `theta[p]`: `[b, theta_dim(p)]`, `gamma`: `[b, latent]`, `lengths`: `[b, 20]` (m)
    /// - → per part `[b, condition_width(p)]`
    pub fn conditions(
        &self,
        theta: &[Tensor<2>],
        gamma: Tensor<2>,
        lengths: Tensor<2>,
    ) -> Vec<Tensor<2>> {
        let lengths = lengths / LENGTH_UNIT_M;
        let fg = self.bones.forward(lengths.clone()); // [b, 16]
        (0..NUM_PARTS)
            .map(|p| {
                let local = if p == 0 {
                    lengths.clone().narrow(1, 0, 5)
                } else {
                    lengths.clone().narrow(1, part_bone(p), 1)
                };
                Tensor::cat(vec![theta[p].clone(), gamma.clone(), fg.clone(), local], 1)
            })
            .collect()
    }
}
