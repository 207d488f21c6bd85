//! Fitting to point clouds: recovery of a known pose and shape, graceful degradation under
//! noise, holes and outliers, left hands, the PHRIT gradients, and errors for bad scans.

use crate::common;

use glam::{Mat3, Vec3};
use phrit::fit::shared::params::{self, Parameterisation};
use phrit::fit::shared::surface::{DiffSurface, Features};
use phrit::fit::{Cloud, FitError, FitOptions, Fitter};
use phrit::geometry::TriMesh;
use phrit::skeleton::kinematics::{Articulation, NamedPose};
use phrit::skeleton::{NUM_KEYPOINTS, Skeleton};
use phrit::{Hand, Template, lbs, mesh};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn template() -> Template {
    Template::bundled().unwrap()
}

/// A known hand: turned, moved, scaled, with its own proportions and a relaxed pose.
fn known_params(t: &Template) -> (Parameterisation, params::Params) {
    let p = Parameterisation::new(&t.rest)
        .with_base(Mat3::from_rotation_y(0.7) * Mat3::from_rotation_x(-0.4));
    let mut q = p.rest_params();
    p.set_articulation(
        &mut q,
        &NamedPose::Relaxed.articulation(&Articulation::of(&t.rest)),
    );
    q[params::SCALE] = 0.04;
    q[params::PALM_WIDTH] = 0.03;
    q[params::LENGTHS + 6] = 0.05;
    q[params::LENGTHS + 12] = -0.04;
    q[params::TRANSLATION] += 0.05;
    q[params::TRANSLATION + 2] -= 0.1;
    (p, q)
}

fn lbs_scan(t: &Template, skel: &Skeleton) -> TriMesh {
    mesh::geometry_view(t, &lbs::pose_geometry(t, skel), Hand::Right)
}

fn sample(mesh: &TriMesh, n: usize, seed: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let zeros = vec![0u8; mesh.positions.len()];
    let (p, n, _) = phrit::data::synth::sample_surface(mesh, &zeros, n, &mut rng);
    (p, n)
}

fn keypoint_errors(a: &[Vec3; NUM_KEYPOINTS], b: &[Vec3; NUM_KEYPOINTS]) -> (f32, f32) {
    let e: Vec<f32> = a.iter().zip(b).map(|(x, y)| x.distance(*y)).collect();
    (
        e.iter().sum::<f32>() / e.len() as f32,
        e.iter().copied().fold(0.0, f32::max),
    )
}

fn quiet() -> impl FnMut(&phrit::fit::Progress) -> bool {
    |_| true
}

#[test]
fn lbs_fit_recovers_a_known_pose_and_shape_without_keypoints() {
    let t = template();
    let (p, q) = known_params(&t);
    let truth = p.skeleton(&q).unwrap();
    let scan = lbs_scan(&t, &truth);
    let (points, normals) = sample(&scan, 20_000, 1);
    let cloud = Cloud::from_points("known", points, Some(normals)).unwrap();
    let fitter = Fitter::lbs(&t);
    let result = fitter
        .fit(&cloud, &FitOptions::default(), &mut quiet())
        .unwrap();
    let (mean, max) = keypoint_errors(&result.keypoints, truth.keypoints());
    assert!(
        mean < 3e-3 && max < 6e-3,
        "keypoints off by {:.2} mm on average, {:.2} mm at worst (from {})",
        mean * 1e3,
        max * 1e3,
        result.hypothesis
    );
    let scores = phrit::fit::score(
        &lbs_scan(&t, &Skeleton::new(result.keypoints, Hand::Right).unwrap()),
        &cloud,
    );
    assert!(scores.v2s_scan_to_fit_mm < 1.0, "{scores:?}");
    assert!(phrit::fit::confidence_warnings(&scores, &result).is_empty());

    // Noise (1 mm), a hole (the back of the palm) and 2 % outliers: worse, but gracefully.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (points, _) = sample(&scan, 20_000, 3);
    let hole_centre = truth.keypoints()[9] + (truth.keypoints()[0] - truth.keypoints()[9]) * 0.4;
    let mut noisy: Vec<Vec3> = points
        .into_iter()
        .filter(|p| p.distance(hole_centre) > 0.02)
        .map(|p| {
            p + Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ) * 1.7e-3
        })
        .collect();
    let (lo, hi) = noisy
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    for _ in 0..noisy.len() / 50 {
        noisy.push(Vec3::new(
            rng.random_range(lo.x..hi.x),
            rng.random_range(lo.y..hi.y),
            rng.random_range(lo.z..hi.z),
        ));
    }
    let cloud = Cloud::from_points("noisy", noisy, None).unwrap();
    let opts = FitOptions {
        trim: 0.03,
        ..Default::default()
    };
    let noisy = fitter.fit(&cloud, &opts, &mut quiet()).unwrap();
    let (nmean, nmax) = keypoint_errors(&noisy.keypoints, truth.keypoints());
    assert!(
        nmean < 6e-3 && nmax < 15e-3,
        "noisy: {:.2} mm mean, {:.2} mm worst",
        nmean * 1e3,
        nmax * 1e3
    );
}

