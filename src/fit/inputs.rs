//! Reading and checking the files of a fit to a photo (the picture, its 2D keypoints, its
//! camera) and of a fit to a depth image (the depth, its camera, a mask), all before anything
//! is fitted or written: the one place `phrit fit` and the studio's *Fit to photo…* and
//! *Fit to depth…* take them from, so both refuse the same input with the same message.
//! The fits themselves are [`crate::fit::photo::image::fit_image`] and [`crate::fit::Fitter::fit`].

use std::path::{Path, PathBuf};

use glam::Vec3;
use image::RgbImage;

use crate::camera::pinhole::{Camera, CameraError};
use crate::fit::depth::crop::{DepthImage, Mask, depth_cloud};
use crate::fit::error::InputError;
use crate::fit::photo::image::{ImageObservation, Origin};
use crate::fit::photo::keypoints2d::{Keypoints2d, Read2dOptions};
use crate::fit::shared::cloud::Cloud;
use crate::hand::Hand;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};

pub use crate::fit::photo::image::{DEFAULT_MIN_CONFIDENCE, PRIOR_SAMPLES};

/// The files of a fit to a photo's 2D keypoints.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhotoFiles {
    /// The 2D keypoint file (phrit's, OpenPose's or MediaPipe's).
    pub keypoints: PathBuf,
    /// The camera file; `None` for the default camera of the image's size.
    pub camera: Option<PathBuf>,
    /// The photo (PNG or JPEG), when there is one.
    pub image: Option<PathBuf>,
    /// Which hand: picks one from a two-hand file or overrides its side (`None`: the file's).
    pub hand: Option<Hand>,
    /// MediaPipe: the image was mirrored (selfie view) before detection.
    pub mirrored_image: bool,
    /// Keypoints at or below this confidence are not used.
    pub min_confidence: f32,
}

/// A photo fit's input, read and checked against each other.
#[derive(Clone, Debug)]
pub struct PhotoInput {
    /// The photo, decoded to RGB (when one was given).
    pub photo: Option<RgbImage>,
    /// The camera: the file's, or the default one of the image's size.
    pub camera: Camera,
    /// The camera file's name, or "the default camera of a W×H image".
    pub camera_name: String,
    /// The 2D keypoints.
    pub keypoints: Keypoints2d,
    /// The keypoint file's name.
    pub keypoints_name: String,
    /// The confidence the keypoints were checked with.
    pub min_confidence: f32,
    /// What the reader chose (which hand of several) and the check changed (keypoints
    /// outside the image dropped).
    pub notes: Vec<String>,
}

impl PhotoInput {
    /// What the 2D fit is given: the keypoints above the confidence threshold, `world`, 3D
    /// keypoints of the same hand in any frame when known, and `proportions`, the hand's own
    /// skeleton in any pose ([`ImageObservation::proportions`]).
    pub fn observation(
        &self,
        world: Option<[Vec3; NUM_KEYPOINTS]>,
        proportions: Option<Skeleton>,
    ) -> ImageObservation {
        ImageObservation {
            hand: self.keypoints.hand,
            points: self.keypoints.points,
            weights: self.keypoints.weights(self.min_confidence),
            world,
            proportions,
            points_from: match self.keypoints.from_detector {
                true => Origin::Detector,
                false => Origin::Given,
            },
            world_from: Origin::Given,
        }
    }
}

/// Decodes a PNG or JPEG photo to upright RGB ([`crate::files::read_image`]).
pub fn read_photo(path: &Path) -> Result<RgbImage, InputError> {
    Ok(crate::files::read_image(path)?)
}

/// Reads a photo fit's files and checks them against each other: the camera's size against
/// the photo's and the keypoint file's, at least [`crate::fit::photo::keypoints2d::MIN_CONFIDENT`]
/// confident keypoints, each inside the image.
pub fn read_photo_input(files: &PhotoFiles) -> Result<PhotoInput, InputError> {
    let photo = files.image.as_deref().map(read_photo).transpose()?;
    let photo_size = photo.as_ref().map(|p| p.dimensions());
    let camera_file = files.camera.as_deref().map(Camera::load).transpose()?;
    let size_hint = photo_size.or(camera_file.map(|c| (c.width, c.height)));
    let kp_name = files.keypoints.display().to_string();
    let keypoints = Keypoints2d::load(
        &files.keypoints,
        &Read2dOptions {
            hand: files.hand,
            image_size: size_hint,
            mirrored_image: files.mirrored_image,
            ..Default::default()
        },
    )?;
    let (camera, camera_name) = match (camera_file, &files.camera) {
        (Some(c), Some(p)) => (c, p.display().to_string()),
        _ => {
            let Some((w, h)) = photo_size.or(keypoints.image_size) else {
                return Err(InputError::NoCamera { path: kp_name });
            };
            let c = Camera::default_for(w, h).map_err(|e| {
                CameraError::File(crate::files::FileError::invalid(
                    kp_name.clone(),
                    e.to_string(),
                ))
            })?;
            (c, format!("the default camera of a {w}×{h} image"))
        }
    };
    if let (Some(size), Some(img)) = (photo_size, &files.image) {
        camera.check_size(&camera_name, &img.display().to_string(), size)?;
    }
    let mut keypoints = keypoints;
    let mut notes = keypoints.notes.clone();
    notes.extend(keypoints.check(&kp_name, &camera, &camera_name, files.min_confidence)?);
    Ok(PhotoInput {
        photo,
        camera,
        camera_name,
        keypoints,
        keypoints_name: kp_name,
        min_confidence: files.min_confidence,
        notes,
    })
}

/// The files of a fit to a depth image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DepthFiles {
    /// The depth image (16-bit PNG or `.npy`).
    pub depth: PathBuf,
    /// The depth camera's file (required: a depth image has no default camera).
    pub camera: PathBuf,
    /// A mask of the hand's pixels, when known.
    pub mask: Option<PathBuf>,
    /// Metres per stored depth unit (`None`: the file's own or the format's default).
    pub depth_scale: Option<f32>,
}

/// A depth fit's input, read and checked.
#[derive(Debug)]
pub struct DepthInput {
    /// The depth image.
    pub depth: DepthImage,
    /// Its camera.
    pub camera: Camera,
    /// The hand's readings as a cloud in camera coordinates, normals towards the camera.
    pub cloud: Cloud,
}

/// Reads a depth fit's files: the depth, the camera (of the depth's size), the mask, and the
/// hand's readings as a cloud ([`depth_cloud`]).
pub fn read_depth_input(files: &DepthFiles) -> Result<DepthInput, InputError> {
    let name = files.depth.display().to_string();
    let depth = DepthImage::load(&files.depth, files.depth_scale)?;
    let camera = Camera::load(&files.camera)?;
    depth.check_camera(&name, &camera, &files.camera.display().to_string())?;
    let mask = files.mask.as_deref().map(Mask::load).transpose()?;
    let cloud = depth_cloud(&depth, &camera, mask.as_ref(), &name)?;
    Ok(DepthInput {
        depth,
        camera,
        cloud,
    })
}
