//! A personal model's texture from coloured scans (a PLY with vertex colours, an OBJ with
//! vertex colours or with its texture image): every texel of the model's UV map is a point
//! of the personal surface posed as a scan was fitted, and takes the colour of the scan
//! points nearest it; a texel no scan comes near (a hole, the wrist's cut, the far side of a
//! one-sided scan) and the gutters between UV charts take the colour of the nearest coloured
//! texel.

use std::collections::VecDeque;
use std::num::NonZero;
use std::path::Path;

use glam::{Vec2, Vec3};
use image::RgbImage;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{PersonalError, folder_err};
use crate::geometry::TriMesh;
use crate::hand::Hand;
use crate::template::RenderMesh;

pub use crate::engine::model::TEXTURE_FILE;
/// How near a scan point must be to a texel's surface point to colour it (m).
pub const REACH: f32 = 0.004;
/// Points sampled on a coloured or textured scan mesh's surface.
const MESH_SAMPLES: usize = 400_000;
/// Scan points averaged for a texel's colour (inverse-distance weighted).
const NEIGHBOURS: usize = 4;

/// A scan's colours: points (the scan's own frame, metres) with their sRGB colours (0-1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColouredPoints {
    /// Points (m).
    pub points: Vec<Vec3>,
    /// Their colours, sRGB, each channel in 0-1.
    pub colours: Vec<Vec3>,
}

/// How a scan mesh is coloured.
enum Paint {
    /// A colour per vertex.
    Vertex(Vec<Vec3>),
    /// Texture coordinates per vertex (OBJ's convention, origin bottom-left) and, per
    /// triangle, the image it samples.
    Texture {
        uvs: Vec<Vec2>,
        image_of: Vec<Option<usize>>,
        images: Vec<RgbImage>,
    },
}

impl Paint {
    /// The colour at barycentric `bary` of `mesh`'s triangle `t`.
    fn at(&self, mesh: &TriMesh, t: usize, bary: [f32; 3]) -> Option<Vec3> {
        let tri = mesh.triangles[t].map(|i| i as usize);
        match self {
            Paint::Vertex(c) => Some((0..3).map(|k| c[tri[k]] * bary[k]).sum()),
            Paint::Texture {
                uvs,
                image_of,
                images,
            } => {
                let image = &images[image_of[t]?];
                let uv: Vec2 = (0..3).map(|k| uvs[tri[k]] * bary[k]).sum();
                Some(sample_bilinear(image, Vec2::new(uv.x, 1.0 - uv.y)))
            }
        }
    }
}

/// `image` at `uv` (origin top-left, clamped to the edge, as a texture atlas is), bilinear,
/// in 0-1.
pub fn sample_bilinear(image: &RgbImage, uv: Vec2) -> Vec3 {
    if image.width() == 0 || image.height() == 0 {
        return Vec3::ZERO;
    }
    crate::render::bilinear(image, uv, crate::render::Edge::Clamp, |c| {
        Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0
    })
}

impl ColouredPoints {
    /// As the right hand's: a left hand's scan mirrored ([`Hand::mirror_point`]).
    pub fn as_right(&self, hand: Hand) -> ColouredPoints {
        ColouredPoints {
            points: self.points.iter().map(|p| hand.mirror_point(*p)).collect(),
            colours: self.colours.clone(),
        }
    }

