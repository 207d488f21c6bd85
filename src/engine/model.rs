//! Where a model comes from (the bundled default in `assets/model`, or a folder written by
//! `phrit train`), its shape codes, and its canonical meshes, extracted once per resolution and
//! cached beside the model (or in the user's cache folder for the bundled one).

use std::path::{Path, PathBuf};

use glam::Vec3;

use super::{EngineError, Weights, extract_canonical};
use crate::files::FileError;
use crate::geometry::TriMesh;
use crate::model::infer::{Canonical, upsample_weights};
use crate::template::Template;

const BUNDLED_CONFIG: &[u8] = include_bytes!("../../assets/model/config.json");
const BUNDLED_WEIGHTS: &[u8] = include_bytes!("../../assets/model/model.safetensors");
const BUNDLED_STATE: &[u8] = include_bytes!("../../assets/model/state.json");
const BUNDLED_LOSSES: &[u8] = include_bytes!("../../assets/model/losses.csv");

/// A model folder's own texture (a personal model's, baked from its scans' colours), used
/// wherever a texture is not given.
pub const TEXTURE_FILE: &str = "texture.png";

/// A model ready for inference.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    /// The engine's weights.
    pub weights: Weights,
    /// Human-readable origin (`bundled` or the folder).
    pub source: String,
    /// The folder it was read from (`None` for the bundled model).
    pub dir: Option<PathBuf>,
    /// A content hash of the weights (keys the canonical-mesh cache).
    pub hash: u64,
}

/// The texture ([`TEXTURE_FILE`]) of the model folder `dir` (`None`: the bundled model, which
/// has none), when it has one.
pub fn model_texture(dir: Option<&Path>) -> Option<PathBuf> {
    dir.map(|d| d.join(TEXTURE_FILE)).filter(|p| p.is_file())
}

/// FNV-1a over bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

impl LoadedModel {
    /// The model bundled with phrit (`assets/model`).
    pub fn bundled() -> Result<LoadedModel, EngineError> {
        let weights = Weights::from_bytes(
            BUNDLED_CONFIG,
            Path::new("bundled:assets/model/config.json"),
            BUNDLED_WEIGHTS,
            Path::new("bundled:assets/model/model.safetensors"),
        )?;
        Ok(LoadedModel {
            weights,
            source: "bundled".into(),
            dir: None,
            hash: fnv1a(BUNDLED_WEIGHTS),
        })
    }

    /// A folder written by `phrit train`.
    pub fn from_dir(dir: &Path) -> Result<LoadedModel, EngineError> {
        let config_path = dir.join("config.json");
        let config =
            std::fs::read(&config_path).map_err(|e| FileError::io(config_path.display(), e))?;
        let path = dir.join("model.safetensors");
        let bytes = std::fs::read(&path).map_err(|e| FileError::io(path.display(), e))?;
        Ok(LoadedModel {
            weights: Weights::from_bytes(&config, &config_path, &bytes, &path)?,
            source: dir.display().to_string(),
            dir: Some(dir.to_path_buf()),
            hash: fnv1a(&bytes),
        })
    }

    /// The bundled model, or the folder when one is given.
    pub fn open(dir: Option<&Path>) -> Result<LoadedModel, EngineError> {
        match dir {
            Some(d) => LoadedModel::from_dir(d),
            None => LoadedModel::bundled(),
        }
    }

    /// Writes the bundled model's files (config, weights, state, loss log) into `dir`, so
    /// tools that need a model folder (the training framework's loader) can read it.
    pub fn write_bundled(dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        for (name, bytes) in [
            ("config.json", BUNDLED_CONFIG),
            ("model.safetensors", BUNDLED_WEIGHTS),
            ("state.json", BUNDLED_STATE),
            ("losses.csv", BUNDLED_LOSSES),
        ] {
            crate::files::write_atomic(&dir.join(name), bytes)?;
        }
        Ok(())
    }

    /// The model folder's own texture ([`TEXTURE_FILE`]), when it has one.
    pub fn texture_file(&self) -> Option<PathBuf> {
        model_texture(self.dir.as_deref())
    }

    /// The model as a folder on disk, for tools that read one (the training framework's
    /// loader): its own folder, or the bundled model unpacked into a temporary one.
    pub fn folder(&self) -> std::io::Result<ModelFolder> {
        ModelFolder::open(self.dir.as_deref())
    }

    /// The loss log, if the model has one (the bundled model's is built in).
    pub fn losses_csv(&self) -> Option<String> {
        match &self.dir {
            None => Some(String::from_utf8_lossy(BUNDLED_LOSSES).into_owned()),
            Some(d) => std::fs::read_to_string(d.join("losses.csv")).ok(),
        }
    }

    /// The shape code: training identity `n`, or the mean code.
    pub fn gamma(&self, identity: Option<usize>) -> Result<Vec<f32>, EngineError> {
        match identity {
            None => Ok(self.weights.mean_code()),
            Some(n) => self.weights.codes.get(n).cloned().ok_or_else(|| {
                EngineError::Input(format!(
                    "identity {n}: the model has {} training identities",
                    self.weights.codes.len()
                ))
            }),
        }
    }

