//! Posing a hand, the one way: (PHRIT model or LBS, template, resolution) becomes posed
//! world-space render meshes with normals, UVs and per-vertex part weights, and the skin of a
//! skinned export. The CLI's pose, animate, render and fit outputs, the studio's levels of
//! detail, the Python package and the bench all pose through [`Posing`]; [`Mode`] says which
//! surface moves (γ never says it).
//!
//! A PHRIT posing is the fast engine on one canonical mesh with that mesh's render view
//! ([`RenderEngine`]), on the CPU or, with feature `gpu` and [`Posing::set_gpu`], on the wgpu
//! compute path; an LBS posing is the template deformed by linear blend skinning.

use crate::engine::{EngineError, LoadedModel, RenderEngine};
use crate::export::{self, ExportSkin};
use crate::skeleton::Skeleton;
use crate::template::{PartWeights, RenderMesh, Template};

/// Which surface poses the hand.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    /// The PHRIT model (RefNet's canonical mesh through the DeformNets).
    #[default]
    Phrit,
    /// The template's linear blend skinning (the baseline).
    Lbs,
}

/// Errors of posing.
#[derive(Debug, thiserror::Error)]
pub enum PosingError {
    /// The engine refused the frame (or could not be built).
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The model gave non-finite vertices for this pose.
    #[error("the model produced non-finite vertices for this pose")]
    NonFinite,
    /// The GPU path cannot run here.
    #[error("{0}")]
    Gpu(String),
}

/// The surface that moves.
enum Surface {
    /// The PHRIT model through the fast engine.
    Phrit {
        /// The engine on its canonical mesh, with the mesh's render view.
        render: Box<RenderEngine>,
        /// The same engine on the GPU, when switched on.
        #[cfg(feature = "gpu")]
        gpu: Option<Box<crate::engine::gpu::GpuEngine>>,
    },
    /// The template deformed by linear blend skinning.
    Lbs,
}

/// A hand poser: what moves, on which mesh, and each render vertex's part weights.
pub struct Posing {
    template: Template,
    surface: Surface,
    weights: Vec<PartWeights>,
}

impl Posing {
    /// The PHRIT `model` on its canonical mesh extracted at `resolution` (cached on disk), or
    /// on the template mesh itself for `None`.
    pub fn phrit(
        model: &LoadedModel,
        template: &Template,
        resolution: Option<usize>,
    ) -> Result<Posing, EngineError> {
        let render = RenderEngine::new(model, template, resolution)?;
        Ok(Posing::with_engine(render, template))
    }

    /// The PHRIT model through `render` (an engine on a canonical mesh of `template`, with the
    /// mesh's render view).
    pub fn with_engine(render: RenderEngine, template: &Template) -> Posing {
        let weights = render.weights();
        Posing {
            template: template.clone(),
            surface: Surface::Phrit {
                render: Box::new(render),
                #[cfg(feature = "gpu")]
                gpu: None,
            },
            weights,
        }
    }

    /// The template posed by linear blend skinning.
    pub fn lbs(template: &Template) -> Posing {
        let weights = template
            .render_to_geometry
            .iter()
            .map(|&g| template.weights[g as usize])
            .collect();
        Posing {
            template: template.clone(),
            surface: Surface::Lbs,
            weights,
        }
    }

    /// `mode`'s posing: [`Posing::phrit`] of `model` at `resolution`, or [`Posing::lbs`].
    pub fn new(
        mode: Mode,
        model: &LoadedModel,
        template: &Template,
        resolution: Option<usize>,
    ) -> Result<Posing, EngineError> {
        match mode {
            Mode::Phrit => Posing::phrit(model, template, resolution),
            Mode::Lbs => Ok(Posing::lbs(template)),
        }
    }

    /// Which surface moves.
    pub fn mode(&self) -> Mode {
        match self.surface {
            Surface::Phrit { .. } => Mode::Phrit,
            Surface::Lbs => Mode::Lbs,
        }
    }

    /// The template.
    pub fn template(&self) -> &Template {
        &self.template
    }

    /// The PHRIT engine with its render view (`None` for LBS).
    pub fn render_engine(&self) -> Option<&RenderEngine> {
        match &self.surface {
            Surface::Phrit { render, .. } => Some(render),
            Surface::Lbs => None,
        }
    }

    /// Vertices of the mesh that deforms: the canonical mesh's, or the template geometry's.
    pub fn vertex_count(&self) -> usize {
        match &self.surface {
            Surface::Phrit { render, .. } => render.engine.canonical().mesh.positions.len(),
            Surface::Lbs => self.template.geometry.positions.len(),
        }
    }

    /// Per render vertex, its part weights (the same for every pose).
    pub fn weights(&self) -> &[PartWeights] {
        &self.weights
    }

    /// The world-space render mesh (mirrored for a left hand) of `skeleton`, with shape code
    /// `gamma` (ignored by LBS); on the GPU when it is switched on.
    pub fn pose(&self, skeleton: &Skeleton, gamma: &[f32]) -> Result<RenderMesh, PosingError> {
        let (render, posed) = match &self.surface {
            Surface::Lbs => return Ok(crate::lbs::pose(&self.template, skeleton)),
            #[cfg(feature = "gpu")]
            Surface::Phrit {
                render,
                gpu: Some(g),
            } => {
                let positions = g.pose_positions(&render.engine, skeleton, gamma)?;
                let normals = crate::geometry::vertex_normals(
                    &positions,
                    &render.engine.canonical().mesh.triangles,
                );
                (render, crate::engine::Posed { positions, normals })
            }
            Surface::Phrit { render, .. } => (render, render.engine.pose(skeleton, gamma)?),
        };
        if posed.positions.iter().any(|p| !p.is_finite()) {
            return Err(PosingError::NonFinite);
        }
        Ok(render.render(&posed, skeleton.hand()))
    }

    /// The skin of a skinned export of a mesh posed on `skeleton`.
    pub fn skin(&self, skeleton: &Skeleton) -> ExportSkin {
        export::skin_from_weights(&self.weights, skeleton)
    }

    /// Switches the PHRIT engine's frames to the wgpu compute path (`on`) or back to the CPU.
    /// Returns the adapter's name when on.
    #[cfg(feature = "gpu")]
    pub fn set_gpu(&mut self, on: bool) -> Result<Option<String>, PosingError> {
        let Surface::Phrit { render, gpu } = &mut self.surface else {
            return if on {
                Err(PosingError::Gpu(
                    "the GPU path needs the PHRIT model".into(),
                ))
            } else {
                Ok(None)
            };
        };
        if !on {
            *gpu = None;
            return Ok(None);
        }
        if gpu.is_none() {
            *gpu = crate::engine::gpu::GpuEngine::new(&render.engine).map(Box::new);
        }
        match gpu {
            Some(g) => Ok(Some(g.adapter.clone())),
            None => Err(PosingError::Gpu(
                "no GPU adapter found (or the model does not fit the shader)".into(),
            )),
        }
    }

    /// Whether frames run on the GPU.
    pub fn gpu_on(&self) -> bool {
        match &self.surface {
            #[cfg(feature = "gpu")]
            Surface::Phrit { gpu, .. } => gpu.is_some(),
            _ => false,
        }
    }
}
