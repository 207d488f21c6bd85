//! *File › Open video…* off the UI thread: the video decoded (ffmpeg), its hands followed and
//! fitted frame by frame ([`crate::fit::VideoFitter`], as `phrit track` does) and cleaned
//! into a clip ([`crate::motion::clean()`]); the frames are kept (up to [`MAX_FRAME_BYTES`]) to
//! show behind the hand at each playhead position. Boxes around hands on the first frame
//! (*Find a hand in a box…*) seed the tracker for hands the palm detector misses; a video in
//! which no hand is found comes back with no clip, to be shown for a box. *File › Open
//! keypoint folder…* is the same job on another tool's per-frame 2D keypoint files
//! ([`crate::fit::video::lift_keypoint_folder`], as `phrit track FOLDER`), with no frames to
//! show. Progress is a frame count, then the hands fitted again with the clip's one shape; a
//! cancel stops at the next frame or batch.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use image::RgbImage;

use crate::camera::pinhole::Camera;
use crate::detector::HandBox;
use crate::fit::VideoFitError;
use crate::fit::inputs::PRIOR_SAMPLES;
use crate::fit::photo::image::ShapePrior;
use crate::fit::video::{KeypointFolder, VideoFitOptions, VideoFitter, lift_keypoint_folder};
use crate::formats::{Format, Recording};
use crate::hand::Hand;
use crate::motion::{CleanOptions, Smoothing};
use crate::skeleton::Skeleton;

/// The most bytes of decoded frames kept for the backdrop (later frames are not shown).
pub const MAX_FRAME_BYTES: usize = 1 << 30;

/// One frame's detected landmarks of one hand (px) with their confidence; `None` where the
/// hand was not seen.
pub type SeenFrame = Option<Vec<(glam::Vec2, f32)>>;

/// Per side, per frame, a clip's fitted 2D keypoints ([`TrackedVideo::seen`]).
pub type SeenSides = Vec<(Hand, Vec<SeenFrame>)>;

/// A tracked video.
#[derive(Clone, Debug)]
pub struct TrackedVideo {
    /// The video's file.
    pub path: PathBuf,
    /// The video's file, as shown.
    pub name: String,
    /// The boxes on its first frame the tracker was seeded with.
    pub boxes: Vec<HandBox>,
    /// The default camera of its frame size (the clip is in its coordinates).
    pub camera: Camera,
    /// The cleaned clip: one track per side, the frames' times (no track where no hand was
    /// found in any frame).
    pub clip: Recording,
    /// Frames per second of the clip.
    pub fps: f32,
    /// The decoded frames, from the first (fewer than the clip's when they would pass
    /// [`MAX_FRAME_BYTES`]).
    pub frames: Vec<RgbImage>,
    /// Per side, per frame, the detected 2D landmarks (px) where the hand was seen, with
    /// each one's confidence.
    pub seen: SeenSides,
    /// Whether the clip was lifted from a folder of 2D keypoint files (no frames to show;
    /// `path` is the folder).
    pub from_keypoints: bool,
}

/// Where a [`VideoJob`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobProgress {
    /// Tracking: frames done, and the number the video states (when it does).
    Frames(usize, Option<usize>),
    /// Fitting each frame's hand again with the clip's one shape: hands done, of how many.
    Shape(usize, usize),
}

/// The shape stage's (done, total), shared with the job's thread (total 0: not begun).
type ShapeCount = Arc<(AtomicUsize, AtomicUsize)>;

/// A running *Open video…*.
pub struct VideoJob {
    rx: mpsc::Receiver<Result<TrackedVideo, String>>,
    done: Arc<AtomicUsize>,
    total: Option<usize>,
    shape: ShapeCount,
    cancel: Arc<AtomicBool>,
    /// The video's file.
    pub path: PathBuf,
}

