//! The ground-truth surface model (documented in `docs/synthetic-data.md`).
//!
//! 1. **Base**: the template's geometry mesh, Loop-subdivided (three levels: about 74k vertices,
//!    0.7 mm spacing), with the template's part weights carried along.
//! 2. **Canonical detail** (every identity): fingernails, palm creases, finger flexion creases,
//!    knuckle pads and dorsal wrinkles, as normal offsets of 0.1-0.5 mm at the ≤ 2 mm scale.
//! 3. **Identity**: per-part girth, palm thickness and fingertip pads in the template's rest pose,
//!    then the identity's own bone lengths, palm width and thumb placement by a rest-to-rest
//!    skinning.
//! 4. **Pose**: joint-angle-driven correctives in the identity's rest space (volume-preserving
//!    bulges and a crease fold on the flexion side, thinning on the stretched side, knuckle
//!    prominence), then dual-quaternion skinning with weights smoothed beyond the template's.

use glam::Vec3;

use super::joints::{Joint, gauss, smoothstep};
use super::skinning::{DualQuat, dqs};
use crate::geometry::TriMesh;
use crate::geometry::subdivide::{apply_arrays, loop_subdivide};
use crate::lbs;
use crate::skeleton::{Finger, NUM_PARTS, Skeleton};
use crate::template::{PartWeights, Template};

const MM: f32 = 1e-3;
/// Jacobi smoothing steps applied to the template weights for the ground truth's skinning.
pub const SKIN_SMOOTHING: usize = 20;

/// The subdivided template with canonical detail, shared by all identities.
#[derive(Clone, Debug)]
pub struct BaseSurface {
    /// The detailed canonical mesh in the template's rest pose (hand space).
    pub mesh: TriMesh,
    /// Template part weights interpolated onto it (reshaping, labels).
    pub weights: Vec<PartWeights>,
    /// Smoothed weights used to pose the ground truth.
    pub skin: Vec<PartWeights>,
    /// The first `template_vertices` vertices are the template's geometry vertices.
    pub template_vertices: usize,
}

/// Smooths per-vertex weights over the mesh's edges (`iterations` Jacobi steps of
/// `w ← (w + mean(neighbours)) / 2`).
fn smooth_weights(mesh: &TriMesh, weights: &[PartWeights], iterations: usize) -> Vec<PartWeights> {
    let mut nb: Vec<Vec<u32>> = vec![Vec::new(); mesh.positions.len()];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if !nb[a as usize].contains(&b) {
                nb[a as usize].push(b);
                nb[b as usize].push(a);
            }
        }
    }
    let mut w = weights.to_vec();
    for _ in 0..iterations {
        w = (0..w.len())
            .map(|i| {
                let mut out = w[i];
                if nb[i].is_empty() {
                    return out;
                }
                let inv = 1.0 / nb[i].len() as f32;
                for p in 0..NUM_PARTS {
                    let mean: f32 = nb[i].iter().map(|&j| w[j as usize][p]).sum::<f32>() * inv;
                    out[p] = 0.5 * (out[p] + mean);
                }
                out
            })
            .collect();
    }
    w
}

impl BaseSurface {
    /// Subdivides the template `levels` times and adds the canonical detail.
    pub fn new(template: &Template, levels: usize) -> BaseSurface {
        let mut mesh = template.geometry.clone();
        let mut weights = template.weights.clone();
        let mut skin = smooth_weights(&template.geometry, &template.weights, SKIN_SMOOTHING);
        for _ in 0..levels {
            let (finer, stencils) = loop_subdivide(&mesh);
            weights = apply_arrays(&stencils, &weights);
            skin = apply_arrays(&stencils, &skin);
            mesh = finer;
        }
        let normals = mesh.vertex_normals();
        let rest = &template.rest;
        let joints = Joint::all(rest);
        for (i, p) in mesh.positions.iter_mut().enumerate() {
            let d = canonical_detail(*p, normals[i], &weights[i], rest, &joints);
            *p += normals[i] * d;
        }
        BaseSurface {
            mesh,
            weights,
            skin,
            template_vertices: template.geometry.positions.len(),
        }
    }
}

