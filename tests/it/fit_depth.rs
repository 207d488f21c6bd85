//! Fitting to one depth image (`phrit::fit::depth`, `phrit fit --depth`): depth rendered from
//! known hands and from a held-out synthetic scan, the one-sided fit's accuracy on the
//! visible surface and the keypoints, the CLI's outputs, and bad input.

use crate::common;
use crate::common::{phrit, phrit_json};

use std::path::Path;

use glam::{Quat, Vec3};
use phrit::Hand;
use phrit::camera::depth_image::MM_SCALE;
use phrit::fit::depth::crop::depth_cloud;
use phrit::fit::depth::eval::{depth_view, score_view, view_seed};
use phrit::fit::{Camera, FitOptions, Fitter};
use phrit::geometry::TriMesh;
use phrit::render::depth::depth_image;
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;

fn camera() -> Camera {
    Camera::new(300.0, 300.0, 160.0, 120.0, 320, 240).unwrap()
}

/// A known hand, palm towards a 320×240 camera 0.45 m away: its camera-space keypoints and
/// its LBS surface (the given hand's side: right, or mirrored for left).
fn known_hand(hand: Hand) -> ([Vec3; 21], TriMesh) {
    let t = common::template();
    let kp = NamedPose::Relaxed.keypoints(&t.rest);
    let centre = kp.iter().copied().sum::<Vec3>() / 21.0;
    let q = Quat::from_rotation_x(2.6) * Quat::from_rotation_z(0.4);
    let kp = kp
        .map(|p| q * (p - centre) + Vec3::new(0.01, -0.005, 0.45))
        .map(|p| hand.mirror_point(p));
    let skel = Skeleton::new(kp, hand).unwrap();
    let m = phrit::lbs::pose(&t, &skel);
    (
        kp,
        TriMesh {
            positions: m.positions,
            triangles: m.triangles,
        },
    )
}

fn mean_error_mm(a: &[Vec3; 21], b: &[Vec3; 21]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x.distance(*y)).sum::<f32>() / 21.0 * 1e3
}

/// The known hand's depth (whole millimetres) as a 16-bit PNG, and its camera, in `dir`.
fn depth_files(dir: &Path, hand: Hand) -> [Vec3; 21] {
    let (kp, mesh) = known_hand(hand);
    let depth = depth_image(&[&mesh], &camera());
    std::fs::write(dir.join("depth.png"), depth.to_png16(MM_SCALE)).unwrap();
    std::fs::write(dir.join("K.json"), camera().to_json()).unwrap();
    kp
}

