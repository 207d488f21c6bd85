//! A small software rasteriser for previews and checks: orthographic, z-buffered, Lambert
//! shading with optional per-vertex heat colours. It lets the CLI and the tests "look at"
//! meshes without a GPU (the studio renders with wgpu).

use glam::{Mat3, Vec3};
use image::{Rgb, RgbImage};

use crate::geometry::TriMesh;

/// An orthographic view: the camera looks along `forward`, with `up` towards the image top.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// Viewing direction (into the screen).
    pub forward: Vec3,
    /// Up direction (made orthogonal to `forward`).
    pub up: Vec3,
}

impl View {
    fn basis(&self) -> Mat3 {
        let f = self.forward.normalize();
        let r = f.cross(self.up).normalize();
        let u = r.cross(f);
        // Rows: screen x (right), screen y (up), depth (forward).
        Mat3::from_cols(r, u, f).transpose()
    }
}

/// How to colour a mesh.
#[derive(Clone, Copy, Debug)]
pub enum Paint<'a> {
    /// One colour.
    Solid([u8; 3]),
    /// Per-vertex values from 0 (blue) to `max` (red).
    Heat(&'a [f32], f32),
}

fn heat(t: f32) -> Vec3 {
    let t = t.clamp(0.0, 1.0);
    // Blue → cyan → yellow → red.
    let stops = [
        Vec3::new(0.1, 0.2, 0.9),
        Vec3::new(0.1, 0.8, 0.9),
        Vec3::new(0.95, 0.9, 0.2),
        Vec3::new(0.9, 0.1, 0.1),
    ];
    let x = t * 3.0;
    let i = (x.floor() as usize).min(2);
    stops[i].lerp(stops[i + 1], x - i as f32)
}

/// Renders `mesh` into a `size`×`size` image, framed on `frame` (a set of points whose bounds
/// fill the view; the mesh's own points when `None`).
pub fn render(
    mesh: &TriMesh,
    paint: Paint,
    view: View,
    size: u32,
    frame: Option<&[Vec3]>,
) -> RgbImage {
    let mut img = RgbImage::from_pixel(size, size, Rgb([245, 245, 245]));
    if mesh.positions.is_empty() || size == 0 {
        return img;
    }
    let m = view.basis();
    let cam: Vec<Vec3> = mesh.positions.iter().map(|&p| m * p).collect();
    let fpts: Vec<Vec3> = frame
        .unwrap_or(&mesh.positions)
        .iter()
        .map(|&p| m * p)
        .collect();
    let lo = fpts.iter().fold(Vec3::INFINITY, |a, &p| a.min(p));
    let hi = fpts.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p));
    let extent = (hi - lo).truncate().max_element().max(1e-9) * 1.08;
    let centre = (lo + hi) * 0.5;
    let s = size as f32 / extent;
    let to_px = |p: Vec3| {
        Vec3::new(
            (p.x - centre.x) * s + size as f32 * 0.5,
            (centre.y - p.y) * s + size as f32 * 0.5,
            p.z,
        )
    };
    let px: Vec<Vec3> = cam.iter().map(|&p| to_px(p)).collect();
    let normals = mesh.vertex_normals();
    let light = (m.transpose() * Vec3::new(-0.3, 0.5, -1.0)).normalize();
    let mut depth = vec![f32::INFINITY; (size * size) as usize];
    for tri in &mesh.triangles {
        let [a, b, c] = tri.map(|i| px[i as usize]);
        let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a.x.min(b.x).min(c.x).floor().max(0.0) as u32;
        let x1 = (a.x.max(b.x).max(c.x).ceil() as u32).min(size - 1);
        let y0 = a.y.min(b.y).min(c.y).floor().max(0.0) as u32;
        let y1 = (a.y.max(b.y).max(c.y).ceil() as u32).min(size - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
                let w0 = ((b.x - fx) * (c.y - fy) - (b.y - fy) * (c.x - fx)) / area;
                let w1 = ((c.x - fx) * (a.y - fy) - (c.y - fy) * (a.x - fx)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a.z + w1 * b.z + w2 * c.z;
                let k = (y * size + x) as usize;
                if z >= depth[k] {
                    continue;
                }
                depth[k] = z;
                let [i0, i1, i2] = tri.map(|i| i as usize);
                let n =
                    (normals[i0] * w0 + normals[i1] * w1 + normals[i2] * w2).normalize_or_zero();
                let base = match paint {
                    Paint::Solid(c) => Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0,
                    Paint::Heat(v, max) => {
                        let t = (v[i0] * w0 + v[i1] * w1 + v[i2] * w2) / max.max(1e-12);
                        heat(t)
                    }
                };
                let shade = 0.25 + 0.75 * n.dot(-light).abs();
                let c = (base * shade).clamp(Vec3::ZERO, Vec3::ONE) * 255.0;
                img.put_pixel(x, y, Rgb([c.x as u8, c.y as u8, c.z as u8]));
            }
        }
    }
    img
}

/// Places images side by side in rows (all the same size).
pub fn grid(rows: &[Vec<RgbImage>]) -> RgbImage {
    let (w, h) = rows
        .first()
        .and_then(|r| r.first())
        .map_or((1, 1), |i| (i.width(), i.height()));
    let cols = rows.iter().map(|r| r.len()).max().unwrap_or(1) as u32;
    let mut out = RgbImage::from_pixel(w * cols, h * rows.len() as u32, Rgb([255, 255, 255]));
    for (r, row) in rows.iter().enumerate() {
        for (c, img) in row.iter().enumerate() {
            image::imageops::replace(&mut out, img, (c as u32 * w) as i64, (r as u32 * h) as i64);
        }
    }
    out
}
