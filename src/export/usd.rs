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
//! - `.usdz`: an uncompressed zip whose first file is the `.usda` layer, then the texture,
//!   each file's data 64-byte aligned, as the USDZ specification asks. Binary `.usdc` is not
//!   written (usd-core's `usdcat` converts a `.usda`).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use glam::{Mat4, Vec3};

use super::skin::parent_from_joint;
use super::{AtomicFile, ExportError, ExportMesh, Texture};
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

/// Whether `path` names a USD file phrit writes (`.usda`, `.usdz`); `Err` for `.usdc` and
/// `.usd`, with the reason.
pub fn is_usd(path: &Path) -> Result<bool, ExportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "usda" | "usdz" => Ok(true),
        "usdc" | "usd" => Err(ExportError::BadMesh(format!(
            "{}: binary USD (.usdc) is not written; write .usda (or .usdz) and convert it with \
             usd-core's `usdcat x.usda -o x.usdc`",
            path.display()
        ))),
        _ => Ok(false),
    }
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

/// The `.usda` text of `export` with `motion`; `texture` is the texture's file name as the
/// layer refers to it (beside it, or inside the `.usdz`).
pub fn encode_usda(
    export: &ExportMesh,
    motion: Motion,
    texture: Option<&str>,
    fps: f32,
) -> Result<String, ExportError> {
    let mesh: &RenderMesh = export.mesh;
    let skin = export.skin;
    let times: &[f32] = match motion {
        Motion::Still => &[],
        Motion::Joints(a) => &a.times,
        Motion::Points(c) => &c.times,
    };
    if let Motion::Joints(a) = motion {
        let skin = skin.ok_or_else(|| ExportError::BadMesh("an animation needs a skin".into()))?;
        a.check(skin.names.len())?;
    }
    if let Motion::Points(c) = motion {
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
    // A frame's time code; times that are whole frames give whole codes.
    let code = |t: f32| {
        let c = f64::from(t) * f64::from(fps);
        if (c - c.round()).abs() < 1e-3 {
            c.round()
        } else {
            c
        }
    };
    let mut o = String::with_capacity(64 * mesh.positions.len());
    let _ = writeln!(o, "#usda 1.0\n(");
    let _ = writeln!(
        o,
        "    defaultPrim = \"Hand\"\n    metersPerUnit = 1\n    upAxis = \"Y\""
    );
    if let (Some(first), Some(last)) = (times.first(), times.last()) {
        let _ = writeln!(
            o,
            "    startTimeCode = {}\n    endTimeCode = {}\n    timeCodesPerSecond = {fps}\n    framesPerSecond = {fps}",
            code(*first),
            code(*last)
        );
    }
    let _ = writeln!(o, "    doc = \"PHRIT hand, written by phrit\"\n)\n");
    let root = if skin.is_some() { "SkelRoot" } else { "Xform" };
    let _ = writeln!(o, "def {root} \"Hand\" (\n    kind = \"component\"\n)\n{{");
    // The skeleton and its animation.
    if let Some(skin) = skin {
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
        matrices(&mut o, &bind);
        o.push_str("\n        uniform matrix4d[] restTransforms = ");
        matrices(&mut o, &rest);
        o.push('\n');
        if let Motion::Joints(a) = motion {
            let _ = writeln!(
                o,
                "        rel skel:animationSource = </Hand/Skeleton/Motion>\n\n        def SkelAnimation \"Motion\"\n        {{"
            );
            let _ = writeln!(o, "            uniform token[] joints = [{joints}]");
            let mut translations =
                String::from("            float3[] translations.timeSamples = {\n");
            let mut rotations = String::from("            quatf[] rotations.timeSamples = {\n");
            // Per joint, its local translations and rotations over the frames (the glTF
            // animation's tracks), written frame by frame.
            let tracks: Vec<(Vec<Vec3>, Vec<glam::Quat>)> = (0..skin.names.len())
                .map(|k| super::anim::local_tracks(skin, a, k))
                .collect();
            for (f, t) in a.times.iter().enumerate() {
                let tr: Vec<Vec3> = tracks.iter().map(|(t, _)| t[f]).collect();
                let _ = write!(translations, "                {}: ", code(*t));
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
                    code(*t),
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
    // The mesh.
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
                let _ = write!(o, "            {}: ", code(*t));
                vec3s(&mut o, p);
                o.push_str(",\n");
            }
            o.push_str("        }\n        normal3f[] normals.timeSamples = {\n");
            for (t, n) in c.times.iter().zip(&c.normals) {
                let _ = write!(o, "            {}: ", code(*t));
                vec3s(&mut o, n);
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
            vec3s(&mut o, &mesh.positions);
            o.push_str("\n        normal3f[] normals = ");
            vec3s(&mut o, &mesh.normals);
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
        matrix(&mut o, Mat4::IDENTITY);
        let _ = writeln!(o, "\n        rel skel:skeleton = </Hand/Skeleton>");
    }
    let _ = writeln!(
        o,
        "        uniform token subdivisionScheme = \"none\"\n        rel material:binding = </Hand/Materials/Skin>\n    }}\n"
    );
    material(&mut o, texture);
    o.push_str("}\n");
    Ok(o)
}

fn material(o: &mut String, texture: Option<&str>) {
    let _ = writeln!(
        o,
        "    def Scope \"Materials\"\n    {{\n        def Material \"Skin\"\n        {{\n            token outputs:surface.connect = </Hand/Materials/Skin/Surface.outputs:surface>\n"
    );
    let _ = writeln!(
        o,
        "            def Shader \"Surface\"\n            {{\n                uniform token info:id = \"UsdPreviewSurface\"\n                float inputs:roughness = 0.6\n                float inputs:metallic = 0"
    );
    match texture {
        Some(_) => {
            let _ = writeln!(
                o,
                "                color3f inputs:diffuseColor.connect = </Hand/Materials/Skin/Texture.outputs:rgb>"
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
            "            def Shader \"Texture\"\n            {{\n                uniform token info:id = \"UsdUVTexture\"\n                asset inputs:file = @{file}@\n                token inputs:sourceColorSpace = \"sRGB\"\n                token inputs:wrapS = \"repeat\"\n                token inputs:wrapT = \"repeat\"\n                float2 inputs:st.connect = </Hand/Materials/Skin/St.outputs:result>\n                float3 outputs:rgb\n            }}"
        );
    }
    let _ = writeln!(o, "        }}\n    }}");
}

/// Writes `export` with `motion` to `path` (`.usda`, with the texture beside it as
/// `NAME.png`/`.jpg`; or `.usdz` with the texture inside), atomically. Returns the files
/// written.
pub fn write(
    path: &Path,
    export: &ExportMesh,
    motion: Motion,
    fps: f32,
) -> Result<Vec<std::path::PathBuf>, ExportError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ExportError::Io { path: p, source }
    };
    let zip = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("usdz"));
    let stem = path
        .file_stem()
        .map_or_else(|| "hand".to_string(), |s| s.to_string_lossy().into_owned());
    let texture: Option<(&Texture, String)> = export
        .texture
        .map(|t| (t, format!("{stem}.{}", t.extension())));
    let layer = encode_usda(
        export,
        motion,
        texture.as_ref().map(|(_, n)| n.as_str()),
        fps,
    )?;
    if zip {
        let mut file = AtomicFile::create(path).map_err(io(path))?;
        {
            let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
            let opts = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Stored)
                .with_alignment(64);
            let zerr = |e: zip::result::ZipError| ExportError::BadMesh(format!("usdz: {e}"));
            z.start_file(format!("{stem}.usda"), opts).map_err(zerr)?;
            z.write_all(layer.as_bytes()).map_err(io(path))?;
            if let Some((t, name)) = &texture {
                z.start_file(name.as_str(), opts).map_err(zerr)?;
                z.write_all(&t.bytes).map_err(io(path))?;
            }
            let bytes = z.finish().map_err(zerr)?.into_inner();
            file.write_all(&bytes).map_err(io(path))?;
        }
        file.commit().map_err(io(path))?;
        return Ok(vec![path.to_path_buf()]);
    }
    let mut files: Vec<(std::path::PathBuf, Vec<u8>)> =
        vec![(path.to_path_buf(), layer.into_bytes())];
    if let Some((t, name)) = texture {
        files.push((path.with_file_name(name), t.bytes.clone()));
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    super::write_all_atomic(&refs).map_err(io(path))?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}