/// Canonical detail at a vertex: the normal offset in metres (positive outwards).
fn canonical_detail(p: Vec3, n: Vec3, w: &PartWeights, rest: &Skeleton, joints: &[Joint]) -> f32 {
    let mut d = 0.0;
    // Fingernails on the distal parts' backs: a 0.4 mm plate with a 0.25 mm fold behind it.
    for f in Finger::ALL {
        let part = 3 + 3 * f.index();
        if w[part] < 0.5 {
            continue;
        }
        let lcs = rest.lcs(part);
        let q = lcs.rotation.transpose() * (p - lcs.origin);
        let bone = rest.bone_lengths()[part + 4];
        let zn = q.z / bone;
        let angle = q.y.atan2(q.x).abs(); // 0 palm-wards, π dorsal
        let half_width = if f == Finger::Thumb { 1.0 } else { 0.85 };
        let across = smoothstep(
            std::f32::consts::PI - half_width,
            std::f32::consts::PI - half_width + 0.15,
            angle,
        );
        let along = smoothstep(-0.02, 0.04, zn) * (1.0 - smoothstep(0.36, 0.44, zn));
        d += 0.6 * MM * across * along;
        // Lateral nail folds: grooves along both sides of the plate.
        d -= 0.35 * MM * gauss(angle - (std::f32::consts::PI - half_width), 0.08) * along;
        d -= 0.3 * MM * across * gauss(zn + 0.04, 0.02);
    }
    // D-shaped finger cross-sections: fuller pulp on the palm side, flatter backs (the
    // template's fingers are round tubes).
    for (p_part, &wp) in w.iter().enumerate().skip(1) {
        if wp <= 0.0 {
            continue;
        }
        let lcs = rest.lcs(p_part);
        let q = lcs.rotation.transpose() * (p - lcs.origin);
        let r = (q.x * q.x + q.y * q.y).sqrt().max(1e-9);
        let side = q.x / r;
        d += wp * (0.5 * MM * side.max(0.0).powi(2) - 0.3 * MM * (-side).max(0.0).powi(2));
    }
    // Finger joints: flexion creases on the palm side, knuckle pads and wrinkles on the back.
    for j in joints {
        let wj = w[j.parent_part].max(w[j.child_part]);
        if wj < 0.05 || (j.level == 0 && w[j.child_part] < 0.02) {
            continue;
        }
        let c = j.coords(p);
        let near = gauss((c.radius - 9.0 * MM).max(0.0), 3.0 * MM);
        let palm = c.side.max(0.0);
        let back = (-c.side).max(0.0);
        let offsets: &[f32] = if j.level == 1 { &[-1.0, 1.0] } else { &[0.0] };
        for &o in offsets {
            d -= 0.8 * MM * palm * gauss(c.s - o * MM, 0.5 * MM) * near;
        }
        if j.level == 0 {
            d += 1.2 * MM * back * back * gauss(c.s + 2.0 * MM, 5.0 * MM) * near;
        }
        // Fleshy palmar pads between the flexion creases.
        {
            d += 0.8
                * MM
                * palm
                * palm
                * gauss(
                    c.s - 0.45 * segment_length(rest, j),
                    0.22 * segment_length(rest, j),
                )
                * near;
        }
        // Dorsal skin wrinkles over the PIP (three) and DIP (two) joints.
        let wrinkles: &[f32] = match j.level {
            1 => &[-1.8, 0.0, 1.8],
            2 => &[-0.9, 0.9],
            _ => &[],
        };
        for &o in wrinkles {
            d -= 0.25 * MM * back * gauss(c.s - o * MM, 0.4 * MM) * near;
        }
    }
    // Skin micro-relief everywhere: three crossing ripples of 2.4-3.6 mm wavelength.
    for (dir, wavelength, phase) in MICRO_RELIEF {
        let k = std::f32::consts::TAU / (wavelength * MM);
        d += 0.06 * MM * (Vec3::from(dir).dot(p) * k + phase).sin();
    }
    dorsal_veins(p, n, w, rest, &mut d);
    palm_creases(p, n, w, rest, &mut d);
    d
}

