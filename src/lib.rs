//! phrit: a parametric hand model with an implicit template (PHRIT), in Rust.
//!
//! Data flows one way: keypoints → [`skeleton`] (frames, θ, bone features) → deformation
//! ([`lbs`] for the baseline) → [`mesh`] → [`export`].
//!
//! Modules:
//! - [`hand`]: left/right and the mirror between them.
//! - [`skeleton`]: the 21-keypoint skeleton, bone frames, part LCS, θ and bone features.
//! - [`geometry`]: triangle-mesh primitives (closest points, rays, normals, welding).
//! - [`template`]: the bundled WebXR hand and the generic skinned-glTF importer.
//! - [`lbs`]: the rigid-part linear-blend-skinning baseline.
//! - [`mesh`]: posed render meshes.
//! - [`pose_file`]: keypoint JSON files.
//! - [`formats`]: keypoint files of detectors and datasets (and phrit sequences), read into one
//!   recording type; detection, joint orders, units, gap filling and writers.
//! - [`export`]: glTF/GLB and OBJ writers, with atomic writes.
//! - [`model`]: the PHRIT networks, losses and reference inference (burn).
//! - [`engine`]: the fast per-frame inference engine (gemm + rayon).
//! - [`studio`]: the studio's GUI-free core; `app` (feature `gui`): its window.
//! - [`train`], [`eval`], [`data`], [`metrics`], [`render`]: training, evaluation, scans, scores and previews.

#![warn(missing_docs)]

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
