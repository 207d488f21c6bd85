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

/// The 16 part colours (linear RGB).
pub fn part_palette() -> [[f32; 3]; 16] {
    std::array::from_fn(|p| {
        let h = p as f32 / 16.0 * 6.0;
        let (i, f) = (h.floor() as i32, h.fract());
        let (a, b) = (0.25, 0.9);
        let (up, down) = (a + (b - a) * f, b - (b - a) * f);
        let rgb = match i % 6 {
            0 => [b, up, a],
            1 => [down, b, a],
            2 => [a, b, up],
            3 => [a, down, b],
            4 => [up, a, b],
            _ => [b, a, down],
        };
        if p % 2 == 1 {
            rgb.map(|c| c * 0.7)
        } else {
            rgb
        }
    })
}