    /// The colours of the scan at `path`, coordinates multiplied by `to_metres`: a PLY's
    /// vertex colours (`red green blue`, integers 0-255 or floats 0-1), an OBJ's vertex
    /// colours (`v x y z r g b`) or its material's `map_Kd` image through its `vt`
    /// coordinates. A mesh's surface is sampled, its colours interpolated. `None` when the
    /// scan has no colours.
    pub fn read(path: &Path, to_metres: f32) -> Result<Option<ColouredPoints>, PersonalError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let (mesh, paint) = match ext.as_str() {
            "ply" => {
                let d = crate::data::ply::read(path).map_err(|e| folder_err(path, e))?;
                let Some(colours) = d.colours else {
                    return Ok(None);
                };
                let points: Vec<Vec3> = d.positions.iter().map(|p| *p * to_metres).collect();
                if d.triangles.is_empty() {
                    return Ok(Some(ColouredPoints { points, colours }));
                }
                let mesh = TriMesh {
                    positions: points,
                    triangles: d.triangles,
                };
                (mesh, Paint::Vertex(colours))
            }
            "obj" => match read_obj_paint(path, to_metres)? {
                Some(m) => m,
                None => return Ok(None),
            },
            _ => return Ok(None),
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let samples = crate::data::synth::sample_barycentric(&mesh, MESH_SAMPLES, &mut rng);
        let mut out = ColouredPoints::default();
        for (t, bary) in samples {
            if let Some(c) = paint.at(&mesh, t, bary) {
                let tri = mesh.triangles[t];
                out.points.push(
                    (0..3)
                        .map(|k| mesh.positions[tri[k] as usize] * bary[k])
                        .sum(),
                );
                out.colours.push(c);
            }
        }
        Ok((!out.points.is_empty()).then_some(out))
    }
}

/// An OBJ's mesh and colouring: its vertex colours, else its materials' `map_Kd` images
/// through its texture coordinates; `None` when it has neither.
fn read_obj_paint(path: &Path, to_metres: f32) -> Result<Option<(TriMesh, Paint)>, PersonalError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, materials) = tobj::load_obj(path, &opts).map_err(|e| folder_err(path, e))?;
    // A missing or broken MTL file leaves the scan uncoloured, like an OBJ without one.
    let materials = materials.unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut images: Vec<RgbImage> = Vec::new();
    let mut image_index: Vec<Option<usize>> = Vec::with_capacity(materials.len());
    for m in &materials {
        image_index.push(match &m.diffuse_texture {
            Some(name) if !name.trim().is_empty() => {
                let file = dir.join(name.trim());
                let img = crate::files::read_image(&file).map_err(|e| folder_err(&file, e))?;
                images.push(img);
                Some(images.len() - 1)
            }
            _ => None,
        });
    }
    let mut mesh = TriMesh {
        positions: Vec::new(),
        triangles: Vec::new(),
    };
    let (mut vertex_colours, mut uvs, mut image_of) = (Vec::new(), Vec::new(), Vec::new());
    let (mut all_coloured, mut all_uvs) = (true, true);
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let n = m.positions.len() / 3;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2]) * to_metres),
        );
        all_coloured &= m.vertex_color.len() == 3 * n;
        all_uvs &= m.texcoords.len() == 2 * n;
        vertex_colours.extend(
            m.vertex_color
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        let image = m
            .material_id
            .and_then(|k| image_index.get(k).copied().flatten());
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(folder_err(
                    path,
                    "a face refers to a vertex that does not exist",
                ));
            }
            mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
            image_of.push(image);
        }
    }
    if mesh.triangles.is_empty() || mesh.positions.iter().any(|p| !p.is_finite()) {
        return Ok(None);
    }
    if vertex_colours.iter().any(|c: &Vec3| !c.is_finite()) {
        return Err(folder_err(path, "a vertex colour is not a finite number"));
    }
    for c in &mut vertex_colours {
        *c = c.clamp(Vec3::ZERO, Vec3::ONE);
    }
    let paint = if all_coloured && !vertex_colours.is_empty() {
        Paint::Vertex(vertex_colours)
    } else if all_uvs && image_of.iter().any(Option::is_some) {
        Paint::Texture {
            uvs,
            image_of,
            images,
        }
    } else {
        return Ok(None);
    };
    Ok(Some((mesh, paint)))
}

/// One scan for [`bake`]: the personal surface posed as the scan was fitted, and the scan's
/// colours in the same frame.
#[derive(Clone, Copy, Debug)]
pub struct BakeView<'a> {
    /// The posed surface (its render view: the model's UVs).
    pub surface: &'a RenderMesh,
    /// The scan's colours.
    pub colours: &'a ColouredPoints,
}

