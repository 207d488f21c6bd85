//! The 2D fit (`phrit::fit::photo::image`, `phrit fit --keypoints2d`) on synthetic photos'
//! keypoints with a known camera: accuracy against ground truth, the pinhole overlay's
//! registration, and bad input.

use crate::common;
use crate::common::{phrit, phrit_json};

use std::path::Path;

use glam::{Quat, Vec2, Vec3};
use image::{Rgb, RgbImage};
use phrit::Hand;
use phrit::fit::Camera;
use phrit::fit::photo::image::{ImageFitOptions, ShapePrior};
use phrit::fit::photo::image_eval::{Given3d, SyntheticView, evaluate, synthetic_views};
use phrit::render::viewport::{Look, Surface, render_pinhole};
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;

/// The shape prior as the CLI uses it (fewer samples: the statistics settle well before).
fn prior() -> ShapePrior {
    ShapePrior::synthetic(&common::template().rest, 1000)
}

fn views() -> Vec<SyntheticView> {
    synthetic_views(&common::template().rest, 12, 2.0, 7).unwrap()
}

#[test]
fn hands_are_recovered_from_2d_keypoints_within_the_targets() {
    let rest = common::template().rest;
    let s = evaluate(
        &rest,
        &views(),
        &prior(),
        &ImageFitOptions::default(),
        Given3d::Nothing,
    )
    .unwrap();
    assert_eq!(s.views, 12);
    assert!(s.pa_mpjpe_mm <= 8.0, "PA-MPJPE {:.2} mm", s.pa_mpjpe_mm);
    assert!(
        s.root_relative_mm <= 15.0,
        "root-relative {:.2} mm",
        s.root_relative_mm
    );
    assert!(
        s.reprojection_px <= 3.0,
        "reprojection {:.2} px",
        s.reprojection_px
    );
}

#[test]
fn with_the_bone_lengths_given_the_depth_is_within_5_percent() {
    let rest = common::template().rest;
    let s = evaluate(
        &rest,
        &views(),
        &prior(),
        &ImageFitOptions::default(),
        Given3d::Keypoints,
    )
    .unwrap();
    for v in &s.per_view {
        assert!(
            v.depth_error <= 0.05,
            "{}: depth off by {:.1}%",
            v.name,
            v.depth_error * 100.0
        );
    }
    assert!(s.pa_mpjpe_mm <= 8.0, "PA-MPJPE {:.2} mm", s.pa_mpjpe_mm);
    assert!(s.root_relative_mm <= 15.0);
    assert!(s.reprojection_px <= 3.0);
}

#[test]
fn a_wrong_focal_length_shows_in_the_depth_error() {
    // The depth measure can fail: the same views seen through a camera whose focal length is
    // 30 % too long put the hand 30 % too far away.
    let rest = common::template().rest;
    let wrong: Vec<SyntheticView> = views()
        .into_iter()
        .take(4)
        .map(|mut v| {
            let c = v.camera;
            v.camera = Camera::new(c.fx * 1.3, c.fy * 1.3, c.cx, c.cy, c.width, c.height).unwrap();
            v
        })
        .collect();
    let s = evaluate(
        &rest,
        &wrong,
        &prior(),
        &ImageFitOptions::default(),
        Given3d::Keypoints,
    )
    .unwrap();
    assert!(s.depth_error > 0.2, "depth error {:.3}", s.depth_error);
}

/// A known hand in front of a 320×240 camera: its camera-space keypoints.
fn known_hand() -> (Camera, [Vec3; 21]) {
    let t = common::template();
    let camera = Camera::new(300.0, 300.0, 160.0, 120.0, 320, 240).unwrap();
    let kp = NamedPose::Relaxed.keypoints(&t.rest);
    let centre = kp.iter().copied().sum::<Vec3>() / 21.0;
    let q = Quat::from_rotation_x(2.6) * Quat::from_rotation_z(0.4);
    (
        camera,
        kp.map(|p| q * (p - centre) + Vec3::new(0.01, -0.005, 0.45)),
    )
}

