//! Starting points of a fit without keypoints: the template's principal axes matched to the
//! cloud's in each right-handed sign choice, for a flat, a relaxed and a fist pose.

use glam::{Mat3, Vec3};

use crate::fit::shared::cloud::{self, Cloud};
use crate::fit::shared::fitter::Fitter;
use crate::fit::shared::params::{self, Parameterisation, Params};
use crate::fit::shared::surface::Features;
use crate::fit::shared::visibility::visible_from;
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::hand::Hand;
use crate::skeleton::Skeleton;
use crate::skeleton::kinematics::{Articulation, NamedPose};

impl Fitter {
    /// Initial hypotheses from the cloud's principal axes: for each of three poses (flat,
    /// relaxed, fist) and the four right-handed sign choices of the two main axes. A cloud
    /// seen from `viewpoint` only is matched by the centroid of the part of the hand seen
    /// from there, not of the whole hand.
    pub(in crate::fit) fn hypotheses(
        &self,
        cloud: &Cloud,
        viewpoint: Option<Vec3>,
    ) -> Vec<(String, Parameterisation, Params)> {
        let (c_scan, a_scan, e_scan) = cloud::principal_axes(&cloud.points);
        let mut out = Vec::new();
        for pose in [NamedPose::Flat, NamedPose::Relaxed, NamedPose::Fist] {
            let base = Parameterisation::new(&self.rest);
            let mut q = base.rest_params();
            base.set_articulation(&mut q, &pose.articulation(&Articulation::of(&self.rest)));
            let Ok(skel) = base.skeleton(&q) else {
                continue;
            };
            let verts = self
                .lbs
                .forward(&Features::of(&self.rest, &skel), &[])
                .positions;
            let (_, a_t, e_t) = cloud::principal_axes(&verts);
            let scale = (e_scan[0] / e_t[0].max(1e-6)).ln().clamp(-0.5, 0.5);
            let template_axes = Mat3::from_cols(a_t[0], a_t[1], a_t[2]);
            // One side of a hand seen at a slant has its thickness, not its width, as the
            // second axis: one-sided clouds also try the hand rolled a quarter turn.
            let rolls: &[usize] = if viewpoint.is_some() { &[1, 2] } else { &[1] };
            let choices = rolls.iter().flat_map(|&k| {
                [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].map(|(s0, s1)| (k, s0, s1))
            });
            for (k2, s0, s1) in choices {
                let (x, y) = (a_scan[0] * s0, a_scan[k2] * s1);
                let scan_axes = Mat3::from_cols(x, y, x.cross(y));
                let r0 = scan_axes * template_axes.transpose();
                let param = Parameterisation::new(&self.rest).with_base(r0);
                let mut qh = q;
                qh[params::SCALE] = scale;
                for k in 0..3 {
                    qh[params::TRANSLATION + k] = 0.0;
                }
                let Ok(kp) = param.keypoints(&qh) else {
                    continue;
                };
                // Put the template's centroid on the scan's.
                let Ok(sk) = Skeleton::new(kp, Hand::Right) else {
                    continue;
                };
                let v = self
                    .lbs
                    .forward(&Features::of(&self.rest, &sk), &[])
                    .positions;
                let c = v.iter().copied().sum::<Vec3>() / v.len().max(1) as f32;
                let mut shift = c_scan - c;
                if let Some(eye) = viewpoint {
                    let placed: Vec<Vec3> = v.iter().map(|p| *p + shift).collect();
                    let normals = crate::geometry::vertex_normals(&placed, &self.lbs.triangles);
                    let bvh = Bvh::new(TriMesh {
                        positions: placed.clone(),
                        triangles: self.lbs.triangles.clone(),
                    });
                    let seen = visible_from(&placed, &normals, &bvh, eye);
                    let (sum, n) = placed
                        .iter()
                        .zip(&seen)
                        .filter(|(_, s)| **s)
                        .fold((Vec3::ZERO, 0usize), |(a, n), (p, _)| (a + *p, n + 1));
                    if n > 0 {
                        shift += c_scan - sum / n as f32;
                    }
                }
                for k in 0..3 {
                    qh[params::TRANSLATION + k] = shift[k];
                }
                let roll = if k2 == 2 { ", rolled" } else { "" };
                out.push((
                    format!("{}, axes {s0:+} {s1:+}{roll}", pose.name()),
                    param,
                    qh,
                ));
            }
        }
        out
    }
}
