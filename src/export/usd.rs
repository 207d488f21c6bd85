//! USD: a hand as a UsdSkel asset (skeleton, skin binding, joint animation) or as a point
//! cache of the exact surface per frame, written as `.usda` text or packaged with its texture
//! as `.usdz`.
//!
//! Conventions, exactly:
//! - Stage: `upAxis = "Y"`, `metersPerUnit = 1` (phrit's metres), `defaultPrim = "Hand"`,
//!   `timeCodesPerSecond` the clip's frame rate, a frame's samples at `time × fps`.
//! - `/Hand` is a `SkelRoot` (an `Xform` without a skeleton) holding `Mesh` (with `normals`,
//!   `primvars:st`: glTF's UVs with v flipped, USD's origin being bottom-left) and
//!   `Materials/Skin`, a `UsdPreviewSurface` with the texture through `UsdUVTexture` (sRGB) or
//!   glTF export's base colour.
//! - With a skin: `Skeleton` with the skin's joints as paths (`wrist/thumb1/...`),
//!   `bindTransforms` the joints' world transforms in the bind pose (the exported mesh's pose),
//!   `restTransforms` the same as local transforms; the mesh's `primvars:skel:jointIndices` and
//!   `jointWeights` (4 per vertex) and an identity `geomBindTransform`. With an animation, a
//!   `SkelAnimation` of the joints' local translations and rotations per frame.
//! - A point cache: the mesh's `points` (and `normals`) time-sampled per frame, no skeleton.
//! - Matrices are written as USD stores them: rows are glam's columns (translation last).
//! - Encodings: `.usda` is the text; `.usdc` (and `.usd`) the binary crate format, the same
//!   layer re-encoded by `openusd`'s crate writer (format 0.12.0, which usd-core reads);
//!   `.usdz` an uncompressed zip whose first file is that crate layer, then the texture, each
//!   file's data 64-byte aligned, as the USDZ specification asks.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use glam::{Mat4, Vec3};

use super::skin::parent_from_joint;
use super::{AtomicFile, ExportError, ExportMesh, ExportSkin, Texture};
use crate::template::RenderMesh;

/// The surface of every frame, for a point cache.
#[derive(Clone, Debug)]
pub struct PointCache {
    /// Frame times in seconds.
    pub times: Vec<f32>,
    /// Per frame, the mesh's positions (the same vertices and triangles as the exported mesh).
    pub positions: Vec<Vec<Vec3>>,
    /// Per frame, the vertex normals.
    pub normals: Vec<Vec<Vec3>>,
}

/// What moves in a USD file.
#[derive(Clone, Copy, Debug)]
pub enum Motion<'a> {
    /// Nothing: one pose.
    Still,
    /// The skin's joints, per frame (`world_from_joint` of every joint).
    Joints(&'a super::JointAnimation),
    /// The surface itself, per frame.
    Points(&'a PointCache),
}

/// How a USD file stores its layer, from the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// `.usda`: text.
    Text,
    /// `.usdc` or `.usd`: the binary crate format.
    Crate,
    /// `.usdz`: a package holding the crate layer and its texture.
    Package,
}

impl Encoding {
    /// The encoding `path`'s extension names, or `None` when it is not a USD file.
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "usda" => Some(Self::Text),
            "usdc" | "usd" => Some(Self::Crate),
            "usdz" => Some(Self::Package),
            _ => None,
        }
    }
}

/// Whether `path` names a USD file phrit writes (`.usda`, `.usdc`, `.usd`, `.usdz`).
pub fn is_usd(path: &Path) -> bool {
    Encoding::of(path).is_some()
}