/// Dorsal veins: four raised cords from the wrist towards the gaps between the knuckles (the normal offset added to `d`, m).
fn dorsal_veins(p: Vec3, n: Vec3, w: &PartWeights, rest: &Skeleton, d: &mut f32) {
    if w[0] > 0.5 {
        let palm = rest.lcs(0);
        let q = palm.rotation.transpose() * (p - palm.origin);
        let facing = (palm.rotation.transpose() * n).y.max(0.0);
        if facing > 0.2 {
            let kp = rest.hand_points();
            let at = |v: Vec3| {
                let v = palm.rotation.transpose() * (v - palm.origin);
                glam::Vec2::new(v.x, v.z)
            };
            let wrist = at(kp[0]);
            let x = glam::Vec2::new(q.x, q.z);
            for (k, lateral) in [(5usize, 14.0f32), (9, 4.0), (13, -6.0), (17, -16.0)] {
                let gap = if k == 17 {
                    at(kp[17])
                } else {
                    (at(kp[k]) + at(kp[k + 4])) * 0.5
                };
                let end = gap + glam::Vec2::new(0.0, -12.0 * MM);
                let start = wrist + glam::Vec2::new(lateral * MM, 8.0 * MM);
                let mid = (start + end) * 0.5 + glam::Vec2::new(3.0 * MM, 0.0);
                *d += 0.7
                    * MM
                    * facing.min(1.0)
                    * gauss(bezier_distance(x, start, mid, end), 1.2 * MM);
            }
        }
    }
}

/// Palm creases: three lines on the palm's front, each 0.5 mm deep and ~1.2 mm wide, the wrist creases and the thenar and hypothenar eminences (the normal offset added to `d`, m).
fn palm_creases(p: Vec3, n: Vec3, w: &PartWeights, rest: &Skeleton, d: &mut f32) {
    if w[0] > 0.5 {
        let palm = rest.lcs(0);
        let q = palm.rotation.transpose() * (p - palm.origin);
        let facing = (-(palm.rotation.transpose() * n).y).max(0.0);
        if facing > 0.2 {
            let kp = rest.hand_points();
            let to_palm = |i: usize| {
                let v = palm.rotation.transpose() * (kp[i] - palm.origin);
                glam::Vec2::new(v.x, v.z)
            };
            let (index, pinky, thumb, wrist) = (to_palm(5), to_palm(17), to_palm(1), to_palm(0));
            let lines = [
                // Distal transverse crease: under the pinky, ring and middle MCPs.
                [
                    pinky + glam::Vec2::new(-4.0, -14.0) * MM,
                    (index + pinky) * 0.5 + glam::Vec2::new(8.0, -9.0) * MM,
                    index + glam::Vec2::new(-6.0, -8.0) * MM,
                ],
                // Proximal transverse crease.
                [
                    pinky + glam::Vec2::new(-2.0, -34.0) * MM,
                    (index + pinky) * 0.5 + glam::Vec2::new(2.0, -24.0) * MM,
                    index + glam::Vec2::new(4.0, -20.0) * MM,
                ],
                // Thenar crease around the thumb's base.
                [
                    index + glam::Vec2::new(6.0, -22.0) * MM,
                    (thumb + wrist) * 0.5 + glam::Vec2::new(-12.0, 6.0) * MM,
                    wrist + glam::Vec2::new(4.0, 10.0) * MM,
                ],
            ];
            let x = glam::Vec2::new(q.x, q.z);
            for [a, b, c] in lines {
                let dist = bezier_distance(x, a, b, c);
                *d -= 1.0 * MM * facing.min(1.0) * gauss(dist, 0.6 * MM);
            }
            // Two wrist creases across the palm's base.
            for off in [6.0, 11.0] {
                *d -= 0.7 * MM * facing.min(1.0) * gauss(q.z - wrist.y - off * MM, 0.6 * MM);
            }
            // Thenar and hypothenar eminences: the muscle pads the template lacks.
            let (thenar, hypothenar) = eminence_centres(rest);
            *d += 1.5 * MM * facing * gauss(x.distance(thenar), 13.0 * MM);
            *d += 1.2 * MM * facing * gauss(x.distance(hypothenar), 12.0 * MM);
        }
    }
}

/// Directions (unit), wavelengths (mm) and phases of the skin micro-relief ripples.
const MICRO_RELIEF: [([f32; 3], f32, f32); 3] = [
    ([0.6, 0.8, 0.0], 2.4, 0.3),
    ([0.0, 0.6, 0.8], 3.0, 1.7),
    ([0.8, 0.0, 0.6], 3.6, 4.1),
];

/// Length of the bone that starts at joint `j` (its child bone).
fn segment_length(rest: &Skeleton, j: &Joint) -> f32 {
    rest.bone_lengths()[5 + 3 * j.finger.index() + j.level]
}

