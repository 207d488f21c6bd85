//! The studio's hand: keypoints → skeleton → (PHRIT engine or LBS) → a world-space render mesh
//! with normals, UVs and part colours, at a drag level of detail or full resolution. Plain data
//! in, plain data out, so the GUI only uploads what this returns.

use std::time::Instant;

use glam::Vec3;

use crate::engine::{DEFAULT_RESOLUTION, DRAG_RESOLUTION, Engine, EngineError, LoadedModel};
use crate::hand::Hand;
use crate::model::uv::{UvView, transfer_uvs};
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};
use crate::template::{PartWeights, RenderMesh, Template};

/// One level of detail of the PHRIT model: engine plus its render view.
struct Level {
    engine: Engine,
    view: UvView,
    /// Per render vertex, its part weights.
    weights: Vec<PartWeights>,
    /// The same engine on the GPU, when switched on.
    #[cfg(feature = "gui")]
    gpu: Option<crate::engine::gpu::GpuEngine>,
}

impl Level {
    /// A frame, on the GPU when it is switched on.
    fn pose(&self, skel: &Skeleton, gamma: &[f32]) -> Result<crate::engine::Posed, String> {
        #[cfg(feature = "gui")]
        if let Some(g) = &self.gpu {
            let positions = g
                .pose_positions(&self.engine, skel, gamma)
                .map_err(|e| e.to_string())?;
            let normals = crate::geometry::vertex_normals(
                &positions,
                &self.engine.canonical().mesh.triangles,
            );
            return Ok(crate::engine::Posed { positions, normals });
        }
        self.engine.pose(skel, gamma).map_err(|e| e.to_string())
    }

    fn new(
        model: &LoadedModel,
        template: &Template,
        resolution: usize,
    ) -> Result<Level, EngineError> {
        let canonical = model.canonical(template, resolution)?;
        let view = transfer_uvs(template, &canonical.mesh);
        let weights = view
            .source
            .iter()
            .map(|&g| canonical.weights[g as usize])
            .collect();
        Ok(Level {
            engine: Engine::new(model.weights.clone(), &template.rest, canonical)?,
            view,
            weights,
            #[cfg(feature = "gui")]
            gpu: None,
        })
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
    full: Option<Level>,
    drag: Option<Level>,
}

impl Poser {
    /// Prepares both levels of detail of `model` (or LBS only).
    pub fn new(template: Template, model: Option<LoadedModel>) -> Result<Poser, EngineError> {
        let (full, drag) = match &model {
            Some(m) => (
                Some(Level::new(m, &template, DEFAULT_RESOLUTION)?),
                Some(Level::new(m, &template, DRAG_RESOLUTION)?),
            ),
            None => (None, None),
        };
        Ok(Poser {
            template,
            model,
            full,
            drag,
        })
    }

    /// Switches the model's per-frame deformation to the wgpu compute path (or back to the
    /// CPU engine). Returns the adapter's name, or why the GPU path is unavailable.
    #[cfg(feature = "gui")]
    pub fn set_gpu(&mut self, on: bool) -> Result<Option<String>, String> {
        let mut adapter = None;
        let mut failed = false;
        for level in [&mut self.full, &mut self.drag].into_iter().flatten() {
            if !on {
                level.gpu = None;
                continue;
            }
            if level.gpu.is_none() {
                level.gpu = crate::engine::gpu::GpuEngine::new(&level.engine);
            }
            match &level.gpu {
                Some(g) => adapter = Some(g.adapter.clone()),
                None => failed = true,
            }
        }
        if failed {
            self.full.iter_mut().for_each(|l| l.gpu = None);
            self.drag.iter_mut().for_each(|l| l.gpu = None);
            return Err("no GPU adapter found (or the model does not fit the shader)".into());
        }
        if on && adapter.is_none() {
            return Err("the GPU path needs the PHRIT model".into());
        }
        Ok(adapter)
    }