/// The binary crate encoding of a `.usda` layer (as [`encode_usda_scene`] writes it), by
/// `openusd`'s reader of the text and writer of the crate format.
pub fn encode_usdc(layer: &str) -> Result<Vec<u8>, ExportError> {
    fn bad(what: &str, e: impl std::fmt::Display) -> ExportError {
        ExportError::BadMesh(format!("usdc: cannot {what} the layer: {e:#}"))
    }
    let data = openusd::usda::parse(layer).map_err(|e| bad("read", e))?;
    let mut out = std::io::Cursor::new(Vec::with_capacity(layer.len() / 3));
    openusd::usdc::CrateWriter::write(&data, &mut out).map_err(|e| bad("encode", e))?;
    Ok(out.into_inner())
}

fn vec3s(out: &mut String, v: &[Vec3]) {
    out.push('[');
    for (i, p) in v.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(out, "({}, {}, {})", p.x, p.y, p.z);
    }
    out.push(']');
}

fn matrix(out: &mut String, m: Mat4) {
    let c = m.to_cols_array_2d();
    out.push('(');
    for (i, row) in c.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(out, "({}, {}, {}, {})", row[0], row[1], row[2], row[3]);
    }
    out.push(')');
}

fn matrices(out: &mut String, ms: &[Mat4]) {
    out.push('[');
    for (i, m) in ms.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        matrix(out, *m);
    }
    out.push(']');
}

/// A valid prim name from `s` (letters, digits, `_`; not starting with a digit).
fn identifier(s: &str) -> String {
    let mut id: String = s
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if id.is_empty() || id.starts_with(|c: char| c.is_ascii_digit()) {
        id.insert(0, '_');
    }
    id
}

/// The skin's joints as UsdSkel paths (`wrist`, `wrist/thumb1`, ...).
fn joint_paths(names: &[String], parents: &[Option<usize>]) -> Vec<String> {
    (0..names.len())
        .map(|j| {
            let mut chain = vec![identifier(&names[j])];
            let mut at = parents[j];
            while let Some(p) = at {
                chain.push(identifier(&names[p]));
                at = parents[p];
            }
            chain.reverse();
            chain.join("/")
        })
        .collect()
}

/// One hand of a USD layer: its mesh, skin and texture, its motion and its prim's name.
#[derive(Clone, Copy)]
pub struct UsdHand<'a> {
    /// The mesh, skin and texture.
    pub export: &'a ExportMesh<'a>,
    /// Its motion over the layer's frames.
    pub motion: Motion<'a>,
    /// The prim's name (`RightHand`, `LeftHand`; the one hand of a layer is `Hand`).
    pub name: &'a str,
}

/// The `.usda` text of `export` with `motion`; `texture` is the texture's file name as the
/// layer refers to it (beside it, or inside the `.usdz`).
pub fn encode_usda(
    export: &ExportMesh,
    motion: Motion,
    texture: Option<&str>,
    fps: f32,
) -> Result<String, ExportError> {
    let hand = UsdHand {
        export,
        motion,
        name: "Hand",
    };
    encode_usda_scene(&[(hand, texture)], fps)
}

