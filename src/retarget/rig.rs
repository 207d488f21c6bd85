//! A character's rig as read from its own glTF, GLB or VRM file: the node tree with each node's
//! rest transform, the file's JSON kept whole (so that writing it back changes only what the
//! retargeter adds) and its binary chunk, and a VRM humanoid table when the file has one.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use serde_json::Value;

use super::RetargetError;

/// Largest rig file read (512 MiB).
pub const MAX_RIG_BYTES: u64 = 512 << 20;

/// How the file is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// Binary glTF (`.glb`, `.vrm`): a JSON chunk and an optional binary chunk.
    Glb,
    /// JSON glTF (`.gltf`), its buffers in data URIs or files beside it.
    Json,
}

/// One node of the rig, with its rest transform.
#[derive(Clone, Debug)]
pub struct RigNode {
    /// The node's name (`node N` when the file gives none).
    pub name: String,
    /// Its parent node.
    pub parent: Option<usize>,
    /// Rest translation, in the parent's space.
    pub translation: Vec3,
    /// Rest rotation, in the parent's space.
    pub rotation: Quat,
    /// Rest scale.
    pub scale: Vec3,
    /// Whether the file gives the node a `matrix` (which an animated node may not keep).
    pub has_matrix: bool,
}

impl RigNode {
    /// The rest transform `parent_from_node`.
    pub fn local(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// The VRM humanoid table: humanoid bone names (`leftIndexProximal`, ...) to nodes.
#[derive(Clone, Debug)]
pub struct Humanoid {
    /// `VRMC_vrm` (VRM 1.0) or `VRM` (VRM 0.x).
    pub version: VrmVersion,
    /// Bone name to node index.
    pub bones: BTreeMap<String, usize>,
}

/// Which VRM a humanoid table is from; the thumb's bones are named differently.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VrmVersion {
    /// VRM 0.x (`extensions.VRM`): thumb `Proximal`, `Intermediate`, `Distal`.
    V0,
    /// VRM 1.0 (`extensions.VRMC_vrm`): thumb `Metacarpal`, `Proximal`, `Distal`.
    V1,
}

/// A rig: a glTF document's nodes and the document itself.
#[derive(Clone, Debug)]
pub struct Rig {
    /// The file, for messages.
    pub name: String,
    /// How the file is stored.
    pub container: Container,
    /// The document's JSON, as read.
    pub json: Value,
    /// The GLB binary chunk.
    pub bin: Option<Vec<u8>>,
    /// The nodes, in the file's order.
    pub nodes: Vec<RigNode>,
    /// The VRM humanoid table, if the file has one.
    pub humanoid: Option<Humanoid>,
}

impl Rig {
    /// Reads a rig from a `.glb`, `.vrm` or `.gltf` file.
    pub fn open(path: &Path) -> Result<Rig, RetargetError> {
        let name = path.display().to_string();
        let io = |source| RetargetError::File(crate::files::FileError::io(&name, source));
        let size = std::fs::metadata(path).map_err(io)?.len();
        if size > MAX_RIG_BYTES {
            return Err(RetargetError::invalid(
                &name,
                format!("{size} bytes, more than the {MAX_RIG_BYTES} a rig may have"),
            ));
        }
        let bytes = std::fs::read(path).map_err(io)?;
        Rig::from_bytes(&bytes, &name)
    }

    /// Reads a rig from a file's bytes (GLB when they start with `glTF`, else JSON); `name`
    /// labels errors.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Rig, RetargetError> {
        let bad = |m: String| RetargetError::invalid(name, m);
        let (container, json, bin) = if bytes.starts_with(b"glTF") {
            let glb = gltf::Glb::from_slice(bytes).map_err(|e| bad(format!("not a GLB: {e}")))?;
            let json: Value = serde_json::from_slice(&glb.json)
                .map_err(|e| bad(format!("its JSON chunk: {e}")))?;
            (Container::Glb, json, glb.bin.map(|b| b.into_owned()))
        } else {
            let json: Value =
                serde_json::from_slice(bytes).map_err(|e| bad(format!("not glTF JSON: {e}")))?;
            (Container::Json, json, None)
        };
        if !json.is_object() || json.get("asset").is_none() {
            return Err(bad("not a glTF document (no \"asset\")".into()));
        }
        let nodes = read_nodes(&json).map_err(bad)?;
        let humanoid = read_humanoid(&json, nodes.len()).map_err(bad)?;
        Ok(Rig {
            name: name.to_string(),
            container,
            json,
            bin,
            nodes,
            humanoid,
        })
    }

