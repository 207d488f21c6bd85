//! Writing a retargeted clip: the character's own file with one animation added (every other
//! part of it as it was), and BVH with the rig's bone names.
//!
//! The animation's data goes at the end of the GLB's binary chunk (its first buffer), or, for
//! JSON glTF and GLBs whose first buffer is a file, into a new buffer in a data URI. A driven
//! node that the file gave a `matrix` gets the same transform as translation, rotation and
//! scale instead, because glTF forbids animating a node with a matrix.

use std::path::Path;

use base64::Engine as _;
use glam::{EulerRot, Quat, Vec3};
use serde_json::{Value, json};

use super::RetargetError;
use super::map::BoneMap;
use super::rig::{Container, Rig};
use super::solve::{NodeTrack, world_rotations};
use crate::export::bvh::{BvhJoint, encode_hierarchy};

/// The animation's name in the written file.
pub const ANIMATION_NAME: &str = "phrit retarget";

fn push(json: &mut Value, key: &str, item: Value) -> usize {
    let list = json
        .as_object_mut()
        .map(|o| o.entry(key).or_insert_with(|| json!([])));
    match list.and_then(Value::as_array_mut) {
        Some(a) => {
            a.push(item);
            a.len() - 1
        }
        None => 0,
    }
}

/// The file's bytes with `tracks` (sampled at `times`, seconds) added as one animation.
pub fn with_animation(
    rig: &Rig,
    tracks: &[NodeTrack],
    times: &[f32],
) -> Result<Vec<u8>, RetargetError> {
    let mut json = rig.json.clone();
    if json.get("nodes").and_then(Value::as_array).is_none() {
        return Err(RetargetError::invalid(&rig.name, "the file has no nodes"));
    }
    // The data: times, then each track's rotations.
    let mut data: Vec<u8> = Vec::new();
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    let mut add = |values: &[f32], data: &mut Vec<u8>| {
        while !data.len().is_multiple_of(4) {
            data.push(0);
        }
        let start = data.len();
        for v in values {
            data.extend_from_slice(&v.to_le_bytes());
        }
        ranges.push((start, data.len() - start));
    };
    // Per channel: its node, path, output type; data in the same order after the times.
    let mut channels_of: Vec<(usize, &str, &str)> = Vec::new();
    add(times, &mut data);
    for t in tracks {
        let flat: Vec<f32> = t.rotations.iter().flat_map(|q| q.to_array()).collect();
        add(&flat, &mut data);
        channels_of.push((t.node, "rotation", "VEC4"));
        if let Some(tr) = &t.translations {
            let flat: Vec<f32> = tr.iter().flat_map(|v| v.to_array()).collect();
            add(&flat, &mut data);
            channels_of.push((t.node, "translation", "VEC3"));
        }
    }
    // Where it goes: the GLB chunk (buffer 0 without a URI), else a new data-URI buffer.
    let mut bin = rig.bin.clone();
    let glb_buffer = rig.container == Container::Glb
        && json
            .get("buffers")
            .and_then(Value::as_array)
            .is_none_or(|b| b.first().is_some_and(|b| b.get("uri").is_none()));
    let (buffer, base) = if glb_buffer {
        let chunk = bin.get_or_insert_with(Vec::new);
        while !chunk.len().is_multiple_of(4) {
            chunk.push(0);
        }
        let base = chunk.len();
        chunk.extend_from_slice(&data);
        let length = chunk.len();
        if json
            .get("buffers")
            .and_then(Value::as_array)
            .is_none_or(Vec::is_empty)
        {
            push(&mut json, "buffers", json!({ "byteLength": length }));
        } else {
            json["buffers"][0]["byteLength"] = json!(length);
        }
        (0, base)
    } else {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&data)
        );
        let b = push(
            &mut json,
            "buffers",
            json!({ "byteLength": data.len(), "uri": uri }),
        );
        (b, 0)
    };
    let mut accessors = Vec::new();
    for (k, &(start, len)) in ranges.iter().enumerate() {
        let view = push(
            &mut json,
            "bufferViews",
            json!({ "buffer": buffer, "byteOffset": base + start, "byteLength": len }),
        );
        let accessor = if k == 0 {
            let (lo, hi) = (times[0], times[times.len() - 1]);
            json!({ "bufferView": view, "componentType": 5126, "count": times.len(),
                    "type": "SCALAR", "min": [lo], "max": [hi] })
        } else {
            json!({ "bufferView": view, "componentType": 5126, "count": times.len(),
                    "type": channels_of[k - 1].2 })
        };
        accessors.push(push(&mut json, "accessors", accessor));
    }
    let samplers: Vec<Value> = (0..channels_of.len())
        .map(|k| json!({ "input": accessors[0], "output": accessors[k + 1], "interpolation": "LINEAR" }))
        .collect();
    let channels: Vec<Value> = channels_of
        .iter()
        .enumerate()
        .map(|(k, (node, path, _))| json!({ "sampler": k, "target": { "node": node, "path": path } }))
        .collect();
    push(
        &mut json,
        "animations",
        json!({ "name": ANIMATION_NAME, "samplers": samplers, "channels": channels }),
    );
    for t in tracks {
        let n = &rig.nodes[t.node];
        if n.has_matrix
            && let Some(node) = json["nodes"][t.node].as_object_mut()
        {
            node.remove("matrix");
            node.insert("translation".into(), json!(n.translation.to_array()));
            node.insert("rotation".into(), json!(n.rotation.to_array()));
            node.insert("scale".into(), json!(n.scale.to_array()));
        }
    }
    let text = serde_json::to_vec(&json)
        .map_err(|e| RetargetError::invalid(&rig.name, format!("cannot encode its JSON: {e}")))?;
    match rig.container {
        Container::Json => Ok(text),
        Container::Glb => {
            let glb = gltf::Glb {
                header: gltf::binary::Header {
                    magic: *b"glTF",
                    version: 2,
                    length: 0,
                },
                json: std::borrow::Cow::Owned(text),
                bin: bin.map(std::borrow::Cow::Owned),
            };
            glb.to_vec()
                .map_err(|e| RetargetError::invalid(&rig.name, format!("cannot write GLB: {e}")))
        }
    }
}

