//! The studio viewport's look without a GPU: the orbit camera's perspective, the shader's key,
//! fill and specular lights (`shaders/mesh.wgsl`), its shaded, textured, part-colour and normal
//! modes, the ground grid and the dark background, rasterised in software with 2×2
//! supersampling (the viewport's MSAA), into an image with the window's pixel values. `phrit render` draws with it.
//! [`render_pinhole`] draws through a photo's pinhole camera instead, and [`overlay`] blends that
//! over the photo (`phrit fit --keypoints2d … --overlay`).

use glam::{Mat4, Vec2, Vec3, Vec4};
use image::{Rgb, RgbImage};

use crate::camera::Camera;
use crate::camera::OrbitCamera;
use crate::camera::view::Grid;
use crate::mesh::part_palette;
use crate::template::{PartWeights, RenderMesh};

/// The viewport's skin colour (linear RGB, as in `shaders/mesh.wgsl`).
pub const SKIN: [f32; 3] = [0.86, 0.66, 0.55];

/// The viewport's background (linear RGB).
pub const BACKGROUND: [f32; 3] = [0.035, 0.04, 0.05];

/// How a surface is coloured: the studio's render modes.
#[derive(Clone, Copy, Debug)]
pub enum Look<'a> {
    /// Lit skin colour.
    Shaded,
    /// A texture (sRGB, like the studio's albedo) through the mesh's UVs, lit.
    Textured(&'a RgbImage),
    /// Per-vertex linear colours, lit (the part colours come from [`part_colours`]).
    Colours(&'a [[f32; 3]]),
    /// World-space normals as colours (`n / 2 + 1/2`), unlit.
    Normals,
}

/// One mesh to draw, and how.
#[derive(Clone, Copy, Debug)]
pub struct Surface<'a> {
    /// The world-space mesh (normals per vertex, triangles counter-clockwise from outside).
    pub mesh: &'a RenderMesh,
    /// Its colouring.
    pub look: Look<'a>,
}

/// What to draw into: the camera, the image size and the optional ground grid.
#[derive(Clone, Copy, Debug)]
pub struct Shot {
    /// The camera (perspective, as the viewport's).
    pub camera: OrbitCamera,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The ground grid, if drawn.
    pub grid: Option<Grid>,
}

/// Per vertex, the part palette blended by its skin weights (the studio's parts mode).
pub fn part_colours(weights: &[PartWeights]) -> Vec<[f32; 3]> {
    let palette = part_palette();
    weights
        .iter()
        .map(|w| {
            let mut c = [0.0f32; 3];
            for (wp, pc) in w.iter().zip(&palette) {
                for k in 0..3 {
                    c[k] += wp * pc[k];
                }
            }
            c
        })
        .collect()
}

