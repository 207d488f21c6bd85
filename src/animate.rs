//! Animated export of a keypoint clip: per-frame skeletons of one hand (after the motion
//! clean-up) go out as a skinned glTF with an animation of its joints, a morph-target glTF of
//! PHRIT's exact surface per frame, BVH, or a PC2 point cache beside an OBJ of the first frame.
//! Two hands ([`export_hands`]) share one skinned glTF or USD layer, or write a file per hand.
//!
//! The bind (rest) pose of the skinned glTF and of the BVH is the template's rest pose with the
//! clip's bone lengths ([`Clip::bind`]); one shape code holds for every frame.

use std::path::{Path, PathBuf};

use glam::Vec3;
use rayon::prelude::*;
use thiserror::Error;

use crate::engine::EngineError;
use crate::export::{self, ExportError, ExportMesh, JointAnimation};
use crate::hand::Hand;
use crate::motion::Frame;
use crate::motion::clip::clip_bone_lengths;
use crate::motion::pose::{compose, decompose};
use crate::posing::{Posing, PosingError};
use crate::skeleton::{NUM_BONES, Skeleton, SkeletonError};
use crate::template::RenderMesh;

/// Why an animated export failed. Nothing is left at the destination when it does.
#[derive(Debug, Error)]
pub enum AnimateError {
    /// A frame's keypoints do not make a skeleton.
    #[error("frame {frame}: {source}")]
    Skeleton {
        /// The frame (from 0).
        frame: usize,
        /// What is wrong with it.
        source: SkeletonError,
    },
    /// The clip itself is unusable (no frames, times that do not increase).
    #[error("{0}")]
    Clip(String),
    /// The destination's extension is not one we write.
    #[error("{}: unknown animation format (use .glb, .gltf, .usda, .usdc, .usdz, .bvh or .pc2)", path.display())]
    UnknownFormat {
        /// The destination.
        path: PathBuf,
    },
    /// The model could not pose a frame.
    #[error("frame {frame}: {source}")]
    Posing {
        /// The frame (from 0).
        frame: usize,
        /// The engine's error.
        source: PosingError,
    },
    /// The model could not be prepared.
    #[error(transparent)]
    Model(#[from] EngineError),
    /// Writing failed.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// One hand's motion: a skeleton and a time per frame.
#[derive(Clone, Debug)]
pub struct Clip {
    /// The hand.
    pub hand: Hand,
    /// Per frame, the skeleton.
    pub frames: Vec<Skeleton>,
    /// Per frame, its time in seconds (strictly increasing, the first 0).
    pub times: Vec<f32>,
}

impl Clip {
    /// A clip from world keypoints (mediapipe order, metres) and frame times in seconds; the
    /// times are shifted to start at 0.
    pub fn new(hand: Hand, keypoints: &[Frame], times: &[f32]) -> Result<Clip, AnimateError> {
        if keypoints.is_empty() {
            return Err(AnimateError::Clip("the clip has no frames".into()));
        }
        if times.len() != keypoints.len() {
            return Err(AnimateError::Clip(format!(
                "{} frames but {} times",
                keypoints.len(),
                times.len()
            )));
        }
        export::check_times(times).map_err(AnimateError::Clip)?;
        let frames = keypoints
            .iter()
            .enumerate()
            .map(|(frame, k)| {
                Skeleton::new(*k, hand).map_err(|source| AnimateError::Skeleton { frame, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let t0 = times[0];
        Ok(Clip {
            hand,
            frames,
            times: times.iter().map(|t| t - t0).collect(),
        })
    }

    /// Frames per second: the clip's mean rate (30 for a single frame).
    pub fn fps(&self) -> f32 {
        export::clip_fps(&self.times)
    }

    /// The clip's bone lengths (per bone, the median over frames).
    pub fn bone_lengths(&self) -> [f32; NUM_BONES] {
        let frames: Vec<Frame> = self.frames.iter().map(|s| *s.keypoints()).collect();
        clip_bone_lengths(&frames)
    }

    /// The bind pose: the template's rest pose (`rest`, a right hand, mirrored for a left
    /// clip) with every bone direction kept and the clip's bone lengths.
    pub fn bind(&self, rest: &Skeleton) -> Result<Skeleton, AnimateError> {
        let hand = self.hand;
        let rest_points: Frame = rest.keypoints().map(|p| hand.mirror_point(p));
        let keypoints = compose(&decompose(&rest_points, None), &self.bone_lengths());
        Skeleton::new(keypoints, hand).map_err(|source| AnimateError::Skeleton { frame: 0, source })
    }
}

/// `posing`'s world-space render mesh of `skel` with shape code `gamma`, as frame `frame`.
fn frame_mesh(
    posing: &Posing,
    gamma: &[f32],
    skel: &Skeleton,
    frame: usize,
) -> Result<RenderMesh, AnimateError> {
    posing
        .pose(skel, gamma)
        .map_err(|source| AnimateError::Posing { frame, source })
}

/// What an animated export writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A skinned glTF whose animation drives the joints (`binary`: `.glb`).
    Skin {
        /// `.glb` rather than `.gltf`.
        binary: bool,
    },
    /// A glTF with every frame's surface as a morph target.
    Morph {
        /// `.glb` rather than `.gltf`.
        binary: bool,
    },
    /// BVH motion of the 21 keypoints.
    Bvh,
    /// A PC2 point cache, with an OBJ of the first frame beside it.
    Pc2,
    /// A USD point cache (`.usda`, `.usdc`, `.usdz`): every frame's surface as time-sampled points.
    UsdPoints,
}

impl Target {
    /// The target a path's extension names; `morph` picks morph targets over a skin for glTF.
    pub fn from_path(path: &Path, morph: bool) -> Option<Target> {
        // USD: UsdSkel (the skin path, routed by the extension) or a point cache.
        if crate::export::usd::is_usd(path) {
            return Some(if morph {
                Target::UsdPoints
            } else {
                Target::Skin { binary: true }
            });
        }
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match (ext.as_str(), morph) {
            ("glb", false) => Target::Skin { binary: true },
            ("gltf", false) => Target::Skin { binary: false },
            ("glb", true) => Target::Morph { binary: true },
            ("gltf", true) => Target::Morph { binary: false },
            ("bvh", _) => Target::Bvh,
            ("pc2", _) => Target::Pc2,
            _ => return None,
        })
    }
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Frames written.
    pub frames: usize,
    /// The clip's frame rate.
    pub fps: f32,
    /// Vertices of the exported mesh (0 for BVH).
    pub vertices: usize,
    /// The files written, the animation first.
    pub files: Vec<PathBuf>,
    /// Their total size in bytes.
    pub bytes: u64,
}

/// Frames posed at once in the streaming exports: enough to keep every core busy, few enough
/// to hold in memory.
fn batch_size() -> usize {
    2 * rayon::current_num_threads().max(1)
}

/// Writes `clip` to `path` as `target`, posed by `posing` with shape code `gamma`. `progress` is called
/// with the number of frames done so far.
pub fn export(
    path: &Path,
    target: Target,
    clip: &Clip,
    posing: &Posing,
    gamma: &[f32],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Summary, AnimateError> {
    let frames = clip.frames.len();
    let mut vertices = 0;
    let files = match target {
        Target::Skin { .. } => {
            let (mesh, skin, animation) = skinned(clip, posing, gamma)?;
            vertices = mesh.positions.len();
            let files = export::export_animated(
                path,
                &ExportMesh {
                    mesh: &mesh,
                    skin: Some(&skin),
                    texture: None,
                },
                &animation,
            )?;
            progress(frames);
            files
        }
        Target::Bvh => {
            let bind = clip.bind(&posing.template().rest)?;
            export::bvh::write(path, &bind, &clip.frames, 1.0 / clip.fps())?;
            progress(frames);
            vec![path.to_path_buf()]
        }
        Target::Morph { .. } => {
            let first = frame_mesh(posing, gamma, &clip.frames[0], 0)?;
            vertices = first.positions.len();
            let mut writer = export::morph::MorphWriter::create(path, &first, &clip.times)?;
            progress(1);
            stream(clip, posing, gamma, 1, progress, |mesh| writer.push(mesh))?;
            writer.finish()?;
            vec![path.to_path_buf()]
        }
        Target::UsdPoints => {
            let (first, cache) = point_cache(clip, posing, gamma, progress)?;
            vertices = first.positions.len();
            let e = ExportMesh {
                mesh: &first,
                skin: None,
                texture: None,
            };
            export::usd::write(path, &e, export::usd::Motion::Points(&cache), clip.fps())?
        }
        Target::Pc2 => {
            let first = frame_mesh(posing, gamma, &clip.frames[0], 0)?;
            vertices = first.positions.len();
            let obj = path.with_extension("obj");
            let mut writer = export::pc2::Pc2Writer::create(path, vertices, frames, 0.0)?;
            writer.push(&first.positions)?;
            progress(1);
            stream(clip, posing, gamma, 1, progress, |mesh| {
                writer.push(&mesh.positions)
            })?;
            let mut files = vec![path.to_path_buf()];
            files.extend(export::export(
                &obj,
                &ExportMesh {
                    mesh: &first,
                    skin: None,
                    texture: None,
                },
            )?);
            writer.finish()?;
            files
        }
    };
    Ok(Summary {
        frames,
        fps: clip.fps(),
        vertices,
        bytes: total_bytes(&files),
        files,
    })
}

/// The first frame's mesh and every frame's surface of `clip`, for a USD point cache.
fn point_cache(
    clip: &Clip,
    posing: &Posing,
    gamma: &[f32],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(RenderMesh, export::usd::PointCache), AnimateError> {
    let first = frame_mesh(posing, gamma, &clip.frames[0], 0)?;
    let mut cache = export::usd::PointCache {
        times: clip.times.clone(),
        positions: vec![first.positions.clone()],
        normals: vec![first.normals.clone()],
    };
    progress(1);
    stream(clip, posing, gamma, 1, progress, |mesh| {
        cache.positions.push(mesh.positions.clone());
        cache.normals.push(mesh.normals.clone());
        Ok(())
    })?;
    Ok((first, cache))
}

/// The size of `files` on disk, in bytes.
fn total_bytes(files: &[PathBuf]) -> u64 {
    files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum()
}

/// A clip's skinned hand: the mesh in the bind pose, its skin, and the joints' animation.
fn skinned(
    clip: &Clip,
    posing: &Posing,
    gamma: &[f32],
) -> Result<(RenderMesh, export::ExportSkin, JointAnimation), AnimateError> {
    let bind = clip.bind(&posing.template().rest)?;
    let mesh = frame_mesh(posing, gamma, &bind, 0)?;
    let skin = posing.skin(&bind);
    let animation = JointAnimation {
        times: clip.times.clone(),
        world_from_joint: clip.frames.iter().map(export::joint_transforms).collect(),
    };
    Ok((mesh, skin, animation))
}

/// The file a two-hand export writes for `hand` in the formats that hold one hand per file
/// (morph glTF, BVH, PC2): `clip.bvh` → `clip-right.bvh`, `clip-left.bvh`.
pub fn hand_path(path: &Path, hand: Hand) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "clip".to_string(), |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(e) => format!("{stem}-{hand}.{}", e.to_string_lossy()),
        None => format!("{stem}-{hand}"),
    };
    path.with_file_name(name)
}

/// Exports one clip per hand (one or two, the same frames and times): a skinned glTF holds
/// every hand in one file (a mesh and skin per hand, named `right hand` and `left hand`, one
/// animation moving them all), and so does USD (UsdSkel or a point cache: a prim per hand
/// under `/Hands`); the other targets hold one hand per file, so two hands write one file each
/// at [`hand_path`]. One shape code holds for both hands.
pub fn export_hands(
    path: &Path,
    target: Target,
    clips: &[Clip],
    posing: &Posing,
    gamma: &[f32],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Summary, AnimateError> {
    match clips {
        [] => return Err(AnimateError::Clip("no hands to animate".into())),
        [one] => return export(path, target, one, posing, gamma, progress),
        _ => {}
    }
    let (first, rest) = clips.split_first().expect("two or more");
    if let Some(c) = rest.iter().find(|c| c.times != first.times) {
        return Err(AnimateError::Clip(format!(
            "the {} hand's frame times differ from the {} hand's",
            c.hand, first.hand
        )));
    }
    let frames = first.frames.len();
    if let Target::Skin { .. } = target {
        let parts = clips
            .iter()
            .map(|c| Ok((c.hand, skinned(c, posing, gamma)?)))
            .collect::<Result<Vec<_>, AnimateError>>()?;
        let items: Vec<(ExportMesh, &JointAnimation, Hand)> = parts
            .iter()
            .map(|(hand, (mesh, skin, animation))| {
                let e = ExportMesh {
                    mesh,
                    skin: Some(skin),
                    texture: None,
                };
                (e, animation, *hand)
            })
            .collect();
        let files = export::export_animated_scene(path, &items)?;
        progress(frames);
        return Ok(Summary {
            frames,
            fps: first.fps(),
            vertices: parts.iter().map(|p| p.1.0.positions.len()).sum(),
            bytes: total_bytes(&files),
            files,
        });
    }
    if let Target::UsdPoints = target {
        return usd_point_caches(path, clips, posing, gamma, progress);
    }
    let mut total = Summary {
        frames,
        fps: first.fps(),
        vertices: 0,
        files: Vec::new(),
        bytes: 0,
    };
    for c in clips {
        match export(&hand_path(path, c.hand), target, c, posing, gamma, progress) {
            Ok(s) => {
                total.vertices += s.vertices;
                total.files.extend(s.files);
                total.bytes += s.bytes;
            }
            Err(e) => {
                // All or nothing: the other hand's files go too.
                for f in &total.files {
                    let _ = std::fs::remove_file(f);
                }
                return Err(e);
            }
        }
    }
    Ok(total)
}

/// Two or more hands' point caches in one USD layer (`/Hands/RightHand`, `/Hands/LeftHand`).
fn usd_point_caches(
    path: &Path,
    clips: &[Clip],
    posing: &Posing,
    gamma: &[f32],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Summary, AnimateError> {
    let caches = clips
        .iter()
        .map(|c| point_cache(c, posing, gamma, progress))
        .collect::<Result<Vec<_>, AnimateError>>()?;
    let hands: Vec<(ExportMesh, &export::usd::PointCache, Hand)> = caches
        .iter()
        .zip(clips)
        .map(|((mesh, cache), c)| {
            let e = ExportMesh {
                mesh,
                skin: None,
                texture: None,
            };
            (e, cache, c.hand)
        })
        .collect();
    let fps = clips[0].fps();
    let files = export::export_point_caches(path, &hands)?;
    Ok(Summary {
        frames: clips[0].frames.len(),
        fps,
        vertices: caches.iter().map(|(m, _)| m.positions.len()).sum(),
        bytes: total_bytes(&files),
        files,
    })
}

/// Poses frames `start..` in parallel batches and hands each mesh, in order, to `sink`.
fn stream(
    clip: &Clip,
    posing: &Posing,
    gamma: &[f32],
    start: usize,
    progress: &(dyn Fn(usize) + Sync),
    mut sink: impl FnMut(&RenderMesh) -> Result<(), ExportError>,
) -> Result<(), AnimateError> {
    let frames = clip.frames.len();
    let mut at = start;
    while at < frames {
        let end = (at + batch_size()).min(frames);
        let meshes: Vec<RenderMesh> = (at..end)
            .into_par_iter()
            .map(|f| frame_mesh(posing, gamma, &clip.frames[f], f))
            .collect::<Result<_, _>>()?;
        for (mesh, f) in meshes.iter().zip(at..end) {
            if let Some(v) = mesh.positions.iter().position(|p: &Vec3| !p.is_finite()) {
                return Err(AnimateError::Clip(format!(
                    "frame {f}: the model produced a non-finite vertex ({v})"
                )));
            }
            sink(mesh)?;
        }
        at = end;
        progress(at);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::synthetic::synthetic_frames;
    use crate::template::Template;
    use glam::{Affine3A, Quat};

    fn clip(hand: Hand, frames: usize) -> (Template, Clip) {
        let t = Template::bundled().expect("bundled template");
        let rest =
            Skeleton::new(t.rest.keypoints().map(|p| hand.mirror_point(p)), hand).expect("rest");
        let keypoints = synthetic_frames(&rest, 7, frames);
        let times: Vec<f32> = (0..frames).map(|f| 0.5 + f as f32 / 30.0).collect();
        let clip = Clip::new(hand, &keypoints, &times).expect("clip");
        (t, clip)
    }

    fn nothing(_: usize) {}

    #[test]
    fn clips_start_at_zero_and_refuse_bad_times_and_keypoints() {
        let (_, c) = clip(Hand::Right, 4);
        assert_eq!(c.times[0], 0.0);
        assert!((c.fps() - 30.0).abs() < 1e-3);
        let k: Vec<Frame> = c.frames.iter().map(|s| *s.keypoints()).collect();
        let err = Clip::new(Hand::Right, &k, &[0.0, 0.1, 0.1, 0.2]).expect_err("equal times");
        assert!(err.to_string().contains("frame 2"), "{err}");
        let mut bad = k.clone();
        bad[3][5] = bad[3][6];
        let err = Clip::new(Hand::Right, &bad, &[0.0, 0.1, 0.2, 0.3]).expect_err("zero bone");
        assert!(err.to_string().starts_with("frame 3"), "{err}");
        assert!(Clip::new(Hand::Right, &[], &[]).is_err());
    }

    #[test]
    fn the_bind_pose_has_the_clips_bone_lengths() {
        for hand in [Hand::Right, Hand::Left] {
            let (t, c) = clip(hand, 12);
            let bind = c.bind(&t.rest).expect("bind");
            assert_eq!(bind.hand(), hand);
            for (a, b) in bind.bone_lengths().iter().zip(c.bone_lengths()) {
                assert!((a - b).abs() < 1e-6);
            }
        }
    }

    /// World positions of the first skin's joints at keyframe `f`, from the animation's
    /// samplers.
    fn animated_joints(
        doc: &gltf::Document,
        buffers: &[gltf::buffer::Data],
        f: usize,
    ) -> Vec<Vec3> {
        animated_skin_joints(doc, buffers, f, 0)
    }

    /// World positions of skin `which`'s joints at keyframe `f`, from the animation's samplers.
    fn animated_skin_joints(
        doc: &gltf::Document,
        buffers: &[gltf::buffer::Data],
        f: usize,
        which: usize,
    ) -> Vec<Vec3> {
        let anim = doc.animations().next().expect("an animation");
        let mut local: Vec<Affine3A> = doc
            .nodes()
            .map(|n| {
                let (t, r, _) = n.transform().decomposed();
                Affine3A::from_rotation_translation(Quat::from_array(r), Vec3::from(t))
            })
            .collect();
        let mut t_of = vec![None; local.len()];
        let mut r_of = vec![None; local.len()];
        for ch in anim.channels() {
            let reader = ch.reader(|b| Some(&buffers[b.index()]));
            let node = ch.target().node().index();
            match reader.read_outputs().expect("outputs") {
                gltf::animation::util::ReadOutputs::Translations(it) => {
                    t_of[node] = it.map(Vec3::from).nth(f)
                }
                gltf::animation::util::ReadOutputs::Rotations(it) => {
                    r_of[node] = it.into_f32().map(Quat::from_array).nth(f)
                }
                _ => {}
            }
        }
        for (k, l) in local.iter_mut().enumerate() {
            if let (Some(t), Some(r)) = (t_of[k], r_of[k]) {
                *l = Affine3A::from_rotation_translation(r, t);
            }
        }
        let mut parent = vec![None; local.len()];
        for n in doc.nodes() {
            for c in n.children() {
                parent[c.index()] = Some(n.index());
            }
        }
        let world = |mut k: usize| {
            let mut m = local[k];
            while let Some(p) = parent[k] {
                m = local[p] * m;
                k = p;
            }
            m
        };
        let skin = doc.skins().nth(which).expect("a skin");
        skin.joints()
            .map(|j| world(j.index()).translation.into())
            .collect()
    }

    #[test]
    fn a_skinned_clip_puts_every_joint_on_its_keypoint_for_both_hands() {
        let dir = tempfile::tempdir().expect("tempdir");
        for hand in [Hand::Right, Hand::Left] {
            let (t, c) = clip(hand, 9);
            let path = dir.path().join(format!("{hand}.glb"));
            let target = Target::from_path(&path, false).expect("glb");
            let s = export(&path, target, &c, &Posing::lbs(&t), &[], &nothing).expect("export");
            assert_eq!((s.frames, s.files.len()), (9, 1));
            let (doc, buffers, _) = gltf::import(&path).expect("readable glTF");
            let anim = doc.animations().next().expect("animation");
            assert_eq!(anim.channels().count(), 2 * 21);
            let keys = export::joint_keypoints();
            for f in [0, 4, 8] {
                let joints = animated_joints(&doc, &buffers, f);
                for (k, p) in joints.iter().enumerate() {
                    let want = c.frames[f].keypoints()[keys[k]];
                    assert!((*p - want).length() < 1e-5, "{hand} frame {f} joint {k}");
                }
            }
        }
    }

    #[test]
    fn two_hands_share_one_skinned_gltf_or_write_a_file_each() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (t, right) = clip(Hand::Right, 7);
        let (_, left) = clip(Hand::Left, 7);
        let clips = [right, left];
        let path = dir.path().join("both.glb");
        let target = Target::from_path(&path, false).expect("glb");
        let s =
            export_hands(&path, target, &clips, &Posing::lbs(&t), &[], &nothing).expect("export");
        assert_eq!((s.frames, s.files.len()), (7, 1));
        let (doc, buffers, _) = gltf::import(&path).expect("readable glTF");
        let names: Vec<_> = doc.meshes().filter_map(|m| m.name()).collect();
        assert_eq!(names, ["right hand", "left hand"]);
        assert_eq!(
            doc.animations().count(),
            1,
            "one animation moves both hands"
        );
        let anim = doc.animations().next().expect("animation");
        assert_eq!(anim.channels().count(), 2 * 2 * 21);
        let keys = export::joint_keypoints();
        for (which, c) in clips.iter().enumerate() {
            for f in [0, 6] {
                let joints = animated_skin_joints(&doc, &buffers, f, which);
                for (k, p) in joints.iter().enumerate() {
                    let want = c.frames[f].keypoints()[keys[k]];
                    assert!(
                        (*p - want).length() < 1e-5,
                        "{} frame {f} joint {k}",
                        c.hand
                    );
                }
            }
        }
        // One hand per file in the other formats.
        let bvh = dir.path().join("both.bvh");
        let s =
            export_hands(&bvh, Target::Bvh, &clips, &Posing::lbs(&t), &[], &nothing).expect("bvh");
        assert_eq!(
            s.files,
            [
                dir.path().join("both-right.bvh"),
                dir.path().join("both-left.bvh")
            ]
        );
        assert!(s.files.iter().all(|f| f.exists()) && !bvh.exists());
        // A USD point cache holds both hands in one layer, each with its own frames.
        let usd = dir.path().join("both.usda");
        let s = export_hands(
            &usd,
            Target::UsdPoints,
            &clips,
            &Posing::lbs(&t),
            &[],
            &nothing,
        )
        .expect("usd");
        assert_eq!(s.files, std::slice::from_ref(&usd));
        let text = std::fs::read_to_string(&usd).expect("usda");
        for prim in ["def Xform \"RightHand\"", "def Xform \"LeftHand\""] {
            assert!(text.contains(prim), "{prim}");
        }
        let right = text.find("\"RightHand\"").expect("right");
        let left = text.find("\"LeftHand\"").expect("left");
        let samples = |t: &str| t.matches("point3f[] points.timeSamples").count();
        assert_eq!(
            (samples(&text[right..left]), samples(&text[left..])),
            (1, 1)
        );
        // Clips on different clocks are refused, and nothing is written.
        let (_, short) = clip(Hand::Left, 5);
        let clips = [clips[0].clone(), short];
        let err = export_hands(
            &dir.path().join("x.glb"),
            target,
            &clips,
            &Posing::lbs(&t),
            &[],
            &nothing,
        )
        .expect_err("different times");
        assert!(err.to_string().contains("frame times differ"), "{err}");
        assert!(!dir.path().join("x.glb").exists());
    }

    #[test]
    fn morph_targets_and_the_point_cache_hold_every_frames_surface() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (t, c) = clip(Hand::Left, 5);
        let want: Vec<RenderMesh> = c
            .frames
            .iter()
            .map(|s| frame_mesh(&Posing::lbs(&t), &[], s, 0).expect("mesh"))
            .collect();
        for name in ["m.glb", "m.gltf"] {
            let path = dir.path().join(name);
            let done = std::sync::Mutex::new(Vec::new());
            let target = Target::from_path(&path, true).expect("morph");
            export(&path, target, &c, &Posing::lbs(&t), &[], &|n| {
                done.lock().expect("lock").push(n)
            })
            .expect("export");
            assert_eq!(done.into_inner().expect("lock").last(), Some(&5));
            let (doc, buffers, _) = gltf::import(&path).expect("readable glTF");
            let prim = doc
                .meshes()
                .next()
                .expect("mesh")
                .primitives()
                .next()
                .expect("prim");
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let base: Vec<Vec3> = reader
                .read_positions()
                .expect("positions")
                .map(Vec3::from)
                .collect();
            let targets: Vec<Vec<Vec3>> = reader
                .read_morph_targets()
                .map(|(p, _, _)| p.expect("positions").map(Vec3::from).collect())
                .collect();
            assert_eq!(targets.len(), 4, "{name}");
            for (f, mesh) in want.iter().enumerate() {
                for (v, p) in mesh.positions.iter().enumerate() {
                    let got = if f == 0 {
                        base[v]
                    } else {
                        base[v] + targets[f - 1][v]
                    };
                    assert!((got - *p).length() < 1e-6, "{name} frame {f} vertex {v}");
                }
            }
        }
        let path = dir.path().join("c.pc2");
        let s = export(&path, Target::Pc2, &c, &Posing::lbs(&t), &[], &nothing).expect("export");
        assert!(
            s.files
                .iter()
                .any(|f| f.extension().is_some_and(|e| e == "obj"))
        );
        let (start, frames) = export::pc2::read(&std::fs::read(&path).expect("read")).expect("pc2");
        assert_eq!((start, frames.len()), (0.0, 5));
        for (got, mesh) in frames.iter().zip(&want) {
            assert_eq!(got, &mesh.positions);
        }
    }

    #[test]
    fn a_failed_export_leaves_no_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (_, c) = clip(Hand::Right, 3);
        let lbs = Posing::lbs(&Template::bundled().expect("template"));
        let first = frame_mesh(&lbs, &[], &c.frames[0], 0).expect("mesh");
        let path = dir.path().join("x.glb");
        let mut w = export::morph::MorphWriter::create(&path, &first, &c.times).expect("writer");
        let mut short = first.clone();
        short.positions.pop();
        assert!(w.push(&short).is_err());
        assert!(w.finish().is_err(), "two of three frames are missing");
        let mut pc =
            export::pc2::Pc2Writer::create(&dir.path().join("x.pc2"), 3, 2, 0.0).expect("pc2");
        pc.push(&[Vec3::ZERO; 3]).expect("a frame");
        assert!(pc.finish().is_err());
        let left: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").collect();
        assert!(left.is_empty(), "files left behind: {left:?}");
        assert!(Target::from_path(Path::new("a.fbx"), false).is_none());
    }
}