/// Centres of the thenar and hypothenar eminences in the palm's (x, z) plane.
fn eminence_centres(rest: &Skeleton) -> (glam::Vec2, glam::Vec2) {
    let palm = rest.lcs(0);
    let kp = rest.hand_points();
    let at = |p: Vec3| {
        let v = palm.rotation.transpose() * (p - palm.origin);
        glam::Vec2::new(v.x, v.z)
    };
    let thenar = at(kp[0] * 0.4 + kp[1] * 0.35 + kp[5] * 0.25);
    let hypothenar = at(kp[0] * 0.45 + kp[17] * 0.55) + glam::Vec2::new(-6.0 * MM, 0.0);
    (thenar, hypothenar)
}

/// Distance from `x` to the quadratic Bézier `a, b, c` (sampled as a 32-segment polyline).
fn bezier_distance(x: glam::Vec2, a: glam::Vec2, b: glam::Vec2, c: glam::Vec2) -> f32 {
    let at = |t: f32| a * (1.0 - t) * (1.0 - t) + b * 2.0 * t * (1.0 - t) + c * t * t;
    let mut best = f32::INFINITY;
    let mut prev = at(0.0);
    for k in 1..=32 {
        let next = at(k as f32 / 32.0);
        let seg = next - prev;
        let t = ((x - prev).dot(seg) / seg.length_squared().max(1e-12)).clamp(0.0, 1.0);
        best = best.min(x.distance(prev + seg * t));
        prev = next;
    }
    best
}

/// Per-identity shape factors applied in the template's rest pose.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShapeFactors {
    /// Radial girth factor per finger part (index 0, the palm, scales palm thickness).
    pub girth: [f32; NUM_PARTS],
    /// Fingertip pad fullness per finger (−0.15..0.15: flatter..fuller).
    pub pad: [f32; 5],
    /// Extra thickness of the palm's fat pad on the front (m, may be negative).
    pub palm_pad: f32,
    /// Extra thickness of the soft tissue on the back of the hand (m, may be negative).
    pub back_pad: f32,
    /// Cross-section ellipticity per finger (−0.08..0.08): positive makes the finger wider
    /// across and flatter front to back.
    pub flatness: [f32; 5],
    /// Bumps and creases the template never had (none in the training distribution; see
    /// [`super::identity::IdentityParams::beyond`]).
    #[serde(default)]
    pub bumps: Vec<Bump>,
}

/// A smooth bump (or, with a negative height, a crease) on the canonical surface: a Gaussian
/// displacement along the surface normal, placed in the template's rest pose.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bump {
    /// Centre (m, template rest space).
    pub centre: [f32; 3],
    /// Standard deviation of the Gaussian (m).
    pub radius: f32,
    /// Displacement at the centre along the outward normal (m; negative: a dent).
    pub height: f32,
}

/// `positions` moved along their `normals` by the sum of `bumps`.
fn add_bumps(positions: &[Vec3], normals: &[Vec3], bumps: &[Bump]) -> Vec<Vec3> {
    positions
        .iter()
        .zip(normals)
        .map(|(&v, &n)| {
            let h: f32 = bumps
                .iter()
                .map(|b| {
                    let d2 = v.distance_squared(Vec3::from(b.centre));
                    b.height * (-d2 / (2.0 * b.radius * b.radius)).exp()
                })
                .sum();
            v + n * h
        })
        .collect()
}