#[test]
fn left_hands_are_fitted_as_mirrored_right_hands() {
    let t = template();
    let (p, q) = known_params(&t);
    let truth = p.skeleton(&q).unwrap();
    let scan = lbs_scan(&t, &truth);
    let (points, normals) = sample(&scan, 10_000, 4);
    let m = |v: &Vec3| Vec3::new(-v.x, v.y, v.z);
    let cloud = Cloud::from_points(
        "left",
        points.iter().map(m).collect(),
        Some(normals.iter().map(m).collect()),
    )
    .unwrap();
    let truth_left = Skeleton::new(truth.keypoints().map(|p| m(&p)), Hand::Left).unwrap();
    let kp_init: [Vec3; NUM_KEYPOINTS] = truth_left.keypoints().map(|p| p + Vec3::splat(0.004));
    let opts = FitOptions {
        hand: Hand::Left,
        keypoints: Some(kp_init),
        iterations: 60,
        ..Default::default()
    };
    let r = Fitter::lbs(&t).fit(&cloud, &opts, &mut quiet()).unwrap();
    assert_eq!(r.hand, Hand::Left);
    assert_eq!(r.hypothesis, "keypoints");
    let (mean, _) = keypoint_errors(&r.keypoints, truth_left.keypoints());
    assert!(mean < 3e-3, "left: {:.2} mm", mean * 1e3);
}

#[test]
fn phrit_gradients_match_finite_differences() {
    let t = template();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let fitter_model = {
        // The burn model, through the same path the fitter uses.
        let dir = tempfile::tempdir().unwrap();
        phrit::engine::LoadedModel::write_bundled(dir.path()).unwrap();
        let device = burn::tensor::Device::flex().autodiff();
        let (net, _, _) = phrit::train::load_model(dir.path(), &device).unwrap();
        (net, device)
    };
    let canonical = model.canonical(&t, 24).unwrap();
    let surface = DiffSurface::phrit(&fitter_model.0, &fitter_model.1, &canonical, &t.rest);
    let skel = NamedPose::Pinch.skeleton(&t.rest).unwrap();
    let feats = Features::of(&t.rest, &skel);
    let gamma = model.gamma(Some(3)).unwrap();
    let n = surface.vertices();
    let dirs: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new((i as f32).sin(), (i as f32 * 0.7).cos(), 0.3))
        .collect();
    let energy = |f: &Features, g: &[f32]| -> f64 {
        let fw = surface.forward(f, g);
        fw.positions
            .iter()
            .zip(&dirs)
            .map(|(p, d)| p.dot(*d) as f64)
            .sum()
    };
    let fw = surface.forward(&feats, &gamma);
    let back = surface.backward(&feats, fw, &dirs);
    let h = 1e-2f32;
    for k in [0usize, 17, 90] {
        let (mut gp, mut gm) = (gamma.clone(), gamma.clone());
        gp[k] += h;
        gm[k] -= h;
        let fd = (energy(&feats, &gp) - energy(&feats, &gm)) / (2.0 * h as f64);
        let ad = back.gamma[k] as f64;
        assert!(
            (fd - ad).abs() < 2e-2 * fd.abs().max(1e-3) + 1e-4,
            "dγ[{k}]: autodiff {ad}, finite differences {fd}"
        );
    }
    for (p, k) in [(0usize, 3usize), (5, 0), (11, 1)] {
        let (mut fp, mut fm) = (feats.clone(), feats.clone());
        fp.theta[p][k] += h;
        fm.theta[p][k] -= h;
        let fd = (energy(&fp, &gamma) - energy(&fm, &gamma)) / (2.0 * h as f64);
        let ad = back.features.theta[p][k] as f64;
        assert!(
            (fd - ad).abs() < 2e-2 * fd.abs().max(1e-3) + 1e-4,
            "dθ[{p}][{k}]: autodiff {ad}, finite differences {fd}"
        );
    }
    let (mut fp, mut fm) = (feats.clone(), feats.clone());
    fp.scale[4].z += h;
    fm.scale[4].z -= h;
    let fd = (energy(&fp, &gamma) - energy(&fm, &gamma)) / (2.0 * h as f64);
    let ad = back.features.scale[4].z as f64;
    assert!(
        (fd - ad).abs() < 2e-2 * fd.abs().max(1e-3) + 1e-4,
        "d scale: autodiff {ad}, finite differences {fd}"
    );
}

