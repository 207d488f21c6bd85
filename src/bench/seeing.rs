//! `phrit bench --detector`: the detector's time per photo and per hand, by stage (the palm
//! stage: letterbox, network, decoding; the landmark stage: crop and network, per hand), in
//! rounds between which the caller can time another detector on the same photos (MediaPipe's
//! Python package, interleaved, so their ratio comes from one run); and the whole pipeline of
//! `phrit track` (tracking, fits, clean-up) over a video's frames held in memory.

use std::time::Instant;

use image::RgbImage;
use serde::Serialize;

use crate::detector::Detector;
use crate::fit::photo::image::ShapePrior;
use crate::fit::video::{VideoFitOptions, VideoFitter};
use crate::motion::{CleanOptions, clean};
use crate::skeleton::Skeleton;

use super::median;

/// The detector's timings on a set of photos.
#[derive(Clone, Debug, Serialize)]
pub struct DetectorBench {
    /// Photos timed.
    pub photos: usize,
    /// Hands found in them (one round).
    pub hands: usize,
    /// Rounds over all the photos.
    pub rounds: usize,
    /// Median time of a whole detection of one photo (ms).
    pub photo_ms: f64,
    /// Total detection time over the rounds divided by the hands found in them (ms).
    pub hand_ms: f64,
    /// Median time of the palm stage (letterbox, network, decoding) of a photo (ms).
    pub palm_ms: f64,
    /// Median time of the landmark stage (crop, network) of one hand (ms).
    pub landmark_ms: f64,
    /// Threads of the pool the detector ran in.
    pub threads: usize,
}

/// Times `detector` on `photos` for `rounds` rounds; `between(r)` runs after round `r` (for
/// another detector's round on the same photos).
pub fn detector(
    detector: &Detector,
    photos: &[RgbImage],
    rounds: usize,
    mut between: impl FnMut(usize),
) -> DetectorBench {
    let rounds = rounds.max(1);
    // Warm-up: the networks' first runs allocate.
    for p in photos {
        let _ = detector.detect(p);
    }
    let (mut whole, mut palm, mut landmark) = (Vec::new(), Vec::new(), Vec::new());
    let mut hands = 0;
    let mut total = 0.0;
    for r in 0..rounds {
        for p in photos {
            let s = Instant::now();
            let found = detector.detect(p).map(|h| h.len()).unwrap_or(0);
            let ms = s.elapsed().as_secs_f64() * 1e3;
            whole.push(ms);
            total += ms;
            if r == 0 {
                hands += found;
            }
            let s = Instant::now();
            let palms = detector.palms(p).unwrap_or_default();
            palm.push(s.elapsed().as_secs_f64() * 1e3);
            for pa in palms {
                let rect = pa.hand_rect(p.dimensions());
                let s = Instant::now();
                let _ = detector.hand_in(p, &rect);
                landmark.push(s.elapsed().as_secs_f64() * 1e3);
            }
        }
        between(r);
    }
    DetectorBench {
        photos: photos.len(),
        hands,
        rounds,
        photo_ms: median(whole),
        hand_ms: total / (rounds * hands.max(1)) as f64,
        palm_ms: median(palm),
        landmark_ms: median(landmark),
        threads: rayon::current_num_threads(),
    }
}

/// `phrit track`'s pipeline over a video's frames.
#[derive(Clone, Debug, Serialize)]
pub struct TrackBench {
    /// Frames.
    pub frames: usize,
    /// Their size (px).
    pub size: (u32, u32),
    /// Hands fitted, summed over the frames.
    pub hands: usize,
    /// Detection (tracking, the palm detector at its interval), ms per frame.
    pub detect_ms: f64,
    /// The fits, ms per frame.
    pub fit_ms: f64,
    /// Each side's frames fitted again with the clip's one shape
    /// ([`VideoFitter::share_shape`]), ms per frame.
    pub shape_ms: f64,
    /// The clean-up of the whole clip, ms per frame.
    pub clean_ms: f64,
    /// Everything, ms per frame.
    pub total_ms: f64,
    /// Frames per second of the whole pipeline.
    pub fps: f64,
}

/// Runs `phrit track`'s pipeline (default options, the detector's networks shared) over
/// `frames` (already decoded, at `fps`), seen by the default camera of their size.
pub fn track(
    detector: &Detector,
    template_rest: &Skeleton,
    frames: &[RgbImage],
    fps: f32,
    options: VideoFitOptions,
) -> Option<TrackBench> {
    let (w, h) = frames.first()?.dimensions();
    let camera = crate::camera::pinhole::Camera::default_for(w, h).ok()?;
    let prior = ShapePrior::synthetic(template_rest, crate::fit::inputs::PRIOR_SAMPLES);
    let start = Instant::now();
    let mut fitter = VideoFitter::new(detector, camera, template_rest, prior, options);
    for (i, f) in frames.iter().enumerate() {
        fitter.push(f, i as f32 / fps).ok()?;
    }
    let fitted = start.elapsed().as_secs_f64();
    fitter.share_shape();
    let shaped = start.elapsed().as_secs_f64();
    let rec = fitter.recording().ok()?;
    let _ = clean(&rec, &CleanOptions::default()).ok()?;
    let total = start.elapsed().as_secs_f64();
    let n = frames.len() as f64;
    let detect: f64 = fitter
        .frames()
        .iter()
        .map(|f| f.detect_seconds as f64)
        .sum();
    let fit: f64 = fitter.frames().iter().map(|f| f.fit_seconds as f64).sum();
    Some(TrackBench {
        frames: frames.len(),
        size: (w, h),
        hands: fitter.frames().iter().map(|f| f.hands.len()).sum(),
        detect_ms: detect * 1e3 / n,
        fit_ms: fit * 1e3 / n,
        shape_ms: (shaped - fitted) * 1e3 / n,
        clean_ms: (total - shaped) * 1e3 / n,
        total_ms: total * 1e3 / n,
        fps: n / total,
    })
}