/// The identity's canonical surface: reshaped in the template's rest pose, then carried onto
/// the identity's rest skeleton (`identity_rest`) by rest-to-rest skinning.
pub fn identity_canonical(
    base: &BaseSurface,
    template_rest: &Skeleton,
    identity_rest: &Skeleton,
    shape: &ShapeFactors,
) -> Vec<Vec3> {
    let lcs: Vec<_> = (0..NUM_PARTS).map(|p| template_rest.lcs(p)).collect();
    let lengths = template_rest.bone_lengths();
    let bumped;
    let positions = if shape.bumps.is_empty() {
        &base.mesh.positions
    } else {
        bumped = add_bumps(
            &base.mesh.positions,
            &base.mesh.vertex_normals(),
            &shape.bumps,
        );
        &bumped
    };
    let reshaped: Vec<Vec3> = positions
        .iter()
        .zip(&base.weights)
        .map(|(&v, w)| {
            let mut out = Vec3::ZERO;
            for (p, &wp) in w.iter().enumerate() {
                if wp <= 0.0 {
                    continue;
                }
                let l = lcs[p];
                let mut q = l.rotation.transpose() * (v - l.origin);
                if p == 0 {
                    q.y *= shape.girth[0];
                    q.y += if q.y < 0.0 {
                        -shape.palm_pad * smoothstep(0.0, 6.0 * MM, -q.y)
                    } else {
                        shape.back_pad * smoothstep(0.0, 6.0 * MM, q.y)
                    };
                } else {
                    let flat = shape.flatness[(p - 1) / 3];
                    q.x *= shape.girth[p] * (1.0 - flat);
                    q.y *= shape.girth[p] * (1.0 + flat);
                    if (p - 1) % 3 == 2 {
                        // Fingertip pad: fuller or flatter on the palm side near the tip.
                        let f = (p - 1) / 3;
                        let zn = q.z / lengths[p + 4];
                        q.x *= 1.0
                            + shape.pad[f] * smoothstep(0.0, 0.35, zn) * (q.x > 0.0) as i32 as f32;
                    }
                }
                out += (l.rotation * q + l.origin) * wp;
            }
            out
        })
        .collect();
    let transforms = lbs::part_transforms(template_rest, identity_rest);
    lbs::blend(&reshaped, &base.weights, &transforms)
}

/// Pose-dependent corrective offsets (in the identity's rest space) for the change of flexion
/// at each joint from `rest` to `target`.
pub fn pose_correctives(
    canonical: &[Vec3],
    weights: &[PartWeights],
    rest: &Skeleton,
    target: &Skeleton,
    scale: f32,
) -> Vec<Vec3> {
    let joints = Joint::all(rest);
    let flex: Vec<f32> = joints
        .iter()
        .map(|j| {
            let b = 5 + 3 * j.finger.index() + j.level;
            target.bone_angles(b).flexion - rest.bone_angles(b).flexion
        })
        .collect();
    let soft = palm_drive(rest, &flex, scale);
    canonical
        .iter()
        .zip(weights)
        .map(|(&v, w)| {
            let mut offset = Vec3::ZERO;
            for (j, &df) in joints.iter().zip(&flex) {
                if df.abs() < 1e-3 {
                    continue;
                }
                let wj = w[j.parent_part] + w[j.child_part];
                if wj < 0.02 || (j.level == 0 && w[j.child_part] < 0.01) {
                    continue;
                }
                let c = j.coords(v);
                let near =
                    gauss((c.radius - 11.0 * MM * scale).max(0.0), 3.0 * MM * scale) * wj.min(1.0);
                let amp = [1.1, 1.0, 0.7][j.level] * near;
                let bend = (df.max(0.0) / std::f32::consts::FRAC_PI_2).min(1.4);
                let extend = ((-df).max(0.0) / 0.5).min(1.0);
                let palm = c.side.max(0.0);
                let back = (-c.side).max(0.0);
                let sg = |s: f32| gauss(c.s, s * MM * scale);
                let mut d = 0.0;
                // Volume-preserving bulge of the compressed palm side, with a fold at the crease.
                d += 3.5 * MM * bend * palm * palm * sg(10.0);
                d -= 1.4 * MM * bend * palm * sg(1.0);
                // Lateral bulge.
                d += 3.0 * MM * bend * (1.0 - c.side * c.side) * sg(8.0);
                // Thinning of the stretched back, and the knuckle (the parent bone's head).
                d -= 1.0 * MM * bend * back * back * sg(11.0);
                d += [7.5, 6.5, 4.0][j.level] / [1.1, 1.0, 0.7][j.level]
                    * MM
                    * bend
                    * back
                    * back
                    * back
                    * gauss(c.s + 2.5 * MM * scale, 7.0 * MM * scale);
                // Hyperextension folds the back skin.
                d -= 0.8 * MM * extend * back * sg(1.0);
                offset += c.radial * (d * amp);
            }
            offset + palm_soft_tissue(v, w, &soft)
        })
        .collect()
}

/// What drives the palm's soft tissue in a pose.
struct PalmDrive {
    palm: crate::skeleton::Lcs,
    thenar: glam::Vec2,
    hypothenar: glam::Vec2,
    centre: glam::Vec2,
    web: glam::Vec2,
    mcp_z: f32,
    /// Mean flexion change (fraction of 90°) of the index..pinky MCPs, of ring and pinky, and
    /// of the thumb's CMC and MCP.
    fingers: f32,
    ulnar: f32,
    thumb: f32,
    scale: f32,
}