    /// Whether frames run on the GPU.
    pub fn gpu_on(&self) -> bool {
        #[cfg(feature = "gui")]
        {
            self.full.as_ref().is_some_and(|l| l.gpu.is_some())
        }
        #[cfg(not(feature = "gui"))]
        {
            false
        }
    }

    /// Vertex counts of the (full, drag) levels.
    pub fn vertex_counts(&self) -> Option<(usize, usize)> {
        Some((
            self.full.as_ref()?.engine.canonical().mesh.positions.len(),
            self.drag.as_ref()?.engine.canonical().mesh.positions.len(),
        ))
    }

    /// The posed mesh for world keypoints of `hand`: the model with shape code `gamma`
    /// (`coarse` picks the drag level of detail), or LBS when `gamma` is `None` or no model is
    /// loaded.
    pub fn pose(
        &self,
        keypoints: &[Vec3; NUM_KEYPOINTS],
        hand: Hand,
        gamma: Option<&[f32]>,
        coarse: bool,
    ) -> Result<PosedHand, String> {
        let start = Instant::now();
        let skel = Skeleton::new(*keypoints, hand).map_err(|e| e.to_string())?;
        let level = if coarse { &self.drag } else { &self.full };
        let (Some(level), Some(gamma)) = (level, gamma) else {
            let mesh = crate::lbs::pose(&self.template, &skel);
            let weights = self
                .template
                .render_to_geometry
                .iter()
                .map(|&g| self.template.weights[g as usize])
                .collect();
            return Ok(PosedHand {
                mesh,
                weights,
                ms: start.elapsed().as_secs_f64() * 1e3,
                coarse: false,
            });
        };
        let posed = level.pose(&skel, gamma)?;
        if posed.positions.iter().any(|p| !p.is_finite()) {
            return Err("the model produced non-finite vertices for this pose".into());
        }
        let mesh = render_view(&level.view, &posed.positions, &posed.normals, hand);
        Ok(PosedHand {
            mesh,
            weights: level.weights.clone(),
            ms: start.elapsed().as_secs_f64() * 1e3,
            coarse,
        })
    }

    /// The full-resolution posed mesh at another marching-cubes `resolution` (for export),
    /// or the template itself (`None`).
    pub fn pose_at(
        &self,
        keypoints: &[Vec3; NUM_KEYPOINTS],
        hand: Hand,
        gamma: &[f32],
        resolution: Option<usize>,
    ) -> Result<(RenderMesh, Vec<PartWeights>), String> {
        let model = self.model.as_ref().ok_or("no model is loaded")?;
        let skel = Skeleton::new(*keypoints, hand).map_err(|e| e.to_string())?;
        let level = match resolution {
            Some(r) => Level::new(model, &self.template, r).map_err(|e| e.to_string())?,
            None => {
                let c = crate::model::infer::Canonical::template(&self.template);
                let view = transfer_uvs(&self.template, &c.mesh);
                let weights = view.source.iter().map(|&g| c.weights[g as usize]).collect();
                Level {
                    engine: Engine::new(model.weights.clone(), &self.template.rest, c)
                        .map_err(|e| e.to_string())?,
                    view,
                    weights,
                    #[cfg(feature = "gui")]
                    gpu: None,
                }
            }
        };
        let posed = level.engine.pose(&skel, gamma).map_err(|e| e.to_string())?;
        Ok((
            render_view(&level.view, &posed.positions, &posed.normals, hand),
            level.weights,
        ))
    }
}

/// World-space render mesh from hand-space positions and normals of a canonical mesh's
/// vertices, through its UV view (mirrored for left hands).
pub fn render_view(view: &UvView, positions: &[Vec3], normals: &[Vec3], hand: Hand) -> RenderMesh {
    RenderMesh {
        positions: view
            .source
            .iter()
            .map(|&g| hand.mirror_point(positions[g as usize]))
            .collect(),
        normals: view
            .source
            .iter()
            .map(|&g| hand.mirror_point(normals[g as usize]))
            .collect(),
        uvs: view.uvs.clone(),
        triangles: crate::mesh::world_triangles(&view.triangles, hand),
    }
}