/// Writes a retargeted clip: to `out` the character's file with the animation added, to
/// `bvh` BVH with its bone names (`frame_time` seconds a frame), each atomically. Returns the
/// files written.
pub fn save(
    rig: &Rig,
    map: &BoneMap,
    result: &super::Retargeted,
    out: Option<&Path>,
    bvh_path: Option<&Path>,
    frame_time: f32,
) -> Result<Vec<std::path::PathBuf>, RetargetError> {
    let io = |p: &Path| {
        let path = p.display().to_string();
        move |source| RetargetError::File(crate::files::FileError::write(&path, source))
    };
    let mut files = Vec::new();
    if let Some(p) = out {
        let bytes = with_animation(rig, &result.tracks, &result.times)?;
        crate::files::write_atomic(p, &bytes).map_err(io(p))?;
        files.push(p.to_path_buf());
    }
    if let Some(p) = bvh_path {
        let text = bvh(rig, map, &result.tracks, frame_time);
        crate::files::write_atomic(p, text.as_bytes()).map_err(io(p))?;
        files.push(p.to_path_buf());
    }
    Ok(files)
}

/// Checks that `out` can hold `rig` with its external files still found: a JSON glTF that
/// refers to files beside it must be written into the same folder.
pub fn check_destination(rig: &Rig, rig_path: &Path, out: &Path) -> Result<(), RetargetError> {
    let external = ["buffers", "images"].iter().any(|k| {
        rig.json.get(*k).and_then(Value::as_array).is_some_and(|a| {
            a.iter().any(|b| {
                b.get("uri")
                    .and_then(Value::as_str)
                    .is_some_and(|u| !u.starts_with("data:"))
            })
        })
    });
    let folder = |p: &Path| {
        let parent = p.parent().filter(|p| !p.as_os_str().is_empty());
        std::fs::canonicalize(parent.unwrap_or(Path::new("."))).ok()
    };
    if external && folder(rig_path) != folder(out) {
        return Err(RetargetError::invalid(
            &rig.name,
            format!(
                "it refers to files beside it (buffers or images by URI), so {} must be in the \
                 same folder (or convert the rig to .glb)",
                out.display()
            ),
        ));
    }
    let want = match rig.container {
        Container::Glb => ["glb", "vrm"].as_slice(),
        Container::Json => ["gltf"].as_slice(),
    };
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !want.contains(&ext.as_str()) {
        return Err(RetargetError::invalid(
            &out.display().to_string(),
            format!(
                "the rig is {}, so the output is too: use .{}",
                if rig.container == Container::Glb {
                    "binary glTF"
                } else {
                    "JSON glTF"
                },
                want.join(" or .")
            ),
        ));
    }
    Ok(())
}

