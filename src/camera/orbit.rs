//! The viewport's orbit camera: yaw/pitch/distance about a target, perspective projection
//! (wgpu depth 0..1), picking rays and screen projection. The view's up is world −y: the
//! template's fingers point along −y, so the hand is shown fingers up, wrist down.
//!
//! The camera can also look through a photo's pinhole camera (its *lens*, the photo view of
//! the studio's `backdrop`): world coordinates are then that camera's (OpenCV axes: x right, y
//! down, z forward, metres), the photo letterboxed into the viewport. Orbiting, panning,
//! zooming and framing leave the lens for the orbit view they stand for.

use glam::{Mat4, Vec2, Vec3};

use super::pinhole::Camera;

/// The viewer's up direction in world space (the wrist-to-fingers direction of the rest hand).
pub const UP: Vec3 = Vec3::NEG_Y;

/// An orbit / pan / zoom camera.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// The point orbited.
    pub target: Vec3,
    /// Rotation about the world y axis (rad).
    pub yaw: f32,
    /// Elevation towards [`UP`] (rad, within ±89°).
    pub pitch: f32,
    /// Distance from the target (m).
    pub distance: f32,
    /// Vertical field of view (rad).
    pub fov_y: f32,
    /// The photo view's pinhole camera, when looking through it (see [`OrbitCamera::through`]);
    /// not saved: the photo is not part of the autosaved session.
    #[serde(skip)]
    pub lens: Option<Camera>,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: Vec3::new(0.0, 0.08, 0.0),
            yaw: 0.0,
            pitch: 0.3,
            distance: 0.45,
            fov_y: 35f32.to_radians(),
            lens: None,
        }
    }
}

/// The half extents, in normalised device coordinates, of a `photo_aspect` (width / height)
/// picture letterboxed into a viewport of `view_aspect`: as large as fits, centred, its own
/// aspect kept (one of the two is 1).
pub fn letterbox(photo_aspect: f32, view_aspect: f32) -> Vec2 {
    let (p, v) = (photo_aspect.max(1e-6), view_aspect.max(1e-6));
    if v > p {
        Vec2::new(p / v, 1.0)
    } else {
        Vec2::new(1.0, v / p)
    }
}

impl OrbitCamera {
    /// The view through `lens` (world = its camera coordinates), as the orbit camera at its
    /// centre looking along +z at a target `depth` metres away with its vertical field of view,
    /// so that leaving the lens keeps almost the same view.
    pub fn through(lens: Camera, depth: f32) -> OrbitCamera {
        let depth = if depth.is_finite() {
            depth.clamp(0.02, 10.0)
        } else {
            0.5
        };
        OrbitCamera {
            target: Vec3::new(0.0, 0.0, depth),
            // The eye is `target + distance · (sin yaw, 0, cos yaw)` at zero pitch: yaw = π
            // puts it at the camera centre, looking along +z with up −y (OpenCV's axes).
            yaw: std::f32::consts::PI,
            pitch: 0.0,
            distance: depth,
            fov_y: 2.0 * (0.5 * lens.height as f32 / lens.fy).atan(),
            lens: Some(lens),
        }
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * (Vec3::new(cp * sy, 0.0, cp * cy) + sp * UP)
    }