/// A shader output in [0, 1] as the studio displays it: egui samples the viewport's sRGB target
/// back to linear values and shows those as they are, so the window shows `c × 255` (its
/// background, 0.035, is pixel value 9), and so do these images.
fn display(c: f32) -> u8 {
    (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// The linear value of each 8-bit sRGB level.
fn srgb_table() -> [f32; 256] {
    std::array::from_fn(|i| {
        let s = i as f32 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    })
}

/// Bilinear, wrapping lookup of an sRGB texture at `uv` (origin top-left), in linear colour.
fn sample_linear(img: &RgbImage, table: &[f32; 256], uv: Vec2) -> Vec3 {
    super::bilinear(img, uv, super::Edge::Wrap, |c| {
        Vec3::new(
            table[c[0] as usize],
            table[c[1] as usize],
            table[c[2] as usize],
        )
    })
}

/// The linear colour buffer and depth of one image, at the supersampled resolution.
struct Target {
    w: u32,
    h: u32,
    colour: Vec<Vec3>,
    depth: Vec<f32>,
}

/// A vertex after projection: sample coordinates, depth in [0, 1] and 1/w.
#[derive(Clone, Copy)]
struct Projected {
    x: f32,
    y: f32,
    z: f32,
    inv_w: f32,
}

fn project(clip_from_world: &Mat4, p: Vec3, w: u32, h: u32) -> Option<Projected> {
    let c = *clip_from_world * p.extend(1.0);
    (c.w > 1e-6).then(|| {
        let inv_w = 1.0 / c.w;
        Projected {
            x: (c.x * inv_w + 1.0) * 0.5 * w as f32,
            y: (1.0 - c.y * inv_w) * 0.5 * h as f32,
            z: c.z * inv_w,
            inv_w,
        }
    })
}

/// The viewport shader's lighting of a surface point (`shaders/mesh.wgsl`, `fs_mesh`).
fn lit(base: Vec3, n: Vec3, world: Vec3, eye: Vec3) -> Vec3 {
    let view = (eye - world).normalize_or_zero();
    let key = (view + Vec3::new(0.3, -0.6, 0.2)).normalize_or_zero();
    let fill = Vec3::new(-0.5, 0.2, -0.6).normalize();
    let diffuse = n.dot(key).max(0.0) * 0.75 + n.dot(fill).max(0.0) * 0.2 + 0.18;
    let half = (key + view).normalize_or_zero();
    let spec = n.dot(half).max(0.0).powf(40.0) * 0.12;
    base * diffuse + Vec3::splat(spec)
}

fn draw_surface(
    t: &mut Target,
    s: &Surface,
    clip_from_world: &Mat4,
    eye: Vec3,
    table: &[f32; 256],
) {
    let m = s.mesh;
    let n = m.positions.len();
    // A look whose per-vertex data is short falls back to the skin colour.
    let look = match s.look {
        Look::Colours(c) if c.len() < n => Look::Shaded,
        Look::Textured(_) if m.uvs.len() < n => Look::Shaded,
        l => l,
    };
    let px: Vec<Option<Projected>> = m
        .positions
        .iter()
        .map(|&p| project(clip_from_world, p, t.w, t.h))
        .collect();
    let skin = Vec3::from(SKIN);
    for tri in &m.triangles {
        let idx = tri.map(|i| i as usize);
        if idx.iter().any(|&i| i >= n) {
            continue;
        }
        let (Some(a), Some(b), Some(c)) = (px[idx[0]], px[idx[1]], px[idx[2]]) else {
            continue;
        };
        let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if !area.is_finite() || area.abs() < 1e-12 {
            continue;
        }
        // Counter-clockwise in normalised device coordinates (y up) is clockwise here (y down).
        let front = area < 0.0;
        let x0 = a.x.min(b.x).min(c.x).floor().max(0.0);
        let y0 = a.y.min(b.y).min(c.y).floor().max(0.0);
        let x1 = a.x.max(b.x).max(c.x).ceil().min(t.w as f32 - 1.0);
        let y1 = a.y.max(b.y).max(c.y).ceil().min(t.h as f32 - 1.0);
        if x0 > x1 || y0 > y1 {
            continue;
        }
        for y in y0 as u32..=y1 as u32 {
            for x in x0 as u32..=x1 as u32 {
                let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
                let w0 = ((b.x - fx) * (c.y - fy) - (b.y - fy) * (c.x - fx)) / area;
                let w1 = ((c.x - fx) * (a.y - fy) - (c.y - fy) * (a.x - fx)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a.z + w1 * b.z + w2 * c.z;
                let k = (y * t.w + x) as usize;
                if !(0.0..=1.0).contains(&z) || z >= t.depth[k] {
                    continue;
                }
                t.depth[k] = z;
                // Perspective-correct weights for the vertex attributes.
                let (p0, p1, p2) = (w0 * a.inv_w, w1 * b.inv_w, w2 * c.inv_w);
                let sum = p0 + p1 + p2;
                let (p0, p1, p2) = (p0 / sum, p1 / sum, p2 / sum);
                let [i0, i1, i2] = idx;
                let world = m.positions[i0] * p0 + m.positions[i1] * p1 + m.positions[i2] * p2;
                let normal = |k: usize| m.normals.get(k).copied().unwrap_or(Vec3::ZERO);
                let mut nrm =
                    (normal(i0) * p0 + normal(i1) * p1 + normal(i2) * p2).normalize_or_zero();
                if !front {
                    nrm = -nrm;
                }
                t.colour[k] = match look {
                    Look::Normals => nrm * 0.5 + Vec3::splat(0.5),
                    Look::Shaded => lit(skin, nrm, world, eye),
                    Look::Colours(c) => {
                        let base = Vec3::from(c[i0]) * p0
                            + Vec3::from(c[i1]) * p1
                            + Vec3::from(c[i2]) * p2;
                        lit(base, nrm, world, eye)
                    }
                    Look::Textured(img) => {
                        let uv = m.uvs[i0] * p0 + m.uvs[i1] * p1 + m.uvs[i2] * p2;
                        lit(sample_linear(img, table, uv), nrm, world, eye)
                    }
                };
            }
        }
    }
}

/// Clips the segment `a..b` (clip space) to the part in front of the camera.
fn clip_segment(a: Vec4, b: Vec4) -> Option<(Vec4, Vec4)> {
    const NEAR: f32 = 1e-4;
    match (a.w > NEAR, b.w > NEAR) {
        (true, true) => Some((a, b)),
        (false, false) => None,
        (a_in, _) => {
            let s = (NEAR - a.w) / (b.w - a.w);
            let m = a.lerp(b, s);
            Some(if a_in { (a, m) } else { (m, b) })
        }
    }
}

/// Draws a depth-tested line `width` samples wide, pulled slightly towards the camera so it
/// wins over a surface it lies on (as the viewport's `vs_line`).
fn draw_line(t: &mut Target, clip_from_world: &Mat4, a: Vec3, b: Vec3, colour: Vec3, width: u32) {
    let Some((ca, cb)) = clip_segment(
        *clip_from_world * a.extend(1.0),
        *clip_from_world * b.extend(1.0),
    ) else {
        return;
    };
    let screen = |c: Vec4| {
        Vec3::new(
            (c.x / c.w + 1.0) * 0.5 * t.w as f32,
            (1.0 - c.y / c.w) * 0.5 * t.h as f32,
            (c.z - 2e-4 * c.w) / c.w,
        )
    };
    let (sa, sb) = (screen(ca), screen(cb));
    let len = (sb - sa).truncate().length();
    if !len.is_finite() {
        return;
    }
    let steps = (len.ceil() as u32).clamp(1, 1 << 16);
    let (wf, hf) = (t.w as f32, t.h as f32);
    for i in 0..=steps {
        let p = sa.lerp(sb, i as f32 / steps as f32);
        if !(0.0..=1.0).contains(&p.z) {
            continue;
        }
        for oy in 0..width {
            for ox in 0..width {
                let x = p.x - width as f32 * 0.5 + ox as f32 + 0.5;
                let y = p.y - width as f32 * 0.5 + oy as f32 + 0.5;
                if x < 0.0 || y < 0.0 || x >= wf || y >= hf {
                    continue;
                }
                let k = (y as u32 * t.w + x as u32) as usize;
                if p.z < t.depth[k] {
                    t.depth[k] = p.z;
                    t.colour[k] = colour;
                }
            }
        }
    }
}

/// The ground grid's lines, as the studio's viewport draws them.
fn draw_grid(t: &mut Target, clip_from_world: &Mat4, g: Grid, width: u32) {
    for (a, b, colour) in g.lines() {
        draw_line(t, clip_from_world, a, b, Vec3::from(colour), width);
    }
}

/// Renders `surfaces` as the studio's viewport shows them, from `shot.camera`, into a
/// `shot.width`×`shot.height` image (2×2 supersampled up to 4 megapixels).
pub fn render_shot(surfaces: &[Surface], shot: &Shot) -> RgbImage {
    let (w, h) = (shot.width.max(1), shot.height.max(1));
    let cam = shot.camera;
    let clip_from_world = cam.clip_from_world(w as f32 / h as f32);
    let (t, ss) = rasterise(surfaces, &clip_from_world, cam.eye(), w, h, shot.grid);
    resolve(&t, ss, w, h).0
}

/// Rasterises the grid and `surfaces` into a supersampled target for a `w`×`h` image.
fn rasterise(
    surfaces: &[Surface],
    clip_from_world: &Mat4,
    eye: Vec3,
    w: u32,
    h: u32,
    grid: Option<Grid>,
) -> (Target, u32) {
    let ss: u32 = if (w as u64) * (h as u64) <= 4 << 20 {
        2
    } else {
        1
    };
    let mut t = Target {
        w: w * ss,
        h: h * ss,
        colour: vec![Vec3::from(BACKGROUND); (w * ss * h * ss) as usize],
        depth: vec![f32::INFINITY; (w * ss * h * ss) as usize],
    };
    let table = srgb_table();
    if let Some(g) = grid {
        draw_grid(&mut t, clip_from_world, g, ss);
    }
    for s in surfaces {
        draw_surface(&mut t, s, clip_from_world, eye, &table);
    }
    (t, ss)
}

/// Averages the supersamples into the image, and the fraction of each pixel's samples that
/// something covers.
fn resolve(t: &Target, ss: u32, w: u32, h: u32) -> (RgbImage, Vec<f32>) {
    let scale = 1.0 / (ss * ss) as f32;
    let mut coverage = vec![0.0f32; (w * h) as usize];
    let image = RgbImage::from_fn(w, h, |x, y| {
        let mut sum = Vec3::ZERO;
        let mut covered = 0u32;
        for dy in 0..ss {
            for dx in 0..ss {
                let k = ((y * ss + dy) * t.w + x * ss + dx) as usize;
                sum += t.colour[k];
                covered += u32::from(t.depth[k].is_finite());
            }
        }
        coverage[(y * w + x) as usize] = covered as f32 * scale;
        let c = sum * scale;
        Rgb([display(c.x), display(c.y), display(c.z)])
    });
    (image, coverage)
}

/// A render through a photo's camera: the image (the viewport's background where nothing is
/// drawn) and, per pixel, the fraction of it the surfaces cover (row-major, 0..1).
#[derive(Clone, Debug)]
pub struct PhotoLayer {
    /// The rendered image, the camera's size.
    pub image: RgbImage,
    /// Per pixel coverage.
    pub coverage: Vec<f32>,
}

/// Near and far planes of [`render_pinhole`] (m).
const PINHOLE_DEPTH_RANGE: (f32, f32) = (0.01, 100.0);

/// Renders camera-space `surfaces` (OpenCV axes) through the pinhole `camera` at its image
/// size, lit as the viewport lights them, so that a point lands on the pixel
/// [`Camera::project`] gives (pixel centres at half-integers).
pub fn render_pinhole(surfaces: &[Surface], camera: &Camera) -> PhotoLayer {
    let (near, far) = PINHOLE_DEPTH_RANGE;
    let clip = camera.clip_from_camera(near, far);
    let (w, h) = (camera.width, camera.height);
    let (t, ss) = rasterise(surfaces, &clip, Vec3::ZERO, w, h, None);
    let (image, coverage) = resolve(&t, ss, w, h);
    PhotoLayer { image, coverage }
}

/// The photo with the layer blended over it: `photo·(1 − α·c) + layer·α·c` per pixel, `c`
/// the layer's coverage and `α` the `opacity`. The photo must have the layer's size.
pub fn overlay(photo: &RgbImage, layer: &PhotoLayer, opacity: f32) -> RgbImage {
    let w = layer.image.width();
    let a = opacity.clamp(0.0, 1.0);
    RgbImage::from_fn(w, layer.image.height(), |x, y| {
        let c = layer.coverage[(y * w + x) as usize] * a;
        let p = photo.get_pixel(x, y).0;
        let r = layer.image.get_pixel(x, y).0;
        Rgb(std::array::from_fn(|i| {
            (p[i] as f32 * (1.0 - c) + r[i] as f32 * c + 0.5).clamp(0.0, 255.0) as u8
        }))
    })
}

/// Marks each finite point (pixels, origin at the image's top-left corner) with a filled
/// square `2·radius + 1` pixels wide, clipped to the image.
pub fn mark_points(img: &mut RgbImage, points: &[Vec2], colour: [u8; 3], radius: u32) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let r = radius as i64;
    for p in points.iter().filter(|p| p.is_finite()) {
        let (cx, cy) = (p.x.floor() as i64, p.y.floor() as i64);
        for y in (cy - r).max(0)..=(cy + r).min(h - 1) {
            for x in (cx - r).max(0)..=(cx + r).min(w - 1) {
                img.put_pixel(x as u32, y as u32, Rgb(colour));
            }
        }
    }
}

/// Draws each segment `(from, to)` of `segments` on `img` in `colour`, `width` pixels wide
/// (segments with a non-finite end are left out).
pub fn mark_segments(img: &mut RgbImage, segments: &[(Vec2, Vec2)], colour: [u8; 3], width: u32) {
    let r = (width as f32 / 2.0).max(0.5);
    for &(a, b) in segments
        .iter()
        .filter(|(a, b)| a.is_finite() && b.is_finite())
    {
        let steps = ((b - a).length().ceil() as usize).clamp(1, 1 << 16);
        let dots: Vec<Vec2> = (0..=steps)
            .map(|i| a + (b - a) * (i as f32 / steps as f32))
            .collect();
        mark_points(img, &dots, colour, r.floor() as u32);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 cm square in the plane z = 0 facing +z (counter-clockwise seen from +z).
    fn square() -> RenderMesh {
        let h = 0.02;
        RenderMesh {
            positions: vec![
                Vec3::new(-h, -h, 0.0),
                Vec3::new(h, -h, 0.0),
                Vec3::new(h, h, 0.0),
                Vec3::new(-h, h, 0.0),
            ],
            normals: vec![Vec3::Z; 4],
            uvs: vec![Vec2::ZERO; 4],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    fn camera_on_square(from: Vec3) -> OrbitCamera {
        let mut cam = OrbitCamera::default();
        cam.look_along(-from);
        let h = Vec3::new(0.02, 0.02, 0.0);
        cam.fit(-h, h, 1.0);
        cam
    }

    fn shot(cam: OrbitCamera) -> Shot {
        Shot {
            camera: cam,
            width: 64,
            height: 64,
            grid: None,
        }
    }

    #[test]
    fn the_square_fills_the_frame_and_normals_face_the_camera() {
        let mesh = square();
        let bg = BACKGROUND.map(display);
        for (from, flip) in [(Vec3::Z, false), (Vec3::NEG_Z, true)] {
            let cam = camera_on_square(from);
            let s = [Surface {
                mesh: &mesh,
                look: Look::Normals,
            }];
            let img = render_shot(&s, &shot(cam));
            // Fitted with a 5 % margin: the centre and the near-edge area are covered, the
            // corners of the image are background.
            assert_eq!(img.get_pixel(0, 0).0, bg);
            let c = img.get_pixel(32, 32).0;
            // The normal shown faces the camera: +z from the front, −z (flipped) from behind.
            let z = c[2] as f32;
            if flip {
                assert!(z < 40.0, "{c:?}");
            } else {
                assert!(z > 240.0, "{c:?}");
            }
            let covered = img.pixels().filter(|p| p.0 != bg).count();
            assert!(covered > 64 * 64 * 3 / 4, "{covered} pixels covered");
        }
    }

    #[test]
    fn the_modes_colour_differently_and_light_like_the_viewport() {
        let mesh = square();
        let cam = camera_on_square(Vec3::Z);
        let red = vec![[1.0, 0.0, 0.0]; 4];
        let tex = RgbImage::from_pixel(4, 4, Rgb([0, 0, 255]));
        let at_centre = |look| {
            render_shot(&[Surface { mesh: &mesh, look }], &shot(cam))
                .get_pixel(32, 32)
                .0
        };
        let shaded = at_centre(Look::Shaded);
        let parts = at_centre(Look::Colours(&red));
        let textured = at_centre(Look::Textured(&tex));
        // Skin is warm (r > g > b); the red vertex colour has only specular in green and
        // blue; the blue texture only specular in red and green.
        assert!(shaded[0] > shaded[1] && shaded[1] > shaded[2], "{shaded:?}");
        assert!(
            parts[0] > 200 && parts[1] < 120 && parts[1] == parts[2],
            "{parts:?}"
        );
        assert!(textured[2] > 200 && textured[0] < 120, "{textured:?}");
        // The shader's light at the square's centre, seen head-on: expected from the formula.
        let world = Vec3::ZERO;
        let expect = lit(Vec3::from(SKIN), Vec3::Z, world, cam.eye())
            .to_array()
            .map(display);
        for k in 0..3 {
            assert!(
                (shaded[k] as i32 - expect[k] as i32).abs() <= 2,
                "{shaded:?} vs {expect:?}"
            );
        }
        // Colours too short for the mesh fall back to skin instead of indexing out of bounds.
        assert_eq!(at_centre(Look::Colours(&red[..2])), shaded);
    }

    #[test]
    fn the_grid_is_drawn_behind_the_hand_and_clipped_at_the_camera() {
        let mesh = square();
        let mut cam = camera_on_square(Vec3::new(0.0, -0.5, 1.0).normalize());
        cam.distance *= 2.0;
        let grid = Grid {
            centre: Vec3::ZERO,
            floor: 0.025,
        };
        let s = [Surface {
            mesh: &mesh,
            look: Look::Shaded,
        }];
        let plain = render_shot(&s, &shot(cam));
        let with = render_shot(
            &s,
            &Shot {
                grid: Some(grid),
                ..shot(cam)
            },
        );
        let bg = BACKGROUND.map(display);
        let lines = with
            .pixels()
            .zip(plain.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert!(lines > 50, "{lines} grid pixels");
        // The square in the middle hides the grid.
        assert_eq!(with.get_pixel(32, 32), plain.get_pixel(32, 32));
        assert_ne!(plain.get_pixel(32, 32).0, bg);
    }

    #[test]
    fn the_part_colours_blend_the_palette() {
        let palette = part_palette();
        let mut w = [0.0; 16];
        w[3] = 0.5;
        w[7] = 0.5;
        let c = part_colours(&[w])[0];
        for k in 0..3 {
            assert!((c[k] - 0.5 * (palette[3][k] + palette[7][k])).abs() < 1e-6);
        }
    }
}
