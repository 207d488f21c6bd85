//! A seeded, real-looking test clip: the template's rest skeleton moving smoothly between
//! named presets under a slow global rotation and translation, and detector-like noise to
//! add to it. The motion tests and `phrit sequence demo` use the same clip.

use glam::{Mat3, Vec3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

use super::Frame;
use crate::formats::{Format, Recording, Track};
use crate::skeleton::kinematics::{Articulation, NamedPose, forward};
use crate::skeleton::{JointAngles, NUM_KEYPOINTS, Skeleton};

/// Frame rate of the synthetic clip.
pub const SYNTHETIC_FPS: f32 = 30.0;
/// Seconds spent moving from one preset to the next.
const SECONDS_PER_POSE: f32 = 1.2;

/// Detector-like noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseOptions {
    /// Standard deviation of the Gaussian noise on each coordinate (metres).
    pub sigma_m: f32,
    /// Fraction of frames with one outlier keypoint.
    pub outlier_fraction: f32,
    /// Distance of an outlier keypoint from its true place (metres).
    pub outlier_m: f32,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for NoiseOptions {
    fn default() -> Self {
        NoiseOptions {
            sigma_m: 0.003,
            outlier_fraction: 0.02,
            outlier_m: 0.02,
            seed: 1,
        }
    }
}

/// Smoothstep `3s² − 2s³`: eases in and out, so the motion has no velocity jumps.
fn ease(s: f32) -> f32 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The articulation between `a` and `b` at fraction `s`.
fn blend(a: &Articulation, b: &Articulation, s: f32) -> Articulation {
    let lerp = |x: JointAngles, y: JointAngles| JointAngles {
        flexion: x.flexion + (y.flexion - x.flexion) * s,
        abduction: x.abduction + (y.abduction - x.abduction) * s,
    };
    Articulation {
        angles: std::array::from_fn(|f| {
            std::array::from_fn(|l| lerp(a.angles[f][l], b.angles[f][l]))
        }),
    }
}

/// A clean clip of `frames` frames at [`SYNTHETIC_FPS`] of `rest` (its hand and bone
/// lengths): presets in a seeded order, eased from one to the next, the whole hand turning
/// slowly (up to about 30°) and drifting a few centimetres about 40 cm in front of the camera.
pub fn synthetic_frames(rest: &Skeleton, seed: u64, frames: usize) -> Vec<Frame> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let rest_art = Articulation::of(rest);
    let per_pose = (SECONDS_PER_POSE * SYNTHETIC_FPS) as usize;
    let keys: Vec<Articulation> = (0..frames / per_pose + 2)
        .map(|_| {
            let p = NamedPose::ALL[rng.random_range(0..NamedPose::ALL.len())];
            p.articulation(&rest_art)
        })
        .collect();
    let phase: [f32; 4] = std::array::from_fn(|_| rng.random_range(0.0..std::f32::consts::TAU));
    let wrist = rest.keypoints()[0];
    (0..frames)
        .map(|i| {
            let t = i as f32 / SYNTHETIC_FPS;
            let k = i / per_pose;
            let s = ease((i % per_pose) as f32 / per_pose as f32);
            let art = blend(&keys[k], &keys[k + 1], s);
            let kp = forward(rest, &art, None);
            let w = std::f32::consts::TAU;
            let turn = Mat3::from_rotation_y(0.5 * (w * t / 7.0 + phase[0]).sin())
                * Mat3::from_rotation_x(0.3 * (w * t / 5.0 + phase[1]).sin());
            let shift = Vec3::new(
                0.04 * (w * t / 6.0 + phase[2]).sin(),
                0.03 * (w * t / 4.0 + phase[3]).sin(),
                0.4,
            );
            kp.map(|p| turn * (p - wrist) + shift)
        })
        .collect()
}

/// The clean synthetic clip of the bundled template's right hand as a recording.
pub fn synthetic_clip(
    seed: u64,
    frames: usize,
) -> Result<Recording, crate::template::TemplateError> {
    let rest = crate::Template::bundled()?.rest;
    let mut rec = Recording::new(Format::Phrit);
    rec.fps = Some(SYNTHETIC_FPS);
    rec.hands = vec![Track::new(
        rest.hand(),
        synthetic_frames(&rest, seed, frames),
    )];
    Ok(rec)
}

/// `frames` with Gaussian noise on every coordinate, and in a random `outlier_fraction` of
/// frames one random keypoint moved `outlier_m` in a random direction.
pub fn add_noise_to_frames(frames: &[Frame], opts: &NoiseOptions) -> Vec<Frame> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let sigma = if opts.sigma_m.is_finite() {
        opts.sigma_m.max(0.0)
    } else {
        0.0
    };
    frames
        .iter()
        .map(|f| {
            let mut out = f.map(|p| {
                let z: [f32; 3] = std::array::from_fn(|_| rng.sample(StandardNormal));
                p + Vec3::from(z) * sigma
            });
            if rng.random::<f32>() < opts.outlier_fraction {
                let j = rng.random_range(0..NUM_KEYPOINTS);
                let d = loop {
                    let v = Vec3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    if let Some(u) = v.try_normalize().filter(|_| v.length() <= 1.0) {
                        break u;
                    }
                };
                out[j] += d * opts.outlier_m;
            }
            out
        })
        .collect()
}

/// `rec` with [`add_noise_to_frames`] applied to every hand.
pub fn add_noise(rec: &Recording, opts: &NoiseOptions) -> Recording {
    let mut out = rec.clone();
    for (h, t) in out.hands.iter_mut().enumerate() {
        let o = NoiseOptions {
            seed: opts.seed.wrapping_add(h as u64),
            ..*opts
        };
        t.frames = add_noise_to_frames(&t.frames, &o);
    }
    out
}
