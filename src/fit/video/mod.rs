//! Fitting a video: every frame's hands found by the detector's tracker (each hand followed
//! from its last crop, with its identity and side, the palm detector at an interval), each
//! hand fitted to its 2D landmarks with its world landmarks as the 3D prior, in the camera's
//! coordinates, every fit after a hand's first started from its last
//! ([`crate::fit::photo::image::fit_image_from`]); then the hands as one [`Recording`] (one
//! track per side, gaps filled, the video's times), which [`crate::motion::clean()`] turns
//! into a clip with one skeleton.
//!
//! Frames are pushed one at a time ([`VideoFitter::push`]), so a caller decodes, shows
//! progress and cancels as it likes. Another tool's 2D keypoints of a video's frames (a
//! folder of OpenPose files, [`crate::fit::photo::keypoint_frames`]) are lifted the same way
//! ([`VideoFitter::for_keypoints`], [`VideoFitter::push_keypoints`]): each hand fitted from
//! its last fit, then the same recording.
//!
//! A clip shows one hand (per side) throughout, so before the recording is made each side's
//! frames are fitted again with one shape, the clip's own ([`VideoFitter::share_shape`]):
//! the shape prior centred on the median of the frames' shapes, [`CLIP_SHAPE_SIGMA`] times
//! as wide as the population's. Each frame's depth then follows from the same hand, and the
//! clean-up's one skeleton matches what the frames show.

pub mod clip_eval;

use std::time::Instant;

use glam::Vec2;
use image::RgbImage;

use crate::camera::pinhole::Camera;
use crate::detector::{
    DetectedHand, Detector, DetectorOptions, HandTracker, TrackedHand, TrackerOptions,
};
use crate::fit::error::VideoFitError;
use crate::fit::photo::image::{
    ImageFit, ImageFitOptions, ImageObservation, Origin, ShapePrior, fit_image, fit_image_from,
};
use crate::fit::photo::keypoint_frames::{check_keypoint_frames, read_keypoint_folder};
use crate::fit::photo::keypoints2d::{Keypoints2d, Read2dOptions};
use crate::fit::shared::params::SCALE;
use crate::formats::{Format, ImageSpace, ImageTrack, Recording, Track, fill_gaps};
use crate::hand::Hand;
use crate::motion::clip::median;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};

/// How a video is fitted.
#[derive(Clone, Debug)]
pub struct VideoFitOptions {
    /// The detector's thresholds and number of hands.
    pub detector: DetectorOptions,
    /// How often the palm detector looks for new hands.
    pub tracker: TrackerOptions,
    /// The per-frame 2D fit.
    pub fit: ImageFitOptions,
    /// Landmarks at or below this confidence are not fitted.
    pub min_confidence: f32,
    /// Whether the detector's world landmarks bind each frame's fit (bone lengths, angles
    /// and with them the depth); without, the shape prior alone gives the depth.
    pub world_prior: bool,
    /// Boxes around hands on the first frame (pixels), for hands the palm detector misses:
    /// each is followed from there ([`HandTracker::seed`]).
    pub first_boxes: Vec<crate::detector::HandBox>,
    /// The person's own hands' skeletons in any pose (a personal model's, fits to scans of
    /// them; one of each side at most), when known: each frame's fit of a hand is bound to
    /// the proportions of the one of its side, else of the first, mirrored, and with them the
    /// depth ([`ImageObservation::with_proportions_of`]); empty: none.
    pub proportions: Vec<Skeleton>,
    /// Whether each side's frames are fitted again with one shape, the clip's own
    /// ([`VideoFitter::share_shape`]); unused when [`VideoFitOptions::proportions`] are given.
    pub clip_shape: bool,
}

/// How wide the prior of a clip's own shape is, in units of the population prior's σ.
pub const CLIP_SHAPE_SIGMA: f32 = 0.3;

/// Fewest frames of a side from which the clip's own shape is taken (fewer keep the
/// population prior).
pub const CLIP_SHAPE_MIN_FRAMES: usize = 5;

/// How much wider than the population's the shape prior of each frame's first fit is, for
/// keypoints given at a file's noise, when the clip's shape is shared: each frame then says
/// more of its own shape, and their median is less drawn to the population's mean. (At the
/// detector's noise a frame says too little, and the first fits keep the population prior.)
pub const CLIP_FIRST_PASS_WIDEN: f32 = 2.0;

