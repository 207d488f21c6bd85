//! The model's networks and losses: forward-mode Jacobians against finite differences, identity
//! initialisation, geometric initialisation, and each loss on toy cases.

use burn::tensor::{Device, Tensor};
use phrit::model::losses::*;
use phrit::model::mlp::normal;
use phrit::model::{DeformNetConfig, RefNetConfig};

fn device() -> Device {
    let d = Device::flex();
    d.seed(7);
    d
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32 tensor")
}

fn points(n: usize, d: &Device) -> Tensor<2> {
    normal([n, 3], 0.03, d)
}

#[test]
fn refnet_gradient_matches_finite_differences() {
    let d = device();
    let net = RefNetConfig::new().with_width(32).with_hidden(3).init(&d);
    let x = points(16, &d);
    let (sdf, grad) = net.forward_with_gradient(x.clone());
    // The tangent pass gives the same values as the plain pass.
    let plain = values(net.forward(x.clone()));
    for (a, b) in values(sdf).iter().zip(&plain) {
        assert!((a - b).abs() < 1e-6);
    }
    let grad = values(grad);
    let h = 1e-4f32;
    for k in 0..3 {
        let mut e = [0.0f32; 3];
        e[k] = h;
        let step = Tensor::<1>::from_floats(e, &d).unsqueeze_dim::<2>(0);
        let plus = values(net.forward(x.clone() + step.clone()));
        let minus = values(net.forward(x.clone() - step));
        for i in 0..16 {
            let fd = (plus[i] - minus[i]) / (2.0 * h);
            let g = grad[i * 3 + k];
            assert!(
                (fd - g).abs() < 2e-3 * (1.0 + g.abs()),
                "point {i} axis {k}: fd {fd} vs {g}"
            );
        }
    }
}

#[test]
fn refnet_starts_as_a_sphere_sdf() {
    let d = device();
    let net = RefNetConfig::new().init(&d);
    // Points along random directions at radii 0 .. 0.2 m.
    let dirs = values(normal([64, 3], 1.0, &d));
    let mut pts = Vec::new();
    let mut radii = Vec::new();
    for (k, dir) in dirs.chunks(3).enumerate() {
        let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        let r = 0.2 * k as f32 / 63.0;
        pts.extend(dir.iter().map(|v| v / n * r));
        radii.push(r);
    }
    let x = Tensor::<1>::from_floats(pts.as_slice(), &d).reshape([64, 3]);
    let (sdf, grad) = net.forward_with_gradient(x);
    let sdf = values(sdf);
    assert!(sdf[0] < 0.0, "inside at the centre: {}", sdf[0]);
    assert!(sdf[63] > 0.0, "outside far away: {}", sdf[63]);
    // Grows with the radius, like a distance (the initialisation is approximate per direction).
    let mean = |r: std::ops::Range<usize>| sdf[r.clone()].iter().sum::<f32>() / r.len() as f32;
    assert!(
        mean(0..16) < mean(24..40) && mean(24..40) < mean(48..64),
        "not increasing outwards: {sdf:?}"
    );
    // Gradients mostly point outwards.
    let g = values(grad);
    let radial = (32..64)
        .filter(|&k| {
            let (gx, p) = (&g[k * 3..k * 3 + 3], &pts[k * 3..k * 3 + 3]);
            let dot: f32 = gx.iter().zip(p).map(|(a, b)| a * b).sum::<f32>() / radii[k];
            dot > 0.5 * gx.iter().map(|v| v * v).sum::<f32>().sqrt()
        })
        .count();
    assert!(radial >= 26, "only {radial} of 32 gradients point outwards");
}