/// The `.usda` text of several hands, each with the file name of its texture. One hand is the
/// layer's `/Hand`; two or more are `/Hands/NAME` under an assembly `Xform`, `/Hands` the
/// default prim.
pub fn encode_usda_scene(
    hands: &[(UsdHand, Option<&str>)],
    fps: f32,
) -> Result<String, ExportError> {
    if hands.is_empty() {
        return Err(ExportError::BadMesh("the scene has no hands".into()));
    }
    for (h, _) in hands {
        check_motion(h)?;
    }
    let times = hands.iter().flat_map(|(h, _)| match h.motion {
        Motion::Still => &[][..],
        Motion::Joints(a) => &a.times[..],
        Motion::Points(c) => &c.times[..],
    });
    let span = times.fold(None, |span: Option<(f32, f32)>, &t| {
        Some(span.map_or((t, t), |(a, b)| (a.min(t), b.max(t))))
    });
    let vertices: usize = hands
        .iter()
        .map(|(h, _)| h.export.mesh.positions.len())
        .sum();
    let mut o = String::with_capacity(64 * vertices);
    let top = if hands.len() == 1 { "Hand" } else { "Hands" };
    let _ = writeln!(o, "#usda 1.0\n(");
    let _ = writeln!(
        o,
        "    defaultPrim = \"{top}\"\n    metersPerUnit = 1\n    upAxis = \"Y\""
    );
    if let Some((first, last)) = span {
        let _ = writeln!(
            o,
            "    startTimeCode = {}\n    endTimeCode = {}\n    timeCodesPerSecond = {fps}\n    framesPerSecond = {fps}",
            time_code(first, fps),
            time_code(last, fps)
        );
    }
    let _ = writeln!(o, "    doc = \"PHRIT hand, written by phrit\"\n)\n");
    if let [(hand, texture)] = hands {
        hand_prim(&mut o, "/Hand", hand, *texture, fps);
        return Ok(o);
    }
    let _ = writeln!(o, "def Xform \"Hands\" (\n    kind = \"assembly\"\n)\n{{");
    for (i, (hand, texture)) in hands.iter().enumerate() {
        let mut prim = String::with_capacity(64 * hand.export.mesh.positions.len());
        hand_prim(
            &mut prim,
            &format!("/Hands/{}", hand.name),
            hand,
            *texture,
            fps,
        );
        if i > 0 {
            o.push('\n');
        }
        for line in prim.lines() {
            if !line.is_empty() {
                o.push_str("    ");
            }
            o.push_str(line);
            o.push('\n');
        }
    }
    o.push_str("}\n");
    Ok(o)
}

/// Checks that `hand`'s motion fits its mesh and skin.
fn check_motion(hand: &UsdHand) -> Result<(), ExportError> {
    let (mesh, skin) = (hand.export.mesh, hand.export.skin);
    if let Motion::Joints(a) = hand.motion {
        let skin = skin.ok_or_else(|| ExportError::BadMesh("an animation needs a skin".into()))?;
        a.check(skin.names.len())?;
    }
    if let Motion::Points(c) = hand.motion {
        let n = mesh.positions.len();
        if c.positions.len() != c.times.len()
            || c.normals.len() != c.times.len()
            || c.positions.iter().chain(&c.normals).any(|p| p.len() != n)
        {
            return Err(ExportError::BadMesh(format!(
                "a point cache needs {n} points and normals in each of its {} frames",
                c.times.len()
            )));
        }
    }
    Ok(())
}

/// The prim of one hand at `path` (`/Hand`, `/Hands/RightHand`): a `SkelRoot` with its
/// skeleton (or an `Xform` without one), its mesh and its material.
fn hand_prim(o: &mut String, path: &str, hand: &UsdHand, texture: Option<&str>, fps: f32) {
    let (mesh, skin, motion) = (hand.export.mesh, hand.export.skin, hand.motion);
    let kind = if skin.is_some() { "SkelRoot" } else { "Xform" };
    let name = path.rsplit('/').next().unwrap_or("Hand");
    let _ = writeln!(
        o,
        "def {kind} \"{name}\" (\n    kind = \"component\"\n)\n{{"
    );
    if let Some(skin) = skin {
        skeleton_prim(o, path, skin, motion, fps);
    }
    mesh_prim(o, path, mesh, skin, motion, fps);
    material(o, path, texture);
    o.push_str("}\n");
}

/// A frame's time code at `fps`; times that are whole frames give whole codes.
fn time_code(t: f32, fps: f32) -> f64 {
    let c = f64::from(t) * f64::from(fps);
    if (c - c.round()).abs() < 1e-3 {
        c.round()
    } else {
        c
    }
}