#[test]
fn the_reverse_pass_matches_the_training_frameworks_autodiff() {
    let t = template();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let dir = tempfile::tempdir().unwrap();
    phrit::engine::LoadedModel::write_bundled(dir.path()).unwrap();
    let device = burn::tensor::Device::flex().autodiff();
    let (net, _, _) = phrit::train::load_model(dir.path(), &device).unwrap();
    let canonical = model.canonical(&t, 24).unwrap();
    let reference = DiffSurface::phrit(&net, &device, &canonical, &t.rest);
    let fast = DiffSurface::phrit_fast(&model.weights, &canonical, &t.rest);
    let skel = NamedPose::Claw.skeleton(&t.rest).unwrap();
    // Bone lengths and part scales away from the rest hand's, so every input matters.
    let mut feats = Features::of(&t.rest, &skel);
    feats
        .lengths
        .iter_mut()
        .enumerate()
        .for_each(|(b, l)| *l *= 1.0 + 0.01 * b as f32);
    feats.scale[3] *= Vec3::new(1.1, 0.9, 1.05);
    let gamma = model.gamma(Some(5)).unwrap();
    let n = reference.vertices();
    let dirs: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new((i as f32 * 1.3).sin(), (i as f32 * 0.7).cos(), 0.3))
        .collect();
    let (a, b) = (
        reference.forward(&feats, &gamma),
        fast.forward(&feats, &gamma),
    );
    let worst = a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "the two forward passes differ by {worst} m");
    let (ga, gb) = (
        reference.backward(&feats, a, &dirs),
        fast.backward(&feats, b, &dirs),
    );
    let close = |name: &str, x: &[f32], y: &[f32]| {
        assert_eq!(x.len(), y.len(), "{name}");
        let scale = x.iter().map(|v| v.abs()).fold(1e-3f32, f32::max);
        for (k, (u, v)) in x.iter().zip(y).enumerate() {
            assert!(
                (u - v).abs() < 2e-3 * scale,
                "{name}[{k}]: autodiff {u}, reverse pass {v}"
            );
        }
    };
    close("γ", &ga.gamma, &gb.gamma);
    close("lengths", &ga.features.lengths, &gb.features.lengths);
    for p in 0..ga.features.theta.len() {
        close(
            &format!("θ[{p}]"),
            &ga.features.theta[p],
            &gb.features.theta[p],
        );
    }
    close("the rest", &ga.features.flatten(), &gb.features.flatten());
}