/// What [`bake`] made, with how much of it came from the scans.
#[derive(Clone, Debug)]
pub struct Baked {
    /// The texture (glTF's UV convention: origin top-left).
    pub image: RgbImage,
    /// How it came out.
    pub report: TextureReport,
}

/// A baked texture's numbers, as `personal.json` reports them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TextureReport {
    /// The file, in the model folder.
    pub file: String,
    /// Its width and height (texels).
    pub size: u32,
    /// Fraction of the texels on the surface that a scan point was near (the rest took the
    /// nearest such texel's colour).
    pub from_scan: f32,
    /// Mean distance from those texels' surface points to their nearest scan point (mm).
    pub mean_distance_mm: f32,
    /// Seconds the bake took (posing the model on each coloured scan included).
    #[serde(default)]
    pub seconds: f32,
}

/// Bakes the coloured ones among `scans` into the personal model in `work` (its texture
/// file): the model posed with `gamma` on each such scan's right-hand skeleton `carried[k]`
/// at `opts.resolution`, against the scan's colours as a right hand's. `None` when no scan
/// has colours or `opts.texture_size` is 0.
pub(super) fn bake_scans(
    work: &Path,
    template: &crate::template::Template,
    scans: &[super::ScanInput],
    carried: &[crate::skeleton::Skeleton],
    gamma: &[f32],
    opts: &super::PersonaliseOptions,
) -> Result<Option<TextureReport>, PersonalError> {
    if opts.texture_size == 0 || scans.iter().all(|s| s.colours.is_none()) {
        return Ok(None);
    }
    let start = std::time::Instant::now();
    let model = crate::engine::LoadedModel::open(Some(work))?;
    let posing = crate::posing::Posing::phrit(&model, template, Some(opts.resolution))?;
    let (mut surfaces, mut colours, mut names) = (Vec::new(), Vec::new(), Vec::new());
    for (scan, skeleton) in scans.iter().zip(carried) {
        let Some(c) = &scan.colours else {
            continue;
        };
        surfaces.push(
            posing
                .pose(skeleton, gamma)
                .map_err(|e| folder_err(work, e))?,
        );
        colours.push(c.as_right(scan.hand));
        names.push(scan.name.as_str());
    }
    let views: Vec<BakeView> = surfaces
        .iter()
        .zip(&colours)
        .map(|(surface, colours)| BakeView { surface, colours })
        .collect();
    let mut baked = bake(&views, opts.texture_size, REACH).ok_or_else(|| PersonalError::Scan {
        scan: names.join(", "),
        problem: format!(
            "no coloured point lies within {} mm of the fitted surface: no texture can be made",
            REACH * 1000.0
        ),
    })?;
    let path = work.join(TEXTURE_FILE);
    let mut png = Vec::new();
    baked
        .image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| folder_err(&path, e))?;
    crate::files::write_atomic(&path, &png).map_err(|e| folder_err(&path, e))?;
    baked.report.file = TEXTURE_FILE.to_string();
    baked.report.seconds = start.elapsed().as_secs_f32();
    Ok(Some(baked.report))
}

/// The texel → (triangle, barycentric) map of `mesh`'s UV layout at `size` × `size`.
fn rasterise(mesh: &RenderMesh, size: u32) -> Vec<Option<(u32, [f32; 3])>> {
    let n = size as usize;
    let mut map = vec![None; n * n];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| mesh.uvs[i as usize] * size as f32);
        let area = (b - a).perp_dot(c - a);
        if area.abs() < 1e-12 {
            continue;
        }
        let lo = a.min(b).min(c).floor().max(Vec2::ZERO);
        let hi = a.max(b).max(c).ceil().min(Vec2::splat(size as f32));
        for y in lo.y as usize..hi.y as usize {
            for x in lo.x as usize..hi.x as usize {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let wa = (b - p).perp_dot(c - p) / area;
                let wb = (c - p).perp_dot(a - p) / area;
                let wc = 1.0 - wa - wb;
                if wa >= -1e-4 && wb >= -1e-4 && wc >= -1e-4 && map[y * n + x].is_none() {
                    map[y * n + x] = Some((t as u32, [wa, wb, wc]));
                }
            }
        }
    }
    map
}