    /// Where the canonical mesh at `resolution` is cached.
    fn cache_path(&self, template: &Template, resolution: usize) -> Option<PathBuf> {
        let key = fnv1a(template.name.as_bytes())
            ^ self.hash.rotate_left(17)
            ^ EXTRACTION_VERSION.rotate_left(41);
        let name = format!("canonical-{resolution}-{key:016x}.bin");
        match &self.dir {
            Some(d) => Some(d.join(name)),
            None => {
                let base = std::env::var_os("XDG_CACHE_HOME")
                    .map(PathBuf::from)
                    .or_else(|| {
                        std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache"))
                    })?;
                Some(base.join("phrit").join(name))
            }
        }
    }

    /// The canonical mesh at `resolution` (8..=512): read from the cache, or extracted and
    /// cached (a cache that cannot be written is skipped silently).
    pub fn canonical(
        &self,
        template: &Template,
        resolution: usize,
    ) -> Result<Canonical, EngineError> {
        if !(8..=512).contains(&resolution) {
            return Err(EngineError::Input(format!(
                "resolution {resolution} is outside 8..=512"
            )));
        }
        let cache = self.cache_path(template, resolution);
        if let Some(mesh) = cache.as_deref().and_then(read_mesh) {
            let weights = upsample_weights(template, &mesh.positions);
            return Ok(Canonical { mesh, weights });
        }
        let c = extract_canonical(&self.weights, template, resolution);
        if c.mesh.triangles.is_empty() {
            return Err(EngineError::Input(format!(
                "{}: the model's canonical surface is empty at resolution {resolution}",
                self.source
            )));
        }
        if let Some(path) = cache {
            if let Some(parent) = path.parent() {
                let _ = std::fs::create_dir_all(parent);
            }
            let _ = crate::files::write_atomic(&path, &mesh_bytes(&c.mesh));
        }
        Ok(c)
    }
}

/// A model folder on disk: a given one, or the bundled model unpacked into a temporary folder
/// that is removed when this value is dropped.
#[derive(Debug)]
pub struct ModelFolder {
    path: PathBuf,
    _unpacked: Option<tempfile::TempDir>,
}

impl ModelFolder {
    /// `dir`, or (for `None`) the bundled model's files written to a new temporary folder.
    pub fn open(dir: Option<&Path>) -> std::io::Result<ModelFolder> {
        match dir {
            Some(d) => Ok(ModelFolder {
                path: d.to_path_buf(),
                _unpacked: None,
            }),
            None => {
                let tmp = tempfile::tempdir()?;
                LoadedModel::write_bundled(tmp.path())?;
                Ok(ModelFolder {
                    path: tmp.path().to_path_buf(),
                    _unpacked: Some(tmp),
                })
            }
        }
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

const MAGIC: &[u8; 8] = b"PHRITCM1";

/// Part of the canonical-mesh cache key: bump it whenever extraction (narrow band, fast RefNet
/// kernels, marching cubes) can give another mesh for the same weights, so that meshes cached
/// by an older build are extracted again rather than reused.
const EXTRACTION_VERSION: u64 = 2;

fn mesh_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(24 + mesh.positions.len() * 12 + mesh.triangles.len() * 12);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(mesh.positions.len() as u64).to_le_bytes());
    out.extend_from_slice(&(mesh.triangles.len() as u64).to_le_bytes());
    for p in &mesh.positions {
        for c in p.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// Reads a cached mesh; anything malformed reads as "not cached".
fn read_mesh(path: &Path) -> Option<TriMesh> {
    let b = std::fs::read(path).ok()?;
    if b.len() < 24 || &b[..8] != MAGIC {
        return None;
    }
    let nv = u64::from_le_bytes(b[8..16].try_into().ok()?) as usize;
    let nt = u64::from_le_bytes(b[16..24].try_into().ok()?) as usize;
    if b.len()
        != 24usize
            .checked_add(nv.checked_mul(12)?)?
            .checked_add(nt.checked_mul(12)?)?
    {
        return None;
    }
    let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let u = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let positions: Vec<Vec3> = (0..nv)
        .map(|i| Vec3::new(f(24 + 12 * i), f(28 + 12 * i), f(32 + 12 * i)))
        .collect();
    let base = 24 + 12 * nv;
    let triangles: Vec<[u32; 3]> = (0..nt)
        .map(|i| [u(base + 12 * i), u(base + 12 * i + 4), u(base + 12 * i + 8)])
        .collect();
    let valid = positions.iter().all(|p| p.is_finite())
        && triangles.iter().flatten().all(|&i| (i as usize) < nv);
    valid.then_some(TriMesh {
        positions,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_cache_round_trips_and_rejects_garbage() {
        let mesh = TriMesh {
            positions: vec![Vec3::X, Vec3::Y, Vec3::Z],
            triangles: vec![[0, 1, 2]],
        };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.bin");
        std::fs::write(&p, mesh_bytes(&mesh)).unwrap();
        let back = read_mesh(&p).unwrap();
        assert_eq!(back.positions, mesh.positions);
        assert_eq!(back.triangles, mesh.triangles);
        let mut bad = mesh_bytes(&mesh);
        bad[24 + 36] = 9; // triangle index out of range
        std::fs::write(&p, &bad).unwrap();
        assert!(read_mesh(&p).is_none());
        std::fs::write(&p, &bad[..30]).unwrap();
        assert!(read_mesh(&p).is_none());
    }
}