    /// `clip_from_world` for a viewport of `aspect` (width / height).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 20.0 + 1.0;
        if let Some(lens) = &self.lens {
            // World = the lens camera's coordinates: its clip matrix, shrunk to the letterbox.
            let half = letterbox(lens.width as f32 / lens.height as f32, aspect);
            return Mat4::from_scale(half.extend(1.0)) * lens.clip_from_camera(near, far);
        }
        perspective_rh(self.fov_y, aspect.max(1e-3), near, far)
            * look_at_rh(self.eye(), self.target, UP)
    }

    /// Rotates by a mouse drag of `delta` pixels (leaving the lens).
    pub fn orbit(&mut self, delta: Vec2) {
        self.lens = None;
        // Yaw turns about world y, which points down the screen: a drag to the right turns the
        // hand's near side to the right.
        self.yaw += delta.x * 0.01;
        self.pitch = (self.pitch + delta.y * 0.01).clamp(-1.55, 1.55);
    }

    /// Pans by a mouse drag of `delta` pixels in a viewport `height` pixels tall (leaving the
    /// lens).
    pub fn pan(&mut self, delta: Vec2, height: f32) {
        self.lens = None;
        let (right, up) = self.basis();
        let s = 2.0 * self.distance * (self.fov_y * 0.5).tan() / height.max(1.0);
        self.target += (-right * delta.x + up * delta.y) * s;
    }

    /// Zooms by `steps` (positive: closer; leaving the lens).
    pub fn zoom(&mut self, steps: f32) {
        self.lens = None;
        self.distance = (self.distance * (-steps * 0.1).exp()).clamp(0.01, 10.0);
    }

    /// Camera right and up vectors in world space.
    pub fn basis(&self) -> (Vec3, Vec3) {
        let fwd = (self.target - self.eye()).normalize_or_zero();
        let right = fwd.cross(UP).try_normalize().unwrap_or(Vec3::X);
        (right, right.cross(fwd))
    }

    /// Looks along `dir` (towards the target), keeping target and distance (leaving the lens).
    pub fn look_along(&mut self, dir: Vec3) {
        self.lens = None;
        let d = -dir.normalize_or_zero();
        self.pitch = d.dot(UP).clamp(-1.0, 1.0).asin().clamp(-1.55, 1.55);
        self.yaw = d.x.atan2(d.z);
    }

    /// Screen position (pixels from the viewport's top-left) of a world point, if in front.
    pub fn project(&self, p: Vec3, size: Vec2) -> Option<Vec2> {
        let c = self.clip_from_world(size.x / size.y) * p.extend(1.0);
        (c.w > 1e-6).then(|| {
            let ndc = c.truncate() / c.w;
            Vec2::new((ndc.x + 1.0) * 0.5 * size.x, (1.0 - ndc.y) * 0.5 * size.y)
        })
    }

    /// World-space ray (origin, unit direction) through a screen position.
    pub fn ray(&self, pos: Vec2, size: Vec2) -> (Vec3, Vec3) {
        let inv = self.clip_from_world(size.x / size.y).inverse();
        let ndc = Vec2::new(pos.x / size.x * 2.0 - 1.0, 1.0 - pos.y / size.y * 2.0);
        let a = inv.project_point3(ndc.extend(0.0));
        let b = inv.project_point3(ndc.extend(1.0));
        (a, (b - a).normalize_or_zero())
    }

    /// The point at screen position `pos` on the plane through `p` facing the camera.
    pub fn unproject_on_view_plane(&self, pos: Vec2, size: Vec2, p: Vec3) -> Option<Vec3> {
        let (o, d) = self.ray(pos, size);
        let n = (self.eye() - self.target).normalize_or_zero();
        let den = d.dot(n);
        (den.abs() > 1e-9).then(|| o + d * ((p - o).dot(n) / den))
    }
}

