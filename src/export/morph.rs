//! A glTF whose morph targets hold every frame's exact surface: the mesh is the first frame,
//! target `f - 1` moves it to frame `f` (position and normal displacements), and one animation
//! drives the weights, one-hot per frame with linear blending in between. The file therefore
//! plays back what PHRIT computed, non-LBS deformation included.
//!
//! Frames are written as they are computed: they stream to an unnamed scratch file beside the
//! destination (only one frame is held in memory), and the glTF JSON, which needs every
//! target's bounds, is written when the clip is complete; then the file is assembled and
//! renamed into place. Each frame costs `24 × vertices` bytes (positions and normals, `f32`)
//! plus `4 × frames` bytes of weights.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use glam::Vec3;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::buffer::accessor;
use super::gltf::skin_material;
use super::{AtomicFile, ExportError, Format};
use crate::template::RenderMesh;

/// Bytes per frame of a morph export of a mesh with `vertices` vertices in a clip of
/// `frames` frames (its target and its row of weights).
pub fn bytes_per_frame(vertices: usize, frames: usize) -> usize {
    24 * vertices + 4 * frames.saturating_sub(1)
}

/// Streams a morph-target glTF (`.glb` or `.gltf`) frame by frame.
pub struct MorphWriter {
    path: PathBuf,
    binary: bool,
    scratch: BufWriter<std::fs::File>,
    base: RenderMesh,
    times: Vec<f32>,
    /// Per written target, the bounds of its position displacements.
    bounds: Vec<(Vec3, Vec3)>,
}

fn unit_normals(normals: &[Vec3]) -> Vec<Vec3> {
    normals
        .iter()
        .map(|v| v.try_normalize().unwrap_or(Vec3::Z))
        .collect()
}

impl MorphWriter {
    /// Starts a clip whose first frame is `first`, with one time (seconds, increasing) per
    /// frame; the other frames follow through [`push`](Self::push).
    pub fn create(
        path: &Path,
        first: &RenderMesh,
        times: &[f32],
    ) -> Result<MorphWriter, ExportError> {
        let binary = match Format::from_path(path) {
            Some(Format::Glb) => true,
            Some(Format::Gltf) => false,
            _ => {
                return Err(ExportError::UnknownFormat {
                    path: path.to_path_buf(),
                });
            }
        };
        super::check_render_mesh(first)?;
        if times.is_empty() {
            return Err(ExportError::BadMesh("the clip has no frames".into()));
        }
        super::check_times(times).map_err(ExportError::BadMesh)?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let io = super::cannot_write(path);
        let mut scratch =
            BufWriter::with_capacity(1 << 20, tempfile::tempfile_in(dir).map_err(&io)?);
        let base = RenderMesh {
            normals: unit_normals(&first.normals),
            ..first.clone()
        };
        scratch
            .write_all(bytemuck::cast_slice(&base.positions))
            .map_err(&io)?;
        scratch
            .write_all(bytemuck::cast_slice(&base.normals))
            .map_err(&io)?;
        scratch
            .write_all(bytemuck::cast_slice(&base.uvs))
            .map_err(&io)?;
        let indices: Vec<u32> = base.triangles.iter().flatten().copied().collect();
        scratch
            .write_all(bytemuck::cast_slice(&indices))
            .map_err(&io)?;
        if times.len() > 1 {
            scratch
                .write_all(bytemuck::cast_slice(times))
                .map_err(&io)?;
            let targets = times.len() - 1;
            let mut row = vec![0.0f32; targets];
            for f in 0..times.len() {
                row.iter_mut().for_each(|w| *w = 0.0);
                if f > 0 {
                    row[f - 1] = 1.0;
                }
                scratch.write_all(bytemuck::cast_slice(&row)).map_err(&io)?;
            }
        }
        Ok(MorphWriter {
            path: path.to_path_buf(),
            binary,
            scratch,
            base,
            times: times.to_vec(),
            bounds: Vec::with_capacity(times.len().saturating_sub(1)),
        })
    }

    /// Frames written so far (the first included).
    pub fn frames_written(&self) -> usize {
        1 + self.bounds.len()
    }

