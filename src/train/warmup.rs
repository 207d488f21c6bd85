//! RefNet warm-up: before the main objective, RefNet is fitted to the template's signed
//! distance field, so that training starts from a canonical hand compatible with the template
//! (§3.1.1) rather than from a sphere, and E_mano's correspondences are meaningful from step 1.

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use glam::Vec3;
use rand::Rng;

use crate::geometry::bvh::Bvh;
use crate::model::RefNet;
use crate::model::losses::loss_igr;
use crate::template::Template;

/// Signed distance to the template surface: the closest point's distance, negative inside
/// (the sign from the normal interpolated at the closest point).
pub fn template_sdf(bvh: &Bvh, normals: &[Vec3], p: Vec3) -> f32 {
    let Some(c) = bvh.closest_point(p) else {
        return f32::INFINITY;
    };
    let mesh = bvh.mesh();
    let tri = mesh.triangles[c.triangle as usize];
    let [a, b, cc] = tri.map(|i| mesh.positions[i as usize]);
    // Barycentric weights of the closest point.
    let v0 = b - a;
    let v1 = cc - a;
    let v2 = c.point - a;
    let d00 = v0.dot(v0);
    let d01 = v0.dot(v1);
    let d11 = v1.dot(v1);
    let d20 = v2.dot(v0);
    let d21 = v2.dot(v1);
    let den = (d00 * d11 - d01 * d01).max(1e-20);
    let w1 = (d11 * d20 - d01 * d21) / den;
    let w2 = (d00 * d21 - d01 * d20) / den;
    let w0 = 1.0 - w1 - w2;
    let n = normals[tri[0] as usize] * w0
        + normals[tri[1] as usize] * w1
        + normals[tri[2] as usize] * w2;
    if (p - c.point).dot(n) < 0.0 {
        -c.distance
    } else {
        c.distance
    }
}

/// Fits `refnet` to the template's SDF for `steps` Adam steps (L1 plus the Eikonal term).
pub fn warm_up(
    refnet: RefNet,
    template: &Template,
    steps: usize,
    rng: &mut impl Rng,
    device: &Device,
) -> RefNet {
    let bvh = Bvh::new(template.geometry.clone());
    let normals = template.geometry.vertex_normals();
    let pos = &template.geometry.positions;
    let lo = pos.iter().fold(Vec3::INFINITY, |a, &p| a.min(p)) - 0.02;
    let hi = pos.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p)) + 0.02;
    let mut optim = AdamConfig::new().init();
    let mut net = refnet;
    let n = 2048;
    for _ in 0..steps {
        let mut pts = Vec::with_capacity(n * 3);
        let mut target = Vec::with_capacity(n);
        for k in 0..n {
            let p = if k % 4 == 3 {
                Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    rng.random_range(lo.z..hi.z),
                )
            } else {
                let s = if k % 4 == 0 { 0.002 } else { 0.008 };
                pos[rng.random_range(0..pos.len())]
                    + Vec3::new(
                        rng.random_range(-s..s),
                        rng.random_range(-s..s),
                        rng.random_range(-s..s),
                    )
            };
            pts.extend(p.to_array());
            target.push(template_sdf(&bvh, &normals, p));
        }
        let x = Tensor::<1>::from_floats(pts.as_slice(), device).reshape([n, 3]);
        let t = Tensor::<1>::from_floats(target.as_slice(), device).reshape([n, 1]);
        let (f, grad) = net.forward_with_gradient(x);
        let loss = (f - t).abs().mean() + loss_igr(grad) * 0.01;
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(1e-3, net, grads);
    }
    net
}
