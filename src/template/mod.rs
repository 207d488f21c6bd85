//! The hand template: a skinned mesh in a rest pose, in both its render view (with UV seams)
//! and its welded, watertight geometry view, with 16-part skin weights and the rest skeleton.
//!
//! The bundled template is the MIT-licensed WebXR generic hand (`assets/template`), parsed at
//! run time by the same importer that reads a user's own skinned glTF hand. Templates are always
//! stored as right hands (see [`crate::hand`]); left-hand files are mirrored on import.

mod error;
mod import;
pub mod names;

pub use error::TemplateError;
pub use import::{ImportOptions, import_gltf, import_gltf_slice};

use glam::{Vec2, Vec3};

use crate::geometry::TriMesh;
use crate::skeleton::{NUM_PARTS, Skeleton};

/// The bundled WebXR generic right hand (GLB bytes).
pub const BUNDLED_GLB: &[u8] = include_bytes!("../../assets/template/generic-hand-right.glb");

/// Per-vertex skin weights over the 16 parts; each row sums to 1.
pub type PartWeights = [f32; NUM_PARTS];

/// A render mesh: per-vertex attributes with UV seams (vertices duplicated along them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderMesh {
    /// Positions (m).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, glTF convention (origin top-left).
    pub uvs: Vec<Vec2>,
    /// Triangles, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// A hand template in its rest pose (right hand, metres).
#[derive(Clone, Debug)]
pub struct Template {
    /// Where it came from (a file name or `"bundled:webxr-generic-hand"`).
    pub name: String,
    /// The render view, as stored in the file.
    pub render: RenderMesh,
    /// The welded geometry view: one vertex per distinct position, watertight for a closed hand.
    pub geometry: TriMesh,
    /// For each render vertex, its geometry vertex.
    pub render_to_geometry: Vec<u32>,
    /// Per geometry vertex, the 16-part weights.
    pub weights: Vec<PartWeights>,
    /// The rest skeleton, from the inverse bind matrices (tips on the surface).
    pub rest: Skeleton,
}

impl Template {
    /// Loads the bundled WebXR generic hand.
    pub fn bundled() -> Result<Template, TemplateError> {
        let mut t = import_gltf_slice(
            BUNDLED_GLB,
            "bundled:webxr-generic-hand",
            &ImportOptions::default(),
        )?;
        t.name = "bundled:webxr-generic-hand".into();
        Ok(t)
    }

    /// The part with the largest weight at each geometry vertex.
    pub fn dominant_parts(&self) -> Vec<usize> {
        self.weights
            .iter()
            .map(|w| {
                (0..NUM_PARTS)
                    .max_by(|&a, &b| w[a].total_cmp(&w[b]))
                    .unwrap_or(0)
            })
            .collect()
    }
}
