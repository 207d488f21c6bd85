//! The engine with its render view: what `phrit pose` writes. The canonical mesh's template
//! UVs through the dense correspondence (seams split into render vertices), the mirror for a
//! left hand, and the skin of a skinned export, shared by the CLI and the Python package.

use glam::Vec3;

use super::{Engine, EngineError, LoadedModel, Posed};
use crate::export::{self, ExportSkin};
use crate::hand::Hand;
use crate::model::infer::Canonical;
use crate::model::uv::{UvView, transfer_uvs};
use crate::skeleton::Skeleton;
use crate::template::{PartWeights, RenderMesh, Template};

/// An [`Engine`] on one canonical mesh and the render view of that mesh.
pub struct RenderEngine {
    /// The per-frame engine (hand space).
    pub engine: Engine,
    /// Render vertices (seams split) over the engine's canonical vertices, with their UVs.
    pub view: UvView,
}

impl RenderEngine {
    /// `model` on its canonical mesh at `resolution` (extracted once, then cached), or on the
    /// template mesh itself for `None`, as `phrit pose` (and `--template-resolution`) poses.
    pub fn new(
        model: &LoadedModel,
        template: &Template,
        resolution: Option<usize>,
    ) -> Result<RenderEngine, EngineError> {
        let canonical = match resolution {
            Some(r) => model.canonical(template, r)?,
            None => Canonical::template(template),
        };
        let engine = Engine::new(model.weights.clone(), &template.rest, canonical)?;
        let view = transfer_uvs(template, &engine.canonical().mesh);
        Ok(RenderEngine { engine, view })
    }

    /// The render mesh (world space: mirrored for a left hand) of an engine pose.
    pub fn render(&self, posed: &Posed, hand: Hand) -> RenderMesh {
        self.view.render(&posed.positions, &posed.normals, hand)
    }

    /// Poses `skeleton` with shape code `gamma` on the CPU engine, as a render mesh.
    pub fn pose(&self, skeleton: &Skeleton, gamma: &[f32]) -> Result<RenderMesh, EngineError> {
        Ok(self.render(&self.engine.pose(skeleton, gamma)?, skeleton.hand()))
    }

    /// Per render vertex, the part weights of the canonical vertex it copies.
    pub fn weights(&self) -> Vec<PartWeights> {
        let canonical = self.engine.canonical();
        self.view
            .source
            .iter()
            .map(|&g| canonical.weights[g as usize])
            .collect()
    }

    /// The skin of a skinned export of a render mesh posed on `skeleton`.
    pub fn skin(&self, skeleton: &Skeleton) -> ExportSkin {
        export::skin_from_weights(&self.weights(), skeleton)
    }

    /// The adjoint of [`RenderEngine::render`] for positions: per-render-vertex gradients
    /// (world space) summed onto the canonical vertices they copy, in hand space.
    pub fn pull_back(&self, grad: &[Vec3], hand: Hand) -> Vec<Vec3> {
        let mut out = vec![Vec3::ZERO; self.engine.canonical().mesh.positions.len()];
        for (&g, d) in self.view.source.iter().zip(grad) {
            // The mirror is a reflection: its own transpose.
            out[g as usize] += hand.mirror_point(*d);
        }
        out
    }
}
