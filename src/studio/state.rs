//! The studio's UI state as plain data: the session being edited (pose, hand, shape, camera),
//! undo/redo history, the shape space (PCA of the learned identity codes), procedural textures
//! and recent files. Nothing here touches the GPU, so it is all unit-tested.

use std::path::PathBuf;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::camera::OrbitCamera;
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

pub use crate::posing::Mode;

/// How the mesh is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RenderMode {
    /// Lit skin colour.
    Shaded,
    /// The texture through the dense correspondence.
    Textured,
    /// Colours from the 16-part skin weights.
    Parts,
    /// Normals as colours.
    Normals,
    /// Distance to the loaded scan as a heat map.
    Error,
}

impl RenderMode {
    /// Shader mode index (see `shaders/mesh.wgsl`).
    pub fn shader_index(self) -> u32 {
        match self {
            RenderMode::Shaded => 0,
            RenderMode::Textured => 1,
            RenderMode::Parts => 2,
            RenderMode::Normals => 3,
            RenderMode::Error => 4,
        }
    }
}

/// What a drag on a keypoint does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EditMode {
    /// IK for fingertips, rotation for the other finger joints, the whole hand for the wrist
    /// (the default).
    Auto,
    /// Move the keypoint in the view plane (changes bone lengths).
    Free,
    /// Rotate the distal chain about the joint (keeps bone lengths).
    Rotate,
    /// Drag the joint and let its chain back to the palm follow (keeps bone lengths).
    Ik,
    /// Move the whole hand.
    WholeHand,
}

/// The document being edited: everything undo/redo and autosave cover.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    /// World-space keypoints (mediapipe order).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// Which hand.
    pub hand: Hand,
    /// Shape-slider values, in standard deviations along each principal direction.
    pub shape: Vec<f32>,
    /// A training identity whose code replaces the sliders' base, if picked.
    pub identity: Option<usize>,
    /// A fitted shape code, which replaces the sliders' base (before `identity`).
    #[serde(default)]
    pub code: Option<Vec<f32>>,
    /// The view.
    pub camera: OrbitCamera,
    /// The clip being edited, if any (File › Open sequence, or made from scratch).
    #[serde(default)]
    pub timeline: Option<super::Timeline>,
    /// The scene's other hand, of the other side, if any (see [`super::hands`]).
    #[serde(default)]
    pub other: Option<super::SceneHand>,
}

/// Undo/redo stacks of sessions.
#[derive(Clone, Debug, Default)]
pub struct History {
    undo: Vec<Session>,
    redo: Vec<Session>,
}

/// How many edits undo remembers.
pub const HISTORY_LIMIT: usize = 200;

