//! A small software rasteriser for previews and checks: orthographic, z-buffered, Lambert
//! shading with optional per-vertex heat colours or a texture through per-vertex UVs. It lets
//! the CLI and the tests "look at" meshes without a GPU (the studio renders with wgpu).
//! [`viewport`] draws the studio viewport's own look (perspective, its lights and modes);
//! [`depth`] renders depth images through a pinhole camera.

pub mod depth;
pub mod viewport;

use glam::{Mat3, Vec2, Vec3};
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
    /// A texture sampled (bilinearly, wrapping) at per-vertex UVs (glTF convention).
    Texture(&'a [Vec2], &'a RgbImage),
}

/// Bilinear, wrapping texture lookup at `uv` (origin top-left), as linear 0..1 colour.
fn sample(img: &RgbImage, uv: Vec2) -> Vec3 {
    bilinear(img, uv, Edge::Wrap, |c| {
        Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0
    })
}

/// What a texture lookup does past the image's edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// The texture repeats (a tiling texture, the renderers').
    Wrap,
    /// The edge texels extend (a texture atlas, a scan's).
    Clamp,
}

/// Bilinear lookup of `img` at `uv` (origin top-left, past the edge as `edge` says), each
/// texel turned into a colour by `texel` before blending.
pub(crate) fn bilinear(
    img: &RgbImage,
    uv: Vec2,
    edge: Edge,
    texel: impl Fn([u8; 3]) -> Vec3,
) -> Vec3 {
    let (w, h) = (img.width().max(1), img.height().max(1));
    let uv = match edge {
        Edge::Wrap => Vec2::new(uv.x.rem_euclid(1.0), uv.y.rem_euclid(1.0)),
        Edge::Clamp => uv.clamp(Vec2::ZERO, Vec2::ONE),
    };
    let x = uv.x * w as f32 - 0.5;
    let y = uv.y * h as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let index = |i: i64, n: u32| match edge {
        Edge::Wrap => i.rem_euclid(n as i64) as u32,
        Edge::Clamp => i.clamp(0, n as i64 - 1) as u32,
    };
    let at = |dx: f32, dy: f32| {
        let px = index((x0 + dx) as i64, w);
        let py = index((y0 + dy) as i64, h);
        texel(img.get_pixel(px, py).0)
    };
    let top = at(0.0, 0.0).lerp(at(1.0, 0.0), fx);
    let bottom = at(0.0, 1.0).lerp(at(1.0, 1.0), fx);
    top.lerp(bottom, fy)
}

/// A UV test texture: a 16×16 checker whose hue runs with u and brightness with v, so that a
/// seam or a stretched chart shows as a break in the pattern.
pub fn uv_checker(size: u32) -> RgbImage {
    let size = size.max(16);
    RgbImage::from_fn(size, size, |x, y| {
        let (u, v) = (x as f32 / size as f32, y as f32 / size as f32);
        let cell = ((u * 16.0) as u32 + (v * 16.0) as u32) % 2;
        let hue = Vec3::new(
            0.5 + 0.5 * (std::f32::consts::TAU * u).cos(),
            0.5 + 0.5 * (std::f32::consts::TAU * (u + 0.333)).cos(),
            0.5 + 0.5 * (std::f32::consts::TAU * (u + 0.667)).cos(),
        );
        let c = if cell == 0 {
            hue * (0.55 + 0.45 * v)
        } else {
            Vec3::splat(0.95)
        };
        let c = c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0;
        Rgb([c.x as u8, c.y as u8, c.z as u8])
    })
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
    let n = mesh.positions.len();
    let paint = match paint {
        Paint::Heat(v, _) if v.len() < n => Paint::Solid([160, 160, 160]),
        Paint::Texture(uv, _) if uv.len() < n => Paint::Solid([160, 160, 160]),
        p => p,
    };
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
                    Paint::Texture(uvs, img) => {
                        sample(img, uvs[i0] * w0 + uvs[i1] * w1 + uvs[i2] * w2)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square facing the camera, UVs spanning the texture.
    fn square() -> (TriMesh, Vec<Vec2>) {
        let mesh = TriMesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        // glTF UVs: v runs down the image, so the top of the square is v = 0.
        let uvs = vec![
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ];
        (mesh, uvs)
    }

    #[test]
    fn textures_map_through_the_uvs() {
        let (mesh, uvs) = square();
        // Left half red, right half blue.
        let tex = RgbImage::from_fn(64, 64, |x, _| {
            if x < 32 {
                Rgb([250, 0, 0])
            } else {
                Rgb([0, 0, 250])
            }
        });
        let view = View {
            forward: Vec3::Z,
            up: Vec3::Y,
        };
        let img = render(&mesh, Paint::Texture(&uvs, &tex), view, 100, None);
        // Looking along +z with +y up puts world +x on the screen's left.
        let left = img.get_pixel(20, 50).0;
        let right = img.get_pixel(80, 50).0;
        assert!(left[2] > 100 && left[0] < 20, "{left:?}");
        assert!(right[0] > 100 && right[2] < 20, "{right:?}");
        // Too few UVs fall back to a solid colour instead of indexing out of bounds.
        let img = render(&mesh, Paint::Texture(&uvs[..2], &tex), view, 100, None);
        let p = img.get_pixel(50, 50).0;
        assert!(p[0] == p[1] && p[1] == p[2], "{p:?}");
    }

    #[test]
    fn the_uv_checker_alternates() {
        let c = uv_checker(256);
        assert_eq!(c.get_pixel(24, 8).0, [242, 242, 242]);
        assert_ne!(c.get_pixel(8, 8).0, [242, 242, 242]);
    }
}
