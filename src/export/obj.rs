//! Wavefront OBJ with an MTL file and a copy of the texture next to it. OBJ's texture origin is
//! bottom-left, so v is flipped relative to glTF.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{ExportMesh, write_all_atomic};

/// Writes `<stem>.obj`, `<stem>.mtl` and, with a texture, `<stem>_albedo.<ext>`.
pub fn write(path: &Path, export: &ExportMesh) -> std::io::Result<Vec<PathBuf>> {
    write_groups(path, &[(export, "hand")])
}

/// Writes several meshes into one OBJ, one object and group per mesh (named as given), with
/// one material; the first mesh's texture, if any, is the material's.
pub fn write_groups(path: &Path, exports: &[(&ExportMesh, &str)]) -> std::io::Result<Vec<PathBuf>> {
    let Some((first, _)) = exports.first() else {
        return Ok(Vec::new());
    };
    let texture = first.texture;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("hand")
        .to_string();
    let mtl_path = path.with_extension("mtl");
    let mtl_name = format!("{stem}.mtl");
    let tex_name = texture.map(|t| format!("{stem}_albedo.{}", t.extension()));

    let mut mtl = String::from(
        "# phrit hand material\nnewmtl skin\nKa 0 0 0\nKs 0.04 0.04 0.04\nNs 40\nillum 2\n",
    );
    match &tex_name {
        Some(name) => {
            let _ = writeln!(mtl, "Kd 1 1 1\nmap_Kd {name}");
        }
        None => mtl.push_str("Kd 0.87 0.72 0.63\n"),
    }

    let vertices: usize = exports.iter().map(|(e, _)| e.mesh.positions.len()).sum();
    let mut obj = String::with_capacity(vertices * 100);
    let _ = writeln!(
        obj,
        "# phrit {}\nmtllib {mtl_name}",
        env!("CARGO_PKG_VERSION")
    );
    let mut base = 0u32;
    for (export, name) in exports {
        let m = export.mesh;
        let _ = writeln!(obj, "o {name}\ng {name}");
        for p in &m.positions {
            let _ = writeln!(obj, "v {} {} {}", p.x, p.y, p.z);
        }
        for t in &m.uvs {
            let _ = writeln!(obj, "vt {} {}", t.x, 1.0 - t.y);
        }
        for n in &m.normals {
            let _ = writeln!(obj, "vn {} {} {}", n.x, n.y, n.z);
        }
        obj.push_str("usemtl skin\n");
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| i + 1 + base);
            if m.uvs.is_empty() {
                let _ = writeln!(obj, "f {a}//{a} {b}//{b} {c}//{c}");
            } else {
                let _ = writeln!(obj, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
            }
        }
        base += m.positions.len() as u32;
    }

    let mut files: Vec<(PathBuf, &[u8])> = Vec::new();
    if let (Some(tex), Some(name)) = (texture, &tex_name) {
        files.push((path.with_file_name(name), &tex.bytes));
    }
    files.push((mtl_path, mtl.as_bytes()));
    files.push((path.to_path_buf(), obj.as_bytes()));
    let refs: Vec<(&Path, &[u8])> = files.iter().map(|(p, b)| (p.as_path(), *b)).collect();
    write_all_atomic(&refs)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}