/// Bakes the scans' colours into a `size` × `size` texture of the personal model's UV map.
/// A texel's surface point takes the inverse-distance-weighted colour of its nearest scan
/// points within `reach` (m), from the scan that comes nearest; the others take the colour
/// of the nearest such texel (in texels). `None` when no view is given, the views' surfaces
/// differ in their triangles, or no scan point comes near the surface.
pub fn bake(views: &[BakeView], size: u32, reach: f32) -> Option<Baked> {
    let first = views.first()?.surface;
    if size == 0
        || views
            .iter()
            .any(|v| v.surface.triangles != first.triangles || v.colours.points.is_empty())
    {
        return None;
    }
    let map = rasterise(first, size);
    let trees: Vec<ImmutableKdTree<f32, 3>> = views
        .iter()
        .map(|v| {
            let flat: Vec<[f32; 3]> = v.colours.points.iter().map(|p| p.to_array()).collect();
            ImmutableKdTree::new_from_slice(&flat).ok()
        })
        .collect::<Option<_>>()?;
    let k = NonZero::new(NEIGHBOURS).unwrap_or(NonZero::<usize>::MIN);
    // Per texel: its colour from the nearest scan, and that scan's nearest distance.
    let painted: Vec<Option<(Vec3, f32)>> = map
        .par_iter()
        .map(|texel| {
            let (t, bary) = (*texel)?;
            let tri = first.triangles[t as usize].map(|i| i as usize);
            let mut best: Option<(Vec3, f32)> = None;
            for (view, tree) in views.iter().zip(&trees) {
                let p: Vec3 = (0..3)
                    .map(|j| view.surface.positions[tri[j]] * bary[j])
                    .sum();
                let hits = tree
                    .query(&p.to_array())
                    .nearest_n::<SquaredEuclidean<f32>>(k)
                    .execute();
                let near = hits.first().map_or(f32::INFINITY, |h| h.distance.sqrt());
                if near > reach || best.is_some_and(|(_, d)| d <= near) {
                    continue;
                }
                let (mut sum, mut weight) = (Vec3::ZERO, 0.0);
                for h in hits.iter().filter(|h| h.distance.sqrt() <= reach) {
                    let w = 1.0 / (h.distance.sqrt() + 1e-4);
                    sum += view.colours.colours[h.item as usize] * w;
                    weight += w;
                }
                best = Some((sum / weight, near));
            }
            best
        })
        .collect();
    let on_surface = map.iter().filter(|t| t.is_some()).count();
    let from_scan: Vec<f32> = painted.iter().flatten().map(|(_, d)| *d).collect();
    if from_scan.is_empty() {
        return None;
    }
    let colours = fill_nearest(
        &painted
            .iter()
            .map(|p| p.map(|(c, _)| c))
            .collect::<Vec<_>>(),
        size as usize,
    );
    let mut image = RgbImage::new(size, size);
    for (pixel, c) in image.pixels_mut().zip(&colours) {
        let c = (c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0).round();
        *pixel = image::Rgb([c.x as u8, c.y as u8, c.z as u8]);
    }
    let report = TextureReport {
        file: String::new(),
        size,
        from_scan: from_scan.len() as f32 / on_surface.max(1) as f32,
        mean_distance_mm: 1000.0 * from_scan.iter().sum::<f32>() / from_scan.len() as f32,
        seconds: 0.0,
    };
    Some(Baked { image, report })
}