#[test]
fn phrit_fit_recovers_a_pose_synthesised_by_the_model() {
    let t = template();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let res = 32;
    let engine = phrit::engine::Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, res).unwrap(),
    )
    .unwrap();
    let (p, q) = known_params(&t);
    let truth = p.skeleton(&q).unwrap();
    let gamma = model.gamma(Some(5)).unwrap();
    let scan = engine.pose_mesh(&truth, &gamma).unwrap();
    let (points, normals) = sample(&scan, 8_000, 6);
    let cloud = Cloud::from_points("phrit-made", points, Some(normals)).unwrap();
    let fitter = Fitter::phrit(&model, &t, res).unwrap();
    assert!(fitter.has_shape_code());
    // Start 5 mm and a little rotation away from the truth.
    let init = truth.keypoints().map(|k| {
        Mat3::from_rotation_z(0.05) * (k - truth.keypoints()[0])
            + truth.keypoints()[0]
            + Vec3::splat(0.003)
    });
    let opts = FitOptions {
        keypoints: Some(init),
        iterations: 40,
        samples: 1000,
        ..Default::default()
    };
    let mut energies = Vec::new();
    let r = fitter
        .fit(&cloud, &opts, &mut |p| {
            energies.push(p.terms.data());
            true
        })
        .unwrap();
    let (mean, _) = keypoint_errors(&r.keypoints, truth.keypoints());
    let (init_mean, _) = keypoint_errors(&init, truth.keypoints());
    assert!(
        mean < 3e-3 && mean < init_mean,
        "PHRIT fit: {:.2} mm (started at {:.2} mm)",
        mean * 1e3,
        init_mean * 1e3
    );
    assert!(energies.last().unwrap() < &energies[0], "{energies:?}");
    assert_eq!(r.gamma.as_ref().map(Vec::len), Some(gamma.len()));
}

#[test]
fn cancelling_stops_the_fit() {
    let t = template();
    let skel = NamedPose::Open.skeleton(&t.rest).unwrap();
    let (points, normals) = sample(&lbs_scan(&t, &skel), 5_000, 7);
    let cloud = Cloud::from_points("cancel", points, Some(normals)).unwrap();
    let mut calls = 0;
    let r = Fitter::lbs(&t).fit(&cloud, &FitOptions::default(), &mut |_| {
        calls += 1;
        calls < 5
    });
    assert!(matches!(r, Err(FitError::Cancelled)), "{r:?}");
    assert_eq!(calls, 5);
}

#[test]
fn a_non_hand_gets_a_low_confidence_warning_and_bounded_time() {
    let t = template();
    // A 9 cm ball.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let points: Vec<Vec3> = (0..5000)
        .map(|_| {
            Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize_or(Vec3::X)
                * 0.045
        })
        .collect();
    let normals = points.iter().map(|p| p.normalize()).collect();
    let cloud = Cloud::from_points("ball", points, Some(normals)).unwrap();
    let opts = FitOptions {
        iterations: 40,
        hypothesis_iterations: 10,
        finger_iterations: 5,
        time_limit: std::time::Duration::from_secs(60),
        ..Default::default()
    };
    let r = Fitter::lbs(&t).fit(&cloud, &opts, &mut quiet()).unwrap();
    // Where the time went: 12 hypotheses × 10 steps, the finger retries, the 40 steps.
    let stages: Vec<(&str, usize)> = r.stages.iter().map(|s| (s.stage, s.steps)).collect();
    assert_eq!(stages.len(), 3, "{stages:?}");
    assert_eq!(stages[0], ("hypotheses", 120));
    assert!(stages[1].0 == "fingers" && stages[1].1 <= 75, "{stages:?}");
    assert_eq!(stages[2], ("fit", 40));
    let timed: f32 = r.stages.iter().map(|s| s.seconds).sum();
    assert!(
        timed > 0.0 && timed <= r.seconds + 0.01,
        "{timed} of {}",
        r.seconds
    );
    let skel = Skeleton::new(r.keypoints, Hand::Right).unwrap();
    let scores = phrit::fit::score(&lbs_scan(&t, &skel), &cloud);
    let warnings = phrit::fit::confidence_warnings(&scores, &r);
    assert!(!warnings.is_empty(), "{scores:?}");
    assert!(r.seconds < 60.0);
}

