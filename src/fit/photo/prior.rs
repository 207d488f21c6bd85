//! The 2D fit's priors, each in one function, every term in units of its standard deviation:
//! the shape prior ([`ShapePrior`], [`shape_residuals`]), the pose prior
//! ([`pose_residuals`]: joint-limit walls, hinge joints, DIP-PIP coupling, a weak pull to the
//! rest), the finger-synergy prior ([`synergy_residuals`]), the thumb prior
//! ([`thumb_residuals`]) and, with given 3D keypoints, the
//! pull towards their shape and angles ([`given_residuals`]). [`super::image`] adds them to
//! the reprojection error.

use rand::SeedableRng;

use crate::data::synth::IdentityParams;
use crate::fit::shared::params::{
    ANGLES, DIM, LENGTHS, PALM_WIDTH, Params, SCALE, THUMB, angle_index,
};
use crate::skeleton::limits::ranges;
use crate::skeleton::{Finger, NUM_BONES, Skeleton};

/// Number of shape parameters (log scale, log palm width, thumb yaw and pitch, 20 log bone
/// factors): `q[SCALE..ANGLES]`.
pub const SHAPE_DIM: usize = ANGLES - SCALE;

/// The prior on the shape parameters: a mean and a standard deviation for each of
/// `q[SCALE..ANGLES]`, all independent.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapePrior {
    /// Means.
    pub mean: [f32; SHAPE_DIM],
    /// Standard deviations.
    pub sigma: [f32; SHAPE_DIM],
}

/// Smallest standard deviation of a shape parameter (bones the distribution holds fixed, like
/// the middle palmar bone, still vary a little in real hands).
const MIN_SHAPE_SIGMA: f32 = 0.02;

impl ShapePrior {
    /// The statistics of `n` identities drawn from the synthetic identity distribution
    /// ([`IdentityParams::sample`], a fixed seed) in the fit's parameterisation: the log of
    /// the overall scale, palm width and bone-length factors, the thumb's angles.
    pub fn synthetic(template_rest: &Skeleton, n: usize) -> ShapePrior {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x2d_f17);
        let mut sum = [0.0f64; SHAPE_DIM];
        let mut sq = [0.0f64; SHAPE_DIM];
        let n = n.max(2);
        for _ in 0..n {
            let id = IdentityParams::sample(&mut rng, template_rest);
            let mut v = [0.0f32; SHAPE_DIM];
            v[0] = id.scale.ln();
            v[PALM_WIDTH - SCALE] = id.palm_width.ln();
            v[THUMB - SCALE] = id.thumb_yaw;
            v[THUMB + 1 - SCALE] = id.thumb_pitch;
            for b in 0..NUM_BONES {
                v[LENGTHS - SCALE + b] = id.length_factors[b].ln();
            }
            for i in 0..SHAPE_DIM {
                sum[i] += v[i] as f64;
                sq[i] += (v[i] as f64).powi(2);
            }
        }
        let mean = std::array::from_fn(|i| (sum[i] / n as f64) as f32);
        let sigma = std::array::from_fn(|i| {
            let m = sum[i] / n as f64;
            let var = (sq[i] / n as f64 - m * m).max(0.0);
            (var.sqrt() as f32).max(MIN_SHAPE_SIGMA)
        });
        ShapePrior { mean, sigma }
    }
}

/// Standard deviation of the joint-limit walls (rad): a joint 0.02 rad past its range costs
/// as much as one σ of reprojection error.
const LIMIT_SIGMA: f32 = 0.02;
/// Standard deviation of sideways bend at hinge joints (rad).
const HINGE_SIGMA: f32 = 0.05;
/// Standard deviation of the DIP's departure from 0.65 × the PIP's flexion (rad).
const COUPLING_SIGMA: f32 = 0.25;
/// The DIP-PIP flexion coupling ratio (as the synthetic poses and real fingers have it).
const COUPLING: f32 = 0.65;
/// Standard deviation of the weak pull of every joint angle towards the rest pose (rad).
const POSE_SIGMA: f32 = 1.2;
/// How tightly given 3D keypoints bind the fit: the standard deviations of the shape
/// parameters and of the joint angles (rad) about theirs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GivenSigmas {
    /// Of the shape parameters (log scale and proportions); `None`: the shape is left to the
    /// shape prior.
    pub shape: Option<f32>,
    /// Of the joint angles (rad); `None`: the pose is left free.
    pub angle: Option<f32>,
}

impl GivenSigmas {
    /// Known 3D keypoints (a skeleton measured in 3D): their shape and angles, tightly.
    pub const EXACT: GivenSigmas = GivenSigmas {
        shape: Some(0.01),
        angle: Some(0.15),
    };

