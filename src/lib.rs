//! phrit: a parametric hand model with an implicit template (PHRIT), in Rust.
//!
//! Data flows one way: keypoints → [`skeleton`] (frames, θ, bone features) → deformation
//! ([`model`], [`engine`]; [`lbs`] for the baseline) → [`mesh`] → [`export`].
//!
//! Modules:
//! - [`hand`]: left/right and the mirror between them.
//! - [`skeleton`]: the 21-keypoint skeleton, bone frames, part LCS, θ and bone features.
//! - [`pose_file`]: keypoint (pose) JSON files.
//! - [`formats`]: keypoint files of detectors and datasets (and phrit sequences), read into one
//!   recording type; detection, joint orders, units, gap filling and writers.
//! - [`template`]: the bundled WebXR hand and the generic skinned-glTF importer.
//! - [`geometry`]: triangle-mesh primitives (closest points, rays, normals, BVH, marching cubes).
//! - [`linalg`]: small dense solves for the IK drag and fitting.
//! - [`lbs`]: the rigid-part linear-blend-skinning baseline.
//! - [`model`]: the PHRIT networks, losses and reference inference (burn).
//! - [`engine`]: the fast per-frame inference engine (gemm + rayon; wgpu compute).
//! - [`mesh`]: posed render meshes.
//! - [`export`]: glTF/GLB and OBJ writers (static, skinned, animated), BVH and PC2, with
//!   atomic writes.
//! - [`data`]: scans, the synthetic scan generator and datasets on disk.
//! - [`train`]: the trainer (§3.2), resumable.
//! - [`eval`]: held-out reconstruction scores (§4, Table 2).
//! - [`metrics`]: surface distances, IoU, Chamfer and normal consistency.
//! - [`motion`]: clip clean-up of keypoint sequences (one skeleton per clip, outliers,
//!   One-Euro and offline smoothing) and its metrics.
//! - [`animate`]: animated export of a clip (skinned or morph glTF, BVH, PC2 point cache).
//! - [`fit`]: fitting the model to a point cloud or scan (Table 3).
//! - [`render`]: a software rasteriser for previews and figures.
//! - [`bench`](mod@bench): `phrit bench`'s timings.
//! - [`fuzzing`]: the loaders' entry points shared by the fuzz targets.
//! - [`studio`]: the studio's GUI-free core; `app` (feature `gui`): its window.

#![warn(missing_docs)]
#![deny(rustdoc::broken_intra_doc_links)]

pub mod animate;
#[cfg(feature = "gui")]
pub mod app;
pub mod bench;
pub mod data;
pub mod engine;
pub mod eval;
pub mod export;
pub mod fit;
pub mod formats;
pub mod fuzzing;
pub mod geometry;
pub mod hand;
pub mod lbs;
pub mod linalg;
pub mod mesh;
pub mod metrics;
pub mod model;
pub mod motion;
pub mod pose_file;
pub mod render;
pub mod skeleton;
pub mod studio;
pub mod template;
pub mod train;

// --- Exports
pub use hand::Hand;
pub use skeleton::{KeypointOrder, Skeleton, SkeletonError};
pub use template::Template;