fn palm_drive(rest: &Skeleton, flex: &[f32], scale: f32) -> PalmDrive {
    let q = std::f32::consts::FRAC_PI_2;
    let mcp = |f: usize| (flex[3 * f] / q).clamp(0.0, 1.2);
    let (thenar, hypothenar) = eminence_centres(rest);
    let palm = rest.lcs(0);
    let kp = rest.hand_points();
    let mcp_z = (1..5)
        .map(|f| (palm.rotation.transpose() * (kp[1 + 4 * f] - palm.origin)).z)
        .sum::<f32>()
        / 4.0;
    let centre = (thenar + hypothenar) * 0.5 + glam::Vec2::new(0.0, 12.0 * MM * scale);
    PalmDrive {
        palm,
        thenar,
        hypothenar,
        centre,
        web: {
            let v = palm.rotation.transpose() * ((kp[2] + kp[5]) * 0.5 - palm.origin);
            glam::Vec2::new(v.x, v.z)
        },
        mcp_z,
        fingers: (1..5).map(mcp).sum::<f32>() / 4.0,
        ulnar: (mcp(3) + mcp(4)) / 2.0,
        thumb: ((flex[0] + flex[1]).max(0.0) / q).min(1.5),
        scale,
    }
}

/// Palm soft tissue under flexion: the eminences bulge as their muscles contract and the skin
/// under the knuckles bunches up. Offsets point palm-wards, on the palm's front only.
fn palm_soft_tissue(v: Vec3, w: &PartWeights, drive: &PalmDrive) -> Vec3 {
    if w[0] < 0.3 {
        return Vec3::ZERO;
    }
    let q = drive.palm.rotation.transpose() * (v - drive.palm.origin);
    let x = glam::Vec2::new(q.x, q.z);
    let s = drive.scale;
    let front = smoothstep(-MM, -5.0 * MM, q.y);
    let back = smoothstep(1.0 * MM, 5.0 * MM, q.y);
    // Towards the knuckles: 0 at the wrist crease, 1 at the MCP row.
    let distal = smoothstep(
        drive.mcp_z - 70.0 * MM * s,
        drive.mcp_z - 10.0 * MM * s,
        q.z,
    );
    // Front: the eminences bulge, the skin under the knuckles bunches, the centre hollows.
    let d_front = 5.0 * MM * drive.thumb * gauss(x.distance(drive.thenar), 16.0 * MM * s)
        + 4.0 * MM * drive.ulnar * gauss(x.distance(drive.hypothenar), 15.0 * MM * s)
        + 3.0 * MM * drive.fingers * gauss(q.z - drive.mcp_z + 12.0 * MM * s, 8.0 * MM * s)
        - 1.5 * MM * drive.fingers * gauss(x.distance(drive.centre), 18.0 * MM * s);
    // Back: the skin is stretched thin over the metacarpals as the fingers close, and the
    // first dorsal interosseous muscle bulges in the thumb-index web as the thumb closes.
    let d_back = -2.0 * MM * drive.fingers * distal
        + 4.0 * MM * drive.thumb * gauss(x.distance(drive.web), 12.0 * MM * s);
    // Offsets are along the outward normal of each side: palm-wards in front, dorsal behind.
    let palmward = -drive.palm.rotation.y_axis;
    (palmward * (d_front * front) - palmward * (d_back * back)) * w[0]
}

/// Poses an identity's canonical vertices onto `target` (same bone lengths as `rest`): pose
/// correctives, then dual-quaternion skinning.
pub fn pose_surface(
    canonical: &[Vec3],
    base: &BaseSurface,
    rest: &Skeleton,
    target: &Skeleton,
    scale: f32,
) -> Vec<Vec3> {
    let offsets = pose_correctives(canonical, &base.weights, rest, target, scale);
    let motions: [DualQuat; NUM_PARTS] = std::array::from_fn(|p| {
        let t = target.lcs(p).hand_from_lcs() * rest.lcs(p).hand_from_lcs().inverse();
        DualQuat::from_rigid(&t)
    });
    canonical
        .iter()
        .zip(&offsets)
        .zip(&base.skin)
        .map(|((&v, &o), w)| dqs(v + o, w, &motions))
        .collect()
}
