//! The viewport's orbit camera: yaw/pitch/distance about a target, perspective projection
//! (wgpu depth 0..1), picking rays and screen projection. The view's up is world −y: the
//! template's fingers point along −y, so the hand is shown fingers up, wrist down.

use glam::{Mat4, Vec2, Vec3};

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
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: Vec3::new(0.0, 0.08, 0.0),
            yaw: 0.0,
            pitch: 0.3,
            distance: 0.45,
            fov_y: 35f32.to_radians(),
        }
    }
}

impl OrbitCamera {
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
        perspective_rh(self.fov_y, aspect.max(1e-3), near, far)
            * look_at_rh(self.eye(), self.target, UP)
    }

    /// Rotates by a mouse drag of `delta` pixels.
    pub fn orbit(&mut self, delta: Vec2) {
        // Yaw turns about world y, which points down the screen: a drag to the right turns the
        // hand's near side to the right.
        self.yaw += delta.x * 0.01;
        self.pitch = (self.pitch + delta.y * 0.01).clamp(-1.55, 1.55);
    }

    /// Pans by a mouse drag of `delta` pixels in a viewport `height` pixels tall.
    pub fn pan(&mut self, delta: Vec2, height: f32) {
        let (right, up) = self.basis();
        let s = 2.0 * self.distance * (self.fov_y * 0.5).tan() / height.max(1.0);
        self.target += (-right * delta.x + up * delta.y) * s;
    }

    /// Zooms by `steps` (positive: closer).
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (-steps * 0.1).exp()).clamp(0.01, 10.0);
    }

    /// Camera right and up vectors in world space.
    pub fn basis(&self) -> (Vec3, Vec3) {
        let fwd = (self.target - self.eye()).normalize_or_zero();
        let right = fwd.cross(UP).try_normalize().unwrap_or(Vec3::X);
        (right, right.cross(fwd))
    }

    /// Frames a bounding box: targets its centre at a distance that fits it.
    pub fn frame(&mut self, lo: Vec3, hi: Vec3) {
        if !(lo.is_finite() && hi.is_finite()) {
            return;
        }
        self.target = 0.5 * (lo + hi);
        let r = 0.5 * (hi - lo).length();
        self.distance = (r / (self.fov_y * 0.5).sin() * 1.1).clamp(0.02, 10.0);
    }

    /// Looks along `dir` (towards the target), keeping target and distance.
    pub fn look_along(&mut self, dir: Vec3) {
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
}
