//! The on-disk dataset format, shared by synthetic and real scans.
//!
//! A dataset is a folder with `dataset.json` and one folder per scan:
//!
//! ```text
//! dataset.json            index: format, version, generator settings, scans
//! canonical.ply           canonical ground truth of the mean identity (synthetic sets)
//! scans/<id>/meta.json    the scan's ScanMeta
//! scans/<id>/keypoints.json   its 21 keypoints (a pose file)
//! scans/<id>/points.ply   surface points: float x y z nx ny nz, uchar part
//! scans/<id>/registration.ply the template in this pose (template geometry topology)
//! scans/<id>/mesh.ply     the ground-truth mesh
//! ```
//!
//! Real scans use the same index: each entry names its files, relative to the folder. `points`
//! may be a PLY point cloud with normals, or a PLY/OBJ mesh (points are then sampled on it);
//! `registration` is a PLY/OBJ mesh in the template's topology (geometry or render vertices);
//! part labels, when the file has none, come from the registration's nearest template part.

use std::path::{Path, PathBuf};

use glam::Vec3;
use rand::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::synth::{SynthConfig, Synthesizer, sample_surface};
use super::{DataError, Scan, ScanMeta, ScanSource, ply};
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::pose_file;
use crate::skeleton::NUM_KEYPOINTS;
use crate::template::Template;
use crate::{Hand, KeypointOrder};

/// The index file's name.
pub const INDEX_FILE: &str = "dataset.json";
/// The format tag in the index.
pub const FORMAT: &str = "phrit-dataset";
/// Points sampled on a real scan given as a mesh.
pub const REAL_SCAN_POINTS: usize = 100_000;

/// One scan in the index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanEntry {
    /// The scan's description.
    #[serde(flatten)]
    pub meta: ScanMeta,
    /// Points (PLY) or a scan mesh (PLY/OBJ), relative to the dataset folder.
    pub points: String,
    /// Keypoints pose file.
    pub keypoints: String,
    /// Registered template mesh.
    pub registration: String,
    /// Ground-truth mesh, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
}

/// The contents of `dataset.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetIndex {
    /// Always `phrit-dataset`.
    pub format: String,
    /// Format version (1).
    pub version: u32,
    /// The generator's settings, for synthetic sets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<SynthConfig>,
    /// The template the registrations use.
    pub template: String,
    /// The canonical mean ground truth (synthetic sets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub canonical: Option<String>,
    /// The scans.
    pub scans: Vec<ScanEntry>,
}

fn json_bytes<T: Serialize>(value: &T) -> Vec<u8> {
    let mut v = serde_json::to_vec_pretty(value).unwrap_or_default();
    v.push(b'\n');
    v
}

