//! The posed PHRIT surface's vector-Jacobian product with respect to the 21 keypoints and the
//! shape code γ, for callers that put the model inside their own optimisation (the Python
//! package's `pose_vjp`). The same two halves as fitting: the DeformNets through the training
//! framework's autodiff ([`DiffSurface::backward`]), and the skeleton maths (keypoints → LCS,
//! θ, bone lengths, part scales) by central differences, as the fitter's parameter Jacobian.

use glam::Vec3;
use rayon::prelude::*;

use crate::engine::LoadedModel;
use crate::fit::error::FitError;
use crate::fit::shared::fitter::phrit_surface;
use crate::fit::shared::surface::{DiffSurface, Features};
use crate::hand::Hand;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};
use crate::template::Template;

/// The central-difference step on keypoint coordinates (m).
const STEP_M: f32 = 1e-4;

/// A differentiable PHRIT surface on one canonical mesh, ready for vector-Jacobian products.
pub struct PoseGradient {
    surface: DiffSurface,
    rest: Skeleton,
    latent: usize,
}

/// One vector-Jacobian product: the forward pass, and ∂L/∂keypoints and ∂L/∂γ for the
/// ∂L/∂positions it was given.
#[derive(Clone, Debug)]
pub struct PoseVjp {
    /// Posed canonical-mesh vertices (hand space, m) of the autodiff forward pass.
    pub positions: Vec<Vec3>,
    /// ∂L/∂keypoints, in the keypoints' own (world) space, mediapipe order.
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// ∂L/∂γ.
    pub gamma: Vec<f32>,
}

impl PoseGradient {
    /// `model`'s canonical mesh at `resolution` (the engine's mesh at that resolution, vertex
    /// for vertex) moved through the training framework with autodiff.
    pub fn new(
        model: &LoadedModel,
        template: &Template,
        resolution: usize,
    ) -> Result<PoseGradient, FitError> {
        Ok(PoseGradient {
            surface: phrit_surface(model, template, resolution)?,
            rest: template.rest.clone(),
            latent: model.weights.latent(),
        })
    }

    /// Number of canonical vertices (the length `dv` must have).
    pub fn vertices(&self) -> usize {
        self.surface.vertices()
    }

    /// Pulls `dv` (∂L/∂positions, hand space, one per canonical vertex) back to the keypoints
    /// of a `hand` (world space, metres) and to `gamma`.
    pub fn vjp(
        &self,
        keypoints: &[Vec3; NUM_KEYPOINTS],
        hand: Hand,
        gamma: &[f32],
        dv: &[Vec3],
    ) -> Result<PoseVjp, FitError> {
        let input = |problem: String| FitError::Input {
            name: "pose_vjp".into(),
            problem,
        };
        if gamma.len() != self.latent || gamma.iter().any(|g| !g.is_finite()) {
            return Err(input(format!(
                "the shape code needs {} finite values, found {}",
                self.latent,
                gamma.len()
            )));
        }
        if dv.len() != self.vertices() || dv.iter().any(|v| !v.is_finite()) {
            return Err(input(format!(
                "the vertex gradient needs {} finite rows, found {}",
                self.vertices(),
                dv.len()
            )));
        }
        let skel = Skeleton::new(*keypoints, hand)?;
        let feats = Features::of(&self.rest, &skel);
        let forward = self.surface.forward(&feats, gamma);
        let positions = forward.positions.clone();
        let back = self.surface.backward(&feats, forward, dv);
        let g = back.features.flatten();
        // ∂features/∂(keypoint j, axis a) · g, by central differences.
        let features_at = |j: usize, a: usize, h: f32| {
            let mut k = *keypoints;
            k[j][a] += h;
            Skeleton::new(k, hand)
                .ok()
                .map(|s| Features::of(&self.rest, &s).flatten())
        };
        let base = feats.flatten();
        let dot = |a: &[f32], b: &[f32], h: f32| -> f32 {
            a.iter()
                .zip(b)
                .zip(&g)
                .map(|((x, y), w)| (x - y) / h * w)
                .sum()
        };
        let d: Vec<f32> = (0..3 * NUM_KEYPOINTS)
            .into_par_iter()
            .map(|i| {
                let (j, a) = (i / 3, i % 3);
                match (features_at(j, a, STEP_M), features_at(j, a, -STEP_M)) {
                    (Some(p), Some(m)) => dot(&p, &m, 2.0 * STEP_M),
                    (Some(p), None) => dot(&p, &base, STEP_M),
                    (None, Some(m)) => dot(&base, &m, STEP_M),
                    (None, None) => 0.0,
                }
            })
            .collect();
        Ok(PoseVjp {
            positions,
            keypoints: std::array::from_fn(|j| Vec3::from_slice(&d[3 * j..3 * j + 3])),
            gamma: back.gamma,
        })
    }
}