/// The `Skeleton` prim of `skin`, with its `SkelAnimation` when `motion` moves the joints.
fn skeleton_prim(o: &mut String, path: &str, skin: &ExportSkin, motion: Motion, fps: f32) {
    let paths = joint_paths(&skin.names, &skin.parents);
    let tokens: Vec<String> = paths.iter().map(|p| format!("\"{p}\"")).collect();
    let joints = tokens.join(", ");
    let bind: Vec<Mat4> = skin
        .world_from_joint
        .iter()
        .map(|w| Mat4::from(*w))
        .collect();
    let rest: Vec<Mat4> = (0..skin.names.len())
        .map(|k| Mat4::from(parent_from_joint(&skin.world_from_joint, &skin.parents, k)))
        .collect();
    let _ = writeln!(
        o,
        "    def Skeleton \"Skeleton\" (\n        prepend apiSchemas = [\"SkelBindingAPI\"]\n    )\n    {{"
    );
    let _ = writeln!(o, "        uniform token[] joints = [{joints}]");
    o.push_str("        uniform matrix4d[] bindTransforms = ");
    matrices(o, &bind);
    o.push_str("\n        uniform matrix4d[] restTransforms = ");
    matrices(o, &rest);
    o.push('\n');
    if let Motion::Joints(a) = motion {
        let _ = writeln!(
            o,
            "        rel skel:animationSource = <{path}/Skeleton/Motion>\n\n        def SkelAnimation \"Motion\"\n        {{"
        );
        let _ = writeln!(o, "            uniform token[] joints = [{joints}]");
        let mut translations = String::from("            float3[] translations.timeSamples = {\n");
        let mut rotations = String::from("            quatf[] rotations.timeSamples = {\n");
        // Per joint, its local translations and rotations over the frames (the glTF
        // animation's tracks), written frame by frame.
        let tracks: Vec<(Vec<Vec3>, Vec<glam::Quat>)> = (0..skin.names.len())
            .map(|k| super::anim::local_tracks(skin, a, k))
            .collect();
        for (f, t) in a.times.iter().enumerate() {
            let tr: Vec<Vec3> = tracks.iter().map(|(t, _)| t[f]).collect();
            let _ = write!(translations, "                {}: ", time_code(*t, fps));
            vec3s(&mut translations, &tr);
            translations.push_str(",\n");
            let q: Vec<String> = tracks
                .iter()
                .map(|(_, r)| r[f])
                .map(|q| format!("({}, {}, {}, {})", q.w, q.x, q.y, q.z))
                .collect();
            let _ = writeln!(
                rotations,
                "                {}: [{}],",
                time_code(*t, fps),
                q.join(", ")
            );
        }
        translations.push_str("            }\n");
        rotations.push_str("            }\n");
        o.push_str(&translations);
        o.push_str(&rotations);
        let ones = vec!["(1, 1, 1)"; paths.len()].join(", ");
        let _ = writeln!(o, "            half3[] scales = [{ones}]\n        }}");
    }
    let _ = writeln!(o, "    }}\n");
}

