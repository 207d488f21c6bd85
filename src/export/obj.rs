//! Wavefront OBJ with an MTL file and a copy of the texture next to it. OBJ's texture origin is
//! bottom-left, so v is flipped relative to glTF.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{ExportMesh, write_all_atomic};

/// Writes `<stem>.obj`, `<stem>.mtl` and, with a texture, `<stem>_albedo.<ext>`.
pub fn write(path: &Path, export: &ExportMesh) -> std::io::Result<Vec<PathBuf>> {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("hand")
        .to_string();
    let mtl_path = path.with_extension("mtl");
    let mtl_name = format!("{stem}.mtl");
    let tex_name = export
        .texture
        .map(|t| format!("{stem}_albedo.{}", t.extension()));

    let mut mtl = String::from(
        "# phrit hand material\nnewmtl skin\nKa 0 0 0\nKs 0.04 0.04 0.04\nNs 40\nillum 2\n",
    );
    match &tex_name {
        Some(name) => {
            let _ = writeln!(mtl, "Kd 1 1 1\nmap_Kd {name}");
        }
        None => mtl.push_str("Kd 0.87 0.72 0.63\n"),
    }

    let m = export.mesh;
    let mut obj = String::with_capacity(m.positions.len() * 100);
    let _ = writeln!(
        obj,
        "# phrit {}\nmtllib {mtl_name}\no hand",
        env!("CARGO_PKG_VERSION")
    );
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
        let [a, b, c] = t.map(|i| i + 1);
        if m.uvs.is_empty() {
            let _ = writeln!(obj, "f {a}//{a} {b}//{b} {c}//{c}");
        } else {
            let _ = writeln!(obj, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
        }
    }

    let mut files: Vec<(PathBuf, &[u8])> = Vec::new();
    if let (Some(tex), Some(name)) = (export.texture, &tex_name) {
        files.push((path.with_file_name(name), &tex.bytes));
    }
    files.push((mtl_path, mtl.as_bytes()));
    files.push((path.to_path_buf(), obj.as_bytes()));
    let refs: Vec<(&Path, &[u8])> = files.iter().map(|(p, b)| (p.as_path(), *b)).collect();
    write_all_atomic(&refs)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}
