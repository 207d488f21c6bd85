//! View maths shared by the software renderer and the studio, GUI-free: the standard views
//! of a hand and its palm axes, framing a box, the studio's default camera and its ground
//! grid.

use std::str::FromStr;

use glam::Vec3;

use super::orbit::OrbitCamera;
use crate::hand::Hand;
use crate::skeleton::Skeleton;

/// The studio's ground grid: 2 cm squares on the plane `y = floor` around `centre`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The grid's centre (its `y` is ignored).
    pub centre: Vec3,
    /// The floor's height (world `y`; the view's up is world −y, so the floor is the largest `y`).
    pub floor: f32,
}

impl Grid {
    /// The grid under a hand whose largest `y` is `lowest` (the view's up is world −y), centred
    /// on `centre`.
    pub fn under(centre: Vec3, lowest: f32) -> Grid {
        Grid {
            centre,
            floor: lowest + 0.005,
        }
    }

    /// Its lines as (from, to, linear RGB): 41 each way, 2 cm apart, the middle ones brighter.
    pub fn lines(&self) -> Vec<(Vec3, Vec3, [f32; 3])> {
        let (n, step) = (20, 0.02f32);
        let half = n as f32 * step;
        let (c, y) = (self.centre, self.floor);
        let mut out = Vec::with_capacity(4 * n as usize + 2);
        for i in -n..=n {
            let off = i as f32 * step;
            let colour = [if i == 0 { 0.45 } else { 0.28 }; 3];
            out.push((
                Vec3::new(c.x + off, y, c.z - half),
                Vec3::new(c.x + off, y, c.z + half),
                colour,
            ));
            out.push((
                Vec3::new(c.x - half, y, c.z + off),
                Vec3::new(c.x + half, y, c.z + off),
                colour,
            ));
        }
        out
    }
}

/// The studio's standard views of a hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StandardView {
    /// The back of the hand (looking at the dorsal side).
    Back,
    /// The palm.
    Palm,
    /// The thumb side.
    Side,
    /// The studio's start-up view: the back of the hand from a little above and the thumb side.
    ThreeQuarter,
}

impl StandardView {
    /// Every view, in the order the CLI lists them.
    pub const ALL: [StandardView; 4] = [
        StandardView::Back,
        StandardView::Palm,
        StandardView::Side,
        StandardView::ThreeQuarter,
    ];

    /// The view's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            StandardView::Back => "back",
            StandardView::Palm => "palm",
            StandardView::Side => "side",
            StandardView::ThreeQuarter => "three-quarter",
        }
    }

    /// Turns `cam` to this view of a `hand` whose world-space dorsal and thumb-side directions
    /// are `dorsal` and `lateral` (see [`palm_axes`]), keeping its target and distance, as the
    /// studio's View menu and start-up view do.
    pub fn apply(self, cam: &mut OrbitCamera, dorsal: Vec3, lateral: Vec3, hand: Hand) {
        match self {
            StandardView::Palm => cam.look_along(dorsal),
            StandardView::Back => cam.look_along(-dorsal),
            StandardView::Side => cam.look_along(-lateral),
            StandardView::ThreeQuarter => {
                cam.look_along(-dorsal);
                cam.yaw += if hand == Hand::Left { -0.5 } else { 0.5 };
                cam.pitch = (cam.pitch + 0.35).clamp(-1.55, 1.55);
            }
        }
    }
}

impl FromStr for StandardView {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StandardView::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                format!("unknown view {s:?} (expected back, palm, side or three-quarter)")
            })
    }
}

/// A skeleton's world-space dorsal direction (out of the back of the hand) and thumb-side
/// direction.
pub fn palm_axes(skel: &Skeleton) -> (Vec3, Vec3) {
    let m = skel.hand().mirror();
    let r = skel.palm_rotation();
    (m * r.y_axis, m * r.x_axis)
}

impl OrbitCamera {
    /// Points the camera at the centre of the box `lo..hi` and sets its distance so that all eight
    /// corners fall inside a `aspect` (width / height) image with a 5 % margin, keeping its
    /// direction and field of view (leaving the lens). A non-finite box leaves the camera as
    /// it was.
    pub fn fit(&mut self, lo: Vec3, hi: Vec3, aspect: f32) {
        if !(lo.is_finite() && hi.is_finite()) {
            return;
        }
        self.lens = None;
        self.target = 0.5 * (lo + hi);
        let (right, up) = self.basis();
        let back = (self.eye() - self.target).normalize_or_zero();
        let tan_y = (self.fov_y * 0.5).tan() / 1.05;
        let tan_x = tan_y * aspect.max(1e-3);
        let mut d: f32 = 0.0;
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            ) - self.target;
            // The corner must satisfy |x| ≤ tan · (d − z), z towards the camera.
            let z = corner.dot(back);
            d = d
                .max(corner.dot(right).abs() / tan_x + z)
                .max(corner.dot(up).abs() / tan_y + z);
        }
        self.distance = d.clamp(0.02, 10.0);
    }
}

/// The studio's default camera (its field of view) turned to `view` of the hand and fitted to
/// the box `lo..hi` padded by 1 cm, for a `width`×`height` image.
pub fn studio_camera(
    view: StandardView,
    dorsal: Vec3,
    lateral: Vec3,
    hand: Hand,
    lo: Vec3,
    hi: Vec3,
    aspect: f32,
) -> OrbitCamera {
    let mut cam = OrbitCamera::default();
    view.apply(&mut cam, dorsal, lateral, hand);
    let pad = Vec3::splat(0.01);
    cam.fit(lo - pad, hi + pad, aspect);
    cam
}

/// The grid the studio shows under a hand spanning `lo..hi` seen by `cam`: centred on the
/// camera's target, just below the hand as shown (the view's up is world −y).
pub fn floor_grid(cam: &OrbitCamera, hi: Vec3) -> Grid {
    Grid::under(cam.target, hi.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_parse_and_point_the_camera() {
        for v in StandardView::ALL {
            assert_eq!(v.name().parse::<StandardView>(), Ok(v));
        }
        assert!("top".parse::<StandardView>().is_err());
        let (dorsal, lateral) = (Vec3::Z, Vec3::X);
        let mut cam = OrbitCamera::default();
        StandardView::Back.apply(&mut cam, dorsal, lateral, Hand::Right);
        // Looking at the back: the eye is on the dorsal side.
        assert!((cam.eye() - cam.target).normalize().dot(dorsal) > 0.999);
        StandardView::Palm.apply(&mut cam, dorsal, lateral, Hand::Right);
        assert!((cam.eye() - cam.target).normalize().dot(dorsal) < -0.999);
        StandardView::Side.apply(&mut cam, dorsal, lateral, Hand::Right);
        assert!((cam.eye() - cam.target).normalize().dot(lateral) > 0.999);
    }
}