#[test]
fn the_pinhole_render_lands_on_the_projected_keypoints() {
    let t = common::template();
    let (camera, kp) = known_hand();
    let mesh = phrit::lbs::pose(&t, &Skeleton::new(kp, Hand::Right).unwrap());
    let layer = render_pinhole(
        &[Surface {
            mesh: &mesh,
            look: Look::Shaded,
        }],
        &camera,
    );
    let covered = |p: Vec2| layer.coverage[(p.y as u32 * camera.width + p.x as u32) as usize];
    // Joints lie inside the fingers and palm: each projects into the silhouette.
    for (k, p) in kp.iter().enumerate() {
        if [4, 8, 12, 16, 20].contains(&k) {
            continue;
        }
        let uv = camera.project(*p).unwrap();
        assert!(
            covered(uv) > 0.0,
            "keypoint {k} at {uv} is outside the silhouette"
        );
    }
    // The silhouette's extent is the projected mesh's, to the pixel.
    let proj: Vec<Vec2> = mesh
        .positions
        .iter()
        .map(|p| camera.project(*p).unwrap())
        .collect();
    let lo = proj.iter().fold(Vec2::splat(f32::MAX), |a, b| a.min(*b));
    let hi = proj.iter().fold(Vec2::splat(f32::MIN), |a, b| a.max(*b));
    let (mut slo, mut shi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for y in 0..camera.height {
        for x in 0..camera.width {
            if layer.coverage[(y * camera.width + x) as usize] > 0.0 {
                slo = slo.min(Vec2::new(x as f32, y as f32));
                shi = shi.max(Vec2::new(x as f32 + 1.0, y as f32 + 1.0));
            }
        }
    }
    assert!((slo - lo).abs().max_element() <= 1.0, "{slo} vs {lo}");
    assert!((shi - hi).abs().max_element() <= 1.0, "{shi} vs {hi}");
}

/// A synthetic photo of the known hand (rendered through its camera on a grey background),
/// its keypoints file, camera file and 3D keypoints (in another frame) in `dir`.
#[test]
fn with_the_hands_own_proportions_the_depth_follows() {
    // The proportions bind the shape; the pose is the fit's to find (from the named starts,
    // not the truth's).
    let rest = common::template().rest;
    let opts = ImageFitOptions::default();
    let own = evaluate(&rest, &views(), &prior(), &opts, Given3d::Proportions).unwrap();
    let plain = evaluate(&rest, &views(), &prior(), &opts, Given3d::Nothing).unwrap();
    // (A flat hand seen obliquely can still take another tilt: 11 of these 12 views are
    // within 5 %, all 40 of docs/eval-fit2d.json's and all 7 real hands' of eval-photos.)
    assert!(
        own.depth_error <= 0.03,
        "depth off by {:.1}%",
        own.depth_error * 100.0
    );
    let over = own.per_view.iter().filter(|v| v.depth_error > 0.05).count();
    assert!(
        over <= 1 && own.worst_depth_error <= 0.08,
        "{over} views over 5 %"
    );
    assert!(own.depth_error < plain.depth_error);
    assert!(
        own.pa_mpjpe_mm < plain.pa_mpjpe_mm,
        "{} mm",
        own.pa_mpjpe_mm
    );
}

fn photo_files(dir: &Path) -> [Vec3; 21] {
    let t = common::template();
    let (camera, kp) = known_hand();
    let mesh = phrit::lbs::pose(&t, &Skeleton::new(kp, Hand::Right).unwrap());
    let layer = render_pinhole(
        &[Surface {
            mesh: &mesh,
            look: Look::Shaded,
        }],
        &camera,
    );
    let grey = RgbImage::from_pixel(camera.width, camera.height, Rgb([90, 100, 110]));
    phrit::render::viewport::overlay(&grey, &layer, 1.0)
        .save(dir.join("photo.png"))
        .unwrap();
    let pts: Vec<String> = kp
        .iter()
        .map(|p| {
            let uv = camera.project(*p).unwrap();
            format!("[{}, {}]", uv.x, uv.y)
        })
        .collect();
    std::fs::write(
        dir.join("k2d.json"),
        format!(
            r#"{{"order": "mediapipe", "units": "px", "hand": "right", "image_size": [320, 240], "keypoints": [{}]}}"#,
            pts.join(", ")
        ),
    )
    .unwrap();
    std::fs::write(dir.join("K.json"), camera.to_json()).unwrap();
    let q = Quat::from_rotation_y(1.0);
    let world = kp.map(|p| q * p + Vec3::new(0.2, 0.0, -1.0));
    phrit::pose_file::write(
        &dir.join("world.json"),
        &world,
        Hand::Right,
        phrit::skeleton::KeypointOrder::Mediapipe,
        phrit::pose_file::Units::M,
    )
    .unwrap();
    kp
}

/// The mean distance between two hands' keypoints (m).
fn mean_distance(a: &[Vec3; 21], b: &[Vec3; 21]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).sum::<f32>() / 21.0
}

