//! Depth images as fitting evidence: the hand's pixels of a depth image (read by
//! [`crate::camera::depth_image`]) turned into a point cloud seen from the camera
//! (back-projection, the crop to the hand, normals facing the camera).
//!
//! The crop ([`hand_points`]): with a mask, the masked readings; without one, the nearest
//! hand-sized blob (pixels joined where neighbouring depths differ by less than
//! [`BLOB_JUMP_M`]). Either way only the readings within [`CROP_RADIUS_M`] of the hand's
//! centre are kept (the field's usual 3D crop), so that a wrist, a body or a table behind the
//! hand does not join it.

use glam::{Vec2, Vec3};

use crate::camera::Camera;
pub use crate::camera::depth_image::{DEPTH_RANGE_M, DepthError, DepthImage, MM_SCALE, Mask};
use crate::fit::error::FitError;
use crate::fit::shared::cloud::Cloud;

/// Neighbouring pixels whose depths differ by more than this (m) are not one surface.
pub const BLOB_JUMP_M: f32 = 0.01;
/// Readings farther than this from the hand's centre are not the hand (m).
pub const CROP_RADIUS_M: f32 = 0.13;
/// Fewest pixels of a blob that can be a hand.
pub const MIN_BLOB_PIXELS: usize = 200;

/// The hand's part of a depth image, back-projected.
#[derive(Clone, Debug)]
pub struct HandPoints {
    /// Camera-space points (m).
    pub points: Vec<Vec3>,
    /// The pixel each point came from.
    pub pixels: Vec<[u32; 2]>,
    /// The hand's median depth (m).
    pub median_depth: f32,
}

/// Connected blobs of readings: the blob index of each pixel (`u32::MAX` for none) and each
/// blob's pixel count.
fn blobs(depth: &DepthImage, allowed: &dyn Fn(usize) -> bool) -> (Vec<u32>, Vec<usize>) {
    let (w, h) = (depth.width as usize, depth.height as usize);
    let mut label = vec![u32::MAX; w * h];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if label[start] != u32::MAX || depth.metres[start] <= 0.0 || !allowed(start) {
            continue;
        }
        let id = sizes.len() as u32;
        let mut n = 0;
        label[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            n += 1;
            let z = depth.metres[k];
            let (x, y) = (k % w, k / w);
            let mut visit = |j: usize| {
                let zj = depth.metres[j];
                if label[j] == u32::MAX
                    && zj > 0.0
                    && allowed(j)
                    && (zj - z).abs() < BLOB_JUMP_M.max(0.02 * z)
                {
                    label[j] = id;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(k - 1);
            }
            if x + 1 < w {
                visit(k + 1);
            }
            if y > 0 {
                visit(k - w);
            }
            if y + 1 < h {
                visit(k + w);
            }
        }
        sizes.push(n);
    }
    (label, sizes)
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let k = v.len() / 2;
    v.select_nth_unstable_by(k, f32::total_cmp);
    v[k]
}