/// Writes a synthetic set to `dir` (in parallel; `progress` is called once per scan written).
pub fn write_synthetic(
    synth: &Synthesizer,
    dir: &Path,
    progress: &(dyn Fn() + Sync),
) -> Result<DatasetIndex, DataError> {
    let scans_dir = dir.join("scans");
    std::fs::create_dir_all(&scans_dir).map_err(|e| DataError::write(scans_dir.display(), e))?;
    let entries = (0..synth.metas().len())
        .into_par_iter()
        .map(|i| {
            let scan = synth.load(i)?;
            let id = scan.meta.id.clone();
            let rel = format!("scans/{id}");
            let folder = dir.join(&rel);
            std::fs::create_dir_all(&folder).map_err(|e| DataError::write(folder.display(), e))?;
            let registration = TriMesh {
                positions: scan.registration.clone(),
                triangles: synth.template.geometry.triangles.clone(),
            };
            let files: [(&str, Vec<u8>); 5] = [
                ("meta.json", json_bytes(&scan.meta)),
                (
                    "keypoints.json",
                    pose_file::to_json(
                        &scan.keypoints,
                        Hand::Right,
                        KeypointOrder::Mediapipe,
                        pose_file::Units::M,
                    )
                    .into_bytes(),
                ),
                (
                    "points.ply",
                    ply::encode_points(&scan.points, &scan.normals, &scan.labels),
                ),
                ("registration.ply", ply::encode_mesh(&registration)),
                (
                    "mesh.ply",
                    scan.mesh.as_ref().map(ply::encode_mesh).unwrap_or_default(),
                ),
            ];
            for (name, bytes) in &files {
                ply::write_file(&folder.join(name), bytes)?;
            }
            progress();
            Ok(ScanEntry {
                meta: scan.meta,
                points: format!("{rel}/points.ply"),
                keypoints: format!("{rel}/keypoints.json"),
                registration: format!("{rel}/registration.ply"),
                mesh: Some(format!("{rel}/mesh.ply")),
            })
        })
        .collect::<Result<Vec<_>, DataError>>()?;
    ply::write_file(
        &dir.join("canonical.ply"),
        &ply::encode_mesh(&synth.canonical_mean()),
    )?;
    let index = DatasetIndex {
        format: FORMAT.into(),
        version: 1,
        generator: Some(synth.config.clone()),
        template: synth.template.name.clone(),
        canonical: Some("canonical.ply".into()),
        scans: entries,
    };
    ply::write_file(&dir.join(INDEX_FILE), &json_bytes(&index))?;
    Ok(index)
}

/// A dataset folder opened for reading.
#[derive(Clone, Debug)]
pub struct DiskDataset {
    root: PathBuf,
    index: DatasetIndex,
    metas: Vec<ScanMeta>,
    template: Template,
    meshes: bool,
}

impl DiskDataset {
    /// Opens `dir/dataset.json`, checking its format and scan ids.
    pub fn open(dir: &Path) -> Result<DiskDataset, DataError> {
        let path = dir.join(INDEX_FILE);
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| DataError::read(&name, e))?;
        let index = parse_index(&text, &name)?;
        let template = Template::bundled()
            .map_err(|e| DataError::format("bundled template", e.to_string()))?;
        Ok(DiskDataset {
            root: dir.to_path_buf(),
            metas: index.scans.iter().map(|e| e.meta.clone()).collect(),
            index,
            template,
            meshes: true,
        })
    }

    /// Whether [`ScanSource::load`] reads the ground-truth meshes (training needs none).
    pub fn with_meshes(mut self, meshes: bool) -> DiskDataset {
        self.meshes = meshes;
        self
    }

    /// The parsed index.
    pub fn index(&self) -> &DatasetIndex {
        &self.index
    }

    /// The dataset folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The canonical mean ground truth, when the set has one.
    pub fn canonical(&self) -> Result<Option<TriMesh>, DataError> {
        let Some(rel) = &self.index.canonical else {
            return Ok(None);
        };
        read_mesh(&self.root.join(rel)).map(Some)
    }
}

/// A path's extension in lower case ("" when it has none).
fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Parses and checks a dataset index (`dataset.json`); `name` labels errors.
pub fn parse_index(text: &str, name: &str) -> Result<DatasetIndex, DataError> {
    let index: DatasetIndex = serde_json::from_str(text)
        .map_err(|e| DataError::format(name, format!("not a dataset index: {e}")))?;

    if index.format != FORMAT {
        return Err(DataError::format(
            name,
            format!("format is {:?}, expected {FORMAT:?}", index.format),
        ));
    }
    if index.version != 1 {
        return Err(DataError::format(
            name,
            format!("unsupported version {}", index.version),
        ));
    }
    let mut seen = std::collections::HashSet::new();
    for e in &index.scans {
        if !seen.insert(e.meta.id.as_str()) {
            return Err(DataError::format(
                name,
                format!("scan id {:?} appears twice", e.meta.id),
            ));
        }
        for f in [&e.points, &e.keypoints, &e.registration]
            .into_iter()
            .chain(e.mesh.as_ref())
        {
            if Path::new(f).is_absolute() || f.split('/').any(|c| c == "..") {
                return Err(DataError::format(
                    name,
                    format!(
                        "scan {:?}: path {f:?} must stay inside the dataset",
                        e.meta.id
                    ),
                ));
            }
        }
    }
    Ok(index)
}

