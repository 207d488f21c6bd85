//! Harder clouds for the fit's robustness benchmark (`phrit eval-fit --cloud`): a scan seen
//! from one side only, as a single depth camera sees it; with outliers; with holes. Each takes
//! a clean scan's points and normals and returns the degraded ones.

use glam::Vec3;
use rand::Rng;
use rayon::prelude::*;

use crate::geometry::bvh::Bvh;

/// How a scan is made harder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Harder {
    /// The scan as it is.
    Full,
    /// Only the points a camera at [`PARTIAL_DISTANCE_M`] from the hand sees.
    Partial,
    /// [`OUTLIER_FRACTION`] of the points added at random in the hand's box.
    Outliers,
    /// [`HOLES`] holes of 8-15 mm radius.
    Holes,
}

/// Distance of the partial scan's camera from the hand's centre (m).
pub const PARTIAL_DISTANCE_M: f32 = 0.5;
/// Outliers added, as a fraction of the scan's points.
pub const OUTLIER_FRACTION: f32 = 0.1;
/// Holes cut into a scan.
pub const HOLES: usize = 10;

impl std::str::FromStr for Harder {
    type Err = String;
    fn from_str(s: &str) -> Result<Harder, String> {
        match s {
            "full" => Ok(Harder::Full),
            "partial" => Ok(Harder::Partial),
            "outliers" => Ok(Harder::Outliers),
            "holes" => Ok(Harder::Holes),
            _ => Err(format!("{s:?}: expected full, partial, outliers or holes")),
        }
    }
}

impl Harder {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Harder::Full => "full",
            Harder::Partial => "partial",
            Harder::Outliers => "outliers",
            Harder::Holes => "holes",
        }
    }
}

/// A degraded scan: points, normals and, for a partial one, the camera centre.
#[derive(Clone, Debug)]
pub struct HarderCloud {
    /// Points (m).
    pub points: Vec<Vec3>,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// The camera centre a partial scan was seen from.
    pub viewpoint: Option<Vec3>,
}

/// Applies `how` to a scan's `points` and `normals` (`surface`: its true surface, for the
/// partial scan's occlusion test).
pub fn degrade(
    how: Harder,
    points: &[Vec3],
    normals: &[Vec3],
    surface: &Bvh,
    rng: &mut impl Rng,
) -> HarderCloud {
    match how {
        Harder::Full => HarderCloud {
            points: points.to_vec(),
            normals: normals.to_vec(),
            viewpoint: None,
        },
        Harder::Partial => {
            let centre = points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32;
            let dir = random_direction(rng);
            let eye = centre + dir * PARTIAL_DISTANCE_M;
            let (points, normals) = seen_points(points, normals, surface, eye);
            HarderCloud {
                points,
                normals,
                viewpoint: Some(eye),
            }
        }
        Harder::Outliers => {
            let (lo, hi) = points
                .iter()
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(*p), hi.max(*p))
                });
            let (lo, hi) = (lo - Vec3::splat(0.02), hi + Vec3::splat(0.02));
            let n = (points.len() as f32 * OUTLIER_FRACTION) as usize;
            let mut p = points.to_vec();
            let mut nn = normals.to_vec();
            for _ in 0..n {
                p.push(Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    rng.random_range(lo.z..hi.z),
                ));
                nn.push(random_direction(rng));
            }
            HarderCloud {
                points: p,
                normals: nn,
                viewpoint: None,
            }
        }
        Harder::Holes => {
            let holes: Vec<(Vec3, f32)> = (0..HOLES)
                .map(|_| {
                    let c = points[rng.random_range(0..points.len())];
                    (c, rng.random_range(0.008f32..0.015))
                })
                .collect();
            let keep: Vec<usize> = (0..points.len())
                .filter(|&i| holes.iter().all(|(c, r)| points[i].distance(*c) > *r))
                .collect();
            HarderCloud {
                points: keep.iter().map(|&i| points[i]).collect(),
                normals: keep.iter().map(|&i| normals[i]).collect(),
                viewpoint: None,
            }
        }
    }
}

/// A uniformly random unit vector.
fn random_direction(rng: &mut impl Rng) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if (1e-3..=1.0).contains(&l) {
            return v / l;
        }
    }
}

/// The points a camera at `eye` sees: facing it, with nothing of `surface` in between.
pub fn seen_points(
    points: &[Vec3],
    normals: &[Vec3],
    surface: &Bvh,
    eye: Vec3,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let seen: Vec<bool> = points
        .par_iter()
        .zip(normals)
        .map(|(&p, &n)| {
            let to_eye = eye - p;
            let dist = to_eye.length();
            let dir = to_eye / dist.max(1e-9);
            if n.dot(dir) <= 0.0 {
                return false;
            }
            surface
                .ray_cast(p + dir * 5e-4, dir)
                .is_none_or(|(t, _)| t > dist - 1e-3)
        })
        .collect();
    let keep = |v: &[Vec3]| -> Vec<Vec3> {
        v.iter()
            .zip(&seen)
            .filter(|(_, s)| **s)
            .map(|(p, _)| *p)
            .collect()
    };
    (keep(points), keep(normals))
}