impl Default for VideoFitOptions {
    fn default() -> Self {
        VideoFitOptions {
            detector: DetectorOptions::default(),
            tracker: TrackerOptions::default(),
            fit: ImageFitOptions::default(),
            min_confidence: crate::fit::photo::image::DEFAULT_MIN_CONFIDENCE,
            world_prior: true,
            first_boxes: Vec::new(),
            proportions: Vec::new(),
            clip_shape: true,
        }
    }
}

/// One hand in one frame: what the detector saw (or a keypoint file holds) and the fit.
#[derive(Clone, Debug)]
pub struct FittedHand {
    /// The tracker's id of the hand (the same while it is followed; a keypoint file's hands
    /// are 0 on the right, 1 on the left).
    pub id: usize,
    /// The detection (its side the track's vote); `None` for a keypoint file's hand.
    pub detected: Option<DetectedHand>,
    /// The 2D keypoints' confidence (0 where missing; the keypoints are `observation.points`).
    pub confidence: [f32; NUM_KEYPOINTS],
    /// What was fitted (the keypoints, their weights and noise, the 3D prior).
    pub observation: ImageObservation,
    /// The fit, in camera coordinates.
    pub fit: ImageFit,
}

/// One frame's hands.
#[derive(Clone, Debug)]
pub struct FrameHands {
    /// The frame's time in the video (s).
    pub time: f32,
    /// The hands found and fitted.
    pub hands: Vec<FittedHand>,
    /// Hands found but not fitted, with why.
    pub unfitted: Vec<(Hand, String)>,
    /// Wall-clock seconds the detector took on the frame.
    pub detect_seconds: f32,
    /// Wall-clock seconds the fits took.
    pub fit_seconds: f32,
}

/// A folder of per-frame 2D keypoint files to lift to 3D ([`lift_keypoint_folder`]).
#[derive(Clone, Debug)]
pub struct KeypointFolder {
    /// The folder.
    pub dir: std::path::PathBuf,
    /// The camera, and the name its errors give it; `None`: the default camera of the image
    /// size the files state.
    pub camera: Option<(Camera, String)>,
    /// The frames' rate (the files hold no times).
    pub fps: f32,
    /// Only the first this many frames.
    pub frames: Option<usize>,
}