/// The `Mesh` prim of `mesh`: its points (or their cache over the frames), normals, UVs and,
/// with a skin, its joint indices and weights.
fn mesh_prim(
    o: &mut String,
    path: &str,
    mesh: &RenderMesh,
    skin: Option<&ExportSkin>,
    motion: Motion,
    fps: f32,
) {
    let schemas = if skin.is_some() {
        "\"SkelBindingAPI\", \"MaterialBindingAPI\""
    } else {
        "\"MaterialBindingAPI\""
    };
    let _ = writeln!(
        o,
        "    def Mesh \"Mesh\" (\n        prepend apiSchemas = [{schemas}]\n    )\n    {{"
    );
    let counts = vec!["3"; mesh.triangles.len()].join(", ");
    let _ = writeln!(o, "        int[] faceVertexCounts = [{counts}]");
    let indices: Vec<String> = mesh
        .triangles
        .iter()
        .flatten()
        .map(u32::to_string)
        .collect();
    let _ = writeln!(
        o,
        "        int[] faceVertexIndices = [{}]",
        indices.join(", ")
    );
    let (lo, hi) = mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    match motion {
        Motion::Points(c) => {
            let (lo, hi) = c
                .positions
                .iter()
                .flatten()
                .fold((lo, hi), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
            let _ = writeln!(
                o,
                "        float3[] extent = [({}, {}, {}), ({}, {}, {})]",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            );
            o.push_str("        point3f[] points.timeSamples = {\n");
            for (t, p) in c.times.iter().zip(&c.positions) {
                let _ = write!(o, "            {}: ", time_code(*t, fps));
                vec3s(o, p);
                o.push_str(",\n");
            }
            o.push_str("        }\n        normal3f[] normals.timeSamples = {\n");
            for (t, n) in c.times.iter().zip(&c.normals) {
                let _ = write!(o, "            {}: ", time_code(*t, fps));
                vec3s(o, n);
                o.push_str(",\n");
            }
            o.push_str("        }\n");
        }
        _ => {
            let _ = writeln!(
                o,
                "        float3[] extent = [({}, {}, {}), ({}, {}, {})]",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            );
            o.push_str("        point3f[] points = ");
            vec3s(o, &mesh.positions);
            o.push_str("\n        normal3f[] normals = ");
            vec3s(o, &mesh.normals);
            o.push('\n');
        }
    }
    let _ = writeln!(
        o,
        "        uniform token normals:interpolation = \"vertex\""
    );
    if mesh.uvs.len() == mesh.positions.len() {
        let st: Vec<String> = mesh
            .uvs
            .iter()
            .map(|u| format!("({}, {})", u.x, 1.0 - u.y))
            .collect();
        let _ = writeln!(
            o,
            "        texCoord2f[] primvars:st = [{}] (\n            interpolation = \"vertex\"\n        )",
            st.join(", ")
        );
    }
    if let Some(skin) = skin {
        let ji: Vec<String> = skin.joints.iter().flatten().map(u16::to_string).collect();
        let jw: Vec<String> = skin.weights.iter().flatten().map(f32::to_string).collect();
        let _ = writeln!(
            o,
            "        int[] primvars:skel:jointIndices = [{}] (\n            elementSize = 4\n            interpolation = \"vertex\"\n        )",
            ji.join(", ")
        );
        let _ = writeln!(
            o,
            "        float[] primvars:skel:jointWeights = [{}] (\n            elementSize = 4\n            interpolation = \"vertex\"\n        )",
            jw.join(", ")
        );
        o.push_str("        matrix4d primvars:skel:geomBindTransform = ");
        matrix(o, Mat4::IDENTITY);
        let _ = writeln!(o, "\n        rel skel:skeleton = <{path}/Skeleton>");
    }
    let _ = writeln!(
        o,
        "        uniform token subdivisionScheme = \"none\"\n        rel material:binding = <{path}/Materials/Skin>\n    }}\n"
    );
}

/// The hand's `Materials` scope: a UsdPreviewSurface, with its texture when given.
fn material(o: &mut String, path: &str, texture: Option<&str>) {
    let _ = writeln!(
        o,
        "    def Scope \"Materials\"\n    {{\n        def Material \"Skin\"\n        {{\n            token outputs:surface.connect = <{path}/Materials/Skin/Surface.outputs:surface>\n"
    );
    let _ = writeln!(
        o,
        "            def Shader \"Surface\"\n            {{\n                uniform token info:id = \"UsdPreviewSurface\"\n                float inputs:roughness = 0.6\n                float inputs:metallic = 0"
    );
    match texture {
        Some(_) => {
            let _ = writeln!(
                o,
                "                color3f inputs:diffuseColor.connect = <{path}/Materials/Skin/Texture.outputs:rgb>"
            );
        }
        None => {
            let _ = writeln!(
                o,
                "                color3f inputs:diffuseColor = (0.87, 0.72, 0.63)"
            );
        }
    }
    let _ = writeln!(o, "                token outputs:surface\n            }}\n");
    if let Some(file) = texture {
        let _ = writeln!(
            o,
            "            def Shader \"St\"\n            {{\n                uniform token info:id = \"UsdPrimvarReader_float2\"\n                string inputs:varname = \"st\"\n                float2 outputs:result\n            }}\n"
        );
        let _ = writeln!(
            o,
            "            def Shader \"Texture\"\n            {{\n                uniform token info:id = \"UsdUVTexture\"\n                asset inputs:file = @{file}@\n                token inputs:sourceColorSpace = \"sRGB\"\n                token inputs:wrapS = \"repeat\"\n                token inputs:wrapT = \"repeat\"\n                float2 inputs:st.connect = <{path}/Materials/Skin/St.outputs:result>\n                float3 outputs:rgb\n            }}"
        );
    }
    let _ = writeln!(o, "        }}\n    }}");
}

/// Writes `export` with `motion` to `path` (`.usda` or `.usdc`, with the texture beside it as
/// `NAME.png`/`.jpg`; or `.usdz` with the texture inside), atomically. Returns the files
/// written.
pub fn write(
    path: &Path,
    export: &ExportMesh,
    motion: Motion,
    fps: f32,
) -> Result<Vec<std::path::PathBuf>, ExportError> {
    let hand = UsdHand {
        export,
        motion,
        name: "Hand",
    };
    write_scene(path, &[hand], fps)
}

/// Writes several hands into one layer at `path`, as [`encode_usda_scene`] lays them out
/// (one hand as [`write()`] does), with each hand's texture beside the `.usda` as
/// `NAME-HAND.png`/`.jpg` (or inside the `.usdz`), atomically, in the encoding the extension
/// names ([`Encoding`]). Returns the files written.
pub fn write_scene(
    path: &Path,
    hands: &[UsdHand],
    fps: f32,
) -> Result<Vec<std::path::PathBuf>, ExportError> {
    let io = super::cannot_write;
    let encoding = Encoding::of(path).unwrap_or(Encoding::Text);
    let stem = path
        .file_stem()
        .map_or_else(|| "hand".to_string(), |s| s.to_string_lossy().into_owned());
    let textures: Vec<Option<(&Texture, String)>> = hands
        .iter()
        .map(|h| {
            h.export.texture.map(|t| {
                let name = match hands {
                    [_] => format!("{stem}.{}", t.extension()),
                    _ => format!("{stem}-{}.{}", h.name.to_ascii_lowercase(), t.extension()),
                };
                (t, name)
            })
        })
        .collect();
    let items: Vec<(UsdHand, Option<&str>)> = hands
        .iter()
        .zip(&textures)
        .map(|(h, t)| (*h, t.as_ref().map(|(_, n)| n.as_str())))
        .collect();
    let layer = encode_usda_scene(&items, fps)?;
    let textures: Vec<&(&Texture, String)> = textures.iter().flatten().collect();
    let layer = match encoding {
        Encoding::Text => layer.into_bytes(),
        Encoding::Crate | Encoding::Package => encode_usdc(&layer)?,
    };
    if encoding == Encoding::Package {
        let mut file = AtomicFile::create(path).map_err(io(path))?;
        {
            let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
            let opts = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Stored)
                .with_alignment(64);
            let zerr = |e: zip::result::ZipError| ExportError::BadMesh(format!("usdz: {e}"));
            z.start_file(format!("{stem}.usdc"), opts).map_err(zerr)?;
            z.write_all(&layer).map_err(io(path))?;
            for (t, name) in &textures {
                z.start_file(name.as_str(), opts).map_err(zerr)?;
                z.write_all(&t.bytes).map_err(io(path))?;
            }
            let bytes = z.finish().map_err(zerr)?.into_inner();
            file.write_all(&bytes).map_err(io(path))?;
        }
        file.commit().map_err(io(path))?;
        return Ok(vec![path.to_path_buf()]);
    }
    let mut files: Vec<(std::path::PathBuf, Vec<u8>)> = vec![(path.to_path_buf(), layer)];
    for (t, name) in textures {
        files.push((path.with_file_name(name), t.bytes.clone()));
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    super::write_all_atomic(&refs).map_err(io(path))?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// A hand's prim name from its display name: `right hand` → `RightHand`.
pub fn prim_name(name: &str) -> String {
    let words = name.split(|c: char| !c.is_ascii_alphanumeric());
    let camel: String = words
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect();
    identifier(&camel)
}
