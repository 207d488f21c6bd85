//! `phrit.Posed`: a posed hand's arrays (vertices, normals, faces, texture coordinates), made
//! from the crate's render meshes.

use glam::Vec3;
use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3};
use phrit::Hand;
use phrit::template::RenderMesh;
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::errors::{Res, input};

/// A posed hand: arrays of vertices, normals, faces and texture coordinates.
///
/// `vertices` and `normals` are `(V, 3)` float32 for one frame, `(B, V, 3)` for a batch
/// (metres, world space: a left hand is the mirror image); `faces` `(F, 3)` int64
/// (counter-clockwise from outside) and `uv` `(V, 2)` float32 (glTF convention) are shared by
/// the batch. Vertices are the render vertices `phrit pose` writes (split at UV seams).
#[pyclass(module = "phrit", frozen, get_all)]
pub struct Posed {
    /// Vertex positions, `(V, 3)` or `(B, V, 3)` float32.
    vertices: Py<PyAny>,
    /// Unit vertex normals, shaped like `vertices`.
    normals: Py<PyAny>,
    /// Triangles, `(F, 3)` int64.
    faces: Py<PyAny>,
    /// Texture coordinates, `(V, 2)` float32.
    uv: Py<PyAny>,
    /// `"left"` or `"right"`.
    hand: String,
}

#[pymethods]
impl Posed {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.vertices.bind(py).getattr("shape")?.repr()?.to_string();
        Ok(format!("Posed(hand={:?}, vertices{shape})", self.hand))
    }
}

/// The arrays of posed render meshes (one frame, or a batch when `batched`).
pub fn posed_from_meshes(
    py: Python<'_>,
    meshes: &[RenderMesh],
    hand: Hand,
    batched: bool,
) -> Res<Posed> {
    let first = meshes.first().ok_or_else(|| input("an empty batch"))?;
    let (b, v) = (meshes.len(), first.positions.len());
    let pack = |f: fn(&RenderMesh) -> &Vec<Vec3>| -> Vec<f32> {
        let mut out = vec![0.0f32; b * v * 3];
        out.par_chunks_mut(v * 3).zip(meshes).for_each(|(o, m)| {
            for (c, p) in o.chunks_exact_mut(3).zip(f(m)) {
                c.copy_from_slice(&p.to_array());
            }
        });
        out
    };
    let (pos, nrm) = (pack(|m| &m.positions), pack(|m| &m.normals));
    let arr = |data: Vec<f32>| -> Bound<'_, PyAny> {
        if batched {
            Array3::from_shape_vec((b, v, 3), data)
                .expect("b × v × 3 values")
                .into_pyarray(py)
                .into_any()
        } else {
            Array2::from_shape_vec((v, 3), data)
                .expect("v × 3 values")
                .into_pyarray(py)
                .into_any()
        }
    };
    let faces: Vec<i64> = first
        .triangles
        .iter()
        .flatten()
        .map(|&i| i as i64)
        .collect();
    let uv: Vec<f32> = first.uvs.iter().flat_map(|u| u.to_array()).collect();
    Ok(Posed {
        vertices: arr(pos).unbind(),
        normals: arr(nrm).unbind(),
        faces: Array2::from_shape_vec((first.triangles.len(), 3), faces)
            .expect("f × 3 indices")
            .into_pyarray(py)
            .into_any()
            .unbind(),
        uv: Array2::from_shape_vec((first.uvs.len(), 2), uv)
            .expect("v × 2 values")
            .into_pyarray(py)
            .into_any()
            .unbind(),
        hand: hand.name().to_string(),
    })
}
