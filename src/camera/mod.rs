//! Cameras and what they see, below both fitting and rendering: the pinhole camera of a photo
//! or depth image ([`pinhole`]), depth images and hand masks ([`depth_image`]), and the
//! viewer's orbit camera ([`orbit`]).

pub mod depth_image;
pub mod orbit;
pub mod pinhole;
pub mod placement;
pub mod view;

pub use depth_image::{DepthError, DepthImage, Mask};
pub use orbit::OrbitCamera;
pub use pinhole::{Camera, CameraError};
