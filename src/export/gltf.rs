//! glTF 2.0 encoding with the `gltf-json` crate: one buffer holding positions, normals, UVs,
//! (joints, weights, inverse bind matrices,) indices and the texture; a PBR material whose base
//! colour is the texture when one is given.

use std::collections::BTreeMap;

use base64::Engine;
use glam::{Affine3A, Mat4, Quat};
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::anim::JointAnimation;
use super::buffer::{BufferBuilder, accessor};
use super::skin::ExportSkin;
use super::{ExportError, ExportMesh, Texture};

fn trs(node: &mut json::Node, local: Affine3A) {
    let (scale, rotation, translation) = local.to_scale_rotation_translation();
    let _ = scale; // Joint transforms are rigid: the scale is 1 up to rounding.
    let q: Quat = rotation.normalize();
    node.rotation = Some(json::scene::UnitQuaternion(q.to_array()));
    node.translation = Some(translation.to_array());
}

/// Encodes the export as GLB bytes (`binary`) or as a self-contained `.gltf` JSON.
pub fn encode(export: &ExportMesh, binary: bool) -> Result<Vec<u8>, ExportError> {
    encode_animated(export, None, binary)
}

/// The default skin material: a matte base colour, or the texture when one is given.
pub(super) fn skin_material() -> json::Material {
    let mut material = json::Material {
        name: Some("skin".into()),
        ..Default::default()
    };
    material.pbr_metallic_roughness.base_color_factor =
        json::material::PbrBaseColorFactor([0.87, 0.72, 0.63, 1.0]);
    material.pbr_metallic_roughness.metallic_factor = json::material::StrengthFactor(0.0);
    material.pbr_metallic_roughness.roughness_factor = json::material::StrengthFactor(0.6);
    material
}

/// Like [`encode`], with an animation of the skin's joints (ignored without a skin).
pub fn encode_animated(
    export: &ExportMesh,
    animation: Option<&JointAnimation>,
    binary: bool,
) -> Result<Vec<u8>, ExportError> {
    encode_scene(&[(export, animation, "hand")], binary)
}

/// Encodes several hands in one scene (e.g. a left and a right one): per hand a mesh, its
/// material, and with a skin its own joints, each named `name`; the hands' joint animations
/// are one glTF animation, `clip`.
pub fn encode_scene(
    hands: &[(&ExportMesh, Option<&JointAnimation>, &str)],
    binary: bool,
) -> Result<Vec<u8>, ExportError> {
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("phrit {}", env!("CARGO_PKG_VERSION"))),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut buf = BufferBuilder {
        data: Vec::new(),
        views: Vec::new(),
    };
    let mut scene_nodes = Vec::new();
    for (export, animation, name) in hands {
        scene_nodes.extend(add_hand(
            &mut root, &mut buf, export, *animation, name, binary,
        )?);
    }
    merge_animations(&mut root);
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("phrit".into()),
        nodes: scene_nodes,
    });
    root.scene = Some(scene);

    while !buf.data.len().is_multiple_of(4) {
        buf.data.push(0);
    }
    root.buffer_views = buf.views;
    let bin = buf.data;
    root.buffers = vec![json::Buffer {
        byte_length: USize64::from(bin.len()),
        name: None,
        uri: (!binary).then(|| {
            format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&bin)
            )
        }),
        extensions: None,
        extras: Default::default(),
    }];

    let to_err = |e: json::Error| ExportError::BadMesh(format!("glTF serialisation failed: {e}"));
    if binary {
        let json_bytes = root.to_vec().map_err(to_err)?;
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length: 0, // Computed by the writer.
            },
            json: json_bytes.into(),
            bin: Some(bin.into()),
        };
        glb.to_vec()
            .map_err(|e| ExportError::BadMesh(format!("GLB encoding failed: {e}")))
    } else {
        root.to_vec_pretty().map_err(to_err)
    }
}