/// Every texel of an `n` × `n` grid given the colour of the nearest known texel (in
/// 4-neighbour steps, a breadth-first search from all the known ones at once).
fn fill_nearest(known: &[Option<Vec3>], n: usize) -> Vec<Vec3> {
    let mut out: Vec<Option<Vec3>> = known.to_vec();
    let mut queue: VecDeque<usize> = (0..out.len()).filter(|&i| out[i].is_some()).collect();
    while let Some(i) = queue.pop_front() {
        let c = out[i];
        let (x, y) = (i % n, i / n);
        let neighbours = [
            (x > 0).then(|| i - 1),
            (x + 1 < n).then(|| i + 1),
            (y > 0).then(|| i - n),
            (y + 1 < n).then(|| i + n),
        ];
        for j in neighbours.into_iter().flatten() {
            if out[j].is_none() {
                out[j] = c;
                queue.push_back(j);
            }
        }
    }
    out.into_iter().map(Option::unwrap_or_default).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth colour field over the hand (m → 0-1).
    fn field(p: Vec3) -> Vec3 {
        Vec3::new(
            0.5 + 0.4 * (p.x * 40.0).sin(),
            0.5 + 0.4 * (p.y * 30.0).cos(),
            0.5 + 0.4 * (p.z * 50.0).sin(),
        )
    }

    #[test]
    fn bakes_a_scans_colours_onto_the_uv_map() {
        let t = crate::template::Template::bundled().unwrap();
        let surface = t.render.clone();
        let mesh = TriMesh {
            positions: surface.positions.clone(),
            triangles: surface.triangles.clone(),
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let points: Vec<Vec3> = crate::data::synth::sample_barycentric(&mesh, 200_000, &mut rng)
            .into_iter()
            .map(|(t, b)| {
                let tri = mesh.triangles[t];
                (0..3).map(|k| mesh.positions[tri[k] as usize] * b[k]).sum()
            })
            .collect();
        let colours = ColouredPoints {
            colours: points.iter().map(|p| field(*p)).collect(),
            points,
        };
        let view = BakeView {
            surface: &surface,
            colours: &colours,
        };
        let baked = bake(&[view], 512, 0.004).unwrap();
        assert!(baked.report.from_scan > 0.99, "{:?}", baked.report);
        assert!(baked.report.mean_distance_mm < 0.5, "{:?}", baked.report);
        // The texture read back through the mesh's own UVs is the field at each vertex; read
        // with v flipped (the OBJ convention), it is far off: the check can fail.
        let mean_error = |flip: bool| {
            let sum: f32 = surface
                .positions
                .iter()
                .zip(&surface.uvs)
                .map(|(p, uv)| {
                    let uv = if flip {
                        Vec2::new(uv.x, 1.0 - uv.y)
                    } else {
                        *uv
                    };
                    (sample_bilinear(&baked.image, uv) - field(*p))
                        .abs()
                        .max_element()
                })
                .sum();
            sum / surface.positions.len() as f32
        };
        let (mean, flipped) = (mean_error(false), mean_error(true));
        assert!(mean < 0.03, "mean colour error {mean}");
        assert!(flipped > 4.0 * mean, "{flipped} against {mean}");
        // No scan point within reach: nothing to bake.
        let far = ColouredPoints {
            points: vec![Vec3::splat(5.0)],
            colours: vec![Vec3::ONE],
        };
        let view = BakeView {
            surface: &surface,
            colours: &far,
        };
        assert!(bake(&[view], 64, 0.004).is_none());
    }

    #[test]
    fn reads_the_colours_of_ply_and_obj_scans() {
        let dir = tempfile::tempdir().unwrap();
        // A PLY point cloud with byte colours, one with float colours, one without.
        let ply = dir.path().join("c.ply");
        std::fs::write(
            &ply,
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
             property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
             end_header\n0 0 0 255 0 51\n1 2 3 0 255 0\n",
        )
        .unwrap();
        let c = ColouredPoints::read(&ply, 0.001).unwrap().unwrap();
        assert_eq!(c.points, vec![Vec3::ZERO, Vec3::new(0.001, 0.002, 0.003)]);
        assert_eq!(c.colours, vec![Vec3::new(1.0, 0.0, 0.2), Vec3::Y]);
        std::fs::write(
            &ply,
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
             property float z\nproperty float r\nproperty float g\nproperty float b\n\
             end_header\n0 0 0 0.5 0.25 1\n",
        )
        .unwrap();
        let c = ColouredPoints::read(&ply, 1.0).unwrap().unwrap();
        assert_eq!(c.colours, vec![Vec3::new(0.5, 0.25, 1.0)]);
        std::fs::write(&ply, crate::data::ply::ascii_points(&[Vec3::ZERO])).unwrap();
        assert!(ColouredPoints::read(&ply, 1.0).unwrap().is_none());
        // An OBJ quad textured with a 2 × 1 image: left half red, right half blue, sampled
        // through its vt coordinates (v up).
        let mut img = RgbImage::new(2, 1);
        img.put_pixel(0, 0, image::Rgb([255, 0, 0]));
        img.put_pixel(1, 0, image::Rgb([0, 0, 255]));
        img.save(dir.path().join("skin.png")).unwrap();
        std::fs::write(dir.path().join("t.mtl"), "newmtl skin\nmap_Kd skin.png\n").unwrap();
        let obj = dir.path().join("t.obj");
        std::fs::write(
            &obj,
            "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
             usemtl skin\nf 1/1 2/2 3/3 4/4\n",
        )
        .unwrap();
        let c = ColouredPoints::read(&obj, 1.0).unwrap().unwrap();
        assert_eq!(c.points.len(), MESH_SAMPLES);
        for (p, col) in c.points.iter().zip(&c.colours).take(2000) {
            // Bilinear between the two texel centres (x = 0.25 and 0.75), clamped outside.
            let red = ((0.75 - p.x) / 0.5).clamp(0.0, 1.0);
            assert!(
                (col.x - red).abs() < 1e-3 && (col.z - (1.0 - red)).abs() < 1e-3,
                "{p} {col}"
            );
        }
        // The same quad with vertex colours (`v x y z r g b`) instead.
        std::fs::write(
            &obj,
            "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 1 1 0 0 1 0\nv 0 1 0 0 1 0\nf 1 2 3 4\n",
        )
        .unwrap();
        let c = ColouredPoints::read(&obj, 1.0).unwrap().unwrap();
        for (p, col) in c.points.iter().zip(&c.colours).take(2000) {
            assert!(
                (col.x - (1.0 - p.y)).abs() < 1e-4 && (col.y - p.y).abs() < 1e-4,
                "{p} {col}"
            );
        }
        std::fs::write(
            &obj,
            "v 0 0 0 nan 0 0\nv 1 0 0 1 0 0\nv 1 1 0 0 1 0\nf 1 2 3\n",
        )
        .unwrap();
        let e = ColouredPoints::read(&obj, 1.0).unwrap_err().to_string();
        assert!(
            e.contains("t.obj") && e.contains("not a finite number"),
            "{e}"
        );
        // Without colours or a texture: none; a texture that is not there: an error naming it.
        std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n").unwrap();
        assert!(ColouredPoints::read(&obj, 1.0).unwrap().is_none());
        std::fs::write(dir.path().join("t.mtl"), "newmtl skin\nmap_Kd gone.png\n").unwrap();
        std::fs::write(&obj, "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nusemtl skin\nf 1/1 2/2 3/3\n").unwrap();
        let e = ColouredPoints::read(&obj, 1.0).unwrap_err().to_string();
        assert!(e.contains("gone.png"), "{e}");
    }

    #[test]
    fn fills_from_the_nearest_known_texel() {
        let mut known = vec![None; 16];
        known[0] = Some(Vec3::X);
        known[15] = Some(Vec3::Y);
        let out = fill_nearest(&known, 4);
        assert_eq!(out[1], Vec3::X);
        assert_eq!(out[14], Vec3::Y);
        assert!(out.iter().all(|c| *c == Vec3::X || *c == Vec3::Y));
    }
}