/// Right-handed `view_from_world` looking from `eye` at `center`.
pub fn look_at_rh(eye: Vec3, center: Vec3, up: Vec3) -> Mat4 {
    let f = (center - eye).normalize_or_zero();
    let s = f.cross(up).try_normalize().unwrap_or(Vec3::X);
    let u = s.cross(f);
    Mat4::from_cols(
        glam::Vec4::new(s.x, u.x, -f.x, 0.0),
        glam::Vec4::new(s.y, u.y, -f.y, 0.0),
        glam::Vec4::new(s.z, u.z, -f.z, 0.0),
        glam::Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// Right-handed perspective projection with depth in `[0, 1]` (wgpu's convention).
pub fn perspective_rh(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let h = 1.0 / (0.5 * fov_y).tan();
    let w = h / aspect;
    let r = far / (near - far);
    Mat4::from_cols(
        glam::Vec4::new(w, 0.0, 0.0, 0.0),
        glam::Vec4::new(0.0, h, 0.0, 0.0),
        glam::Vec4::new(0.0, 0.0, r, -1.0),
        glam::Vec4::new(0.0, 0.0, r * near, 0.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_and_rays_agree() {
        let cam = OrbitCamera::default();
        let size = Vec2::new(800.0, 600.0);
        let p = Vec3::new(0.02, 0.1, -0.01);
        let s = cam.project(p, size).unwrap();
        let back = cam.unproject_on_view_plane(s, size, p).unwrap();
        assert!(back.distance(p) < 1e-5, "{back} vs {p}");
        let (o, d) = cam.ray(s, size);
        let closest = o + d * (p - o).dot(d);
        assert!(closest.distance(p) < 1e-5);
        // The target projects to the centre, with depth inside (0, 1).
        let c = cam.project(cam.target, size).unwrap();
        assert!((c - size / 2.0).length() < 1e-3);
        // Up is world −y: a point further along −y is higher on the screen.
        let above = cam.project(cam.target + 0.01 * UP, size).unwrap();
        assert!(above.y < c.y - 1.0);
        // Looking along a direction and back.
        let mut cam2 = cam;
        let dir = Vec3::new(0.3, -0.5, 0.8).normalize();
        cam2.look_along(dir);
        assert!(((cam2.target - cam2.eye()).normalize() - dir).length() < 1e-5);
        let clip = cam.clip_from_world(size.x / size.y) * cam.target.extend(1.0);
        let z = clip.z / clip.w;
        assert!(z > 0.0 && z < 1.0, "depth {z}");
    }

    #[test]
    fn the_lens_projects_as_its_camera_letterboxed_and_orbiting_leaves_it() {
        let lens = Camera::new(300.0, 310.0, 150.0, 130.0, 320, 240).unwrap();
        let cam = OrbitCamera::through(lens, 0.45);
        assert!(cam.eye().length() < 1e-6, "the eye is the camera centre");
        let p = Vec3::new(0.03, -0.02, 0.45);
        let uv = lens.project(p).unwrap();
        // A viewport wider than the photo: pillarboxed, the photo's height fills it.
        let size = Vec2::new(800.0, 400.0);
        let s = cam.project(p, size).unwrap();
        let (w, h) = (400.0 * 320.0 / 240.0, 400.0);
        let expected = Vec2::new((800.0 - w) / 2.0 + uv.x * w / 320.0, uv.y * h / 240.0);
        assert!((s - expected).length() < 1e-2, "{s} vs {expected}");
        // A tall viewport: letterboxed, the photo's width fills it.
        let size = Vec2::new(400.0, 900.0);
        let s = cam.project(p, size).unwrap();
        let h = 400.0 * 240.0 / 320.0;
        let expected = Vec2::new(uv.x * 400.0 / 320.0, (900.0 - h) / 2.0 + uv.y * h / 240.0);
        assert!((s - expected).length() < 1e-2, "{s} vs {expected}");
        // Rays go back through the same pixel.
        let (o, d) = cam.ray(s, size);
        assert!((o + d * (p - o).dot(d)).distance(p) < 1e-5);
        // The orbit view it leaves for is nearly the same view (same eye, axis and height).
        let mut orbited = cam;
        orbited.orbit(Vec2::ZERO);
        assert_eq!(orbited.lens, None);
        let ahead = orbited.project(Vec3::new(0.0, 0.0, 1.0), size).unwrap();
        assert!((ahead - size / 2.0).length() < 1e-2, "{ahead}");
        let mut zoomed = cam;
        zoomed.zoom(1.0);
        assert_eq!(zoomed.lens, None);
    }
}