    /// Appends the next frame: the same mesh (vertex order and count) in its new pose.
    pub fn push(&mut self, frame: &RenderMesh) -> Result<(), ExportError> {
        let f = self.frames_written();
        if f == self.times.len() {
            return Err(ExportError::BadMesh(format!(
                "more than the {} frames announced",
                self.times.len()
            )));
        }
        let n = self.base.positions.len();
        if frame.positions.len() != n || frame.normals.len() != n {
            return Err(ExportError::BadMesh(format!(
                "frame {f}: {} vertices, the first frame has {n}",
                frame.positions.len()
            )));
        }
        if frame
            .positions
            .iter()
            .chain(&frame.normals)
            .any(|p| !p.is_finite())
        {
            return Err(ExportError::BadMesh(format!(
                "frame {f}: the mesh has non-finite values"
            )));
        }
        let dp: Vec<Vec3> = frame
            .positions
            .iter()
            .zip(&self.base.positions)
            .map(|(a, b)| *a - *b)
            .collect();
        let dn: Vec<Vec3> = unit_normals(&frame.normals)
            .iter()
            .zip(&self.base.normals)
            .map(|(a, b)| *a - *b)
            .collect();
        let lo = dp.iter().fold(Vec3::INFINITY, |a, &p| a.min(p));
        let hi = dp.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p));
        let io = super::cannot_write(&self.path);
        self.scratch
            .write_all(bytemuck::cast_slice(&dp))
            .map_err(&io)?;
        self.scratch
            .write_all(bytemuck::cast_slice(&dn))
            .map_err(&io)?;
        self.bounds.push((lo, hi));
        Ok(())
    }

    /// Writes the glTF JSON and assembles the file (every announced frame must have been
    /// pushed). Returns the file's size in bytes.
    pub fn finish(self) -> Result<u64, ExportError> {
        if self.frames_written() != self.times.len() {
            return Err(ExportError::BadMesh(format!(
                "{} of {} frames written",
                self.frames_written(),
                self.times.len()
            )));
        }
        let io = super::cannot_write(&self.path);
        let mut scratch = self
            .scratch
            .into_inner()
            .map_err(|e| super::cannot_write(&self.path)(e.into_error()))?;
        let bin_len = scratch.stream_position().map_err(&io)?;
        let (root, marker) = gltf_root(&self.base, &self.times, &self.bounds, bin_len, self.binary);
        scratch.seek(SeekFrom::Start(0)).map_err(&io)?;
        let to_err =
            |e: json::Error| ExportError::BadMesh(format!("glTF serialisation failed: {e}"));
        let mut out = AtomicFile::create(&self.path).map_err(&io)?;
        if self.binary {
            let mut json_bytes = root.to_vec().map_err(to_err)?;
            while !json_bytes.len().is_multiple_of(4) {
                json_bytes.push(b' ');
            }
            let total = 12 + 8 + json_bytes.len() as u64 + 8 + bin_len;
            let Ok(total32) = u32::try_from(total) else {
                return Err(ExportError::BadMesh(format!(
                    "the clip needs {total} bytes, more than a GLB can hold (4 GiB); use fewer \
                     frames or a coarser mesh (--template-resolution), or .gltf"
                )));
            };
            out.write_all(b"glTF").map_err(&io)?;
            out.write_all(&2u32.to_le_bytes()).map_err(&io)?;
            out.write_all(&total32.to_le_bytes()).map_err(&io)?;
            out.write_all(&(json_bytes.len() as u32).to_le_bytes())
                .map_err(&io)?;
            out.write_all(b"JSON").map_err(&io)?;
            out.write_all(&json_bytes).map_err(&io)?;
            out.write_all(&(bin_len as u32).to_le_bytes())
                .map_err(&io)?;
            out.write_all(b"BIN\0").map_err(&io)?;
            std::io::copy(&mut scratch, &mut out).map_err(&io)?;
        } else {
            let text = root.to_vec_pretty().map_err(to_err)?;
            let at = find(&text, marker.as_bytes()).ok_or_else(|| {
                ExportError::BadMesh("glTF serialisation lost the buffer's place".into())
            })?;
            out.write_all(&text[..at]).map_err(&io)?;
            let mut enc = base64::write::EncoderWriter::new(
                &mut out,
                &base64::engine::general_purpose::STANDARD,
            );
            std::io::copy(&mut scratch, &mut enc).map_err(&io)?;
            let out = enc.finish().map_err(&io)?;
            out.write_all(&text[at + marker.len()..]).map_err(&io)?;
        }
        out.flush().map_err(&io)?;
        out.commit().map_err(&io)?;
        std::fs::metadata(&self.path).map(|m| m.len()).map_err(&io)
    }
}