#[test]
fn the_cli_writes_the_mesh_the_camera_space_pose_and_the_overlay() {
    let dir = tempfile::tempdir().unwrap();
    let truth = photo_files(dir.path());
    let summary = phrit_json(
        &[
            "fit",
            "--keypoints2d",
            "k2d.json",
            "--camera",
            "K.json",
            "--image",
            "photo.png",
            "--overlay",
            "over.png",
            "--keypoints",
            "world.json",
            "--out",
            "hand.glb",
            "--lbs",
            "--json",
        ],
        dir.path(),
    );
    assert!(
        summary["mean_reprojection_px"].as_f64().unwrap() < 2.0,
        "{summary}"
    );
    for f in ["hand.glb", "hand.pose.json", "hand.camera.json", "over.png"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let pose = phrit::pose_file::read(&dir.path().join("hand.pose.json")).unwrap();
    let err = mean_distance(&pose.keypoints, &truth);
    assert!(err < 0.01, "camera-space keypoints {:.1} mm off", err * 1e3);
    let over = image::open(dir.path().join("over.png")).unwrap().to_rgb8();
    assert_eq!(over.dimensions(), (320, 240));
    // The photo is grey where there is no hand: the overlay changed the pixels of the hand.
    let photo = image::open(dir.path().join("photo.png")).unwrap().to_rgb8();
    assert_ne!(over, photo);
}

#[test]
fn the_cli_takes_the_hands_proportions_from_a_file_or_a_personal_model() {
    let dir = tempfile::tempdir().unwrap();
    let truth = photo_files(dir.path());
    let lengths = |kp: &[Vec3; 21]| Skeleton::new(*kp, Hand::Right).unwrap().bone_lengths();
    let check = |pose: &str| {
        let pose = phrit::pose_file::read(&dir.path().join(pose)).unwrap();
        for (a, b) in lengths(&pose.keypoints).iter().zip(lengths(&truth)) {
            assert!((a / b - 1.0).abs() < 0.02, "bone {a} against {b}");
        }
        let err = mean_distance(&pose.keypoints, &truth);
        assert!(err < 0.01, "camera-space keypoints {:.1} mm off", err * 1e3);
    };
    // A file of the hand in another pose and place: its proportions, not its pose.
    phrit_json(
        &[
            "fit",
            "--keypoints2d",
            "k2d.json",
            "--camera",
            "K.json",
            "--proportions",
            "world.json",
            "--out",
            "hand.glb",
            "--lbs",
            "--json",
        ],
        dir.path(),
    );
    check("hand.pose.json");
    // A personal model gives its own (here the bundled model with a personal.json whose scan
    // was carried through the truth).
    common::personal_model_of(&dir.path().join("mine"), &truth);
    let o = phrit(
        &[
            "fit",
            "--keypoints2d",
            "k2d.json",
            "--camera",
            "K.json",
            "--model",
            "mine",
            "--resolution",
            "40",
            "--out",
            "mine.glb",
        ],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("proportions are the personal model's"),
        "{err}"
    );
    check("mine.pose.json");
    // Not for a scan's fit; a file that is not a hand is named.
    for (args, says) in [
        (
            vec!["fit", "--points", "k2d.json", "--proportions", "world.json"],
            "--proportions goes with --keypoints2d or --image",
        ),
        (
            vec![
                "fit",
                "--keypoints2d",
                "k2d.json",
                "--camera",
                "K.json",
                "--proportions",
                "K.json",
            ],
            "--proportions K.json",
        ),
    ] {
        let mut args = args;
        args.extend(["--out", "bad.glb", "--lbs"]);
        let o = phrit(&args, dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{err}");
        assert!(!dir.path().join("bad.glb").exists());
    }
}

#[test]
fn bad_photo_input_is_an_error_naming_the_file_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    photo_files(dir.path());
    let d = dir.path();
    let text = std::fs::read_to_string(d.join("k2d.json")).unwrap();
    std::fs::write(
        d.join("K-big.json"),
        r#"{"fx": 600, "fy": 600, "cx": 320, "cy": 240, "width": 640, "height": 480}"#,
    )
    .unwrap();
    let first = text.find("[[").unwrap() + 1;
    let end = first + text[first..].find(']').unwrap() + 1;
    std::fs::write(
        d.join("outside.json"),
        format!("{}[2000, 50]{}", &text[..first], &text[end..]),
    )
    .unwrap();
    let conf: Vec<&str> = (0..21)
        .map(|k| if k < 5 { "0.9" } else { "0.05" })
        .collect();
    std::fs::write(
        d.join("few.json"),
        text.replace(
            "\"keypoints\"",
            &format!("\"confidence\": [{}], \"keypoints\"", conf.join(", ")),
        ),
    )
    .unwrap();
    std::fs::write(
        d.join("nan.json"),
        format!("{}[NaN, 50]{}", &text[..first], &text[end..]),
    )
    .unwrap();
    std::fs::write(d.join("broken.json"), &text[..text.len() / 2]).unwrap();
    let cases: [(&[&str], &str, &str); 6] = [
        (
            &[
                "--keypoints2d",
                "k2d.json",
                "--camera",
                "K-big.json",
                "--image",
                "photo.png",
            ],
            "K-big.json",
            "640×480",
        ),
        (
            &["--keypoints2d", "k2d.json", "--camera", "K-big.json"],
            "K-big.json",
            "320×240",
        ),
        (
            &["--keypoints2d", "few.json", "--camera", "K.json"],
            "few.json",
            "only 5 of 21",
        ),
        (
            &["--keypoints2d", "nan.json", "--camera", "K.json"],
            "nan.json",
            "JSON",
        ),
        (
            &["--keypoints2d", "broken.json", "--camera", "K.json"],
            "broken.json",
            "JSON",
        ),
        (
            &[
                "--keypoints2d",
                "k2d.json",
                "--camera",
                "K.json",
                "--pixel-sigma",
                "0",
            ],
            "--pixel-sigma",
            "positive number",
        ),
    ];
    for (args, file, needle) in cases {
        let mut all = vec!["fit", "--out", "bad.glb", "--lbs"];
        if args.contains(&"--image") {
            all.extend(["--overlay", "bad.png"]);
        }
        all.extend(args);
        let o = phrit(&all, d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(
            err.contains(file) && err.contains(needle),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        for f in ["bad.glb", "bad.pose.json", "bad.camera.json", "bad.png"] {
            assert!(!d.join(f).exists(), "{args:?} left {f}");
        }
    }
    // One keypoint far outside the image (a detector's extrapolation): not used, said in a
    // note, and the hand fitted to the others (at the noise the user states).
    let o = phrit(
        &[
            "fit",
            "--out",
            "out.glb",
            "--lbs",
            "--keypoints2d",
            "outside.json",
            "--camera",
            "K.json",
            "--pixel-sigma",
            "3",
        ],
        d,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("outside.json") && err.contains("outside the 320×240 image: not used"),
        "{err}"
    );
}

#[test]
fn a_few_wild_keypoints_are_outvoted() {
    // Two keypoints per view moved 60 px (a detector's mistakes), confidence left at 1: the
    // pseudo-Huber loss bounds their pull, so the hand is still recovered.
    let rest = common::template().rest;
    let wild: Vec<SyntheticView> = views()
        .into_iter()
        .take(6)
        .enumerate()
        .map(|(i, mut v)| {
            v.observed[8 + (i % 3) * 4] += Vec2::new(60.0, 0.0);
            v.observed[3 + (i % 2)] += Vec2::new(0.0, -60.0);
            v
        })
        .collect();
    let s = evaluate(
        &rest,
        &wild,
        &prior(),
        &ImageFitOptions::default(),
        Given3d::Keypoints,
    )
    .unwrap();
    assert!(s.pa_mpjpe_mm <= 8.0, "PA-MPJPE {:.2} mm", s.pa_mpjpe_mm);
    assert!(s.depth_error <= 0.05, "depth {:.3}", s.depth_error);
}

#[test]
fn without_a_camera_file_the_default_camera_is_used_and_written() {
    let dir = tempfile::tempdir().unwrap();
    photo_files(dir.path());
    let o = phrit(
        &[
            "fit",
            "--keypoints2d",
            "k2d.json",
            "--image",
            "photo.png",
            "--out",
            "hand.obj",
            "--lbs",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.path().join("hand.camera.json")).unwrap();
    let cam = Camera::parse(&text, "hand.camera.json").unwrap();
    assert_eq!(cam, Camera::default_for(320, 240).unwrap());
    assert!(dir.path().join("hand.pose.json").is_file());
}

#[test]
fn mediapipe_results_of_a_mirrored_image_fit_the_other_hand() {
    let dir = tempfile::tempdir().unwrap();
    photo_files(dir.path()); // the photo and camera files
    let (camera, kp) = known_hand();
    // The same hand as MediaPipe's JavaScript result of a selfie (mirrored) image: normalised
    // image landmarks, world landmarks, and the handedness label of the mirrored view ("Left").
    let image: Vec<String> = kp
        .iter()
        .map(|p| {
            let uv = camera.project(*p).unwrap();
            format!(
                r#"{{"x": {}, "y": {}, "z": 0.0}}"#,
                uv.x / camera.width as f32,
                uv.y / camera.height as f32
            )
        })
        .collect();
    let world: Vec<String> = kp
        .iter()
        .map(|p| {
            let q = *p - kp[9];
            format!(r#"{{"x": {}, "y": {}, "z": {}}}"#, q.x, q.y, q.z)
        })
        .collect();
    std::fs::write(
        dir.path().join("mp.json"),
        format!(
            r#"{{"landmarks": [[{}]], "worldLandmarks": [[{}]], "handednesses": [[{{"categoryName": "Left", "score": 0.98}}]]}}"#,
            image.join(", "),
            world.join(", ")
        ),
    )
    .unwrap();
    let summary = phrit_json(
        &[
            "fit",
            "--keypoints2d",
            "mp.json",
            "--mirrored-image",
            "--camera",
            "K.json",
            "--image",
            "photo.png",
            "--out",
            "mp.glb",
            "--lbs",
            "--json",
        ],
        dir.path(),
    );
    let pose = phrit::pose_file::read(&dir.path().join("mp.pose.json")).unwrap();
    assert_eq!(
        pose.hand,
        Some(Hand::Right),
        "the label of a mirrored view is swapped"
    );
    assert!(
        summary["mean_reprojection_px"].as_f64().unwrap() < 3.0,
        "{summary}"
    );
}

#[test]
fn real_photos_with_3d_truth_are_lifted_from_their_true_2d_keypoints_within_8_mm() {
    // tests/data/photos3d: InterHand2.6M's four photos (six hands, two of them pairs of
    // interlocked hands, in a lab the detector finds few of) and one DexYCB frame (a right
    // hand over a table); the 2D fit from their true 2D keypoints and cameras is the issue's
    // goal (PA-MPJPE ≤ 8 mm mean).
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d");
    let r = phrit_json(
        &[
            "eval-photos",
            dir.to_str().unwrap(),
            "--views",
            "1",
            "--clip-frames",
            "12",
            "--json",
        ],
        &dir,
    );
    let photos = &r["photos"];
    assert_eq!(photos["hands"], 7);
    let method = |name: &str| {
        photos["methods"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["method"] == name)
            .unwrap_or_else(|| panic!("{name}"))
            .clone()
    };
    let true_2d = method("true 2D keypoints");
    assert_eq!(true_2d["hands"], 7);
    let pa = true_2d["pa_mpjpe_mm"].as_f64().unwrap();
    assert!(pa <= 8.0, "PA-MPJPE {pa:.2} mm");
    let depth = true_2d["wrist_depth_error"].as_f64().unwrap();
    assert!(
        depth <= 0.1,
        "wrist depth off by {:.1}% on average",
        depth * 100.0
    );
    // Given the hand's own proportions (its pose left free) the wrist's depth is within 5 %
    // on every hand.
    let own = method("true 2D + the hand's own proportions");
    assert_eq!(own["hands"], 7);
    let worst = own["worst_wrist_depth_error"].as_f64().unwrap();
    assert!(worst <= 0.05, "wrist depth off by {:.1}%", worst * 100.0);
    assert!(own["pa_mpjpe_mm"].as_f64().unwrap() < pa, "{own}");
    // Every hand the detector found is scored, by the detector's world landmarks too.
    let detected = photos["detected"].as_u64().unwrap();
    assert!(detected >= 2, "the detector found {detected} hands");
    let world = method("detector's world landmarks");
    assert_eq!(world["hands"], detected);
    // From the pixels, the fit (2D landmarks with the world landmarks as a prior) is nearer
    // the truth than the detector's own world landmarks.
    let pixels = method("pixels: 2D + world landmarks (fit --image)");
    assert_eq!(pixels["hands"], detected);
    let (p, w) = (
        pixels["pa_mpjpe_mm"].as_f64().unwrap(),
        world["pa_mpjpe_mm"].as_f64().unwrap(),
    );
    assert!(p < w, "fit --image {p:.2} mm, world landmarks {w:.2} mm");
    for h in photos["per_hand"].as_array().unwrap() {
        if h["detected_as"].is_string() {
            let a = h["world_angle_rms_rad"].as_f64().unwrap();
            assert!((0.0..1.5).contains(&a), "{h}");
        }
        // The search finds the energy's minimum: the truth (the fit bound to it) costs no
        // less, and refining from there ends no lower; the bound fit is nearer the truth.
        let e = &h["energy"];
        let total = |t: &serde_json::Value| {
            ["reprojection", "shape", "pose", "synergy", "thumb", "given"]
                .iter()
                .map(|k| t[*k].as_f64().unwrap())
                .sum::<f64>()
        };
        let (fit, truth) = (total(&e["fit"]), total(&e["truth"]));
        let refined = e["refined_energy"].as_f64().unwrap();
        assert!(fit <= truth * 1.01 && fit <= refined * 1.01, "{h}");
        assert!(
            e["truth_pa_mpjpe_mm"].as_f64().unwrap() < e["fit_pa_mpjpe_mm"].as_f64().unwrap(),
            "{h}"
        );
    }
    assert_eq!(r["views"]["keypoints_2d_only"]["views"], 7);
    // The same hands moving through clips: one shape for each clip is nearer the truth than
    // each frame's own, and its clean clip stays on the images (the clean-up's one skeleton
    // of frames fitted with shapes of their own does not).
    let clip = |i: usize| r["clips"]["methods"][i].clone();
    let (each, one, own) = (clip(0), clip(1), clip(2));
    assert_eq!(one["method"], "one shape for the clip (default)");
    assert_eq!(one["frames"], 7 * 12);
    let mm = |m: &serde_json::Value, k: &str| m[k].as_f64().unwrap();
    assert!(
        mm(&one, "pa_mpjpe_mm") < mm(&each, "pa_mpjpe_mm"),
        "{one} {each}"
    );
    assert!(
        mm(&one, "reprojection_px") < 0.9 * mm(&each, "reprojection_px"),
        "{one} {each}"
    );
    assert_eq!(own["frames_depth_within_5pct"], 7 * 12, "{own}");
}

#[test]
fn a_clip_is_fitted_with_one_shape_and_keeps_a_keypoint_never_seen() {
    use phrit::fit::photo::image_eval::vga_camera;
    use phrit::fit::photo::keypoints2d::Keypoints2d;
    use phrit::fit::photo::photo_eval::read_photo_set;
    use phrit::fit::shared::params::SCALE;
    use phrit::fit::video::clip_eval::real_hand_clips;
    use phrit::fit::video::{VideoFitOptions, VideoFitter};
    let rest = common::template().rest;
    let photos =
        read_photo_set(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d")).unwrap();
    // The thumb-up, moving through 15 frames; its little fingertip never seen (a detector
    // can miss one in every frame).
    let mut clip = real_hand_clips(&photos[..1], &rest, 15, 2.0, 3)
        .unwrap()
        .remove(0);
    assert_eq!(clip.hand, Hand::Right);
    for f in &mut clip.observed {
        f[20] = Vec2::NAN;
    }
    let lift = |clip_shape: bool| {
        let options = VideoFitOptions {
            clip_shape,
            ..VideoFitOptions::default()
        };
        let mut fitter = VideoFitter::for_keypoints(vga_camera(), &rest, prior(), options);
        for (i, p) in clip.observed.iter().enumerate() {
            let seen = Keypoints2d {
                hand: Hand::Right,
                points: *p,
                confidence: p.map(|q| if q.is_finite() { 1.0 } else { 0.0 }),
                image_size: Some((640, 480)),
                format: "phrit".into(),
                from_detector: false,
                notes: Vec::new(),
            };
            fitter.push_keypoints(&[seen], i as f32 / 30.0);
        }
        let scale_of = |f: &VideoFitter| -> Vec<f32> {
            f.frames()
                .iter()
                .flat_map(|f| f.hands.iter().map(|h| h.fit.params[SCALE]))
                .collect()
        };
        if clip_shape {
            // Cancelled at its first report: the frames as they were, and it runs again later.
            let before = scale_of(&fitter);
            let mut reports = Vec::new();
            let cancelled = fitter.share_shape_with(&mut |done, total| {
                reports.push((done, total));
                false
            });
            assert!(matches!(
                cancelled,
                Err(phrit::fit::VideoFitError::Cancelled)
            ));
            assert_eq!(reports, [(15, 15)]);
            assert_eq!(scale_of(&fitter), before);
        }
        let rec = fitter.recording().unwrap();
        assert_eq!(rec.hands.len(), 1);
        assert_eq!(rec.hands[0].frames.len(), 15);
        assert!(rec.hands[0].frames.iter().flatten().all(|p| p.is_finite()));
        // The spread of the frames' overall scale (log).
        let scales = scale_of(&fitter);
        assert_eq!(scales.len(), 15);
        let (lo, hi) = scales
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), s| (lo.min(*s), hi.max(*s)));
        hi - lo
    };
    let (each, one) = (lift(false), lift(true));
    assert!(
        one < 0.3 * each,
        "scale spread: one shape {one}, each frame's {each}"
    );
}