/// BVH of the driven hands with the rig's bone names: the nodes from the rig's root down to
/// each hand, and every node below the hands; rest offsets in the scene's axes and units (so
/// a joint's rest rotation is the identity), rotations relative to the rest pose.
pub fn bvh(rig: &Rig, map: &BoneMap, tracks: &[NodeTrack], frame_time: f32) -> String {
    let frames = tracks.first().map_or(0, |t| t.rotations.len());
    let mut keep = vec![false; rig.nodes.len()];
    for h in &map.hands {
        for n in rig.path_to(h.wrist) {
            keep[n] = true;
        }
        for (i, k) in keep.iter_mut().enumerate() {
            if rig.is_ancestor(h.wrist, i) {
                *k = true;
            }
        }
    }
    // Several roots: keep the first one's tree (a rig has one skeleton).
    let roots: Vec<usize> = (0..rig.nodes.len())
        .filter(|&i| keep[i] && rig.nodes[i].parent.is_none())
        .collect();
    let Some(&root) = roots.first() else {
        return encode_hierarchy(&[], &[], frame_time);
    };
    let mut order = Vec::new();
    fn visit(rig: &Rig, keep: &[bool], n: usize, out: &mut Vec<usize>) {
        out.push(n);
        for c in rig.children(n) {
            if keep[c] {
                visit(rig, keep, c, out);
            }
        }
    }
    visit(rig, &keep, root, &mut order);
    let rest = rig.rest_world();
    let at = |n: usize| rest[n].transform_point3(Vec3::ZERO);
    let index_of = |n: usize| order.iter().position(|&k| k == n);
    let joints: Vec<BvhJoint> = order
        .iter()
        .map(|&n| {
            let parent = rig.nodes[n].parent.filter(|p| keep[*p]);
            let offset = parent.map_or(at(n), |p| at(n) - at(p));
            let leaf = rig.children(n).iter().all(|c| !keep[*c]);
            let moves = tracks
                .iter()
                .any(|t| t.node == n && t.translations.is_some());
            BvhJoint {
                name: rig.nodes[n].name.replace(char::is_whitespace, "_"),
                parent: parent.and_then(index_of),
                offset,
                positions: parent.is_none() || moves,
                end_site: leaf.then_some(offset * 0.5),
            }
        })
        .collect();
    // World rotations from rest, per frame: G(n) = W(n,t) W_rest(n)⁻¹; a joint's channel is
    // G(parent)⁻¹ G(n).
    let track_of = |n: usize| tracks.iter().find(|t| t.node == n);
    let rest_rot: Vec<Quat> = world_rotations(rig, |i| rig.nodes[i].rotation);
    let rows: Vec<Vec<f32>> = (0..frames)
        .map(|f| {
            let pose = |i: usize| {
                let r = &rig.nodes[i];
                let t = track_of(i);
                let rot = t.map_or(r.rotation, |t| t.rotations[f]);
                let at = t
                    .and_then(|t| t.translations.as_ref())
                    .map_or(r.translation, |v| v[f]);
                glam::Mat4::from_scale_rotation_translation(r.scale, rot, at)
            };
            let world = rig.world(pose);
            let now = world_rotations(rig, |i| pose(i).to_scale_rotation_translation().1);
            let pos = |n: usize| world[n].transform_point3(Vec3::ZERO);
            let g = |n: usize| (now[n] * rest_rot[n].inverse()).normalize();
            let mut row = Vec::new();
            for (k, &n) in order.iter().enumerate() {
                let local = match joints[k].parent {
                    Some(p) => {
                        let q = order[p];
                        if joints[k].positions {
                            row.extend((g(q).inverse() * (pos(n) - pos(q))).to_array());
                        }
                        g(q).inverse() * g(n)
                    }
                    None => {
                        row.extend(pos(n).to_array());
                        g(n)
                    }
                };
                let (z, x, y) = local.normalize().to_euler(EulerRot::ZXY);
                row.extend([z.to_degrees(), x.to_degrees(), y.to_degrees()]);
            }
            row
        })
        .collect();
    encode_hierarchy(&joints, &rows, frame_time)
}
