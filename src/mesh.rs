//! Posed meshes: from deformed geometry vertices in hand space to world-space render and
//! geometry views, with normals recomputed on the welded mesh (so UV seams stay smooth) and
//! the mirror and winding flip applied for left hands.

use glam::Vec3;

use crate::geometry::{TriMesh, vertex_normals};
use crate::hand::Hand;
use crate::template::{RenderMesh, Template};

/// Triangles of a hand-space mesh as they must be written in world space for `hand`.
pub fn world_triangles(triangles: &[[u32; 3]], hand: Hand) -> Vec<[u32; 3]> {
    if hand.flips_winding() {
        triangles.iter().map(|t| [t[0], t[2], t[1]]).collect()
    } else {
        triangles.to_vec()
    }
}

/// The world-space geometry mesh for deformed geometry positions given in hand space.
pub fn geometry_view(template: &Template, hand_positions: &[Vec3], hand: Hand) -> TriMesh {
    TriMesh {
        positions: hand_positions
            .iter()
            .map(|&p| hand.mirror_point(p))
            .collect(),
        triangles: world_triangles(&template.geometry.triangles, hand),
    }
}

/// The world-space render mesh (template UVs and seams) for deformed geometry positions given
/// in hand space.
pub fn render_view(template: &Template, hand_positions: &[Vec3], hand: Hand) -> RenderMesh {
    let geo = geometry_view(template, hand_positions, hand);
    let normals = vertex_normals(&geo.positions, &geo.triangles);
    let map = &template.render_to_geometry;
    RenderMesh {
        positions: map.iter().map(|&g| geo.positions[g as usize]).collect(),
        normals: map.iter().map(|&g| normals[g as usize]).collect(),
        uvs: template.render.uvs.clone(),
        triangles: world_triangles(&template.render.triangles, hand),
    }
}