/// Reads a triangle mesh from PLY or OBJ.
pub fn read_mesh(path: &Path) -> Result<TriMesh, DataError> {
    let name = path.display().to_string();
    let (positions, triangles) = match extension(path).as_str() {
        "ply" => {
            let d = ply::read(path)?;
            (d.positions, d.triangles)
        }
        "obj" => read_obj(path)?,
        _ => {
            return Err(DataError::format(
                &name,
                "unknown mesh format (use .ply or .obj)",
            ));
        }
    };
    if triangles.is_empty() {
        return Err(DataError::format(&name, "the mesh has no faces"));
    }
    Ok(TriMesh {
        positions,
        triangles,
    })
}

/// Reads an OBJ's positions and triangles (all objects merged).
pub fn read_obj(path: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), DataError> {
    let name = path.display().to_string();
    let len = std::fs::metadata(path)
        .map_err(|e| DataError::read(&name, e))?
        .len();
    if len > ply::MAX_PLY_BYTES {
        return Err(DataError::TooLarge {
            path: name,
            bytes: len,
            limit: ply::MAX_PLY_BYTES,
        });
    }
    let bytes = std::fs::read(path).map_err(|e| DataError::read(&name, e))?;
    parse_obj(&bytes, &name)
}

/// Parses an OBJ's positions and triangles from bytes (all objects merged; materials are
/// ignored); `name` labels errors.
pub fn parse_obj(bytes: &[u8], name: &str) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), DataError> {
    // Count before parsing, so that a huge file is refused before it is allocated.
    let (mut verts, mut faces) = (0usize, 0usize);
    for line in bytes.split(|&b| b == b'\n') {
        match line {
            [b'v', b' ' | b'\t', ..] => verts += 1,
            [b'f', b' ' | b'\t', ..] => faces += 1,
            _ => {}
        }
    }
    if verts > ply::MAX_VERTICES || faces > ply::MAX_FACES {
        return Err(DataError::format(
            name,
            format!(
                "too large: {verts} vertices and {faces} faces (phrit reads at most {} and {})",
                ply::MAX_VERTICES,
                ply::MAX_FACES
            ),
        ));
    }
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(bytes);
    let (models, _) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| DataError::format(name, format!("not a valid OBJ: {e}")))?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for m in models {
        let base = positions.len() as u32;
        let n = (m.mesh.positions.len() / 3) as u32;
        positions.extend(
            m.mesh
                .positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        for t in m.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= n) {
                return Err(DataError::format(name, "a face refers to a missing vertex"));
            }
            triangles.push([t[0] + base, t[1] + base, t[2] + base]);
        }
    }
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(DataError::format(
            name,
            "a vertex has a non-finite coordinate",
        ));
    }
    Ok((positions, triangles))
}

impl ScanSource for DiskDataset {
    fn metas(&self) -> &[ScanMeta] {
        &self.metas
    }