/// Joins the hands' animations into one `clip` (their samplers and channels side by side), so
/// that viewers which play one animation at a time play every hand together.
fn merge_animations(root: &mut json::Root) {
    let mut all = std::mem::take(&mut root.animations).into_iter();
    let Some(mut merged) = all.next() else {
        return;
    };
    for a in all {
        let offset = merged.samplers.len() as u32;
        merged.samplers.extend(a.samplers);
        merged.channels.extend(a.channels.into_iter().map(|mut c| {
            c.sampler = json::Index::new(c.sampler.value() as u32 + offset);
            c
        }));
    }
    root.animations = vec![merged];
}

/// Adds one hand (mesh, material, skin and animation) to `root` and `buf`; returns its scene
/// nodes.
fn add_hand(
    root: &mut json::Root,
    buf: &mut BufferBuilder,
    export: &ExportMesh,
    animation: Option<&JointAnimation>,
    name: &str,
    binary: bool,
) -> Result<Vec<json::Index<json::Node>>, ExportError> {
    use json::accessor::{ComponentType as C, Type as T};
    let m = export.mesh;
    let n = m.positions.len();
    let target = Some(json::buffer::Target::ArrayBuffer);

    let lo = m
        .positions
        .iter()
        .fold(glam::Vec3::INFINITY, |a, &p| a.min(p));
    let hi = m
        .positions
        .iter()
        .fold(glam::Vec3::NEG_INFINITY, |a, &p| a.max(p));
    let v = buf.push(bytemuck::cast_slice(&m.positions), target);
    let pos = root.push(accessor(
        v,
        n,
        C::F32,
        T::Vec3,
        Some((lo.to_array().into(), hi.to_array().into())),
    ));
    // Unit normals are required; an isolated vertex without one gets +z.
    let normals: Vec<glam::Vec3> = m
        .normals
        .iter()
        .map(|v| v.try_normalize().unwrap_or(glam::Vec3::Z))
        .collect();
    let v = buf.push(bytemuck::cast_slice(&normals), target);
    let nrm = root.push(accessor(v, n, C::F32, T::Vec3, None));

    let mut attributes = BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), pos);
    attributes.insert(Valid(json::mesh::Semantic::Normals), nrm);
    if !m.uvs.is_empty() {
        let v = buf.push(bytemuck::cast_slice(&m.uvs), target);
        let uv = root.push(accessor(v, n, C::F32, T::Vec2, None));
        attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), uv);
    }

    let mut ibm_accessor = None;
    if let Some(skin) = export.skin {
        let v = buf.push(bytemuck::cast_slice(&skin.joints), target);
        let j = root.push(accessor(v, n, C::U16, T::Vec4, None));
        let v = buf.push(bytemuck::cast_slice(&skin.weights), target);
        let w = root.push(accessor(v, n, C::F32, T::Vec4, None));
        attributes.insert(Valid(json::mesh::Semantic::Joints(0)), j);
        attributes.insert(Valid(json::mesh::Semantic::Weights(0)), w);
        let ibms: Vec<[f32; 16]> = skin
            .world_from_joint
            .iter()
            .map(|a| Mat4::from(a.inverse()).to_cols_array())
            .collect();
        let v = buf.push(bytemuck::cast_slice(&ibms), None);
        ibm_accessor = Some(root.push(accessor(v, ibms.len(), C::F32, T::Mat4, None)));
    }

    let indices: Vec<u32> = m.triangles.iter().flatten().copied().collect();
    let v = buf.push(
        bytemuck::cast_slice(&indices),
        Some(json::buffer::Target::ElementArrayBuffer),
    );
    let idx = root.push(accessor(v, indices.len(), C::U32, T::Scalar, None));

    let material = match export.texture {
        Some(tex) => textured_material(root, buf, tex, binary),
        None => skin_material(),
    };
    let material = root.push(material);

    let mesh = root.push(json::Mesh {
        name: Some(name.into()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(idx),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
        extensions: None,
        extras: Default::default(),
    });

    let mut scene_nodes = Vec::new();
    let mut mesh_node = json::Node {
        name: Some(name.into()),
        mesh: Some(mesh),
        ..Default::default()
    };
    if let (Some(skin), Some(ibm)) = (export.skin, ibm_accessor) {
        let (skin_index, first, root_joint) = add_joints(root, skin, ibm, name);
        mesh_node.skin = Some(skin_index);
        scene_nodes.push(json::Index::new(first + root_joint as u32));
        if let Some(anim) = animation {
            let animation = super::anim::channels(root, buf, skin, anim, first)?;
            root.push(animation);
        }
    }
    let mesh_node = root.push(mesh_node);
    scene_nodes.insert(0, mesh_node);
    Ok(scene_nodes)
}

