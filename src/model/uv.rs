//! Dense-correspondence texture coordinates for a canonical mesh: every canonical triangle
//! takes its UVs from the one template render triangle nearest its centroid, with each corner
//! projected (barycentrically, unclamped) into that triangle. A triangle therefore never
//! interpolates across a UV seam; vertices whose triangles use different charts are split, so
//! the result is a render view with seams, like the template's own.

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
    let mut view = UvView::default();
    // (canonical vertex, quantised uv) → render vertex.
    let mut index: HashMap<(u32, [i32; 2]), u32> = HashMap::new();
    for t in &mesh.triangles {
        let corners = t.map(|i| mesh.positions[i as usize]);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let Some(hit) = bvh.closest_point(centroid) else {
            continue;
        };
        let rt = render.triangles[hit.triangle as usize];
        let [ra, rb, rc] = rt.map(|i| render.positions[i as usize]);
        let [ua, ub, uc] = rt.map(|i| render.uvs[i as usize]);
        let tri = std::array::from_fn(|k| {
            let [wa, wb, wc] = barycentric_unclamped(corners[k], ra, rb, rc);
            let uv = ua * wa + ub * wb + uc * wc;
            let key = (t[k], (uv * 1e6).round().as_ivec2().to_array());
            *index.entry(key).or_insert_with(|| {
                view.source.push(t[k]);
                view.uvs.push(uv);
                (view.source.len() - 1) as u32
            })
        });
        view.triangles.push(tri);
    }
    view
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
        // Seams are split: more render vertices than geometry vertices.
        assert!(view.source.len() > t.geometry.positions.len());
    }
}
