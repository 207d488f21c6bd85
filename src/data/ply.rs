//! PLY files: a general reader (ASCII and binary, via `ply-rs-bw`) for scans and meshes from
//! any tool, and a fixed-layout binary little-endian writer for phrit's own files.
//!
//! Written layouts: points are `element vertex N` with `float x y z nx ny nz` and `uchar part`;
//! meshes are `float x y z` vertices and `element face M` with `list uchar uint vertex_indices`.

use std::io::Write as _;
use std::path::Path;

use glam::Vec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{PropertyAccess, PropertyAccessResult};

use super::DataError;
use crate::geometry::TriMesh;

/// Largest PLY file accepted (2 GiB would be a scan of ~10⁸ points; we stop well before).
pub const MAX_PLY_BYTES: u64 = 1 << 30;
/// Most vertices (points) a PLY or OBJ may hold.
pub const MAX_VERTICES: usize = 10_000_000;
/// Most faces a PLY or OBJ may hold.
pub const MAX_FACES: usize = 20_000_000;

/// What a PLY file held.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyData {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Vertex normals, when the file has `nx ny nz`.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex part labels, when the file has `part` (or `label`).
    pub labels: Option<Vec<u8>>,
    /// Per-vertex sRGB colours in 0-1, when the file has `red green blue` (or `r g b`,
    /// `diffuse_red ...`): bytes and 32-bit integers are read as 0-255, 16-bit integers as
    /// 0-65535, floats as 0-1.
    pub colours: Option<Vec<Vec3>>,
    /// Triangles (polygons are fan-triangulated).
    pub triangles: Vec<[u32; 3]>,
}

#[derive(Default)]
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
    has_n: u8,
    label: Option<u8>,
    c: [f32; 3],
    has_c: u8,
}

impl Vertex {
    /// Sets property `name` to `v`; `full` is what a full colour channel reads in its type
    /// (255 for integers, 1 for floats).
    fn set(&mut self, name: &str, v: f64, full: f64) -> PropertyAccessResult {
        let channel = match name {
            "red" | "r" | "diffuse_red" => Some(0),
            "green" | "g" | "diffuse_green" => Some(1),
            "blue" | "b" | "diffuse_blue" => Some(2),
            _ => None,
        };
        if let Some(k) = channel {
            self.c[k] = (v / full) as f32;
            self.has_c |= 1 << k;
            return PropertyAccessResult::Set;
        }
        let v = v as f32;
        match name {
            "x" => self.p[0] = v,
            "y" => self.p[1] = v,
            "z" => self.p[2] = v,
            "nx" => {
                self.n[0] = v;
                self.has_n |= 1;
            }
            "ny" => {
                self.n[1] = v;
                self.has_n |= 2;
            }
            "nz" => {
                self.n[2] = v;
                self.has_n |= 4;
            }
            "part" | "label" => self.label = Some(v.clamp(0.0, 255.0) as u8),
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }
    fn set_char(&mut self, n: &str, v: i8) -> PropertyAccessResult {
        self.set(n, v as f64, 255.0)
    }
    fn set_uchar(&mut self, n: &str, v: u8) -> PropertyAccessResult {
        self.set(n, v as f64, 255.0)
    }
    fn set_short(&mut self, n: &str, v: i16) -> PropertyAccessResult {
        self.set(n, v as f64, 65535.0)
    }
    fn set_ushort(&mut self, n: &str, v: u16) -> PropertyAccessResult {
        self.set(n, v as f64, 65535.0)
    }
    fn set_int(&mut self, n: &str, v: i32) -> PropertyAccessResult {
        self.set(n, v as f64, 255.0)
    }
    fn set_uint(&mut self, n: &str, v: u32) -> PropertyAccessResult {
        self.set(n, v as f64, 255.0)
    }
    fn set_float(&mut self, n: &str, v: f32) -> PropertyAccessResult {
        self.set(n, v as f64, 1.0)
    }
    fn set_double(&mut self, n: &str, v: f64) -> PropertyAccessResult {
        self.set(n, v, 1.0)
    }
}

#[derive(Default)]
struct Face {
    indices: Vec<i64>,
}

impl Face {
    fn set<T: Into<i64>>(&mut self, name: &str, v: Vec<T>) -> PropertyAccessResult {
        if name == "vertex_indices" || name == "vertex_index" {
            self.indices = v.into_iter().map(Into::into).collect();
            PropertyAccessResult::Set
        } else {
            PropertyAccessResult::Ignored
        }
    }
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Face::default()
    }
    fn set_list_char(&mut self, n: &str, v: Vec<i8>) -> PropertyAccessResult {
        self.set(n, v)
    }
    fn set_list_uchar(&mut self, n: &str, v: Vec<u8>) -> PropertyAccessResult {
        self.set(n, v)
    }
    fn set_list_short(&mut self, n: &str, v: Vec<i16>) -> PropertyAccessResult {
        self.set(n, v)
    }
    fn set_list_ushort(&mut self, n: &str, v: Vec<u16>) -> PropertyAccessResult {
        self.set(n, v)
    }
    fn set_list_int(&mut self, n: &str, v: Vec<i32>) -> PropertyAccessResult {
        self.set(n, v)
    }
    fn set_list_uint(&mut self, n: &str, v: Vec<u32>) -> PropertyAccessResult {
        self.set(n, v)
    }
}

