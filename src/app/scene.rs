//! The viewport's vertex building: the posed mesh as GPU [`Vertex`]es coloured by render mode
//! (skin, blended part colours, the scan-distance heat map), and the depth-tested line list
//! (ground grid, wireframe). [`super::viewport`] draws them; [`super::overlays`] paints what
//! goes on top without depth.

use glam::Vec3;

use super::viewport::Vertex;
use crate::studio::state::part_palette;
use crate::studio::{PosedHand, RenderMode};

/// The skin colour of the shaded and textured modes (and where a heat value is missing).
const SKIN: [f32; 3] = [0.8, 0.6, 0.5];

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

/// Line-list vertices (pairs): the ground grid around `target` just below the mesh when
/// `grid`, and the mesh's edges when `wireframe`.
pub(super) fn line_vertices(
    mesh: Option<&PosedHand>,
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
        let y = mesh
            .map(|m| {
                m.mesh
                    .positions
                    .iter()
                    .map(|p| p.y)
                    .fold(f32::NEG_INFINITY, f32::max)
            })
            .unwrap_or(0.0)
            + 0.005;
        let c = target;
        let (n, step) = (20, 0.02);
        for i in -n..=n {
            let t = i as f32 * step;
            let col = if i == 0 { [0.45; 3] } else { [0.28; 3] };
            let half = n as f32 * step;
            line(
                Vec3::new(c.x + t, y, c.z - half),
                Vec3::new(c.x + t, y, c.z + half),
                col,
            );
            line(
                Vec3::new(c.x - half, y, c.z + t),
                Vec3::new(c.x + half, y, c.z + t),
                col,
            );
        }
    }
    if wireframe && let Some(m) = mesh {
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