#[test]
fn deformnet_starts_as_the_identity_and_its_jacobian_matches_fd() {
    let d = device();
    let cfg = DeformNetConfig::new(7).with_width(32).with_stages(3);
    let net = cfg.init(&d);
    let y = points(8, &d);
    let c = normal([8, 7], 1.0, &d);
    let out = values(net.forward(y.clone(), c.clone()));
    for (a, b) in out.iter().zip(values(y.clone())) {
        assert_eq!(*a, b, "a new DeformNet is the identity");
    }
    // Give it non-trivial output layers and check the Jacobian.
    let mut net = net;
    for s in &mut net.stages {
        let [i, o] = s.output.weight.val().dims();
        s.output.weight = burn::module::Param::from_tensor(normal([i, o], 0.3, &d));
    }
    let (yo, jac) = net.forward_with_jacobian(y.clone(), c.clone());
    for (a, b) in values(yo)
        .iter()
        .zip(values(net.forward(y.clone(), c.clone())))
    {
        assert!((a - b).abs() < 1e-6);
    }
    let jac = values(jac);
    let h = 1e-4f32;
    for j in 0..3 {
        let mut e = [0.0f32; 3];
        e[j] = h;
        let step = Tensor::<1>::from_floats(e, &d).unsqueeze_dim::<2>(0);
        let plus = values(net.forward(y.clone() + step.clone(), c.clone()));
        let minus = values(net.forward(y.clone() - step, c.clone()));
        for i in 0..8 {
            for m in 0..3 {
                let fd = (plus[i * 3 + m] - minus[i * 3 + m]) / (2.0 * h);
                let an = jac[i * 9 + j * 3 + m];
                assert!(
                    (fd - an).abs() < 2e-3 * (1.0 + an.abs()),
                    "point {i}: ∂y{m}/∂x{j} fd {fd} vs {an}"
                );
            }
        }
    }
}

#[test]
fn losses_on_toy_cases() {
    let d = device();
    let t = |v: Vec<f32>, n: usize, k: usize| {
        Tensor::<1>::from_floats(v.as_slice(), &d).reshape([n, k])
    };
    let v1 = |x: Tensor<1>| values(x)[0];
    assert!((v1(loss_sdf(t(vec![0.1, -0.3], 2, 1))) - 0.2).abs() < 1e-6);
    assert!(
        (v1(loss_norm(
            t(vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0], 2, 3),
            t(vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0], 2, 3)
        )) - 2f32.sqrt() / 2.0)
            .abs()
            < 1e-6
    );
    assert!(
        (v1(loss_cycle(
            t(vec![3.0, 4.0, 0.0], 1, 3),
            t(vec![0.0; 3], 1, 3)
        )) - 5.0)
            .abs()
            < 1e-6
    );
    assert!(
        (v1(loss_mano(
            t(vec![0.0, 0.0, 2.0], 1, 3),
            t(vec![0.0, 0.0, 1.0], 1, 3)
        )) - 1.0)
            .abs()
            < 1e-6
    );
    assert!((v1(loss_regu(t(vec![3.0, 4.0, 0.0, 0.0], 2, 2))) - 2.5).abs() < 1e-6);
    assert!((v1(loss_off_surface(t(vec![0.0, 1.0], 2, 1), 1000.0)) - 0.5).abs() < 1e-6);
    assert!(v1(loss_igr(t(vec![0.6, 0.8, 0.0], 1, 3))).abs() < 1e-6);
    assert!((v1(loss_igr(t(vec![2.0, 0.0, 0.0], 1, 3))) - 1.0).abs() < 1e-6);
    // The chain rule through a rotation and a Jacobian.
    let grad_p = t(vec![0.0, 0.0, 1.0], 1, 3);
    let rot_t = t(vec![0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0], 1, 9).reshape([1, 3, 3]);
    let jac = t(vec![2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0], 1, 9).reshape([1, 3, 3]);
    assert_eq!(
        values(chain_gradient(grad_p, rot_t, jac)),
        vec![0.0, 0.0, 2.0]
    );
    let w = LossWeights::new();
    assert_eq!(
        (w.sdf, w.norm, w.cycle, w.mano, w.regu, w.off_surface, w.igr),
        (0.1, 1.0, 0.1, 0.1, 1e-4, 0.1, 1.0)
    );
}

#[test]
fn losses_train_through_reverse_mode() {
    // The Eikonal term, built from forward-mode tangents, differentiates in reverse mode.
    let d = device().autodiff();
    let net = RefNetConfig::new().with_width(16).with_hidden(2).init(&d);
    let x = points(32, &d);
    let (_, grad) = net.forward_with_gradient(x);
    let loss = loss_igr(grad);
    let grads = loss.backward();
    let w = net.mlp.layers[0].weight.val();
    let g = w.grad(&grads).expect("the first layer receives a gradient");
    assert!(values(g.abs().sum()).iter().all(|v| *v > 0.0));
}