/// Reads a PLY file.
pub fn read(path: &Path) -> Result<PlyData, DataError> {
    let name = path.display().to_string();
    let len = std::fs::metadata(path)
        .map_err(|e| DataError::read(&name, e))?
        .len();
    if len > MAX_PLY_BYTES {
        return Err(DataError::TooLarge {
            path: name,
            bytes: len,
            limit: MAX_PLY_BYTES,
        });
    }
    let bytes = std::fs::read(path).map_err(|e| DataError::read(&name, e))?;
    parse(&bytes, &name)
}

/// Parses PLY bytes; `name` labels errors.
pub fn parse(bytes: &[u8], name: &str) -> Result<PlyData, DataError> {
    let bad = |m: String| DataError::format(name, m);
    let mut reader = ply_rs_bw::parser::Reader::new(std::io::BufReader::new(bytes));
    let vparser = Parser::<Vertex>::new();
    let header = vparser
        .read_header(&mut reader)
        .map_err(|e| bad(format!("not a valid PLY header: {e}")))?;
    for (ename, limit) in [("vertex", MAX_VERTICES), ("face", MAX_FACES)] {
        if let Some(e) = header.elements.get(ename)
            && e.count > limit
        {
            return Err(bad(format!(
                "too large: {} {ename} elements (phrit reads at most {limit})",
                e.count
            )));
        }
    }
    // Every element takes at least one byte: a larger count is a lie that would allocate.
    let total: usize = header.elements.values().map(|e| e.count).sum();
    if total > bytes.len() {
        return Err(bad(format!(
            "the header declares {total} elements but the file has only {} bytes",
            bytes.len()
        )));
    }
    let mut out = PlyData::default();
    let mut normals_complete = true;
    let mut labels = Vec::new();
    let mut colours = Vec::new();
    for (ename, def) in header.elements.iter() {
        match ename.as_str() {
            "vertex" => {
                let verts = vparser
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| bad(format!("bad vertex data: {e}")))?;
                for v in verts {
                    let p = Vec3::from(v.p);
                    if !p.is_finite() {
                        return Err(bad(format!(
                            "vertex {} has a non-finite coordinate",
                            out.positions.len()
                        )));
                    }
                    out.positions.push(p);
                    normals_complete &= v.has_n == 7;
                    out.normals
                        .get_or_insert_with(Vec::new)
                        .push(Vec3::from(v.n));
                    if let Some(l) = v.label {
                        labels.push(l);
                    }
                    if v.has_c == 7 {
                        let c = Vec3::from(v.c);
                        if !c.is_finite() {
                            return Err(bad(format!(
                                "vertex {} has a non-finite colour",
                                out.positions.len() - 1
                            )));
                        }
                        colours.push(c.clamp(Vec3::ZERO, Vec3::ONE));
                    }
                }
            }
            "face" => {
                let faces = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| bad(format!("bad face data: {e}")))?;
                for (k, f) in faces.iter().enumerate() {
                    if f.indices.len() < 3 {
                        return Err(bad(format!("face {k} has fewer than 3 vertices")));
                    }
                    for w in 1..f.indices.len() - 1 {
                        let tri = [f.indices[0], f.indices[w], f.indices[w + 1]];
                        let mut t = [0u32; 3];
                        for (slot, &i) in t.iter_mut().zip(&tri) {
                            *slot = u32::try_from(i)
                                .map_err(|_| bad(format!("face {k} has a negative index")))?;
                        }
                        out.triangles.push(t);
                    }
                }
            }
            _ => {
                // Skip other elements by reading them generically.
                Parser::<ply_rs_bw::ply::DefaultElement>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| bad(format!("bad {ename} data: {e}")))?;
            }
        }
    }
    if !normals_complete
        || out
            .normals
            .as_ref()
            .is_some_and(|n| n.iter().all(|v| *v == Vec3::ZERO))
    {
        out.normals = None;
    }
    if let Some(n) = &out.normals
        && n.iter().any(|v| !v.is_finite())
    {
        return Err(bad("a normal is non-finite".into()));
    }
    if !labels.is_empty() {
        if labels.len() != out.positions.len() {
            return Err(bad("only some vertices have a part label".into()));
        }
        out.labels = Some(labels);
    }
    if !colours.is_empty() {
        if colours.len() != out.positions.len() {
            return Err(bad("only some vertices have a colour".into()));
        }
        out.colours = Some(colours);
    }
    let n = out.positions.len() as u32;
    if let Some(k) = out.triangles.iter().position(|t| t.iter().any(|&i| i >= n)) {
        return Err(bad(format!(
            "triangle {k} refers to a vertex beyond the {n} vertices"
        )));
    }
    Ok(out)
}