    fn load(&self, index: usize) -> Result<Scan, DataError> {
        let entry = self
            .index
            .scans
            .get(index)
            .ok_or_else(|| DataError::NoSuchScan {
                dataset: self.root.display().to_string(),
                scan: index.to_string(),
            })?;
        let at = |rel: &str| self.root.join(rel);
        // Keypoints, brought into right-hand space.
        let pose = pose_file::read(&at(&entry.keypoints))
            .map_err(|e| DataError::format(&e.path, e.problem))?;
        let hand = pose.hand.unwrap_or_default();
        let keypoints: [Vec3; NUM_KEYPOINTS] = pose.keypoints.map(|p| hand.mirror_point(p));
        // Registration in template topology.
        let reg_path = at(&entry.registration);
        let reg = read_mesh(&reg_path)?;
        let t = &self.template;
        let registration: Vec<Vec3> = if reg.positions.len() == t.geometry.positions.len() {
            reg.positions
                .iter()
                .map(|&p| hand.mirror_point(p))
                .collect()
        } else if reg.positions.len() == t.render.positions.len() {
            let mut g = vec![Vec3::ZERO; t.geometry.positions.len()];
            for (r, &gi) in t.render_to_geometry.iter().enumerate() {
                g[gi as usize] = hand.mirror_point(reg.positions[r]);
            }
            g
        } else {
            return Err(DataError::format(
                reg_path.display(),
                format!(
                    "the registration has {} vertices; the template has {} (or {} with UV seams)",
                    reg.positions.len(),
                    t.geometry.positions.len(),
                    t.render.positions.len()
                ),
            ));
        };
        // Points: a point cloud with normals, or a mesh to sample.
        let points_path = at(&entry.points);
        let pname = points_path.display().to_string();
        let (points, normals, labels) = {
            let (positions, normals, labels, triangles) = match extension(&points_path).as_str() {
                "ply" => {
                    let d = ply::read(&points_path)?;
                    (d.positions, d.normals, d.labels, d.triangles)
                }
                "obj" => {
                    let (p, t) = read_obj(&points_path)?;
                    (p, None, None, t)
                }
                _ => {
                    return Err(DataError::format(
                        &pname,
                        "unknown scan format (use .ply or .obj)",
                    ));
                }
            };
            let positions: Vec<Vec3> = positions.iter().map(|&p| hand.mirror_point(p)).collect();
            match (normals, triangles.is_empty()) {
                (Some(n), true) => {
                    let n = n
                        .iter()
                        .map(|&v| hand.mirror_point(v).normalize_or_zero())
                        .collect();
                    (positions, n, labels)
                }
                (_, false) => {
                    let mut tris = triangles;
                    if hand.flips_winding() {
                        tris.iter_mut().for_each(|t| t.swap(1, 2));
                    }
                    let mesh = TriMesh {
                        positions,
                        triangles: tris,
                    };
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(index as u64);
                    let zeros = vec![0u8; mesh.positions.len()];
                    let (p, n, _) = sample_surface(&mesh, &zeros, REAL_SCAN_POINTS, &mut rng);
                    (p, n, None)
                }
                (None, true) => {
                    return Err(DataError::format(
                        &pname,
                        "a point cloud needs normals (nx ny nz) or faces",
                    ));
                }
            }
        };
        if points.is_empty() {
            return Err(DataError::format(&pname, "the scan has no points"));
        }
        let labels = match labels {
            Some(l) if l.len() == points.len() => l,
            _ => labels_from_registration(t, &registration, &points),
        };
        let mesh = match &entry.mesh {
            Some(rel) if self.meshes => Some(read_mesh(&at(rel))?),
            _ => None,
        };
        Ok(Scan {
            meta: entry.meta.clone(),
            keypoints,
            points,
            normals,
            labels,
            registration,
            mesh,
        })
    }
}

/// Part labels for points from the registered template: the dominant part of the nearest
/// registered triangle's closest corner.
pub fn labels_from_registration(t: &Template, registration: &[Vec3], points: &[Vec3]) -> Vec<u8> {
    let parts = t.dominant_parts();
    let bvh = Bvh::new(TriMesh {
        positions: registration.to_vec(),
        triangles: t.geometry.triangles.clone(),
    });
    points
        .par_iter()
        .map(|&p| {
            let Some(c) = bvh.closest_point(p) else {
                return 0;
            };
            let tri = t.geometry.triangles[c.triangle as usize];
            let corner = tri
                .iter()
                .min_by(|&&a, &&b| {
                    registration[a as usize]
                        .distance(p)
                        .total_cmp(&registration[b as usize].distance(p))
                })
                .copied()
                .unwrap_or(tri[0]);
            parts[corner as usize] as u8
        })
        .collect()
}