#[test]
fn bad_scans_give_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let check = |name: &str, bytes: &[u8], expect: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = Cloud::load(&path, 1.0).unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
        assert!(e.contains(expect), "{name}: expected {expect:?} in {e}");
    };
    check("empty.ply", b"", "");
    check("garbage.ply", b"this is not a ply file\n", "");
    check("garbage.obj", b"v 1 2\nf 1 2 3 4 5\n", "");
    check("what.stl", b"solid x\n", "unknown scan format");
    let ascii = |pts: &[Vec3]| phrit::data::ply::ascii_points(pts);
    check(
        "few.ply",
        &ascii(&[Vec3::ZERO, Vec3::X * 0.01, Vec3::Y * 0.01]),
        "too few",
    );
    let mut pts: Vec<Vec3> = (0..500)
        .map(|i| {
            Vec3::new(
                i as f32 * 1e-4,
                (i % 7) as f32 * 1e-3,
                (i % 3) as f32 * 1e-3,
            )
        })
        .collect();
    pts[17].y = f32::NAN;
    check("nan.ply", &ascii(&pts), "");
    let e = Cloud::from_points("nan points", pts.clone(), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nan points") && e.contains("non-finite"), "{e}");
    let line: Vec<Vec3> = (0..500).map(|i| Vec3::X * (i as f32 * 2e-4)).collect();
    check("line.ply", &ascii(&line), "line");
    let huge: Vec<Vec3> = (0..500)
        .map(|i| Vec3::new(i as f32, (i % 10) as f32 * 10.0, (i % 13) as f32 * 7.0))
        .collect();
    check("millimetres.ply", &ascii(&huge), "units");
    let missing = dir.path().join("missing.ply");
    assert!(
        Cloud::load(&missing, 1.0)
            .unwrap_err()
            .to_string()
            .contains("missing.ply")
    );
}

#[test]
fn the_fit_command_writes_mesh_pose_and_summary_or_fails_cleanly() {
    let t = template();
    let skel = NamedPose::Point.skeleton(&t.rest).unwrap();
    let (points, normals) = sample(&lbs_scan(&t, &skel), 6000, 9);
    let dir = tempfile::tempdir().unwrap();
    let scan = dir.path().join("scan.ply");
    let zeros = vec![0u8; points.len()];
    std::fs::write(
        &scan,
        phrit::data::ply::encode_points(&points, &normals, &zeros),
    )
    .unwrap();
    let out = dir.path().join("fitted.glb");
    let run = common::phrit_command()
        .args(["fit", "--lbs", "--iterations", "40", "--json", "--points"])
        .arg(&scan)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(summary["method"], "lbs");
    let v2s = summary["scores"]["v2s_scan_to_fit_mm"].as_f64().unwrap();
    assert!(v2s < 2.0, "{summary}");
    assert!(out.exists());
    let pose = phrit::pose_file::read(&dir.path().join("fitted.pose.json")).unwrap();
    let (mean, _) = keypoint_errors(&pose.keypoints, skel.keypoints());
    assert!(mean < 5e-3, "{:.2} mm", mean * 1e3);

    // A broken scan: exit status 1, the file named, nothing written.
    let bad = dir.path().join("broken.ply");
    std::fs::write(
        &bad,
        b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n",
    )
    .unwrap();
    let out2 = dir.path().join("never.glb");
    let run = common::phrit_command()
        .args(["fit", "--lbs", "--points"])
        .arg(&bad)
        .arg("--out")
        .arg(&out2)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("broken.ply"));
    assert!(!out2.exists());
}

#[test]
fn huge_scans_are_refused_before_they_are_read() {
    let dir = tempfile::tempdir().unwrap();
    // A header announcing 50M faces (the body is a lie, so nothing big is ever allocated).
    let path = dir.path().join("huge.ply");
    std::fs::write(
        &path,
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
          property float y\nproperty float z\nelement face 50000000\n\
          property list uchar int vertex_indices\nend_header\n",
    )
    .unwrap();
    let e = Cloud::load(&path, 1.0).unwrap_err().to_string();
    assert!(e.contains("huge.ply") && e.contains("too large"), "{e}");
    // An OBJ with more faces than the limit (cheap to write: the lines are short).
    let path = dir.path().join("huge.obj");
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    text.push_str(&"f 1 2 3\n".repeat(phrit::data::ply::MAX_FACES + 1));
    std::fs::write(&path, text).unwrap();
    let e = Cloud::load(&path, 1.0).unwrap_err().to_string();
    assert!(e.contains("huge.obj") && e.contains("too large"), "{e}");
}
