//! Loop subdivision of a closed (or bordered) triangle mesh, carrying per-vertex attributes
//! with the same stencils. Vertex `i` of the input stays vertex `i` of the output (the "even"
//! vertices come first), so correspondences to the coarse mesh survive any number of levels.

use std::collections::HashMap;

use super::TriMesh;

/// One output vertex as a weighted sum of input vertices (weights sum to 1).
pub type Stencil = Vec<(u32, f32)>;

/// Subdivides once. Returns the finer mesh and, per output vertex, its stencil over the input
/// vertices, to interpolate any attribute with [`apply`].
pub fn loop_subdivide(mesh: &TriMesh) -> (TriMesh, Vec<Stencil>) {
    let n = mesh.positions.len();
    // Edge → the opposite vertices of its (one or two) triangles.
    let mut opposite: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            opposite.entry((a.min(b), a.max(b))).or_default().push(c);
            if !neighbours[a as usize].contains(&b) {
                neighbours[a as usize].push(b);
            }
            if !neighbours[b as usize].contains(&a) {
                neighbours[b as usize].push(a);
            }
        }
    }
    let boundary: Vec<bool> = {
        let mut b = vec![false; n];
        for (&(i, j), opp) in &opposite {
            if opp.len() == 1 {
                b[i as usize] = true;
                b[j as usize] = true;
            }
        }
        b
    };

    let mut stencils: Vec<Stencil> = Vec::with_capacity(n + opposite.len());
    for (v, nb) in neighbours.iter().enumerate() {
        let k = nb.len();
        if boundary[v] || k < 3 {
            // Keep border (and isolated or degenerate) vertices where they are.
            stencils.push(vec![(v as u32, 1.0)]);
            continue;
        }
        let beta = if k == 3 {
            3.0 / 16.0
        } else {
            3.0 / (8.0 * k as f32)
        };
        let mut s = vec![(v as u32, 1.0 - k as f32 * beta)];
        s.extend(nb.iter().map(|&u| (u, beta)));
        stencils.push(s);
    }
    // Odd vertices, in a deterministic order (sorted edges).
    let mut edges: Vec<(u32, u32)> = opposite.keys().copied().collect();
    edges.sort_unstable();
    let mut edge_vertex: HashMap<(u32, u32), u32> = HashMap::with_capacity(edges.len());
    for e in edges {
        let opp = &opposite[&e];
        let s = if opp.len() == 2 {
            vec![(e.0, 0.375), (e.1, 0.375), (opp[0], 0.125), (opp[1], 0.125)]
        } else {
            vec![(e.0, 0.5), (e.1, 0.5)]
        };
        edge_vertex.insert(e, stencils.len() as u32);
        stencils.push(s);
    }
    let mid = |a: u32, b: u32| edge_vertex[&(a.min(b), a.max(b))];
    let mut triangles = Vec::with_capacity(mesh.triangles.len() * 4);
    for &[a, b, c] in &mesh.triangles {
        let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
        triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    let positions = apply(&stencils, &mesh.positions);
    (
        TriMesh {
            positions,
            triangles,
        },
        stencils,
    )
}

/// Interpolates an attribute through stencils.
pub fn apply<T>(stencils: &[Stencil], values: &[T]) -> Vec<T>
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    stencils
        .iter()
        .map(|s| {
            let mut it = s.iter();
            let &(i0, w0) = it.next().expect("stencils are never empty");
            it.fold(values[i0 as usize] * w0, |acc, &(i, w)| {
                acc + values[i as usize] * w
            })
        })
        .collect()
}

/// Applies stencils to fixed-size float arrays (such as part weights).
pub fn apply_arrays<const N: usize>(stencils: &[Stencil], values: &[[f32; N]]) -> Vec<[f32; N]> {
    stencils
        .iter()
        .map(|s| {
            let mut out = [0.0f32; N];
            for &(i, w) in s {
                for (o, v) in out.iter_mut().zip(&values[i as usize]) {
                    *o += w * v;
                }
            }
            out
        })
        .collect()
}

/// Mean edge length (for choosing subdivision levels).
pub fn mean_edge_length(mesh: &TriMesh) -> f32 {
    let mut sum = 0.0f64;
    let mut count = 0usize;
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            sum += mesh.positions[a].distance(mesh.positions[b]) as f64;
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn tetra() -> TriMesh {
        TriMesh {
            positions: vec![
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(-1.0, 1.0, -1.0),
                Vec3::new(1.0, -1.0, -1.0),
            ],
            triangles: vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
        }
    }

    #[test]
    fn counts_watertightness_and_shrinkage() {
        let (m1, s1) = loop_subdivide(&tetra());
        assert_eq!(m1.positions.len(), 4 + 6);
        assert_eq!(m1.triangles.len(), 16);
        assert!(m1.is_watertight());
        assert!(
            s1.iter()
                .all(|s| (s.iter().map(|x| x.1).sum::<f32>() - 1.0).abs() < 1e-6)
        );
        let (m2, _) = loop_subdivide(&m1);
        assert!(m2.is_watertight());
        // Loop surfaces lie inside the control polyhedron.
        assert!(m2.positions.iter().all(|p| p.length() < 3f32.sqrt()));
        let _ = mean_edge_length(&m2);
    }
}
