//! The viewport's vertex building: the posed meshes (the edited hand, and the other hand a
//! little darker) as GPU [`Vertex`]es coloured by render mode (skin, blended part colours, the
//! scan-distance heat map) in one vertex and triangle list, and the depth-tested line list
//! (ground grid, wireframe). [`super::viewport`] draws them; [`super::overlays`] paints what
//! goes on top without depth.

use glam::Vec3;

use super::viewport::Vertex;
use crate::camera::view::Grid;
use crate::mesh::part_palette;
use crate::studio::{PosedHand, RenderMode};

/// The skin colour of the shaded and textured modes (and where a heat value is missing).
const SKIN: [f32; 3] = [0.8, 0.6, 0.5];

/// How much the hand not being edited is darkened, so the edited one stands out.
const OTHER_SHADE: f32 = 0.72;

/// One vertex and triangle list for the edited hand's mesh `edited` (coloured by `mode`,
/// `heat` its per-vertex scan distance) and the other hand's `other` (darkened by
/// [`OTHER_SHADE`]).
pub(super) fn scene_mesh(
    edited: Option<&PosedHand>,
    other: Option<&PosedHand>,
    mode: RenderMode,
    heat: Option<&[f32]>,
) -> (Vec<Vertex>, Vec<[u32; 3]>) {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (m, heat, shade) in [(edited, heat, 1.0), (other, None, OTHER_SHADE)] {
        let Some(m) = m else { continue };
        let base = vertices.len() as u32;
        vertices.extend(mesh_vertices(m, mode, heat).into_iter().map(|mut v| {
            v.color = v.color.map(|c| c * shade);
            v
        }));
        triangles.extend(m.mesh.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    (vertices, triangles)
}

/// The mesh's vertices for render mode `mode`; `heat` is the per-vertex distance to the scan
/// (mm) that the error mode shows.
pub(super) fn mesh_vertices(m: &PosedHand, mode: RenderMode, heat: Option<&[f32]>) -> Vec<Vertex> {
    let palette = part_palette();
    m.mesh
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let color = match (mode, m.weights.get(i)) {
                (RenderMode::Error, _) => heat
                    .and_then(|h| h.get(i))
                    .map_or(SKIN, |&d| crate::studio::fitjob::heat_colour(d)),
                (RenderMode::Parts, Some(w)) => {
                    let mut c = [0.0f32; 3];
                    for (wp, pc) in w.iter().zip(&palette) {
                        for k in 0..3 {
                            c[k] += wp * pc[k];
                        }
                    }
                    c
                }
                _ => SKIN,
            };
            Vertex {
                position: p.to_array(),
                normal: m.mesh.normals.get(i).copied().unwrap_or(Vec3::Y).to_array(),
                color,
                uv: m.mesh.uvs.get(i).copied().unwrap_or_default().to_array(),
            }
        })
        .collect()
}

/// Line-list vertices (pairs): the ground grid around `target` just below the meshes when
/// `grid`, and the meshes' edges when `wireframe`.
pub(super) fn line_vertices(
    meshes: &[&PosedHand],
    target: Vec3,
    grid: bool,
    wireframe: bool,
) -> Vec<Vertex> {
    let mut out = Vec::new();
    let mut line = |a: Vec3, b: Vec3, c: [f32; 3]| {
        for p in [a, b] {
            out.push(Vertex {
                position: p.to_array(),
                color: c,
                ..Default::default()
            });
        }
    };
    if grid {
        // The floor lies just below the hand as shown (the view's up is world −y).
        let lowest = meshes
            .iter()
            .flat_map(|m| m.mesh.positions.iter().map(|p| p.y))
            .fold(f32::NEG_INFINITY, f32::max);
        let lowest = if lowest.is_finite() { lowest } else { 0.0 };
        for (a, b, colour) in Grid::under(target, lowest).lines() {
            line(a, b, colour);
        }
    }
    for m in meshes.iter().filter(|_| wireframe) {
        for t in &m.mesh.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                if a < b {
                    line(
                        m.mesh.positions[a as usize],
                        m.mesh.positions[b as usize],
                        [0.1, 0.1, 0.12],
                    );
                }
            }
        }
    }
    out
}