impl History {
    /// Records `before` as the state to return to; clears redo.
    pub fn record(&mut self, before: Session) {
        if self.undo.last() == Some(&before) {
            return;
        }
        self.undo.push(before);
        if self.undo.len() > HISTORY_LIMIT {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Steps back from `current`; `None` when there is nothing to undo.
    pub fn undo(&mut self, current: &Session) -> Option<Session> {
        let s = self.undo.pop()?;
        self.redo.push(current.clone());
        Some(s)
    }

    /// Steps forward from `current`; `None` when there is nothing to redo.
    pub fn redo(&mut self, current: &Session) -> Option<Session> {
        let s = self.redo.pop()?;
        self.undo.push(current.clone());
        Some(s)
    }

    /// Whether undo / redo are available.
    pub fn can(&self) -> (bool, bool) {
        (!self.undo.is_empty(), !self.redo.is_empty())
    }
}

/// Principal directions of the learned identity codes γ.
#[derive(Clone, Debug, Default)]
pub struct ShapeSpace {
    /// The mean code.
    pub mean: Vec<f32>,
    /// Unit principal directions, largest variance first.
    pub directions: Vec<Vec<f32>>,
    /// Standard deviation of the codes along each direction.
    pub sigma: Vec<f32>,
    /// Fraction of the total variance each direction explains.
    pub explained: Vec<f32>,
}

impl ShapeSpace {
    /// PCA of `codes` (rows), keeping up to `k` directions (through the eigenvectors of the
    /// small Gram matrix, by Jacobi rotations).
    pub fn from_codes(codes: &[Vec<f32>], k: usize) -> ShapeSpace {
        let n = codes.len();
        let d = codes.first().map_or(0, Vec::len);
        if n == 0 || d == 0 {
            return ShapeSpace::default();
        }
        let mean: Vec<f32> = (0..d)
            .map(|j| codes.iter().map(|c| c[j]).sum::<f32>() / n as f32)
            .collect();
        let x: Vec<Vec<f64>> = codes
            .iter()
            .map(|c| c.iter().zip(&mean).map(|(a, m)| (a - m) as f64).collect())
            .collect();
        let mut g = vec![vec![0.0f64; n]; n];
        for i in 0..n {
            for j in 0..n {
                g[i][j] = x[i].iter().zip(&x[j]).map(|(a, b)| a * b).sum();
            }
        }
        let (values, vectors) = crate::geometry::symmetric_eigen(g);
        let total: f64 = values.iter().map(|v| v.max(0.0)).sum::<f64>().max(1e-30);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
        let mut space = ShapeSpace {
            mean,
            ..Default::default()
        };
        for &e in order.iter().take(k.min(n.saturating_sub(1)).max(1)) {
            let lambda = values[e];
            if lambda <= 1e-12 {
                break;
            }
            // Direction = Xᵀ v / √λ.
            let dir: Vec<f32> = (0..d)
                .map(|j| {
                    ((0..n).map(|i| x[i][j] * vectors[i][e]).sum::<f64>() / lambda.sqrt()) as f32
                })
                .collect();
            space.directions.push(dir);
            space
                .sigma
                .push((lambda / (n.max(2) - 1) as f64).sqrt() as f32);
            space.explained.push((lambda / total) as f32);
        }
        space
    }

    /// The code for slider values `c` (in σ) added to `base` (the mean when `None`).
    pub fn code(&self, c: &[f32], base: Option<&[f32]>) -> Vec<f32> {
        let mut g = base.map_or_else(|| self.mean.clone(), <[f32]>::to_vec);
        for ((dir, s), &ck) in self.directions.iter().zip(&self.sigma).zip(c) {
            for (o, u) in g.iter_mut().zip(dir) {
                *o += ck * s * u;
            }
        }
        g
    }
}

/// A UV checker (8×8 squares, with a colour gradient so orientation shows).
pub fn checker_texture(size: u32) -> image::RgbaImage {
    image::RgbaImage::from_fn(size, size, |x, y| {
        let (u, v) = (x as f32 / size as f32, y as f32 / size as f32);
        let on = ((x * 8 / size) + (y * 8 / size)).is_multiple_of(2);
        let (r, g) = ((60.0 + 180.0 * u) as u8, (60.0 + 180.0 * v) as u8);
        if on {
            image::Rgba([r, g, 230, 255])
        } else {
            image::Rgba([30, 30, 40, 255])
        }
    })
}

/// A procedural skin albedo: a warm base with low-frequency blotches and fine pores, from
/// hashed value noise (deterministic).
pub fn skin_texture(size: u32) -> image::RgbaImage {
    fn hash(x: i32, y: i32, seed: u32) -> f32 {
        let mut h =
            (x as u32).wrapping_mul(0x8da6_b343) ^ (y as u32).wrapping_mul(0xd816_3841) ^ seed;
        h ^= h >> 13;
        h = h.wrapping_mul(0x5bd1_e995);
        h ^= h >> 15;
        (h & 0xffff) as f32 / 65535.0
    }
    fn noise(u: f32, v: f32, cells: f32, seed: u32) -> f32 {
        let (x, y) = (u * cells, v * cells);
        let (xi, yi) = (x.floor() as i32, y.floor() as i32);
        let (fx, fy) = (x - xi as f32, y - yi as f32);
        let s = |t: f32| t * t * (3.0 - 2.0 * t);
        let (sx, sy) = (s(fx), s(fy));
        let a = hash(xi, yi, seed) * (1.0 - sx) + hash(xi + 1, yi, seed) * sx;
        let b = hash(xi, yi + 1, seed) * (1.0 - sx) + hash(xi + 1, yi + 1, seed) * sx;
        a * (1.0 - sy) + b * sy
    }
    image::RgbaImage::from_fn(size, size, |x, y| {
        let (u, v) = (x as f32 / size as f32, y as f32 / size as f32);
        let blotch = noise(u, v, 6.0, 1) * 0.6 + noise(u, v, 17.0, 2) * 0.4;
        let pores = noise(u, v, 140.0, 3);
        let k = 0.9 + 0.12 * (blotch - 0.5) - 0.05 * (pores - 0.5);
        let red = 0.08 * (noise(u, v, 9.0, 4) - 0.5);
        let c = [(224.0 * (k + red)), (172.0 * k), (150.0 * (k - red * 0.5))];
        image::Rgba([
            c[0].clamp(0.0, 255.0) as u8,
            c[1].clamp(0.0, 255.0) as u8,
            c[2].clamp(0.0, 255.0) as u8,
            255,
        ])
    })
}

/// Most recently used files, newest first, without duplicates.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RecentFiles(pub Vec<PathBuf>);

impl RecentFiles {
    /// Remembers `path` (up to 10).
    pub fn add(&mut self, path: PathBuf) {
        self.0.retain(|p| p != &path);
        self.0.insert(0, path);
        self.0.truncate(10);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session(x: f32) -> Session {
        Session {
            keypoints: [Vec3::splat(x); NUM_KEYPOINTS],
            hand: Hand::Right,
            shape: vec![],
            identity: None,
            code: None,
            camera: OrbitCamera::default(),
            timeline: None,
            other: None,
        }
    }

    #[test]
    fn undo_redo_walk_the_history() {
        let mut h = History::default();
        let (a, b, c) = (session(0.0), session(1.0), session(2.0));
        h.record(a.clone());
        h.record(b.clone());
        assert_eq!(h.undo(&c), Some(b.clone()));
        assert_eq!(h.undo(&b), Some(a.clone()));
        assert_eq!(h.undo(&a), None);
        assert_eq!(h.redo(&a), Some(b.clone()));
        assert_eq!(h.redo(&b), Some(c.clone()));
        assert_eq!(h.redo(&c), None);
        // A new edit clears redo.
        h.undo(&c);
        h.record(session(5.0));
        assert_eq!(h.can(), (true, false));
    }

    #[test]
    fn pca_recovers_the_directions_of_variation() {
        // Codes varying along two known orthogonal directions with σ 3 and 1.
        let d = 8;
        let e0: Vec<f32> = (0..d).map(|j| if j == 2 { 1.0 } else { 0.0 }).collect();
        let e1: Vec<f32> = (0..d).map(|j| if j == 5 { 1.0 } else { 0.0 }).collect();
        let codes: Vec<Vec<f32>> = (0..40)
            .map(|i| {
                let a = 3.0 * ((i as f32) * 0.7).sin();
                let b = ((i as f32) * 1.3).cos();
                (0..d).map(|j| 0.5 + a * e0[j] + b * e1[j]).collect()
            })
            .collect();
        let s = ShapeSpace::from_codes(&codes, 10);
        assert!(s.directions.len() >= 2);
        assert!(s.directions[0][2].abs() > 0.99, "{:?}", s.directions[0]);
        assert!(s.directions[1][5].abs() > 0.99, "{:?}", s.directions[1]);
        assert!(s.sigma[0] > s.sigma[1]);
        assert!((s.explained.iter().sum::<f32>() - 1.0).abs() < 1e-3);
        // Zero sliders give the mean; one σ moves by σ along the direction.
        assert_eq!(s.code(&[0.0; 10], None), s.mean);
        let g = s.code(&[1.0], None);
        let moved: f32 = g
            .iter()
            .zip(&s.mean)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f32>()
            .sqrt();
        assert!((moved - s.sigma[0]).abs() < 1e-4);
    }

    #[test]
    fn recent_files_dedupe_and_cap() {
        let mut r = RecentFiles::default();
        for i in 0..15 {
            r.add(PathBuf::from(format!("{}", i % 12)));
        }
        r.add(PathBuf::from("3"));
        assert_eq!(r.0.len(), 10);
        assert_eq!(r.0[0], PathBuf::from("3"));
        assert_eq!(
            r.0.iter()
                .filter(|p| p.as_path() == std::path::Path::new("3"))
                .count(),
            1
        );
    }
}