/// The hand's readings, back-projected through `camera` (see the module doc for the crop).
/// `name` labels errors. Fails with [`DepthError::NoHand`] when nothing hand-sized is seen
/// and [`DepthError::Units`] when the hand is not [`DEPTH_RANGE_M`] from the camera.
pub fn hand_points(
    depth: &DepthImage,
    camera: &Camera,
    mask: Option<&Mask>,
    name: &str,
) -> Result<HandPoints, DepthError> {
    depth.check_camera(name, camera, "given")?;
    if let Some(m) = mask
        && (m.width, m.height) != (depth.width, depth.height)
    {
        return Err(DepthError::File(crate::files::FileError::invalid(
            name,
            format!(
                "the mask is {}×{} but the depth image is {}×{}",
                m.width, m.height, depth.width, depth.height
            ),
        )));
    }
    let w = depth.width as usize;
    let point = |k: usize| {
        let uv = Vec2::new((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
        camera.unproject(uv, depth.metres[k])
    };
    let readings = depth.readings();
    let allowed = |k: usize| mask.is_none_or(|m| m.hand[k]);
    let (label, sizes) = blobs(depth, &allowed);
    let no_hand = |problem: String| DepthError::NoHand {
        path: name.to_string(),
        problem,
    };
    // The seed: with a mask the largest masked blob, without one the nearest hand-sized one.
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); sizes.len()];
    for (k, &l) in label.iter().enumerate() {
        if l != u32::MAX && sizes[l as usize] >= MIN_BLOB_PIXELS / 4 {
            members[l as usize].push(k);
        }
    }
    let median_z = |ks: &[usize]| median(ks.iter().map(|&k| depth.metres[k]).collect());
    let hand_sized = |ks: &[usize]| {
        if ks.len() < MIN_BLOB_PIXELS {
            return false;
        }
        let (lo, hi) = ks
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &k| {
                let p = point(k);
                (lo.min(p), hi.max(p))
            });
        let size = (hi - lo).length();
        (0.03..1.0).contains(&size)
    };
    let seed = if mask.is_some() {
        (0..sizes.len()).max_by_key(|&i| members[i].len())
    } else {
        (0..sizes.len())
            .filter(|&i| hand_sized(&members[i]))
            .min_by(|&a, &b| median_z(&members[a]).total_cmp(&median_z(&members[b])))
    };
    // Wrong units show first as a blob at an impossible distance.
    let nearest_big = (0..sizes.len())
        .filter(|&i| members[i].len() >= MIN_BLOB_PIXELS)
        .min_by(|&a, &b| median_z(&members[a]).total_cmp(&median_z(&members[b])));
    if let Some(i) = seed.or(nearest_big) {
        let z = median_z(&members[i]);
        if !(DEPTH_RANGE_M.0..=DEPTH_RANGE_M.1).contains(&z) {
            return Err(DepthError::Units {
                path: name.to_string(),
                distance_m: z,
                scale: depth.scale,
            });
        }
    }
    let Some(seed) = seed.filter(|&i| members[i].len() >= MIN_BLOB_PIXELS / 4) else {
        let biggest = sizes.iter().copied().max().unwrap_or(0);
        return Err(no_hand(format!(
            "{readings} pixels have a reading{}, the largest blob has {biggest}; a hand needs at least {MIN_BLOB_PIXELS} pixels a few centimetres across",
            if mask.is_some() {
                " inside the mask"
            } else {
                ""
            }
        )));
    };
    let z_seed = median_z(&members[seed]);
    // The 3D crop: the readings near the hand's centre, the centre moved to their mean.
    let candidates: Vec<usize> = (0..depth.metres.len())
        .filter(|&k| depth.metres[k] > 0.0 && allowed(k))
        .collect();
    let mut centre =
        members[seed].iter().map(|&k| point(k)).sum::<Vec3>() / members[seed].len() as f32;
    let mut kept: Vec<usize> = Vec::new();
    for _ in 0..4 {
        kept = candidates
            .iter()
            .copied()
            .filter(|&k| point(k).distance(centre) < CROP_RADIUS_M)
            .collect();
        if kept.is_empty() {
            break;
        }
        centre = kept.iter().map(|&k| point(k)).sum::<Vec3>() / kept.len() as f32;
    }
    if kept.len() < MIN_BLOB_PIXELS {
        return Err(no_hand(format!(
            "only {} readings near the nearest blob (at {z_seed:.2} m); a hand needs at least {MIN_BLOB_PIXELS}",
            kept.len()
        )));
    }
    let median_depth = median_z(&kept);
    Ok(HandPoints {
        points: kept.iter().map(|&k| point(k)).collect(),
        pixels: kept
            .iter()
            .map(|&k| [(k % w) as u32, (k / w) as u32])
            .collect(),
        median_depth,
    })
}

