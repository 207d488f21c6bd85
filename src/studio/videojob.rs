//! *File › Open video…* off the UI thread: the video decoded (ffmpeg), its hands followed and
//! fitted frame by frame ([`crate::fit::VideoFitter`], as `phrit track` does) and cleaned
//! into a clip ([`crate::motion::clean()`]); the frames are kept (up to [`MAX_FRAME_BYTES`]) to
//! show behind the hand at each playhead position. Boxes around hands on the first frame
//! (*Find a hand in a box…*) seed the tracker for hands the palm detector misses; a video in
//! which no hand is found comes back with no clip, to be shown for a box. Progress is a frame
//! count; a cancel stops at the next frame.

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
use crate::fit::video::{VideoFitOptions, VideoFitter};
use crate::formats::{Format, Recording};
use crate::hand::Hand;
use crate::motion::{CleanOptions, Smoothing};
use crate::skeleton::Skeleton;

/// The most bytes of decoded frames kept for the backdrop (later frames are not shown).
pub const MAX_FRAME_BYTES: usize = 1 << 30;

/// One frame's detected landmarks of one hand (px) with their confidence; `None` where the
/// hand was not seen.
pub type SeenFrame = Option<Vec<(glam::Vec2, f32)>>;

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
    pub seen: Vec<(Hand, Vec<SeenFrame>)>,
}

/// A running *Open video…*.
pub struct VideoJob {
    rx: mpsc::Receiver<Result<TrackedVideo, String>>,
    done: Arc<AtomicUsize>,
    total: Option<usize>,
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
        let cancel = Arc::new(AtomicBool::new(false));
        let (job_done, job_cancel) = (Arc::clone(&done), Arc::clone(&cancel));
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
                    proportions,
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
                let fps = clip.fps.unwrap_or(reader.fps as f32);
                let seen =
                    clip.hands
                        .iter()
                        .map(|t| {
                            let per_frame = fitter
                                .frames()
                                .iter()
                                .map(|f| {
                                    f.hands.iter().find(|h| h.fit.hand == t.hand).map(|h| {
                                        h.points.iter().copied().zip(h.confidence).collect()
                                    })
                                })
                                .collect();
                            (t.hand, per_frame)
                        })
                        .collect();
                Ok(TrackedVideo {
                    path: job_path,
                    name: name.clone(),
                    boxes,
                    camera,
                    clip,
                    fps,
                    frames,
                    seen,
                })
            })();
            let _ = tx.send(result);
            wake();
        });
        Ok(VideoJob {
            rx,
            done,
            total,
            cancel,
            path,
        })
    }

    /// Frames tracked so far, and the number the video states (when it does).
    pub fn progress(&self) -> (usize, Option<usize>) {
        (self.done.load(Ordering::Relaxed), self.total)
    }

    /// Asks the job to stop at the next frame (it then reports "cancelled").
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
