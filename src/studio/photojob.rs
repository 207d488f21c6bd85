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
    /// Starts reading `files` and fitting the template's rest skeleton `rest` to them;
    /// `wake` is called when the result is ready (to repaint the UI).
    pub fn start(files: PhotoFiles, rest: Skeleton, wake: Box<dyn Fn() + Send>) -> PhotoFitJob {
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
                        &input.observation(None),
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
