//! phrit: a parametric hand model with an implicit template (PHRIT), in Rust.
//!
//! Data flows one way: keypoints → [`skeleton`] (frames, θ, bone features) → deformation
//! ([`model`], [`engine`]; [`lbs`] for the baseline) → [`mesh`] → [`export`].
//!
//! The modules stand in floors, lowest first; a module imports only modules on the floors
//! below its own (no import runs up, and none across a floor), and the files of one module
//! import each other without circles:
//!
//! 1. [`hand`]: left/right and the mirror between them; [`linalg`]: small dense solves for
//!    the IK drag and fitting; [`files`]: atomic writes and the loaders' shared file error.
//! 2. [`geometry`]: triangle-mesh primitives (closest points, rays, normals, BVH, marching
//!    cubes).
//! 3. [`skeleton`]: the 21-keypoint skeleton, bone frames, part LCS, θ and bone features.
//! 4. [`pose_file`]: keypoint (pose) JSON files; [`detector`]: seeing hands in images
//!    (MediaPipe's palm detector and landmark model on tract).
//! 5. [`formats`]: keypoint files of detectors and datasets (and phrit sequences), read into
//!    one recording type; detection, joint orders, units, gap filling and writers.
//! 6. [`template`]: the bundled WebXR hand and the generic skinned-glTF importer.
//! 7. [`mesh`]: posed render meshes and the part colours; [`export`]: glTF/GLB and OBJ
//!    writers (static, skinned, animated), BVH and PC2.
//! 8. [`lbs`]: the rigid-part linear-blend-skinning baseline; [`metrics`]: surface
//!    distances, IoU, Chamfer and normal consistency; [`camera`]: the pinhole camera, depth
//!    images and masks, the viewer's orbit camera.
//! 9. [`model`]: the PHRIT networks, losses and reference inference (burn).
//! 10. [`data`]: scans, the synthetic scan generator and datasets on disk; [`engine`]: the
//!     fast per-frame inference engine (gemm + rayon; wgpu compute with feature `gpu`);
//!     [`render`]: a software rasteriser for previews, figures and depth images;
//!     [`motion`]: clip clean-up of keypoint sequences (one skeleton per clip, outliers,
//!     One-Euro and offline smoothing) and its metrics.
//! 11. [`posing`]: the one way to pose a hand (PHRIT or LBS) into render meshes and skins.
//! 12. [`animate`]: animated export of a clip (skinned or morph glTF, BVH, PC2 point cache);
//!     [`train`]: the trainer (§3.2), resumable.
//! 13. [`eval`]: held-out reconstruction scores (§4, Table 2); [`fit`]: fitting the model to
//!     a point cloud or scan (Table 3), a photo's 2D keypoints or a depth image.
//!     [`retarget`]: a clip retargeted onto a character's own rigged hand (glTF, VRM; BVH).
//! 14. [`personal`]: a personal model from scans of one hand (fits, the scans carried into
//!     canonical space, RefNet refined for the hand).
//! 15. [`studio`]: the studio's GUI-free core.
//! 16. [`bench`](mod@bench): `phrit bench`'s timings; [`fuzzing`]: the loaders' entry points
//!     shared by the fuzz targets.
//! 17. `app` (feature `gui`): the studio's window. Above it all, the `phrit` binary's `cli`
//!     (feature `cli`).

#![warn(missing_docs)]
#![deny(rustdoc::broken_intra_doc_links)]

pub mod animate;
#[cfg(feature = "gui")]
pub mod app;
pub mod bench;
pub mod camera;
pub mod data;
pub mod detector;
pub mod engine;
pub mod eval;
pub mod export;
pub mod files;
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
pub mod personal;
pub mod pose_file;
pub mod posing;
pub mod render;
pub mod retarget;
pub mod skeleton;
pub mod studio;
pub mod template;
pub mod train;

// --- Exports
pub use hand::Hand;
pub use skeleton::{KeypointOrder, Skeleton, SkeletonError};
pub use template::Template;
