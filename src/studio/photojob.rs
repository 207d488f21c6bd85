//! The studio's fit to a photo, off the UI thread: a thread that reads and checks the photo,
//! its 2D keypoints and its camera ([`crate::fit::inputs::read_photo_input`], as `phrit fit
//! --keypoints2d` does), then runs the 2D fit ([`crate::fit::fit_image`]) and sends back the
//! input and the result, or the error naming the file. Unlike [`super::fitjob`] it has no
//! live progress: the whole fit takes a fraction of a second in a release build.

use std::sync::mpsc;

use crate::fit::inputs::{PRIOR_SAMPLES, PhotoFiles, PhotoInput, read_photo_input};
use crate::fit::photo::image::{ImageFit, ImageFitOptions, ShapePrior, fit_image};
use crate::skeleton::Skeleton;

/// A finished photo fit: what was read, and the fitted hand (camera coordinates).
pub type PhotoFitResult = Result<(PhotoInput, ImageFit), String>;

/// A running photo fit.
pub struct PhotoFitJob {
    rx: mpsc::Receiver<PhotoFitResult>,
    /// The files being fitted.
    pub files: PhotoFiles,
}

impl PhotoFitJob {
    /// Starts reading `files` and fitting the template's rest skeleton `rest` to them (with
    /// the hand's own `proportions` when known: a personal model's); `wake` is called when
    /// the result is ready (to repaint the UI).
    pub fn start(
        files: PhotoFiles,
        rest: Skeleton,
        proportions: Option<Skeleton>,
        wake: Box<dyn Fn() + Send>,
    ) -> PhotoFitJob {
        let (tx, rx) = mpsc::channel();
        let job_files = files.clone();
        std::thread::spawn(move || {
            let result = read_photo_input(&job_files)
                .map_err(|e| e.to_string())
                .and_then(|input| {
                    let prior = ShapePrior::synthetic(&rest, PRIOR_SAMPLES);
                    let fit = fit_image(
                        &rest,
                        &input.camera,
                        &input.observation(None, proportions),
                        &prior,
                        &ImageFitOptions::default(),
                    )
                    .map_err(|e| format!("{}: {e}", input.keypoints_name))?;
                    Ok((input, fit))
                });
            let _ = tx.send(result);
            wake();
        });
        PhotoFitJob { rx, files }
    }

    /// The result, once the fit has finished (`None` while it runs).
    pub fn poll(&self) -> Option<PhotoFitResult> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err("the photo fit stopped".into())),
        }
    }
}

/// A photo's hands as *File › Open photo…* finds them: the photo, its (default) camera, and
/// every hand detected and fitted ([`crate::fit::fit_photo`]).
#[derive(Clone, Debug)]
pub struct DetectedPhoto {
    /// The photo.
    pub photo: image::RgbImage,
    /// The default camera of its size.
    pub camera: crate::camera::pinhole::Camera,
    /// The photo's file.
    pub name: String,
    /// The hands, one of each side at most (none: the palm detector found no hand).
    pub hands: Vec<crate::fit::DetectedFit>,
    /// The video frame it is, for a re-detected frame.
    pub frame: Option<usize>,
    /// Whether its hands were found in boxes the user drew ([`PhotoSource::Boxed`]).
    pub boxed: bool,
}

/// What *Open photo…* reads: a file, or a video frame already in memory (*Re-detect frame*).
#[derive(Clone, Debug)]
pub enum PhotoSource {
    /// A PNG or JPEG file.
    File(std::path::PathBuf),
    /// Frame `frame` of the video `name`, seen by `camera`.
    Frame {
        /// The frame.
        image: image::RgbImage,
        /// The video's camera.
        camera: crate::camera::pinhole::Camera,
        /// The video's file.
        name: String,
        /// The frame's index.
        frame: usize,
    },
    /// The photo already shown, `name`, seen by `camera`: the hand in each of `boxes` (drawn
    /// by the user where the palm detector found none).
    Boxed {
        /// The photo.
        image: image::RgbImage,
        /// Its camera.
        camera: crate::camera::pinhole::Camera,
        /// Its file.
        name: String,
        /// Where the hands are.
        boxes: Vec<crate::detector::HandBox>,
    },
}

/// A running *Open photo…*: the photo read, its hands detected and fitted on a thread.
pub struct DetectPhotoJob {
    rx: mpsc::Receiver<Result<DetectedPhoto, String>>,
}

impl DetectPhotoJob {
    /// Starts reading the photo (`source`), detecting its hands and fitting them (the
    /// template's rest skeleton `rest`; the hands' own skeletons `proportions` when known, as
    /// [`crate::fit::PhotoFitOptions::proportions`] takes them); `wake` is called when the
    /// result is ready.
    pub fn start(
        source: PhotoSource,
        rest: Skeleton,
        proportions: Vec<Skeleton>,
        wake: Box<dyn Fn() + Send>,
    ) -> DetectPhotoJob {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let result = (|| -> Result<DetectedPhoto, String> {
                let (photo, camera, name, frame, boxes) = match source {
                    PhotoSource::File(path) => {
                        let name = path.display().to_string();
                        let photo = crate::files::read_image(&path).map_err(|e| e.to_string())?;
                        let (w, h) = photo.dimensions();
                        let camera = crate::camera::pinhole::Camera::default_for(w, h)
                            .map_err(|e| format!("{name}: {e}"))?;
                        (photo, camera, name, None, Vec::new())
                    }
                    PhotoSource::Frame {
                        image,
                        camera,
                        name,
                        frame,
                    } => (image, camera, name, Some(frame), Vec::new()),
                    PhotoSource::Boxed {
                        image,
                        camera,
                        name,
                        boxes,
                    } => (image, camera, name, None, boxes),
                };
                let boxed = !boxes.is_empty();
                let label = match frame {
                    Some(f) => format!("{name}: frame {f}"),
                    None => name.clone(),
                };
                let detector = crate::detector::Detector::shared()?;
                let prior = ShapePrior::synthetic(&rest, PRIOR_SAMPLES);
                let options = crate::fit::PhotoFitOptions {
                    boxes,
                    proportions,
                    ..Default::default()
                };
                let hands =
                    match crate::fit::fit_photo(detector, &photo, &camera, &rest, &prior, &options)
                    {
                        Ok(hands) => hands,
                        // A photo with no hand the palm detector sees is still shown, for a
                        // box to be drawn on it.
                        Err(crate::fit::PhotoFitError::NoHand(None)) if frame.is_none() => {
                            Vec::new()
                        }
                        Err(e) => return Err(format!("{label}: {e}")),
                    };
                Ok(DetectedPhoto {
                    photo,
                    camera,
                    name,
                    hands,
                    frame,
                    boxed,
                })
            })();
            let _ = tx.send(result);
            wake();
        });
        DetectPhotoJob { rx }
    }

    /// The result, once the job has finished (`None` while it runs).
    pub fn poll(&self) -> Option<Result<DetectedPhoto, String>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err("opening the photo stopped".into())),
        }
    }
}