    /// The hand's own skeleton in another pose (a personal model's, a scan fit's): its
    /// proportions as tightly as [`GivenSigmas::EXACT`]'s, its pose not at all.
    pub const PROPORTIONS: GivenSigmas = GivenSigmas {
        shape: Some(0.01),
        angle: None,
    };

    /// A detector's world landmarks, `angle` rad apart from the hand's: their joint angles
    /// as a prior of that width, their bone lengths not at all (the detector's hand is a
    /// generic one, not this person's).
    pub fn detector(angle: f32) -> GivenSigmas {
        GivenSigmas {
            shape: None,
            angle: Some(angle),
        }
    }
}

/// The shape prior's residuals `(q_i − μ_i) / σ_i` over `q[SCALE..ANGLES]`.
pub fn shape_residuals(q: &Params, prior: &ShapePrior, out: &mut Vec<f32>) {
    for i in 0..SHAPE_DIM {
        out.push((q[SCALE + i] - prior.mean[i]) / prior.sigma[i]);
    }
}

/// The pose prior's residuals: joint-limit walls (excess beyond each range of
/// [`crate::skeleton::limits::ranges`] / 0.02 rad), hinge joints (sideways bend away from the
/// rest / 0.05 rad at PIP, DIP, thumb MCP and IP), DIP-PIP coupling ((ΔDIP − 0.65 ΔPIP) /
/// 0.25 rad for the four fingers) and a weak pull to the rest angles (/ 1.2 rad).
pub fn pose_residuals(q: &Params, rest: &Params, out: &mut Vec<f32>) {
    for f in Finger::ALL {
        for level in 0..3 {
            let (_, flex, abd) = ranges(f, level);
            for (k, range) in [(0usize, flex), (1, abd)] {
                let i = angle_index(f.index(), level) + k;
                let excess = match range {
                    Some((lo, hi)) => {
                        let (lo, hi) = (lo.to_radians(), hi.to_radians());
                        (q[i] - hi).max(0.0) + (q[i] - lo).min(0.0)
                    }
                    None => 0.0,
                };
                out.push(excess / LIMIT_SIGMA);
            }
            if level > 0 {
                let i = angle_index(f.index(), level) + 1;
                out.push((q[i] - rest[i]) / HINGE_SIGMA);
            }
        }
        if f != Finger::Thumb {
            let pip = angle_index(f.index(), 1);
            let dip = angle_index(f.index(), 2);
            let d_pip = q[pip] - rest[pip];
            let d_dip = q[dip] - rest[dip];
            out.push((d_dip - COUPLING * d_pip) / COUPLING_SIGMA);
        }
    }
    for i in ANGLES..DIM {
        out.push((q[i] - rest[i]) / POSE_SIGMA);
    }
}

/// The finger-synergy prior's default standard deviation (rad), measured on real hands'
/// poses (docs/seeing.md).
pub const DEFAULT_SYNERGY_SIGMA: f32 = 0.6;

/// The finger-synergy prior's residuals: real fingers flex together (one muscle drives the
/// four fingers' flexion, and the tendons of neighbours are linked), so at each level (MCP,
/// PIP, DIP) the difference of neighbouring fingers' flexion from the rest, index-middle,
/// middle-ring and ring-little, divided by `sigma`. Without it, a curled finger seen end-on
/// and a straight finger pointing at the camera project alike, and the fit picks either.
pub fn synergy_residuals(q: &Params, rest: &Params, sigma: f32, out: &mut Vec<f32>) {
    let fingers = [Finger::Index, Finger::Middle, Finger::Ring, Finger::Pinky];
    for level in 0..3 {
        for pair in fingers.windows(2) {
            let flex = |f: Finger| {
                let i = angle_index(f.index(), level);
                q[i] - rest[i]
            };
            out.push((flex(pair[0]) - flex(pair[1])) / sigma);
        }
    }
}

/// The thumb prior's default standard deviation (rad), measured on real hands' poses
/// (docs/seeing.md).
pub const DEFAULT_THUMB_SIGMA: f32 = 0.3;

/// The thumb prior's residuals: the thumb's CMC (which has no joint limits) and MCP angles,
/// flexion and abduction, about the rest pose, divided by `sigma` (rad). Seen from one view a
/// thumb bent sharply at its base and one held out straight can project alike.
pub fn thumb_residuals(q: &Params, rest: &Params, sigma: f32, out: &mut Vec<f32>) {
    for level in 0..2 {
        for k in 0..2 {
            let i = angle_index(Finger::Thumb.index(), level) + k;
            out.push((q[i] - rest[i]) / sigma);
        }
    }
}