/// The clip: `node`'s morph-target weights over the frame times `input`, linearly
/// interpolated, from the weights `output`.
fn weights_animation(
    node: json::Index<json::Node>,
    input: json::Index<json::Accessor>,
    output: json::Index<json::Accessor>,
) -> json::Animation {
    json::Animation {
        extensions: None,
        extras: Default::default(),
        channels: vec![json::animation::Channel {
            sampler: json::Index::new(0),
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node,
                path: Valid(json::animation::Property::MorphTargetWeights),
            },
            extensions: None,
            extras: Default::default(),
        }],
        name: Some("clip".into()),
        samplers: vec![json::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input,
            interpolation: Valid(json::animation::Interpolation::Linear),
            output,
        }],
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// The glTF document for the streamed buffer, and (for `.gltf`) the placeholder in the buffer
/// URI where the base64 data goes.
fn gltf_root(
    base: &RenderMesh,
    times: &[f32],
    bounds: &[(Vec3, Vec3)],
    bin_len: u64,
    binary: bool,
) -> (json::Root, String) {
    use json::accessor::{ComponentType as C, Type as T};
    let n = base.positions.len();
    let targets = bounds.len();
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("phrit {}", env!("CARGO_PKG_VERSION"))),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut offset = 0u64;
    let mut view = |root: &mut json::Root, len: usize, target: Option<json::buffer::Target>| {
        let v = root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(len),
            byte_offset: Some(USize64(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        });
        offset += len as u64;
        v
    };
    let array = Some(json::buffer::Target::ArrayBuffer);
    let lo = base.positions.iter().fold(Vec3::INFINITY, |a, &p| a.min(p));
    let hi = base
        .positions
        .iter()
        .fold(Vec3::NEG_INFINITY, |a, &p| a.max(p));
    let v = view(&mut root, 12 * n, array);
    let pos = root.push(accessor(
        v,
        n,
        C::F32,
        T::Vec3,
        Some((lo.to_array().into(), hi.to_array().into())),
    ));
    let v = view(&mut root, 12 * n, array);
    let nrm = root.push(accessor(v, n, C::F32, T::Vec3, None));
    let mut attributes = BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), pos);
    attributes.insert(Valid(json::mesh::Semantic::Normals), nrm);
    if !base.uvs.is_empty() {
        let v = view(&mut root, 8 * n, array);
        let uv = root.push(accessor(v, n, C::F32, T::Vec2, None));
        attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), uv);
    }
    let count = 3 * base.triangles.len();
    let v = view(
        &mut root,
        4 * count,
        Some(json::buffer::Target::ElementArrayBuffer),
    );
    let idx = root.push(accessor(v, count, C::U32, T::Scalar, None));
    let frames = times.len();
    let mut animation_accessors = None;
    if targets > 0 {
        let v = view(&mut root, 4 * frames, None);
        let input = root.push(accessor(
            v,
            frames,
            C::F32,
            T::Scalar,
            Some((vec![times[0]], vec![times[frames - 1]])),
        ));
        let v = view(&mut root, 4 * frames * targets, None);
        let output = root.push(accessor(v, frames * targets, C::F32, T::Scalar, None));
        animation_accessors = Some((input, output));
    }
    let mut morphs = Vec::with_capacity(targets);
    for (lo, hi) in bounds {
        let v = view(&mut root, 12 * n, array);
        let positions = root.push(accessor(
            v,
            n,
            C::F32,
            T::Vec3,
            Some((lo.to_array().into(), hi.to_array().into())),
        ));
        let v = view(&mut root, 12 * n, array);
        let normals = root.push(accessor(v, n, C::F32, T::Vec3, None));
        morphs.push(json::mesh::MorphTarget {
            positions: Some(positions),
            normals: Some(normals),
            tangents: None,
        });
    }
    debug_assert_eq!(offset, bin_len);
    let material = root.push(skin_material());
    let extras = (targets > 0).then(|| {
        let names: Vec<String> = (1..frames).map(|f| format!("frame {f}")).collect();
        serde_json::value::to_raw_value(&serde_json::json!({ "targetNames": names }))
            .expect("names serialise")
    });
    let mesh = root.push(json::Mesh {
        name: Some("hand".into()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(idx),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: (targets > 0).then_some(morphs),
        }],
        weights: (targets > 0).then(|| vec![0.0; targets]),
        extensions: None,
        extras,
    });
    let node = root.push(json::Node {
        name: Some("hand".into()),
        mesh: Some(mesh),
        ..Default::default()
    });
    if let Some((input, output)) = animation_accessors {
        root.push(weights_animation(node, input, output));
    }
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("phrit".into()),
        nodes: vec![node],
    });
    root.scene = Some(scene);
    let marker = "@@phrit-buffer@@".to_string();
    root.buffers = vec![json::Buffer {
        byte_length: USize64(bin_len),
        name: None,
        uri: (!binary).then(|| format!("data:application/octet-stream;base64,{marker}")),
        extensions: None,
        extras: Default::default(),
    }];
    (root, marker)
}