#[test]
fn the_cli_fits_a_depth_image_and_writes_mesh_pose_and_overlay() {
    let dir = tempfile::tempdir().unwrap();
    let truth = depth_files(dir.path(), Hand::Right);
    let summary = phrit_json(
        &[
            "fit",
            "--depth",
            "depth.png",
            "--camera",
            "K.json",
            "--lbs",
            "--overlay",
            "over.png",
            "--out",
            "hand.glb",
            "--json",
        ],
        dir.path(),
    );
    let scores = &summary["scores"];
    // Both ways on the visible side: the depth → fit, and the seen fitted vertices → depth.
    for k in ["v2s_scan_to_fit_mm", "v2s_fit_to_scan_mm"] {
        assert!(scores[k].as_f64().unwrap() < 1.0, "{k}: {summary}");
    }
    assert_eq!(summary["seen_from"], serde_json::json!([0.0, 0.0, 0.0]));
    for f in ["hand.glb", "hand.pose.json", "over.png"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let pose = phrit::pose_file::read(&dir.path().join("hand.pose.json")).unwrap();
    let err = mean_error_mm(&pose.keypoints, &truth);
    assert!(err < 8.0, "camera-space keypoints {err:.1} mm off");
    let over = image::open(dir.path().join("over.png")).unwrap().to_rgb8();
    // The depth picture, and the fitted hand over it.
    assert_eq!(over.dimensions(), (640, 240));
}

#[test]
fn a_left_hand_depth_image_is_fitted_as_a_left_hand() {
    let dir = tempfile::tempdir().unwrap();
    let truth = depth_files(dir.path(), Hand::Left);
    let o = phrit(
        &[
            "fit",
            "--depth",
            "depth.png",
            "--camera",
            "K.json",
            "--lbs",
            "--hand",
            "left",
            "--out",
            "hand.obj",
            "--json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pose = phrit::pose_file::read(&dir.path().join("hand.pose.json")).unwrap();
    assert_eq!(pose.hand, Some(Hand::Left));
    let err = mean_error_mm(&pose.keypoints, &truth);
    assert!(err < 8.0, "left hand keypoints {err:.1} mm off");
}

#[test]
fn the_one_sided_fit_beats_the_two_sided_one_on_a_depth_image() {
    // Asked to cover the whole hand, the fit drags the unseen back onto the seen side.
    let (truth, mesh) = known_hand(Hand::Right);
    let depth = depth_image(&[&mesh], &camera());
    let cloud = depth_cloud(&depth, &camera(), None, "depth").unwrap();
    let fitter = Fitter::lbs(&common::template());
    let err = |viewpoint: Option<Vec3>| {
        let opts = FitOptions {
            iterations: 60,
            ..viewpoint.map_or_else(FitOptions::default, FitOptions::seen_from)
        };
        let r = fitter.fit(&cloud, &opts, &mut |_| true).unwrap();
        mean_error_mm(&r.keypoints, &truth)
    };
    let (one, two) = (err(Some(Vec3::ZERO)), err(None));
    assert!(
        one < 5.0 && one < two,
        "one-sided {one:.2} mm, two-sided {two:.2} mm"
    );
}

#[test]
fn a_held_out_scan_seen_by_a_depth_camera_is_fitted_within_the_targets() {
    // One unseen identity in an unseen pose from the synthetic set, rendered as
    // `phrit eval-fit-depth` renders it (1 mm noise at 0.5 m, whole millimetres).
    use phrit::data::ScanSource;
    use phrit::data::synth::{SynthConfig, Synthesizer};
    let t = common::template();
    let synth = Synthesizer::new(
        SynthConfig {
            points: 1000,
            levels: 2,
            ..SynthConfig::default()
        },
        t.clone(),
    )
    .unwrap();
    // i31-p48 (a random pose), the third of `phrit eval-fit-depth`'s 24 views; the views it
    // gets wrong are listed in docs/fitting.md.
    let index = synth.find("i31-p48").unwrap();
    let scan = synth.load(index).unwrap();
    let view = depth_view(&scan, 1.0, view_seed(1, index)).unwrap();
    let cloud = depth_cloud(&view.depth, &view.camera, None, &view.name).unwrap();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let fitter = Fitter::phrit(&model, &t, 48).unwrap();
    let opts = FitOptions::seen_from(Vec3::ZERO);
    let r = fitter.fit(&cloud, &opts, &mut |_| true).unwrap();
    let engine = phrit::engine::Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, 64).unwrap(),
    )
    .unwrap();
    let skel = Skeleton::new(r.keypoints, Hand::Right).unwrap();
    let fitted = engine
        .pose_mesh(&skel, r.gamma.as_deref().unwrap_or(&[]))
        .unwrap();
    let s = score_view(&fitted, &r.keypoints, &view, &cloud);
    assert!(s.keypoint_error_mm <= 8.0, "{}: {s:?}", view.name);
    assert!(s.v2s_seen_mm() <= 1.0, "{}: {s:?}", view.name);
}

#[test]
fn bad_depth_input_is_an_error_naming_the_problem_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    depth_files(d, Hand::Right);
    std::fs::write(
        d.join("K-big.json"),
        r#"{"fx": 600, "fy": 600, "cx": 320, "cy": 240, "width": 640, "height": 480}"#,
    )
    .unwrap();
    image::RgbImage::new(320, 240)
        .save(d.join("rgb.png"))
        .unwrap();
    let empty = phrit::fit::DepthImage::empty(320, 240);
    std::fs::write(d.join("empty.png"), empty.to_png16(MM_SCALE)).unwrap();
    image::GrayImage::new(10, 10)
        .save(d.join("mask-small.png"))
        .unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--depth", "depth.png"], "--camera"),
        (
            vec!["--depth", "depth.png", "--camera", "K-big.json"],
            "640×480",
        ),
        (
            vec!["--depth", "rgb.png", "--camera", "K.json"],
            "16-bit grayscale",
        ),
        (
            vec!["--depth", "empty.png", "--camera", "K.json"],
            "no hand-sized blob",
        ),
        (
            vec![
                "--depth",
                "depth.png",
                "--camera",
                "K.json",
                "--depth-scale",
                "1",
            ],
            "wrong depth units",
        ),
        (
            vec![
                "--depth",
                "depth.png",
                "--camera",
                "K.json",
                "--mask",
                "mask-small.png",
            ],
            "mask is 10×10",
        ),
        (
            vec!["--depth", "missing.png", "--camera", "K.json"],
            "missing.png",
        ),
    ];
    for (args, want) in cases {
        let mut all = vec!["fit", "--lbs", "--out", "hand.glb"];
        all.extend(args.iter());
        let o = phrit(&all, d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!d.join("hand.glb").exists(), "{args:?} left a mesh");
        assert!(!d.join("hand.pose.json").exists(), "{args:?} left a pose");
    }
}