    /// Every node's rest transform `world_from_node` (the scene's space).
    pub fn rest_world(&self) -> Vec<Mat4> {
        self.world(|i| self.nodes[i].local())
    }

    /// Every node's transform `world_from_node` with the local transforms `local(i)`.
    pub fn world(&self, local: impl Fn(usize) -> Mat4) -> Vec<Mat4> {
        let mut world: Vec<Option<Mat4>> = vec![None; self.nodes.len()];
        for i in 0..self.nodes.len() {
            self.resolve(i, &local, &mut world);
        }
        world
            .into_iter()
            .map(|m| m.unwrap_or(Mat4::IDENTITY))
            .collect()
    }

    fn resolve(
        &self,
        i: usize,
        local: &impl Fn(usize) -> Mat4,
        world: &mut [Option<Mat4>],
    ) -> Mat4 {
        // The tree was checked acyclic when read, so the chain of parents ends.
        let mut chain = vec![i];
        let mut at = i;
        while world[at].is_none() {
            match self.nodes[at].parent {
                Some(p) if world[p].is_none() => {
                    chain.push(p);
                    at = p;
                }
                _ => break,
            }
        }
        for &n in chain.iter().rev() {
            if world[n].is_none() {
                let parent = self.nodes[n]
                    .parent
                    .and_then(|p| world[p])
                    .unwrap_or(Mat4::IDENTITY);
                world[n] = Some(parent * local(n));
            }
        }
        world[i].unwrap_or(Mat4::IDENTITY)
    }

    /// Whether `a` is `b` or one of its ancestors.
    pub fn is_ancestor(&self, a: usize, b: usize) -> bool {
        let mut at = Some(b);
        while let Some(n) = at {
            if n == a {
                return true;
            }
            at = self.nodes[n].parent;
        }
        false
    }

    /// The path of nodes from the root down to `n` (both included).
    pub fn path_to(&self, n: usize) -> Vec<usize> {
        let mut path = vec![n];
        let mut at = n;
        while let Some(p) = self.nodes[at].parent {
            path.push(p);
            at = p;
        }
        path.reverse();
        path
    }

    /// The children of node `n`, in the file's order.
    pub fn children(&self, n: usize) -> Vec<usize> {
        (0..self.nodes.len())
            .filter(|&c| self.nodes[c].parent == Some(n))
            .collect()
    }

    /// How many animations the file already holds.
    pub fn animation_count(&self) -> usize {
        self.json
            .get("animations")
            .and_then(|a| a.as_array())
            .map_or(0, Vec::len)
    }

    /// The node named `name`, if exactly one is.
    pub fn node_named(&self, name: &str) -> Option<usize> {
        let mut found = self
            .nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.name == name);
        let first = found.next()?.0;
        found.next().is_none().then_some(first)
    }
}

fn floats<const N: usize>(v: &Value, what: &str, node: usize) -> Result<[f32; N], String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == N)
        .ok_or_else(|| format!("node {node}: \"{what}\" must be {N} numbers"))?;
    let mut out = [0.0f32; N];
    for (o, x) in out.iter_mut().zip(a) {
        let x = x
            .as_f64()
            .ok_or_else(|| format!("node {node}: \"{what}\" must be {N} numbers"))?;
        if !x.is_finite() {
            return Err(format!("node {node}: \"{what}\" is not finite"));
        }
        *o = x as f32;
    }
    Ok(out)
}