fn header(out: &mut Vec<u8>, lines: &[String]) {
    out.extend_from_slice(b"ply\nformat binary_little_endian 1.0\ncomment written by phrit\n");
    for l in lines {
        out.extend_from_slice(l.as_bytes());
        out.push(b'\n');
    }
    out.extend_from_slice(b"end_header\n");
}

/// Encodes a point cloud with normals and part labels.
pub fn encode_points(points: &[Vec3], normals: &[Vec3], labels: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(points.len() * 25 + 256);
    header(
        &mut out,
        &[
            format!("element vertex {}", points.len()),
            "property float x\nproperty float y\nproperty float z".into(),
            "property float nx\nproperty float ny\nproperty float nz".into(),
            "property uchar part".into(),
        ],
    );
    for ((p, n), l) in points.iter().zip(normals).zip(labels) {
        for v in [p.x, p.y, p.z, n.x, n.y, n.z] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.push(*l);
    }
    out
}

/// Encodes a triangle mesh.
pub fn encode_mesh(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(mesh.positions.len() * 12 + mesh.triangles.len() * 13 + 256);
    header(
        &mut out,
        &[
            format!("element vertex {}", mesh.positions.len()),
            "property float x\nproperty float y\nproperty float z".into(),
            format!("element face {}", mesh.triangles.len()),
            "property list uchar uint vertex_indices".into(),
        ],
    );
    for p in &mesh.positions {
        for v in [p.x, p.y, p.z] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        out.push(3);
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// Writes bytes to `path` atomically, with an error naming the file.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), DataError> {
    crate::files::write_atomic(path, bytes).map_err(|e| DataError::write(path.display(), e))
}

/// Writes a small ASCII PLY (for tests and hand-made fixtures).
pub fn ascii_points(points: &[Vec3]) -> Vec<u8> {
    let mut out = Vec::new();
    let _ = write!(
        out,
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    );
    for p in points {
        let _ = writeln!(out, "{} {} {}", p.x, p.y, p.z);
    }
    out
}