#[test]
fn pulled_back_sdf_gradient_matches_finite_differences() {
    use phrit::model::PhritConfig;
    use phrit::train::step::sdf_through_inverse;
    let d = device();
    let mut model = PhritConfig::new(RefNetConfig::new().with_width(16).with_hidden(2), 2)
        .with_deform_width(16)
        .with_deform_stages(2)
        .init(&d);
    let part = 5;
    for s in &mut model.inverse[part].stages {
        let [i, o] = s.output.weight.val().dims();
        s.output.weight = burn::module::Param::from_tensor(normal([i, o], 0.3, &d));
    }
    let c = phrit::model::phrit::condition_width(part, 128, 16);
    let n = 6;
    let x = points(n, &d);
    let cond = normal([n, c], 1.0, &d);
    let scale = Tensor::<1>::from_floats([1.1f32, 0.9, 1.2], &d)
        .unsqueeze_dim::<2>(0)
        .repeat_dim(0, n);
    let rot = glam::Mat3::from_rotation_y(0.7) * glam::Mat3::from_rotation_x(-0.3);
    let rot_t = Tensor::<1>::from_floats(rot.to_cols_array(), &d).reshape([3, 3]);
    let origin = Tensor::<1>::from_floats([0.01f32, -0.02, 0.03], &d).unsqueeze_dim::<2>(0);
    let f = |x: Tensor<2>| {
        values(
            sdf_through_inverse(
                &model,
                part,
                x,
                cond.clone(),
                scale.clone(),
                rot_t.clone(),
                origin.clone(),
            )
            .0,
        )
    };
    let (_, grad, _) = sdf_through_inverse(
        &model,
        part,
        x.clone(),
        cond.clone(),
        scale.clone(),
        rot_t.clone(),
        origin.clone(),
    );
    let grad = values(grad);
    let h = 1e-4f32;
    for k in 0..3 {
        let mut e = [0.0f32; 3];
        e[k] = h;
        let step = Tensor::<1>::from_floats(e, &d).unsqueeze_dim::<2>(0);
        let (plus, minus) = (f(x.clone() + step.clone()), f(x.clone() - step));
        for i in 0..n {
            let fd = (plus[i] - minus[i]) / (2.0 * h);
            let g = grad[i * 3 + k];
            assert!(
                (fd - g).abs() < 3e-3 * (1.0 + g.abs()),
                "point {i} axis {k}: fd {fd} vs {g}"
            );
        }
    }
}

#[test]
fn identity_deformnets_give_exactly_the_lbs_baseline() {
    use phrit::model::PhritConfig;
    use phrit::model::infer::{Canonical, pose};
    use phrit::skeleton::kinematics::NamedPose;
    let d = device();
    let model = PhritConfig::new(RefNetConfig::new().with_width(16).with_hidden(2), 2).init(&d);
    let t = phrit::Template::bundled().unwrap();
    let canonical = Canonical::template(&t);
    for preset in [NamedPose::Fist, NamedPose::Spread, NamedPose::Pinch] {
        // Scaled bones as well: the baseline's part scale is part of both.
        let mut kp = preset.keypoints(&t.rest);
        for p in &mut kp {
            *p *= 1.1;
        }
        let s = phrit::Skeleton::new(kp, phrit::Hand::Right).unwrap();
        let ours = pose(&model, &t, &canonical, &s, &[0.0; 128], &d);
        let lbs = phrit::lbs::pose_geometry(&t, &s);
        let worst = ours
            .iter()
            .zip(&lbs)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f32::max);
        assert!(
            worst < 2e-6,
            "{}: {worst} m from the baseline",
            preset.name()
        );
    }
}

#[test]
fn extraction_of_a_warmed_up_refnet_is_the_template_shape() {
    use phrit::model::PhritConfig;
    use phrit::model::infer::Canonical;
    let d = device().autodiff();
    let t = phrit::Template::bundled().unwrap();
    let mut model = PhritConfig::new(RefNetConfig::new().with_width(64).with_hidden(4), 2).init(&d);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
    model.refnet = phrit::train::warmup::warm_up(model.refnet, &t, 150, &mut rng, &d);
    let c = Canonical::extract(&model, &t, 64, &d);
    assert!(c.mesh.is_watertight());
    let bvh = phrit::geometry::bvh::Bvh::new(t.geometry.clone());
    let v2s = phrit::metrics::v2s(&c.mesh.positions, &bvh);
    assert!(
        v2s < 0.004,
        "extracted surface is {v2s} m from the template"
    );
    assert_eq!(c.weights.len(), c.mesh.positions.len());
}