/// Lifts `folder`'s 2D keypoints to 3D as a video's hands are fitted: its files read in frame
/// order ([`read_keypoint_folder`]) and checked against the camera
/// ([`check_keypoint_frames`]), frame `i` fitted at `i / fps` seconds
/// ([`VideoFitter::push_keypoints`]), `progress(done, total)` after each (`false` from it
/// cancels). Returns the fitter (its [`VideoFitter::recording`] is the clip) and the
/// reading's notes.
pub fn lift_keypoint_folder(
    folder: &KeypointFolder,
    template_rest: &Skeleton,
    prior: ShapePrior,
    options: VideoFitOptions,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<(VideoFitter, Vec<String>), VideoFitError> {
    if !(folder.fps.is_finite() && folder.fps > 0.0) {
        return Err(VideoFitError::BadFps { fps: folder.fps });
    }
    let mut frames = read_keypoint_folder(&folder.dir, &Read2dOptions::default(), folder.frames)?;
    let (camera, camera_name) = match &folder.camera {
        Some((c, name)) => (*c, name.clone()),
        None => {
            let stated = frames
                .iter()
                .flat_map(|f| &f.hands)
                .find_map(|h| h.image_size)
                .ok_or(VideoFitError::NoImageSize)?;
            let c = Camera::default_for(stated.0, stated.1)?;
            (c, "the default camera".to_string())
        }
    };
    let notes = check_keypoint_frames(&mut frames, &camera, &camera_name, options.min_confidence)?;
    let mut fitter = VideoFitter::for_keypoints(camera, template_rest, prior, options);
    for (i, f) in frames.iter().enumerate() {
        fitter.push_keypoints(&f.hands, i as f32 / folder.fps);
        if !progress(i + 1, frames.len()) {
            return Err(VideoFitError::Cancelled);
        }
    }
    Ok((fitter, notes))
}

/// How many hands [`VideoFitter::share_shape_with`] fits again between two progress reports.
const SHAPE_BATCH: usize = 32;

/// A hand's 2D keypoints' confidence, as given.
type Seen = [f32; NUM_KEYPOINTS];

/// Fits the frames of one video, in order.
pub struct VideoFitter {
    /// The detector's tracker (`None` for a keypoint sequence).
    tracker: Option<HandTracker>,
    camera: Camera,
    template_rest: Skeleton,
    prior: ShapePrior,
    options: VideoFitOptions,
    frames: Vec<FrameHands>,
    /// Whether [`VideoFitter::share_shape`] has run.
    shared: bool,
}

impl VideoFitter {
    /// A fitter for a video seen by `camera`; `detector`'s networks are shared (its options
    /// are replaced by `options.detector`), `template_rest` is the template's rest skeleton
    /// and `prior` the 2D fit's shape prior.
    pub fn new(
        detector: &Detector,
        camera: Camera,
        template_rest: &Skeleton,
        prior: ShapePrior,
        options: VideoFitOptions,
    ) -> VideoFitter {
        let detector = detector.with_options(options.detector);
        VideoFitter {
            tracker: Some(HandTracker::new(detector, options.tracker)),
            camera,
            template_rest: template_rest.clone(),
            prior,
            options,
            frames: Vec::new(),
            shared: false,
        }
    }

    /// The camera the fits are in.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Detects and fits the hands of the next frame (at `time` seconds); `frame` errors name
    /// the frame's index.
    pub fn push(&mut self, image: &RgbImage, time: f32) -> Result<&FrameHands, VideoFitError> {
        let frame = self.frames.len();
        if image.dimensions() != (self.camera.width, self.camera.height) {
            return Err(VideoFitError::Size {
                frame,
                image: image.dimensions(),
                camera: (self.camera.width, self.camera.height),
            });
        }
        let Some(tracker) = self.tracker.as_mut() else {
            return Err(VideoFitError::NotImages);
        };
        let started = Instant::now();
        if frame == 0 && !self.options.first_boxes.is_empty() {
            tracker
                .seed(image, &self.options.first_boxes)
                .map_err(|error| VideoFitError::Detect { frame, error })?;
        }
        let tracked = tracker
            .next(image)
            .map_err(|error| VideoFitError::Detect { frame, error })?;
        let detect_seconds = started.elapsed().as_secs_f32();
        let hands = tracked
            .into_iter()
            .map(|t: TrackedHand| {
                let obs = ImageObservation::detected(
                    &t.detected,
                    self.options.min_confidence,
                    self.options.world_prior,
                )
                .with_proportions_of(&self.options.proportions);
                let seen = t.detected.confidence();
                (t.id, obs, seen, Some(t.detected))
            })
            .collect();
        Ok(self.fit_frame(time, hands, started, detect_seconds))
    }

    /// A fitter for another tool's 2D keypoints of a video's frames seen by `camera` (no
    /// detector; frames go in with [`VideoFitter::push_keypoints`]).
    pub fn for_keypoints(
        camera: Camera,
        template_rest: &Skeleton,
        prior: ShapePrior,
        options: VideoFitOptions,
    ) -> VideoFitter {
        VideoFitter {
            tracker: None,
            camera,
            template_rest: template_rest.clone(),
            prior,
            options,
            frames: Vec::new(),
            shared: false,
        }
    }

    /// Fits the next frame's hands from their 2D keypoints (at `time` seconds; one hand of
    /// each side at most, checked against the camera), each side from its last fit; the
    /// detector's own files with its noise, others' as keypoint files.
    pub fn push_keypoints(&mut self, hands: &[Keypoints2d], time: f32) -> &FrameHands {
        let started = Instant::now();
        let hands = hands
            .iter()
            .map(|k| {
                let obs = ImageObservation {
                    hand: k.hand,
                    points: k.points,
                    weights: k.weights(self.options.min_confidence),
                    world: None,
                    proportions: None,
                    points_from: if k.from_detector {
                        Origin::Detector
                    } else {
                        Origin::Given
                    },
                    world_from: Origin::Given,
                }
                .with_proportions_of(&self.options.proportions);
                let id = usize::from(k.hand == Hand::Left);
                (id, obs, k.confidence, None)
            })
            .collect();
        self.fit_frame(time, hands, started, 0.0)
    }

    /// Fits one frame's hands (`(id, observation, confidence, detection)`), each
    /// from the last frame's fit of the same id, and keeps the frame.
    fn fit_frame(
        &mut self,
        time: f32,
        hands: Vec<(usize, ImageObservation, Seen, Option<DetectedHand>)>,
        started: Instant,
        detect_seconds: f32,
    ) -> &FrameHands {
        let frame = self.frames.len();
        let last: Vec<FittedHand> = self
            .frames
            .last()
            .map(|f| f.hands.clone())
            .unwrap_or_default();
        let wide = ShapePrior {
            sigma: self.prior.sigma.map(|s| s * CLIP_FIRST_PASS_WIDEN),
            ..self.prior.clone()
        };
        let fit_one = |(id, obs, _, _): &(usize, ImageObservation, Seen, Option<DetectedHand>)| {
            let prior = match self.widens(obs) {
                true => &wide,
                false => &self.prior,
            };
            let before = last.iter().find(|h| h.id == *id);
            match before {
                Some(b) => fit_image_from(
                    &self.template_rest,
                    &self.camera,
                    obs,
                    prior,
                    &self.options.fit,
                    &b.fit,
                ),
                None => fit_image(
                    &self.template_rest,
                    &self.camera,
                    obs,
                    prior,
                    &self.options.fit,
                ),
            }
        };
        let fits: Vec<_> = {
            use rayon::prelude::*;
            hands.par_iter().map(fit_one).collect()
        };
        let mut out = FrameHands {
            time,
            hands: Vec::new(),
            unfitted: Vec::new(),
            detect_seconds,
            fit_seconds: started.elapsed().as_secs_f32() - detect_seconds,
        };
        for ((id, obs, confidence, detected), fit) in hands.into_iter().zip(fits) {
            match fit {
                Ok(fit) => {
                    tracing::debug!(
                        "frame {frame}, hand {id} ({}): {:.2} px from {}, wrist at {:?}, {:.3} s",
                        fit.hand,
                        fit.mean_reprojection_px,
                        fit.hypothesis,
                        fit.keypoints[0],
                        fit.seconds
                    );
                    out.hands.push(FittedHand {
                        id,
                        detected,
                        confidence,
                        observation: obs,
                        fit,
                    })
                }
                Err(e) => out.unfitted.push((obs.hand, e.to_string())),
            }
        }
        self.frames.push(out);
        self.frames.last().expect("just pushed")
    }

    /// The frames pushed so far.
    pub fn frames(&self) -> &[FrameHands] {
        &self.frames
    }

    /// Whether `obs`'s first fit takes the widened prior ([`CLIP_FIRST_PASS_WIDEN`]).
    fn widens(&self, obs: &ImageObservation) -> bool {
        self.options.clip_shape && obs.proportions.is_none() && obs.points_from == Origin::Given
    }

    /// Fits each side's frames again, each from its own fit, with the clip's own shape: the
    /// shape prior centred on the median of those frames' shapes (each parameter's), its σ
    /// [`CLIP_SHAPE_SIGMA`] times the population's. A side seen in fewer than
    /// [`CLIP_SHAPE_MIN_FRAMES`] frames keeps the population prior (its frames fitted again
    /// with it where their first fits took the widened one). Runs once (later calls do
    /// nothing), and not at all without [`VideoFitOptions::clip_shape`] or with the hand's
    /// proportions given; a refit that fails keeps the first fit. [`VideoFitter::recording`]
    /// calls it.
    pub fn share_shape(&mut self) {
        // Without a cancel, it cannot fail.
        let _ = self.share_shape_with(&mut |_, _| true);
    }

    /// [`VideoFitter::share_shape`] with `progress(done, total)` (hands refitted) after each
    /// batch; `false` from it cancels: [`VideoFitError::Cancelled`], the frames as they were,
    /// and a later call starts over.
    pub fn share_shape_with(
        &mut self,
        progress: &mut dyn FnMut(usize, usize) -> bool,
    ) -> Result<(), VideoFitError> {
        if self.shared || !self.options.clip_shape || !self.options.proportions.is_empty() {
            self.shared = true;
            return Ok(());
        }
        // Each side's prior, and each hand to fit again: (frame, index in it, its side's prior).
        let mut priors: Vec<ShapePrior> = Vec::new();
        let mut plan: Vec<(usize, usize, usize)> = Vec::new();
        for side in [Hand::Right, Hand::Left] {
            let at: Vec<(usize, usize)> = self
                .frames
                .iter()
                .enumerate()
                .flat_map(|(i, f)| {
                    f.hands
                        .iter()
                        .enumerate()
                        .filter(move |(_, h)| h.fit.hand == side)
                        .map(move |(j, _)| (i, j))
                })
                .collect();
            let hands: Vec<&FittedHand> =
                at.iter().map(|&(i, j)| &self.frames[i].hands[j]).collect();
            let prior = if hands.len() >= CLIP_SHAPE_MIN_FRAMES {
                ShapePrior {
                    mean: std::array::from_fn(|k| {
                        let mut v: Vec<f32> =
                            hands.iter().map(|h| h.fit.params[SCALE + k]).collect();
                        median(&mut v).unwrap_or(self.prior.mean[k])
                    }),
                    sigma: self.prior.sigma.map(|s| s * CLIP_SHAPE_SIGMA),
                }
            } else if hands.iter().any(|h| self.widens(&h.observation)) {
                self.prior.clone()
            } else {
                continue;
            };
            plan.extend(at.into_iter().map(|(i, j)| (i, j, priors.len())));
            priors.push(prior);
        }
        let total = plan.len();
        let mut refits: Vec<Option<ImageFit>> = Vec::with_capacity(total);
        for batch in plan.chunks(SHAPE_BATCH) {
            use rayon::prelude::*;
            refits.par_extend(batch.par_iter().map(|&(i, j, k)| {
                let h = &self.frames[i].hands[j];
                fit_image_from(
                    &self.template_rest,
                    &self.camera,
                    &h.observation,
                    &priors[k],
                    &self.options.fit,
                    &h.fit,
                )
                .ok()
            }));
            if !progress(refits.len(), total) {
                return Err(VideoFitError::Cancelled);
            }
        }
        for ((i, j, _), refit) in plan.into_iter().zip(refits) {
            if let Some(fit) = refit {
                self.frames[i].hands[j].fit = fit;
            }
        }
        self.shared = true;
        Ok(())
    }

    /// The fitted hands as a recording: one track per side that was fitted in any frame
    /// (the right hand first), camera coordinates in metres, the detector's confidence and
    /// 2D landmarks, the frames' times from 0; a side's missing frames are filled from its
    /// neighbours (held before its first and after its last) with confidence 0, so that the
    /// clean-up refills them. Each side's frames are first fitted again with the clip's one
    /// shape ([`VideoFitter::share_shape`]).
    pub fn recording(&mut self) -> Result<Recording, VideoFitError> {
        self.share_shape();
        let n = self.frames.len();
        if n == 0 {
            return Err(VideoFitError::NoFrames);
        }
        let t0 = self.frames[0].time;
        let times: Vec<f32> = self.frames.iter().map(|f| f.time - t0).collect();
        let mut rec = Recording::new(Format::Phrit);
        rec.fps = crate::formats::mean_rate(&times);
        rec.times = Some(times.clone());
        for side in [Hand::Right, Hand::Left] {
            let mut track = Track::missing(side, n);
            let mut points = vec![[Vec2::NAN; NUM_KEYPOINTS]; n];
            let mut seen = 0;
            for (i, f) in self.frames.iter().enumerate() {
                if let Some(h) = f.hands.iter().find(|h| h.fit.hand == side) {
                    track.frames[i] = h.fit.keypoints;
                    track.confidence[i] = h.confidence;
                    points[i] = h.observation.points;
                    seen += 1;
                }
            }
            if seen == 0 {
                continue;
            }
            // A fitted frame gives every keypoint (those the camera did not see too); the
            // frames where the hand was not fitted are filled from them.
            let valid: Vec<[bool; NUM_KEYPOINTS]> = self
                .frames
                .iter()
                .map(|f| [f.hands.iter().any(|h| h.fit.hand == side); NUM_KEYPOINTS])
                .collect();
            if fill_gaps(&mut track.frames, &valid, Some(&times)).is_err() {
                continue;
            }
            track.image = Some(ImageTrack {
                space: ImageSpace::Pixels,
                points,
            });
            if seen < n {
                rec.notes.push(format!(
                    "the {side} hand was fitted in {seen} of {n} frames; the others are filled in"
                ));
            }
            rec.hands.push(track);
        }
        let unfitted: usize = self.frames.iter().map(|f| f.unfitted.len()).sum();
        if unfitted > 0 {
            rec.notes
                .push(format!("{unfitted} detections could not be fitted"));
        }
        if rec.hands.is_empty() {
            return Err(VideoFitError::NoHands);
        }
        Ok(rec)
    }
}