#[test]
fn a_partial_scan_is_fitted_one_sided_with_seen_from() {
    // The known hand's points a camera at (0.1, 0, 0) m sees (in centimetres, as --units cm
    // reads them), fitted from the command line.
    let dir = tempfile::tempdir().unwrap();
    let (truth, mesh) = known_hand(Hand::Right);
    let bvh = phrit::geometry::bvh::Bvh::new(mesh.clone());
    let eye = Vec3::new(0.1, 0.0, 0.0);
    let (points, normals, _) = phrit::data::synth::sample_surface(
        &mesh,
        &vec![0u8; mesh.positions.len()],
        30_000,
        &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3),
    );
    let (seen, seen_normals) = phrit::fit::scan::harder::seen_points(&points, &normals, &bvh, eye);
    assert!(
        seen.len() < points.len() * 3 / 4,
        "{} of {}",
        seen.len(),
        points.len()
    );
    let cm: Vec<Vec3> = seen.iter().map(|p| *p * 100.0).collect();
    let ply = phrit::data::ply::encode_points(&cm, &seen_normals, &vec![0; cm.len()]);
    std::fs::write(dir.path().join("partial.ply"), ply).unwrap();
    let summary = phrit_json(
        &[
            "fit",
            "--points",
            "partial.ply",
            "--units",
            "cm",
            "--seen-from",
            "10,0,0",
            "--lbs",
            "--out",
            "hand.obj",
            "--json",
        ],
        dir.path(),
    );
    let seen_from: Vec<f64> = serde_json::from_value(summary["seen_from"].clone()).unwrap();
    assert!(
        (seen_from[0] - 0.1).abs() < 1e-6 && seen_from[1] == 0.0,
        "{seen_from:?}"
    );
    let pose = phrit::pose_file::read(&dir.path().join("hand.pose.json")).unwrap();
    let err = mean_error_mm(&pose.keypoints, &truth);
    assert!(err < 8.0, "partial scan keypoints {err:.1} mm off");
    let bad = phrit(
        &[
            "fit",
            "--points",
            "partial.ply",
            "--seen-from",
            "1,2",
            "--out",
            "x.obj",
        ],
        dir.path(),
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("X,Y,Z"));
}
