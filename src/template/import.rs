//! The generic skinned-glTF hand importer (see [`super::names`] for the accepted joint names).

use glam::{Mat4, Vec2, Vec3};

use super::names::{self, JointRole};
use super::{PartWeights, RenderMesh, Template, TemplateError};
use crate::geometry::{TriMesh, weld};
use crate::hand::Hand;
use crate::skeleton::topology::KEYPOINT_NAMES;
use crate::skeleton::{Finger, NUM_KEYPOINTS, NUM_PARTS, Skeleton};

/// Largest template file accepted (64 MiB: a hand needs far less).
pub const MAX_TEMPLATE_BYTES: u64 = 64 << 20;
/// Render vertices closer than this are welded into one geometry vertex (m).
const WELD_TOLERANCE_M: f32 = 1e-6;

/// Options for [`import_gltf`].
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    /// Which hand the file holds; `None` reads it from the joint names (default right).
    pub hand: Option<Hand>,
}

/// Imports a skinned glTF/GLB hand from a file.
pub fn import_gltf(
    path: &std::path::Path,
    options: &ImportOptions,
) -> Result<Template, TemplateError> {
    let name = path.display().to_string();
    let io = |source| TemplateError::File(crate::files::FileError::io(&name, source));
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > MAX_TEMPLATE_BYTES {
        return Err(TemplateError::TooLarge {
            path: name,
            bytes: meta.len(),
            limit: MAX_TEMPLATE_BYTES,
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    import_gltf_slice(&bytes, &name, options)
}

/// Imports a skinned glTF/GLB hand from bytes; `name` labels errors. External buffer URIs are
/// not followed (only GLB and embedded data URIs are read).
pub fn import_gltf_slice(
    bytes: &[u8],
    name: &str,
    options: &ImportOptions,
) -> Result<Template, TemplateError> {
    let invalid =
        |message: String| TemplateError::File(crate::files::FileError::invalid(name, message));
    let gltf_err = |message: String| TemplateError::Gltf {
        path: name.to_string(),
        message,
    };
    // The gltf crate's validation indexes some arrays before checking the indices (found by
    // fuzzing): check those first, and turn any other panic inside it into an error.
    let unchecked =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| gltf_err(e.to_string()))?;
    check_indices(unchecked.document.as_json()).map_err(invalid)?;
    drop(unchecked);
    let gltf = std::panic::catch_unwind(|| gltf::Gltf::from_slice(bytes))
        .map_err(|_| gltf_err("the glTF parser failed on this file".into()))?
        .map_err(|e| gltf_err(e.to_string()))?;
    let buffers = load_buffers(&gltf).map_err(invalid)?;
    let doc = &gltf.document;

    let node = doc
        .nodes()
        .find(|n| n.mesh().is_some() && n.skin().is_some())
        .ok_or_else(|| {
            invalid("no skinned mesh: a template needs a mesh node with a skin".into())
        })?;
    let (Some(mesh), Some(skin)) = (node.mesh(), node.skin()) else {
        return Err(invalid("no skinned mesh".into()));
    };

    // Joint roles and side, from the names.
    let joints: Vec<gltf::Node> = skin.joints().collect();
    let mut roles = Vec::with_capacity(joints.len());
    let mut named_side = None;
    for j in &joints {
        let jname = j.name().unwrap_or("");
        named_side = named_side.or(names::normalize(jname).1);
        roles.push(names::role(jname));
    }
    let hand = options.hand.or(named_side).unwrap_or(Hand::Right);

    // Rest joint positions from the inverse bind matrices (bind pose, mesh space).
    if let Some(a) = skin.inverse_bind_matrices() {
        check_accessor(
            "the inverse bind matrices",
            &a,
            &[gltf::accessor::DataType::F32],
            gltf::accessor::Dimensions::Mat4,
            &buffers,
        )
        .map_err(invalid)?;
    }
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());
    let ibms: Vec<Mat4> = skin
        .reader(get)
        .read_inverse_bind_matrices()
        .ok_or_else(|| invalid("the skin has no inverse bind matrices".into()))?
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    if ibms.len() != joints.len() {
        return Err(invalid(format!(
            "the skin has {} joints but {} inverse bind matrices",
            joints.len(),
            ibms.len()
        )));
    }
    let mut joint_pos = Vec::with_capacity(ibms.len());
    for (k, m) in ibms.iter().enumerate() {
        if m.determinant().abs() < 1e-12 || !m.is_finite() {
            return Err(invalid(format!(
                "inverse bind matrix {k} is singular or non-finite"
            )));
        }
        joint_pos.push(hand.mirror_point(m.inverse().w_axis.truncate()));
    }

    // Keypoints 0..21 from the roles; tips come later from the surface.
    let mut kp: [Option<Vec3>; NUM_KEYPOINTS] = [None; NUM_KEYPOINTS];
    let mut tip_joint: [Option<Vec3>; 5] = [None; 5];
    for (k, role) in roles.iter().enumerate() {
        match role {
            Some(JointRole::Wrist) => kp[0] = Some(joint_pos[k]),
            Some(JointRole::Joint(f, j)) => kp[f.keypoint(*j)] = Some(joint_pos[k]),
            Some(JointRole::Tip(f)) => tip_joint[f.index()] = Some(joint_pos[k]),
            _ => {}
        }
    }
    let missing: Vec<&str> = (0..NUM_KEYPOINTS)
        .filter(|&i| kp[i].is_none() && !is_tip(i))
        .map(|i| KEYPOINT_NAMES[i])
        .collect();
    if !missing.is_empty() {
        return Err(TemplateError::MissingJoints {
            path: name.to_string(),
            missing: missing.join(", "),
        });
    }

    let render = read_mesh(&mesh, &buffers, &roles, hand).map_err(invalid)?;
    let (positions, render_to_geometry) = weld(&render.0.positions, WELD_TOLERANCE_M);
    let triangles: Vec<[u32; 3]> = render
        .0
        .triangles
        .iter()
        .map(|t| t.map(|i| render_to_geometry[i as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    let geometry = TriMesh {
        positions,
        triangles,
    };
    let weights = welded_weights(&render_to_geometry, &render.1, geometry.positions.len())
        .map_err(invalid)?;
    cast_tips(&geometry, &mut kp, &tip_joint).map_err(invalid)?;
    let rest_kp: [Vec3; NUM_KEYPOINTS] = std::array::from_fn(|i| kp[i].unwrap_or_default());
    let rest =
        Skeleton::new(rest_kp, Hand::Right).map_err(|source| TemplateError::BadSkeleton {
            path: name.to_string(),
            source,
        })?;

    Ok(Template {
        name: name.to_string(),
        render: render.0,
        geometry,
        render_to_geometry,
        weights,
        rest,
    })
}

/// Per geometry vertex, the normalised mean of the skin weights of the `render_weights`
/// vertices welded into it; refuses a vertex without weight and a part no vertex is mainly
/// skinned to.
fn welded_weights(
    render_to_geometry: &[u32],
    render_weights: &[PartWeights],
    vertices: usize,
) -> Result<Vec<PartWeights>, String> {
    let mut weights = vec![[0.0f32; NUM_PARTS]; vertices];
    let mut counts = vec![0u32; vertices];
    for (r, &g) in render_to_geometry.iter().enumerate() {
        for (w, v) in weights[g as usize].iter_mut().zip(render_weights[r]) {
            *w += v;
        }
        counts[g as usize] += 1;
    }
    for (w, &c) in weights.iter_mut().zip(&counts) {
        let s: f32 = w.iter().sum();
        if c == 0 || s <= 0.0 {
            return Err("a vertex has no skin weight".into());
        }
        w.iter_mut().for_each(|v| *v /= s);
    }
    for p in 0..NUM_PARTS {
        if !weights.iter().any(|w| w[p] > 0.5) {
            return Err(format!(
                "not a hand: no vertex is mainly skinned to part {}",
                crate::skeleton::topology::PART_NAMES[p]
            ));
        }
    }
    Ok(weights)
}

/// The fingertips (`kp`'s tip keypoints): where each distal bone's axis leaves the mesh, cast
/// from the DIP joint towards the tip joint where the skin has one.
fn cast_tips(
    geometry: &TriMesh,
    kp: &mut [Option<Vec3>; NUM_KEYPOINTS],
    tip_joint: &[Option<Vec3>; 5],
) -> Result<(), String> {
    for f in Finger::ALL {
        let dip = kp[f.keypoint(2)].unwrap_or_default();
        let pip = kp[f.keypoint(1)].unwrap_or_default();
        let toward = tip_joint[f.index()].unwrap_or(dip + (dip - pip));
        let dir = (toward - dip)
            .try_normalize()
            .ok_or_else(|| format!("not a hand: the {} distal bone has zero length", f.name()))?;
        let t = geometry.ray_cast(dip, dir).ok_or_else(|| {
            format!(
                "not a hand: the {} finger's distal axis never leaves the mesh",
                f.name()
            )
        })?;
        kp[f.keypoint(3)] = Some(dip + dir * t);
    }
    Ok(())
}

fn is_tip(i: usize) -> bool {
    i > 0 && i.is_multiple_of(4)
}

/// Loads the GLB blob and any base64 data-URI buffers.
fn load_buffers(gltf: &gltf::Gltf) -> Result<Vec<Vec<u8>>, String> {
    let mut out = Vec::new();
    for b in gltf.document.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => gltf
                .blob
                .clone()
                .ok_or_else(|| "buffer refers to a missing GLB binary chunk".to_string())?,
            gltf::buffer::Source::Uri(uri) => {
                let Some(rest) = uri.strip_prefix("data:") else {
                    return Err(format!(
                        "external buffer {uri:?} is not supported: use a .glb or embedded buffers"
                    ));
                };
                let b64 = rest
                    .split_once(";base64,")
                    .ok_or_else(|| "data URI is not base64".to_string())?
                    .1;
                use base64::Engine;
                base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .map_err(|e| format!("bad base64 buffer: {e}"))?
            }
        };
        if data.len() < b.length() {
            return Err(format!(
                "buffer {} holds {} bytes but declares {}",
                b.index(),
                data.len(),
                b.length()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// Checks that every accessor index of every mesh primitive (attributes, indices, morph
/// targets) exists, which the gltf crate's validation assumes.
fn check_indices(root: &gltf::json::Root) -> Result<(), String> {
    let n = root.accessors.len();
    let ok = |i: &gltf::json::Index<gltf::json::Accessor>| i.value() < n;
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (k, p) in mesh.primitives.iter().enumerate() {
            let targets = p.targets.iter().flatten().flat_map(|t| {
                [
                    t.positions.as_ref(),
                    t.normals.as_ref(),
                    t.tangents.as_ref(),
                ]
            });
            let bad = p.attributes.values().any(|i| !ok(i))
                || p.indices.as_ref().is_some_and(|i| !ok(i))
                || targets.flatten().any(|i| !ok(i));
            if bad {
                return Err(format!(
                    "mesh {m} primitive {k} refers to an accessor that does not exist ({n} exist)"
                ));
            }
        }
    }
    Ok(())
}

/// Checks that an accessor has the component type and shape glTF allows where we read it (the
/// `gltf` crate's readers assume so, and panic otherwise) and that its data lies inside its
/// buffer view and buffer.
fn check_accessor(
    what: &str,
    a: &gltf::Accessor,
    types: &[gltf::accessor::DataType],
    dims: gltf::accessor::Dimensions,
    buffers: &[Vec<u8>],
) -> Result<(), String> {
    if !types.contains(&a.data_type()) || a.dimensions() != dims {
        return Err(format!(
            "{what} has {:?} {:?} components (expected {dims:?} of {types:?})",
            a.dimensions(),
            a.data_type(),
        ));
    }
    if a.sparse().is_some() {
        return Err(format!("{what} is a sparse accessor (not supported)"));
    }
    if let Some(view) = a.view() {
        let elem = a.size();
        let stride = view.stride().unwrap_or(elem).max(elem);
        let need = match a.count() {
            0 => 0,
            n => a
                .offset()
                .saturating_add((n - 1).saturating_mul(stride))
                .saturating_add(elem),
        };
        if need > view.length() {
            return Err(format!("{what} reads past the end of its buffer view"));
        }
        let have = buffers.get(view.buffer().index()).map_or(0, Vec::len);
        if view.offset().saturating_add(view.length()) > have {
            return Err(format!("{what}'s buffer view lies outside its buffer"));
        }
    }
    Ok(())
}

/// [`check_accessor`] for every attribute of a primitive that we read.
fn check_accessors(prim: &gltf::Primitive, buffers: &[Vec<u8>]) -> Result<(), String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::mesh::Semantic as S;
    for (semantic, a) in prim.attributes() {
        let (what, types, dims): (&str, &[T], D) = match semantic {
            S::Positions => ("POSITION", &[T::F32], D::Vec3),
            S::Normals => ("NORMAL", &[T::F32], D::Vec3),
            S::TexCoords(0) => ("TEXCOORD_0", &[T::F32, T::U8, T::U16], D::Vec2),
            S::Joints(0) => ("JOINTS_0", &[T::U8, T::U16], D::Vec4),
            S::Weights(0) => ("WEIGHTS_0", &[T::F32, T::U8, T::U16], D::Vec4),
            _ => continue,
        };
        check_accessor(what, &a, types, dims, buffers)?;
    }
    if let Some(a) = prim.indices() {
        check_accessor(
            "the indices",
            &a,
            &[T::U8, T::U16, T::U32],
            D::Scalar,
            buffers,
        )?;
    }
    Ok(())
}

/// Reads and concatenates the mesh's triangle primitives, mapping joint weights to parts.
/// Positions and normals are mirrored into right-hand space (with the winding flipped).
fn read_mesh(
    mesh: &gltf::Mesh,
    buffers: &[Vec<u8>],
    roles: &[Option<JointRole>],
    hand: Hand,
) -> Result<(RenderMesh, Vec<PartWeights>), String> {
    let mut out = RenderMesh::default();
    let mut weights: Vec<PartWeights> = Vec::new();
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());
    for prim in mesh.primitives() {
        if prim.mode() != gltf::mesh::Mode::Triangles {
            return Err(format!("primitive {} is not a triangle list", prim.index()));
        }
        check_accessors(&prim, buffers)?;
        let r = prim.reader(get);
        let base = out.positions.len() as u32;
        let pos: Vec<Vec3> = r
            .read_positions()
            .ok_or("a primitive has no POSITION")?
            .map(|p| hand.mirror_point(Vec3::from(p)))
            .collect();
        let n = pos.len();
        if pos.iter().any(|p| !p.is_finite()) {
            return Err("non-finite vertex position".into());
        }
        let normals: Vec<Vec3> = match r.read_normals() {
            Some(it) => it.map(|v| hand.mirror_point(Vec3::from(v))).collect(),
            None => vec![Vec3::ZERO; n],
        };
        let uvs: Vec<Vec2> = match r.read_tex_coords(0) {
            Some(t) => t.into_f32().map(Vec2::from).collect(),
            None => vec![Vec2::ZERO; n],
        };
        let joints: Vec<[u16; 4]> = r
            .read_joints(0)
            .ok_or("the mesh has no JOINTS_0 skin attribute")?
            .into_u16()
            .collect();
        let wts: Vec<[f32; 4]> = r
            .read_weights(0)
            .ok_or("the mesh has no WEIGHTS_0 skin attribute")?
            .into_f32()
            .collect();
        if normals.len() != n || uvs.len() != n || joints.len() != n || wts.len() != n {
            return Err("vertex attributes have different counts".into());
        }
        for (j, w) in joints.iter().zip(&wts) {
            let mut pw = [0.0f32; NUM_PARTS];
            for k in 0..4 {
                let role = roles
                    .get(j[k] as usize)
                    .ok_or_else(|| format!("JOINTS_0 refers to joint {} beyond the skin", j[k]))?;
                if !w[k].is_finite() || w[k] < 0.0 {
                    return Err("invalid skin weight".into());
                }
                // Joints outside the hand (a forearm, say) count as palm.
                pw[role.map_or(0, JointRole::part)] += w[k];
            }
            weights.push(pw);
        }
        let idx: Vec<u32> = match r.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if !idx.len().is_multiple_of(3) {
            return Err("index count is not a multiple of 3".into());
        }
        for t in idx.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= n) {
                return Err("a triangle index is out of range".into());
            }
            let tri = [t[0] + base, t[1] + base, t[2] + base];
            out.triangles.push(if hand.flips_winding() {
                [tri[0], tri[2], tri[1]]
            } else {
                tri
            });
        }
        out.positions.extend(pos);
        out.normals.extend(normals);
        out.uvs.extend(uvs);
    }
    if out.triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    // Fill in missing normals from the geometry.
    if out.normals.iter().any(|n| n.length_squared() < 0.5) {
        out.normals = crate::geometry::vertex_normals(&out.positions, &out.triangles);
    }
    Ok((out, weights))
}