/// The skin material with `tex` as its base colour: the image embedded in `buf` (GLB) or as a
/// data URI, its sampler and texture pushed onto `root`.
fn textured_material(
    root: &mut json::Root,
    buf: &mut BufferBuilder,
    tex: &Texture,
    binary: bool,
) -> json::Material {
    let mut material = skin_material();
    let image = if binary {
        let view = buf.push(&tex.bytes, None);
        json::Image {
            buffer_view: Some(view),
            mime_type: Some(json::image::MimeType(tex.mime().into())),
            name: Some("albedo".into()),
            uri: None,
            extensions: None,
            extras: Default::default(),
        }
    } else {
        json::Image {
            buffer_view: None,
            mime_type: None,
            name: Some("albedo".into()),
            uri: Some(format!(
                "data:{};base64,{}",
                tex.mime(),
                base64::engine::general_purpose::STANDARD.encode(&tex.bytes)
            )),
            extensions: None,
            extras: Default::default(),
        }
    };
    let image = root.push(image);
    let sampler = root.push(json::texture::Sampler {
        mag_filter: Some(Valid(json::texture::MagFilter::Linear)),
        min_filter: Some(Valid(json::texture::MinFilter::LinearMipmapLinear)),
        ..Default::default()
    });
    let texture = root.push(json::Texture {
        name: Some("albedo".into()),
        sampler: Some(sampler),
        source: image,
        extensions: None,
        extras: Default::default(),
    });
    material.pbr_metallic_roughness.base_color_factor =
        json::material::PbrBaseColorFactor([1.0; 4]);
    material.pbr_metallic_roughness.base_color_texture = Some(json::texture::Info {
        index: texture,
        tex_coord: 0,
        extensions: None,
        extras: Default::default(),
    });

    material
}

/// Pushes `skin`'s joint nodes (joint k is node `first + k`) and the skin over them; returns
/// the skin, `first` and the root joint.
fn add_joints(
    root: &mut json::Root,
    skin: &ExportSkin,
    ibm: json::Index<json::Accessor>,
    name: &str,
) -> (json::Index<json::Skin>, u32, usize) {
    // Joint nodes first, so that joint k is node `first + k`.
    let first = root.nodes.len() as u32;
    for (k, name) in skin.names.iter().enumerate() {
        let local = super::skin::parent_from_joint(&skin.world_from_joint, &skin.parents, k);
        let mut node = json::Node {
            name: Some(name.clone()),
            ..Default::default()
        };
        trs(&mut node, local);
        root.push(node);
    }
    for k in 0..skin.names.len() {
        let children: Vec<json::Index<json::Node>> = (0..skin.names.len())
            .filter(|&c| skin.parents[c] == Some(k))
            .map(|c| json::Index::new(first + c as u32))
            .collect();
        if !children.is_empty() {
            root.nodes[first as usize + k].children = Some(children);
        }
    }
    let joints: Vec<json::Index<json::Node>> = (0..skin.names.len())
        .map(|k| json::Index::new(first + k as u32))
        .collect();
    let root_joint = (0..skin.names.len())
        .find(|&k| skin.parents[k].is_none())
        .unwrap_or(0);
    let skin_index = root.push(json::Skin {
        extensions: None,
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm),
        joints,
        name: Some(format!("{name}-skeleton")),
        skeleton: Some(json::Index::new(first + root_joint as u32)),
    });
    (skin_index, first, root_joint)
}
