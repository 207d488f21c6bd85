//! The photo view's picture as plain data: a photo (or a depth image's picture) shown behind
//! the hand, the pinhole camera it was taken with, and its opacity; and the view through that
//! camera ([`OrbitCamera::through`]). After a fit to a photo or a depth image, world
//! coordinates are that camera's, so the hand drawn through it lands on the picture. The GPU
//! side is `crate::app::viewport`; *Fit to photo…* and *Fit to depth…* make these.

use image::RgbImage;

use crate::camera::Camera;
use crate::camera::OrbitCamera;

/// What the picture is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackdropKind {
    /// A photo (PNG or JPEG) fitted by its 2D keypoints.
    Photo,
    /// A depth image's picture (near bright, far dark).
    Depth,
}

/// A picture behind the viewport, seen through its camera.
#[derive(Clone, Debug)]
pub struct Backdrop {
    /// The picture, of the camera's size.
    pub image: RgbImage,
    /// The camera that took it (world = its coordinates).
    pub camera: Camera,
    /// The picture's file, for the UI.
    pub name: String,
    /// Photo or depth.
    pub kind: BackdropKind,
    /// The picture's opacity over the viewport's background (0..1).
    pub opacity: f32,
    /// The 2D keypoints fitted (pixels), drawn as marks in the photo view.
    pub keypoints: Vec<glam::Vec2>,
    /// Each keypoint's confidence in [0, 1] (the detector's), shown by the mark's colour;
    /// empty when there is none (every mark fully confident).
    pub confidence: Vec<f32>,
}

impl Backdrop {
    /// A picture (resized to the camera's size if it is not already: a depth picture always
    /// is, a photo is checked against its camera before it gets here).
    pub fn new(image: RgbImage, camera: Camera, name: String, kind: BackdropKind) -> Backdrop {
        let image = if image.dimensions() == (camera.width, camera.height) {
            image
        } else {
            image::imageops::resize(
                &image,
                camera.width,
                camera.height,
                image::imageops::FilterType::Triangle,
            )
        };
        Backdrop {
            image,
            camera,
            name,
            kind,
            opacity: 1.0,
            keypoints: Vec::new(),
            confidence: Vec::new(),
        }
    }

    /// The view through the picture's camera, aimed `depth` metres ahead (the hand's depth,
    /// so that leaving it for the orbit view turns about the hand).
    pub fn view(&self, depth: f32) -> OrbitCamera {
        OrbitCamera::through(self.camera, depth)
    }

    /// Whether `camera` looks through this picture's camera.
    pub fn seen_by(&self, camera: &OrbitCamera) -> bool {
        camera.lens == Some(self.camera)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_looks_through_the_camera_at_the_hand() {
        let camera = Camera::new(300.0, 300.0, 160.0, 120.0, 320, 240).unwrap();
        let b = Backdrop::new(
            RgbImage::new(160, 120),
            camera,
            "photo.png".into(),
            BackdropKind::Photo,
        );
        assert_eq!(b.image.dimensions(), (320, 240));
        let view = b.view(0.5);
        assert!(b.seen_by(&view));
        assert!((view.target.z - 0.5).abs() < 1e-6);
        assert!(!b.seen_by(&OrbitCamera::default()));
    }
}
