//! Dense-correspondence texture coordinates for a canonical mesh. Every canonical vertex takes
//! the UV of its nearest point on the template, and every canonical triangle the UV chart
//! (island) of the template triangle nearest its centroid. A corner whose vertex lies in the
//! triangle's chart uses the vertex's UV, shared with its neighbours; a corner across a seam is
//! projected (barycentrically, unclamped) into that template triangle instead, as a second copy
//! of the vertex. A triangle therefore never interpolates across a seam, and vertices are split
//! only along seams, like the template's own render mesh.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::template::Template;

/// A canonical mesh's render view: per render vertex, its canonical vertex and UV, and the
/// triangles over render vertices.
#[derive(Clone, Debug, Default)]
pub struct UvView {
    /// For each render vertex, the canonical vertex it copies.
    pub source: Vec<u32>,
    /// Texture coordinates (glTF convention).
    pub uvs: Vec<Vec2>,
    /// Triangles over render vertices (same order and winding as the canonical mesh's).
    pub triangles: Vec<[u32; 3]>,
}

impl UvView {
    /// The world-space render mesh from hand-space positions and normals of the canonical
    /// mesh's vertices (mirrored for left hands).
    pub fn render(
        &self,
        positions: &[Vec3],
        normals: &[Vec3],
        hand: crate::hand::Hand,
    ) -> crate::template::RenderMesh {
        let copy = |from: &[Vec3]| {
            self.source
                .iter()
                .map(|&g| hand.mirror_point(from[g as usize]))
                .collect()
        };
        crate::template::RenderMesh {
            positions: copy(positions),
            normals: copy(normals),
            uvs: self.uvs.clone(),
            triangles: crate::mesh::world_triangles(&self.triangles, hand),
        }
    }
}

/// Unclamped barycentric coordinates of `p` projected onto triangle `abc`'s plane.
fn barycentric_unclamped(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
    let (d20, d21) = (v2.dot(v0), v2.dot(v1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-20 {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// Transfers the template's UVs onto `mesh` (in the template's rest pose).
pub fn transfer_uvs(template: &Template, mesh: &TriMesh) -> UvView {
    let render = &template.render;
    let bvh = Bvh::new(TriMesh {
        positions: render.positions.clone(),
        triangles: render.triangles.clone(),
    });
    let chart = uv_charts(&render.triangles, render.positions.len());
    // The UV of `p` in template triangle `tri`'s plane.
    let uv_in = |tri: u32, p: Vec3| {
        let rt = render.triangles[tri as usize];
        let [ra, rb, rc] = rt.map(|i| render.positions[i as usize]);
        let [ua, ub, uc] = rt.map(|i| render.uvs[i as usize]);
        let [wa, wb, wc] = barycentric_unclamped(p, ra, rb, rc);
        ua * wa + ub * wb + uc * wc
    };
    // Each canonical vertex's own chart and UV, from its nearest template point.
    let own: Vec<Option<(u32, Vec2)>> = mesh
        .positions
        .iter()
        .map(|&p| {
            let hit = bvh.closest_point(p)?;
            Some((chart[hit.triangle as usize], uv_in(hit.triangle, hit.point)))
        })
        .collect();
    let mut view = UvView::default();
    // (canonical vertex, chart) → render vertex.
    let mut index: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        let corners = t.map(|i| mesh.positions[i as usize]);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let Some(hit) = bvh.closest_point(centroid) else {
            continue;
        };
        let c = chart[hit.triangle as usize];
        let tri = std::array::from_fn(|k| {
            let v = t[k];
            *index.entry((v, c)).or_insert_with(|| {
                let uv = match own[v as usize] {
                    Some((vc, uv)) if vc == c => uv,
                    _ => uv_in(hit.triangle, corners[k]),
                };
                view.source.push(v);
                view.uvs.push(uv);
                (view.source.len() - 1) as u32
            })
        });
        view.triangles.push(tri);
    }
    view
}

/// The UV chart of each triangle: connected components over shared vertices (the render
/// mesh's vertices are already split along its seams).
fn uv_charts(triangles: &[[u32; 3]], vertices: usize) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..vertices as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for t in triangles {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    triangles.iter().map(|t| find(&mut parent, t[0])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_gets_its_own_uvs_back() {
        let t = Template::bundled().unwrap();
        let view = transfer_uvs(&t, &t.geometry);
        assert_eq!(view.triangles.len(), t.geometry.triangles.len());
        // Every render vertex carries a UV that the template has at that position.
        let mut worst = 0.0f32;
        for (r, &g) in view.source.iter().enumerate() {
            let best = t
                .render_to_geometry
                .iter()
                .enumerate()
                .filter(|&(_, &gg)| gg == g)
                .map(|(i, _)| t.render.uvs[i].distance(view.uvs[r]))
                .fold(f32::INFINITY, f32::min);
            worst = worst.max(best);
        }
        assert!(
            worst < 1e-4,
            "a transferred UV is {worst} away from the template's"
        );
        // Seams are split, and only seams: as many render vertices as the template has.
        assert!(view.source.len() > t.geometry.positions.len());
        assert!(
            view.source.len() <= t.render.positions.len(),
            "{} render vertices for the template's {}",
            view.source.len(),
            t.render.positions.len()
        );
    }

    #[test]
    fn a_finer_mesh_is_split_only_along_seams() {
        // The template subdivided once: a different mesh on the same surface.
        let t = Template::bundled().unwrap();
        let (fine, _) = crate::geometry::subdivide::loop_subdivide(&t.geometry);
        let view = transfer_uvs(&t, &fine);
        let split = view.source.len() as f32 / fine.positions.len() as f32;
        let template_split = t.render.positions.len() as f32 / t.geometry.positions.len() as f32;
        assert!(
            split < 1.0 + 2.0 * (template_split - 1.0).max(0.02),
            "{split:.3} render vertices per vertex (template {template_split:.3}, {} of {})",
            view.source.len(),
            fine.positions.len()
        );
        // Neighbouring corners in one chart share their render vertex: far fewer render
        // vertices than triangle corners.
        assert!(view.source.len() < fine.triangles.len());
    }
}