impl VideoJob {
    /// Opens the video at `path` (its size and frame count now, so that a file that is not a
    /// video fails at once) and starts tracking it on a thread, the hands in `boxes` (on its
    /// first frame, pixels) followed from there; `rest` is the template's rest skeleton,
    /// `proportions` the hand's own when known (a personal model's), `wake` is called after
    /// each frame and at the end.
    pub fn start(
        path: PathBuf,
        rest: Skeleton,
        proportions: Option<Skeleton>,
        boxes: Vec<HandBox>,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> Result<VideoJob, String> {
        let mut reader = crate::files::VideoReader::open(&path).map_err(|e| e.to_string())?;
        let total = reader.frame_count;
        let (tx, rx) = mpsc::channel();
        let done = Arc::new(AtomicUsize::new(0));
        let shape = ShapeCount::default();
        let cancel = Arc::new(AtomicBool::new(false));
        let (job_done, job_cancel) = (Arc::clone(&done), Arc::clone(&cancel));
        let job_shape = Arc::clone(&shape);
        let name = path.display().to_string();
        let job_path = path.clone();
        std::thread::spawn(move || {
            let result = (|| -> Result<TrackedVideo, String> {
                let (w, h) = reader.size;
                let camera = Camera::default_for(w, h).map_err(|e| format!("{name}: {e}"))?;
                let detector = crate::detector::Detector::shared()?;
                let prior = ShapePrior::synthetic(&rest, PRIOR_SAMPLES);
                let options = VideoFitOptions {
                    first_boxes: boxes.clone(),
                    proportions: proportions.into_iter().collect(),
                    ..VideoFitOptions::default()
                };
                let mut fitter = VideoFitter::new(detector, camera, &rest, prior, options);
                let mut frames = Vec::new();
                let mut bytes = 0;
                while let Some((frame, time)) = reader.next_frame().map_err(|e| e.to_string())? {
                    if job_cancel.load(Ordering::Relaxed) {
                        return Err(format!("{name}: cancelled"));
                    }
                    fitter
                        .push(&frame, time as f32)
                        .map_err(|e| format!("{name}: {e}"))?;
                    bytes += frame.as_raw().len();
                    if bytes <= MAX_FRAME_BYTES {
                        frames.push(frame);
                    }
                    job_done.fetch_add(1, Ordering::Relaxed);
                    wake();
                }
                let (clip, seen) = finish(&mut fitter, &name, &job_shape, &job_cancel, &*wake)?;
                let fps = clip.fps.unwrap_or(reader.fps as f32);
                Ok(TrackedVideo {
                    path: job_path,
                    name: name.clone(),
                    boxes,
                    camera,
                    clip,
                    fps,
                    frames,
                    seen,
                    from_keypoints: false,
                })
            })();
            let _ = tx.send(result);
            wake();
        });
        Ok(VideoJob {
            rx,
            done,
            total,
            shape,
            cancel,
            path,
        })
    }

    /// Starts lifting `folder`'s 2D keypoint files to a clip on a thread (as `phrit track
    /// FOLDER` does; `rest`, `proportions` and `wake` as for [`VideoJob::start`]).
    pub fn start_folder(
        folder: KeypointFolder,
        rest: Skeleton,
        proportions: Option<Skeleton>,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> VideoJob {
        let (tx, rx) = mpsc::channel();
        let done = Arc::new(AtomicUsize::new(0));
        let shape = ShapeCount::default();
        let cancel = Arc::new(AtomicBool::new(false));
        let (job_done, job_cancel) = (Arc::clone(&done), Arc::clone(&cancel));
        let job_shape = Arc::clone(&shape);
        let path = folder.dir.clone();
        let name = path.display().to_string();
        std::thread::spawn(move || {
            let result = (|| -> Result<TrackedVideo, String> {
                let prior = ShapePrior::synthetic(&rest, PRIOR_SAMPLES);
                let options = VideoFitOptions {
                    proportions: proportions.into_iter().collect(),
                    ..VideoFitOptions::default()
                };
                let mut progress = |n: usize, _: usize| {
                    job_done.store(n, Ordering::Relaxed);
                    wake();
                    !job_cancel.load(Ordering::Relaxed)
                };
                let (mut fitter, _) =
                    lift_keypoint_folder(&folder, &rest, prior, options, &mut progress).map_err(
                        |e| match e {
                            VideoFitError::NoImageSize => format!(
                                "{name}: its files do not state the image's size: choose the camera (K.json) too"
                            ),
                            e => format!("{name}: {e}"),
                        },
                    )?;
                let (clip, seen) = finish(&mut fitter, &name, &job_shape, &job_cancel, &*wake)?;
                if clip.hands.is_empty() {
                    return Err(format!("{name}: no hand in any file"));
                }
                Ok(TrackedVideo {
                    path: folder.dir.clone(),
                    name: name.clone(),
                    boxes: Vec::new(),
                    camera: *fitter.camera(),
                    fps: clip.fps.unwrap_or(folder.fps),
                    clip,
                    frames: Vec::new(),
                    seen,
                    from_keypoints: true,
                })
            })();
            let _ = tx.send(result);
            wake();
        });
        VideoJob {
            rx,
            done,
            total: None,
            shape,
            cancel,
            path,
        }
    }

    /// Frames tracked so far (and the number the video states), or once they are all
    /// tracked, the hands fitted again with the clip's shape.
    pub fn progress(&self) -> JobProgress {
        match self.shape.1.load(Ordering::Relaxed) {
            0 => JobProgress::Frames(self.done.load(Ordering::Relaxed), self.total),
            n => JobProgress::Shape(self.shape.0.load(Ordering::Relaxed), n),
        }
    }

    /// Asks the job to stop at the next frame or batch (it then reports "cancelled").
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The result, once the job has finished (`None` while it runs).
    pub fn poll(&self) -> Option<Result<TrackedVideo, String>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err("tracking the video stopped".into())),
        }
    }
}

/// A fitter's frames with the clip's one shape ([`VideoFitter::share_shape_with`], counted in
/// `shape`, stopped by `cancel`), cleaned into a clip (no track where no hand was found), with
/// each side's fitted 2D keypoints per frame.
fn finish(
    fitter: &mut VideoFitter,
    name: &str,
    shape: &ShapeCount,
    cancel: &AtomicBool,
    wake: &(dyn Fn() + Send + Sync),
) -> Result<(Recording, SeenSides), String> {
    let mut progress = |done: usize, total: usize| {
        shape.0.store(done, Ordering::Relaxed);
        shape.1.store(total, Ordering::Relaxed);
        wake();
        !cancel.load(Ordering::Relaxed)
    };
    if let Err(VideoFitError::Cancelled) = fitter.share_shape_with(&mut progress) {
        return Err(format!("{name}: cancelled"));
    }
    let clip = match fitter.recording() {
        Err(VideoFitError::NoHands) => Recording::new(Format::Phrit),
        raw => {
            let raw = raw.map_err(|e| format!("{name}: {e}"))?;
            let mut opts = CleanOptions::default();
            if raw.frame_count() < 2 {
                opts.smoothing = Smoothing::None;
            }
            crate::motion::clean(&raw, &opts)
                .map_err(|e| format!("{name}: clean-up: {e}"))?
                .0
        }
    };
    let seen = clip
        .hands
        .iter()
        .map(|t| {
            let per_frame = fitter
                .frames()
                .iter()
                .map(|f| {
                    f.hands.iter().find(|h| h.fit.hand == t.hand).map(|h| {
                        h.observation
                            .points
                            .iter()
                            .copied()
                            .zip(h.confidence)
                            .collect()
                    })
                })
                .collect();
            (t.hand, per_frame)
        })
        .collect();
    Ok((clip, seen))
}
