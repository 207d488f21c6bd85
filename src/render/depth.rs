//! Depth images of meshes through a pinhole camera: the camera-space z of the nearest surface
//! at each pixel centre, as a depth camera would measure it (noise and units are the caller's).

use glam::Vec2;

use crate::camera::Camera;
use crate::camera::DepthImage;
use crate::geometry::TriMesh;

/// Renders camera-space `meshes` (OpenCV axes) into a depth image of `camera`'s size: at
/// each pixel centre (half-integer coordinates, as [`Camera::project`] gives them) the
/// nearest surface's z (m), 0 where none. Triangles are two-sided; any corner closer than
/// 1 mm to the camera plane drops the triangle.
pub fn depth_image(meshes: &[&TriMesh], camera: &Camera) -> DepthImage {
    let (w, h) = (camera.width, camera.height);
    let mut out = DepthImage::empty(w, h);
    let mut inv = vec![0.0f32; w as usize * h as usize];
    for mesh in meshes {
        let projected: Vec<Option<(Vec2, f32)>> = mesh
            .positions
            .iter()
            .map(|&p| camera.project(p).map(|uv| (uv, 1.0 / p.z)))
            .collect();
        for tri in &mesh.triangles {
            let corner = |k: usize| projected.get(tri[k] as usize).copied().flatten();
            let (Some((a, ia)), Some((b, ib)), Some((c, ic))) = (corner(0), corner(1), corner(2))
            else {
                continue;
            };
            let area = (b - a).perp_dot(c - a);
            if !area.is_finite() || area.abs() < 1e-12 {
                continue;
            }
            let lo = a.min(b).min(c);
            let hi = a.max(b).max(c);
            let x0 = (lo.x - 0.5).ceil().max(0.0);
            let y0 = (lo.y - 0.5).ceil().max(0.0);
            let x1 = (hi.x - 0.5).floor().min(w as f32 - 1.0);
            let y1 = (hi.y - 0.5).floor().min(h as f32 - 1.0);
            if x0 > x1 || y0 > y1 {
                continue;
            }
            for y in y0 as u32..=y1 as u32 {
                for x in x0 as u32..=x1 as u32 {
                    let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let w0 = (b - p).perp_dot(c - p) / area;
                    let w1 = (c - p).perp_dot(a - p) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    // 1/z is linear in screen space.
                    let iz = w0 * ia + w1 * ib + w2 * ic;
                    let k = (y * w + x) as usize;
                    if iz > inv[k] {
                        inv[k] = iz;
                    }
                }
            }
        }
    }
    for (z, iz) in out.metres.iter_mut().zip(&inv) {
        if *iz > 0.0 {
            *z = 1.0 / iz;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    #[test]
    fn a_tilted_plane_reads_its_exact_depth_at_each_pixel() {
        let cam = Camera::new(200.0, 200.0, 32.0, 24.0, 64, 48).unwrap();
        // The plane z = 0.5 + 0.2·x, as two big triangles.
        let z = |x: f32, y: f32| Vec3::new(x, y, 0.5 + 0.2 * x);
        let mesh = TriMesh {
            positions: vec![z(-1.0, -1.0), z(1.0, -1.0), z(1.0, 1.0), z(-1.0, 1.0)],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let d = depth_image(&[&mesh], &cam);
        assert_eq!(d.readings(), 64 * 48);
        for (x, y) in [(0u32, 0u32), (63, 47), (10, 30)] {
            let uv = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            // Along the pixel's ray p = t·(u', v', 1): z = 0.5 + 0.2·t·u'.
            let u = (uv.x - cam.cx) / cam.fx;
            let want = 0.5 / (1.0 - 0.2 * u);
            let got = d.at(x, y).unwrap();
            assert!((got - want).abs() < 1e-5, "({x}, {y}): {got} vs {want}");
        }
    }
}