/// With given 3D keypoints (parameters `given`: a detector's or a measured skeleton's, their
/// shape within [`GIVEN_SHAPE_LIMIT_SIGMAS`] of the prior's; or the hand's own skeleton in
/// another pose): shape parameters about theirs (/ `sigmas.shape`, when set) and joint angles
/// about theirs (/ `sigmas.angle` rad, when set).
pub fn given_residuals(q: &Params, given: &Params, sigmas: GivenSigmas, out: &mut Vec<f32>) {
    if let Some(shape) = sigmas.shape {
        for i in SCALE..ANGLES {
            out.push((q[i] - given[i]) / shape);
        }
    }
    if let Some(angle) = sigmas.angle {
        for i in ANGLES..DIM {
            out.push((q[i] - given[i]) / angle);
        }
    }
}

/// How far (in σ of the shape prior) given 3D keypoints' shape may stray from the
/// population before it is taken as wrong: a detector's world landmarks of a hand half out of
/// view can shrink a finger's bone to nothing.
pub const GIVEN_SHAPE_LIMIT_SIGMAS: f32 = 3.0;

impl ShapePrior {
    /// Brings the shape parameters of given 3D keypoints within
    /// [`GIVEN_SHAPE_LIMIT_SIGMAS`] of the prior's means.
    pub fn clamp_given(&self, q: &mut Params) {
        for i in 0..SHAPE_DIM {
            let (m, s) = (self.mean[i], GIVEN_SHAPE_LIMIT_SIGMAS * self.sigma[i]);
            q[SCALE + i] = q[SCALE + i].clamp(m - s, m + s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::shared::params::Parameterisation;

    #[test]
    fn the_synergy_prior_costs_only_fingers_flexing_apart() {
        let rest = crate::Template::bundled().unwrap().rest;
        let rest_q = Parameterisation::new(&rest).rest_params();
        let cost = |q: &Params| {
            let mut r = Vec::new();
            synergy_residuals(q, &rest_q, 0.5, &mut r);
            assert_eq!(r.len(), 9);
            r.iter().map(|x| x * x).sum::<f32>()
        };
        assert_eq!(cost(&rest_q), 0.0);
        // All four fingers curled alike: free; the thumb is not part of it.
        let mut together = rest_q;
        for f in [Finger::Index, Finger::Middle, Finger::Ring, Finger::Pinky] {
            for level in 0..3 {
                together[angle_index(f.index(), level)] += 1.0;
            }
        }
        together[angle_index(Finger::Thumb.index(), 1)] += 1.0;
        assert!(cost(&together) < 1e-9);
        // One finger curled alone (a point): (1 / 0.5)² for each of its two neighbours' pairs.
        let mut apart = rest_q;
        apart[angle_index(Finger::Middle.index(), 1)] += 1.0;
        assert!((cost(&apart) - 8.0).abs() < 1e-4, "{}", cost(&apart));
    }

    #[test]
    fn the_thumb_prior_pulls_only_the_thumbs_base_and_mcp() {
        let rest = crate::Template::bundled().unwrap().rest;
        let rest_q = Parameterisation::new(&rest).rest_params();
        let cost = |q: &Params| {
            let mut r = Vec::new();
            thumb_residuals(q, &rest_q, 0.25, &mut r);
            assert_eq!(r.len(), 4);
            r.iter().map(|x| x * x).sum::<f32>()
        };
        let mut q = rest_q;
        q[angle_index(Finger::Thumb.index(), 2)] += 1.0; // the IP: free
        q[angle_index(Finger::Index.index(), 0)] += 1.0; // another finger: free
        assert_eq!(cost(&q), 0.0);
        q[angle_index(Finger::Thumb.index(), 1)] += 0.5; // the MCP's flexion: (0.5 / 0.25)²
        q[angle_index(Finger::Thumb.index(), 0) + 1] -= 0.25; // the CMC's abduction: 1
        assert!((cost(&q) - 5.0).abs() < 1e-4, "{}", cost(&q));
    }

    #[test]
    fn the_shape_prior_matches_the_identity_distribution() {
        let rest = crate::Template::bundled().unwrap().rest;
        let p = ShapePrior::synthetic(&rest, 2000);
        // Scale uniform in 0.86..1.06: log mean ≈ −0.04, σ ≈ 0.06.
        assert!((p.mean[0] + 0.04).abs() < 0.01, "{}", p.mean[0]);
        assert!((p.sigma[0] - 0.06).abs() < 0.01, "{}", p.sigma[0]);
        assert!(p.sigma.iter().all(|&s| s >= MIN_SHAPE_SIGMA));
    }
}