fn read_nodes(json: &Value) -> Result<Vec<RigNode>, String> {
    let Some(list) = json.get("nodes") else {
        return Ok(Vec::new());
    };
    let list = list.as_array().ok_or("\"nodes\" must be a list")?;
    let mut nodes = Vec::with_capacity(list.len());
    for (i, n) in list.iter().enumerate() {
        let name = n
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("node {i}"), str::to_string);
        let (mut translation, mut rotation, mut scale) = (Vec3::ZERO, Quat::IDENTITY, Vec3::ONE);
        let has_matrix = n.get("matrix").is_some();
        if let Some(m) = n.get("matrix") {
            let m = Mat4::from_cols_array(&floats::<16>(m, "matrix", i)?);
            let (s, r, t) = m.to_scale_rotation_translation();
            (translation, rotation, scale) = (t, r.normalize(), s);
        }
        if let Some(t) = n.get("translation") {
            translation = Vec3::from_array(floats::<3>(t, "translation", i)?);
        }
        if let Some(r) = n.get("rotation") {
            let q = Quat::from_array(floats::<4>(r, "rotation", i)?);
            if q.length_squared() < 1e-12 {
                return Err(format!("node {i}: \"rotation\" is a zero quaternion"));
            }
            rotation = q.normalize();
        }
        if let Some(s) = n.get("scale") {
            scale = Vec3::from_array(floats::<3>(s, "scale", i)?);
        }
        nodes.push(RigNode {
            name,
            parent: None,
            translation,
            rotation,
            scale,
            has_matrix,
        });
    }
    for (i, n) in list.iter().enumerate() {
        let Some(children) = n.get("children") else {
            continue;
        };
        let children = children
            .as_array()
            .ok_or_else(|| format!("node {i}: \"children\" must be a list"))?;
        for c in children {
            let c = c
                .as_u64()
                .map(|c| c as usize)
                .filter(|&c| c < nodes.len())
                .ok_or_else(|| format!("node {i}: child {c} is not a node"))?;
            if nodes[c].parent.is_some() || c == i {
                return Err(format!("node {c} has two parents (or is its own child)"));
            }
            nodes[c].parent = Some(i);
        }
    }
    // One parent each; a cycle would leave a chain that never reaches a root.
    for start in 0..nodes.len() {
        let mut at = start;
        for _ in 0..=nodes.len() {
            match nodes[at].parent {
                Some(p) => at = p,
                None => break,
            }
        }
        if nodes[at].parent.is_some() {
            return Err(format!("the node tree has a cycle through node {start}"));
        }
    }
    Ok(nodes)
}

fn read_humanoid(json: &Value, node_count: usize) -> Result<Option<Humanoid>, String> {
    let ext = json.get("extensions");
    let node = |v: &Value, bone: &str| -> Result<usize, String> {
        v.as_u64()
            .map(|n| n as usize)
            .filter(|&n| n < node_count)
            .ok_or_else(|| format!("VRM humanoid bone {bone:?}: node {v} is not a node"))
    };
    if let Some(bones) = ext
        .and_then(|e| e.get("VRMC_vrm"))
        .and_then(|v| v.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
        .and_then(Value::as_object)
    {
        let mut out = BTreeMap::new();
        for (bone, v) in bones {
            if let Some(n) = v.get("node") {
                out.insert(bone.clone(), node(n, bone)?);
            }
        }
        return Ok(Some(Humanoid {
            version: VrmVersion::V1,
            bones: out,
        }));
    }
    if let Some(bones) = ext
        .and_then(|e| e.get("VRM"))
        .and_then(|v| v.get("humanoid"))
        .and_then(|h| h.get("humanBones"))
        .and_then(Value::as_array)
    {
        let mut out = BTreeMap::new();
        for b in bones {
            if let (Some(bone), Some(n)) = (b.get("bone").and_then(Value::as_str), b.get("node")) {
                out.insert(bone.to_string(), node(n, bone)?);
            }
        }
        return Ok(Some(Humanoid {
            version: VrmVersion::V0,
            bones: out,
        }));
    }
    Ok(None)
}
