//! The studio's hand: keypoints → skeleton → [`Posing`] (PHRIT at a drag level of detail or
//! full resolution, or LBS) → a world-space render mesh with normals, UVs and part weights.
//! Plain data in, plain data out, so the GUI only uploads what this returns.

use std::time::Instant;

use glam::Vec3;

use crate::engine::{DEFAULT_RESOLUTION, DRAG_RESOLUTION, EngineError, LoadedModel};
use crate::hand::Hand;
use crate::posing::{Mode, Posing, PosingError};
use crate::skeleton::{NUM_KEYPOINTS, Skeleton, SkeletonError};
use crate::template::{PartWeights, RenderMesh, Template};

/// Errors of the studio's posing.
#[derive(Debug, thiserror::Error)]
pub enum PoserError {
    /// The keypoints are not a valid hand.
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    /// PHRIT posing was asked for without a model.
    #[error("no model is loaded")]
    NoModel,
    /// The pose could not be computed.
    #[error(transparent)]
    Posing(#[from] PosingError),
}

impl From<EngineError> for PoserError {
    fn from(e: EngineError) -> Self {
        PoserError::Posing(PosingError::Engine(e))
    }
}

/// A posed mesh and how long it took.
#[derive(Clone, Debug)]
pub struct PosedHand {
    /// World-space render mesh.
    pub mesh: RenderMesh,
    /// Per render vertex, its part weights.
    pub weights: Vec<PartWeights>,
    /// Inference time (ms).
    pub ms: f64,
    /// Whether this is the drag level of detail.
    pub coarse: bool,
}

/// Poses the hand with the model (at two levels of detail) or LBS.
pub struct Poser {
    /// The template.
    pub template: Template,
    /// The loaded model, if any.
    pub model: Option<LoadedModel>,
    full: Option<Posing>,
    drag: Option<Posing>,
    lbs: Posing,
}

impl Poser {
    /// Prepares both levels of detail of `model` (or LBS only).
    pub fn new(template: Template, model: Option<LoadedModel>) -> Result<Poser, EngineError> {
        let (full, drag) = match &model {
            Some(m) => (
                Some(Posing::phrit(m, &template, Some(DEFAULT_RESOLUTION))?),
                Some(Posing::phrit(m, &template, Some(DRAG_RESOLUTION))?),
            ),
            None => (None, None),
        };
        let lbs = Posing::lbs(&template);
        Ok(Poser {
            template,
            model,
            full,
            drag,
            lbs,
        })
    }

    /// Switches the model's per-frame deformation to the wgpu compute path (or back to the
    /// CPU engine), both levels of detail together. Returns the adapter's name when on.
    #[cfg(feature = "gpu")]
    pub fn set_gpu(&mut self, on: bool) -> Result<Option<String>, PosingError> {
        let mut adapter = None;
        let mut failed = None;
        for level in [&mut self.full, &mut self.drag].into_iter().flatten() {
            match level.set_gpu(on) {
                Ok(a) => adapter = a.or(adapter),
                Err(e) => failed = Some(e),
            }
        }
        if let Some(e) = failed {
            for level in [&mut self.full, &mut self.drag].into_iter().flatten() {
                let _ = level.set_gpu(false);
            }
            return Err(e);
        }
        if on && adapter.is_none() {
            return Err(PosingError::Gpu(
                "the GPU path needs the PHRIT model".into(),
            ));
        }
        Ok(adapter)
    }

    /// Whether frames run on the GPU.
    pub fn gpu_on(&self) -> bool {
        self.full.as_ref().is_some_and(Posing::gpu_on)
    }

    /// Vertex counts of the (full, drag) levels.
    pub fn vertex_counts(&self) -> Option<(usize, usize)> {
        Some((
            self.full.as_ref()?.vertex_count(),
            self.drag.as_ref()?.vertex_count(),
        ))
    }

    /// The posed mesh for world keypoints of `hand` in `mode`: the model with shape code
    /// `gamma` (`coarse` picks the drag level of detail), or LBS.
    pub fn pose(
        &self,
        keypoints: &[Vec3; NUM_KEYPOINTS],
        hand: Hand,
        mode: Mode,
        gamma: &[f32],
        coarse: bool,
    ) -> Result<PosedHand, PoserError> {
        let start = Instant::now();
        let skel = Skeleton::new(*keypoints, hand)?;
        let (posing, coarse) = match mode {
            Mode::Lbs => (&self.lbs, false),
            Mode::Phrit => {
                let level = if coarse { &self.drag } else { &self.full };
                (level.as_ref().ok_or(PoserError::NoModel)?, coarse)
            }
        };
        let mesh = posing.pose(&skel, gamma)?;
        Ok(PosedHand {
            mesh,
            weights: posing.weights().to_vec(),
            ms: start.elapsed().as_secs_f64() * 1e3,
            coarse,
        })
    }

    /// The posed mesh in `mode` for export: PHRIT at another marching-cubes `resolution` (or
    /// on the template mesh itself, `None`), or LBS; with its per-vertex part weights.
    pub fn pose_at(
        &self,
        keypoints: &[Vec3; NUM_KEYPOINTS],
        hand: Hand,
        mode: Mode,
        gamma: &[f32],
        resolution: Option<usize>,
    ) -> Result<(RenderMesh, Vec<PartWeights>), PoserError> {
        let skel = Skeleton::new(*keypoints, hand)?;
        let posing = match mode {
            Mode::Lbs => Posing::lbs(&self.template),
            Mode::Phrit => {
                let model = self.model.as_ref().ok_or(PoserError::NoModel)?;
                Posing::phrit(model, &self.template, resolution)?
            }
        };
        let mesh = posing.pose(&skel, gamma)?;
        Ok((mesh, posing.weights().to_vec()))
    }
}