/// The hand's readings as a point cloud for a fit: [`hand_points`], normals estimated from
/// neighbours and turned to face the camera (at the origin, the fit's
/// [`crate::fit::FitOptions::viewpoint`]).
pub fn depth_cloud(
    depth: &DepthImage,
    camera: &Camera,
    mask: Option<&Mask>,
    name: &str,
) -> Result<Cloud, FitError> {
    let hand = hand_points(depth, camera, mask, name)?;
    let mut cloud = Cloud::from_points(name, hand.points, None)?;
    cloud.orient_towards(Vec3::ZERO);
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::npy;

    fn camera() -> Camera {
        Camera::new(300.0, 300.0, 80.0, 60.0, 160, 120).unwrap()
    }

    /// A 6×8 cm plate 0.5 m away, and a wall behind it at 1.2 m.
    fn plate() -> DepthImage {
        let cam = camera();
        let mut d = DepthImage::empty(160, 120);
        for y in 0..120 {
            for x in 0..160 {
                let p = cam.unproject(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), 0.5);
                d.metres[y * 160 + x] = if p.x.abs() < 0.03 && p.y.abs() < 0.04 {
                    0.5
                } else {
                    1.2
                };
            }
        }
        d
    }

    #[test]
    fn the_nearest_blob_is_cropped_from_the_wall_behind() {
        let h = hand_points(&plate(), &camera(), None, "plate").unwrap();
        assert!((h.median_depth - 0.5).abs() < 1e-6);
        assert!(h.points.iter().all(|p| (p.z - 0.5).abs() < 1e-6));
        // All of the plate: 6×8 cm at 0.6 px/mm.
        assert!(
            (h.points.len() as f32 - 36.0 * 48.0).abs() < 150.0,
            "{}",
            h.points.len()
        );
    }

    #[test]
    fn pngs_and_npys_round_trip_in_their_units() {
        let d = plate();
        let png = DepthImage::parse(&d.to_png16(MM_SCALE), "d.png", None).unwrap();
        assert_eq!(png.metres, d.metres);
        let npy = DepthImage::parse(&d.to_npy(), "d.npy", None).unwrap();
        assert_eq!(npy.metres, d.metres);
        // Read as metres, a millimetre image puts the hand 500 m away.
        let far = DepthImage::parse(&d.to_png16(MM_SCALE), "d.png", Some(1.0)).unwrap();
        let e = hand_points(&far, &camera(), None, "d.png").unwrap_err();
        assert!(matches!(e, DepthError::Units { .. }), "{e}");
        assert!(e.to_string().contains("500.00 m"), "{e}");
    }

    #[test]
    fn bad_depth_images_are_refused_with_the_reason() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"hello".to_vec(), "expected a 16-bit PNG"),
            (npy::write_f32(&[4, 4, 3], &[1.0; 48]), "shape"),
        ];
        for (bytes, want) in cases {
            let e = DepthImage::parse(&bytes, "bad", None)
                .unwrap_err()
                .to_string();
            assert!(e.contains(want) && e.starts_with("bad:"), "{e}");
        }
        let mut rgb = Vec::new();
        image::DynamicImage::ImageRgb8(image::RgbImage::new(4, 4))
            .write_to(&mut std::io::Cursor::new(&mut rgb), image::ImageFormat::Png)
            .unwrap();
        let e = DepthImage::parse(&rgb, "rgb.png", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("16-bit grayscale"), "{e}");
        // Nothing but a far wall and specks: no hand.
        let mut d = DepthImage::empty(160, 120);
        d.metres[50] = 0.4;
        let e = hand_points(&d, &camera(), None, "empty.png").unwrap_err();
        assert!(matches!(e, DepthError::NoHand { .. }), "{e}");
        // A camera of another size.
        let other = Camera::new(300.0, 300.0, 80.0, 60.0, 320, 240).unwrap();
        let e = hand_points(&plate(), &other, None, "d.png")
            .unwrap_err()
            .to_string();
        assert!(e.contains("160×120") && e.contains("320×240"), "{e}");
    }

    #[test]
    fn a_mask_chooses_the_hand() {
        let d = plate();
        // Mask only the wall's left part: the wall is then the "hand" (and is too far).
        let mask = Mask {
            width: 160,
            height: 120,
            hand: (0..160 * 120).map(|k| k % 160 < 20).collect(),
        };
        let e = hand_points(&d, &camera(), Some(&mask), "d.png");
        assert!(e.is_ok_and(|h| (h.median_depth - 1.2).abs() < 1e-6));
        let small = Mask {
            width: 10,
            height: 10,
            hand: vec![true; 100],
        };
        let e = hand_points(&d, &camera(), Some(&small), "d.png")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mask is 10×10"), "{e}");
    }
}
