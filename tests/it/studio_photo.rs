//! The studio's *Fit to photo…* and *Fit to depth…* driven headlessly by egui_kittest (wgpu
//! on Mesa's lavapipe without a GPU): a synthetic photo of a known LBS hand (rendered through
//! its camera as `tests/fit2d.rs` does) and a depth image of it (`render::depth`) are fitted;
//! the hand lands on the truth, the view looks through the photo's camera with the photo drawn
//! behind, the handles on the photo's keypoints; the hand stays editable, orbiting leaves the
//! view and `P` returns; undo restores the pose; bad files leave the session as it was.

#![cfg(feature = "gui")]

use crate::common;

use std::path::Path;

use eframe::egui::{self, Key, Modifiers, accesskit::Role};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glam::{Quat, Vec2, Vec3};
use image::{Rgb, RgbImage};
use phrit::Hand;
use phrit::app::{Studio, StudioOptions};
use phrit::camera::depth_image::MM_SCALE;
use phrit::camera::orbit::letterbox;
use phrit::fit::{Camera, DepthFiles, PhotoFiles};
use phrit::render::viewport::{Look, Surface, render_pinhole};
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;
use phrit::studio::BackdropKind;

/// The photo's background colour.
const GREY: [u8; 3] = [90, 100, 110];

/// The studio in a 1280 × 800 harness on the LBS baseline (fast), settled; no autosave.
fn studio() -> Harness<'static, Studio> {
    studio_with(StudioOptions {
        lbs: true,
        ..Default::default()
    })
}

/// The studio in a 1280 × 800 harness with `options` (and no autosave), settled.
fn studio_with(options: StudioOptions) -> Harness<'static, Studio> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| {
            Studio::new(
                cc,
                StudioOptions {
                    no_autosave: true,
                    ..options
                },
            )
            .expect("the studio starts")
        });
    h.run();
    h
}

fn camera() -> Camera {
    Camera::new(300.0, 300.0, 160.0, 120.0, 320, 240).unwrap()
}

/// A known right hand 0.45 m in front of the camera, palm towards it (camera coordinates).
fn known_hand() -> [Vec3; 21] {
    let kp = NamedPose::Relaxed.keypoints(&common::template().rest);
    let centre = kp.iter().copied().sum::<Vec3>() / 21.0;
    let q = Quat::from_rotation_x(2.6) * Quat::from_rotation_z(0.4);
    kp.map(|p| q * (p - centre) + Vec3::new(0.01, -0.005, 0.45))
}

/// The known hand's photo (its LBS surface through the camera, on grey), 2D keypoints and
/// camera file in `dir`.
fn photo_files(dir: &Path) -> PhotoFiles {
    let t = common::template();
    let kp = known_hand();
    let mesh = phrit::lbs::pose(&t, &Skeleton::new(kp, Hand::Right).unwrap());
    let layer = render_pinhole(
        &[Surface {
            mesh: &mesh,
            look: Look::Shaded,
        }],
        &camera(),
    );
    let grey = RgbImage::from_pixel(320, 240, Rgb(GREY));
    phrit::render::viewport::overlay(&grey, &layer, 1.0)
        .save(dir.join("photo.png"))
        .unwrap();
    let pts: Vec<String> = kp
        .iter()
        .map(|p| {
            let uv = camera().project(*p).unwrap();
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
    std::fs::write(dir.join("K.json"), camera().to_json()).unwrap();
    PhotoFiles {
        keypoints: dir.join("k2d.json"),
        camera: Some(dir.join("K.json")),
        image: Some(dir.join("photo.png")),
        min_confidence: 0.3,
        ..Default::default()
    }
}

/// Runs frames until no fit runs (at most a minute).
fn wait_for_fit(h: &mut Harness<'static, Studio>) {
    for _ in 0..3000 {
        // While a fit runs the studio repaints continuously, so no `run` (which waits until
        // it stops).
        h.step();
        if !h.state().fitting() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().fitting(), "the fit finished");
    h.run();
}

fn keypoints(h: &Harness<'_, Studio>) -> [Vec3; 21] {
    h.state().session().keypoints
}

fn mean_error_mm(a: &[Vec3; 21], b: &[Vec3; 21]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x.distance(*y)).sum::<f32>() / 21.0 * 1e3
}

/// Where photo pixel `uv` is drawn in the viewport (window points), letterboxed.
fn photo_to_window(h: &Harness<'_, Studio>, uv: Vec2) -> egui::Pos2 {
    let rect = h.state().viewport_rect().unwrap();
    let half = letterbox(320.0 / 240.0, rect.width() / rect.height());
    let size = egui::vec2(half.x * rect.width(), half.y * rect.height());
    rect.center() - size / 2.0 + egui::vec2(uv.x / 320.0 * size.x, uv.y / 240.0 * size.y)
}

#[test]
fn a_photo_fit_poses_the_hand_in_the_photo_view_and_stays_editable() {
    let dir = tempfile::tempdir().unwrap();
    let files = photo_files(dir.path());
    let truth = known_hand();
    let mut h = studio();
    let rest = keypoints(&h);
    // The menu opens the window with its file pickers.
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Fit to photo…").click();
    h.run();
    for label in [
        "Photo…",
        "2D keypoints…",
        "Camera…",
        "as in the file",
        "Fit",
    ] {
        h.get_by_label(label);
    }
    // Fit (as the window's Fit does with the chosen files).
    let ctx = h.ctx.clone();
    h.state_mut().fit_to_photo(&files, &ctx);
    assert!(h.state().fitting());
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e));
    assert_eq!(status.as_ref().map(|s| s.1), Some(false), "{status:?}");
    let fitted = keypoints(&h);
    // In the photo's camera coordinates: each keypoint projects onto its pixel, the hand's
    // shape is right about its wrist, and its depth is the truth's within 5 %.
    let mut reprojection = 0.0;
    for (k, (p, t)) in fitted.iter().zip(&truth).enumerate() {
        let e = (camera().project(*p).unwrap() - camera().project(*t).unwrap()).length();
        assert!(e < 4.0, "keypoint {k} reprojects {e:.1} px off");
        reprojection += e / 21.0;
    }
    assert!(reprojection < 2.0, "mean reprojection {reprojection:.2} px");
    let rel = |kp: &[Vec3; 21]| kp.map(|p| p - kp[0]);
    let shape = mean_error_mm(&rel(&fitted), &rel(&truth));
    assert!(shape < 15.0, "root-relative error {shape:.1} mm");
    let depth = |kp: &[Vec3; 21]| kp.iter().map(|p| p.z).sum::<f32>() / 21.0;
    assert!(
        (depth(&fitted) / depth(&truth) - 1.0).abs() < 0.05,
        "depth {} vs {}",
        depth(&fitted),
        depth(&truth)
    );
    assert_eq!(h.state().session().hand, Hand::Right);
    assert!(
        h.state().in_photo_view(),
        "the view looks through the photo"
    );
    let b = h.state().backdrop().expect("the photo is the backdrop");
    assert_eq!(b.kind, BackdropKind::Photo);
    assert_eq!(b.camera, camera());

    // The hand's handles land on the photo's keypoints as drawn.
    for k in [0, 4, 8, 12, 16, 20] {
        let uv = camera().project(truth[k]).unwrap();
        let on_photo = photo_to_window(&h, uv);
        let handle = h.state().handle_pos(k).unwrap();
        assert!(
            (handle - on_photo).length() < 3.0,
            "keypoint {k}: handle {handle:?}, photo {on_photo:?}"
        );
    }
    // The photo is drawn behind the hand (its grey at the top of the letterbox), the
    // background outside it.
    let img = h.state().viewport_image().expect("a viewport render");
    let rect = h.state().viewport_rect().unwrap();
    let ppp = img.width() as f32 / rect.width();
    let pixel = |p: egui::Pos2| {
        let q = (p - rect.min) * ppp;
        img.get_pixel(q.x as u32, q.y as u32).0
    };
    let photo_grey = pixel(photo_to_window(&h, Vec2::new(160.0, 4.0)));
    for (c, g) in photo_grey.iter().zip(GREY) {
        assert!(c.abs_diff(g) <= 4, "photo pixel {photo_grey:?}");
    }
    // Outside it: beside the photo when pillarboxed, above it when letterboxed.
    let half = letterbox(320.0 / 240.0, rect.width() / rect.height());
    let beside = if half.x < half.y {
        Vec2::new(-8.0, 120.0)
    } else {
        Vec2::new(160.0, -8.0)
    };
    let outside = pixel(photo_to_window(&h, beside));
    assert!(outside[0] < 70, "outside the photo: {outside:?}");

    // The opacity slider fades the photo towards the background.
    h.get_by(|n| n.role() == Role::Slider && n.label().as_deref() == Some("photo opacity"))
        .set_value_accesskit(0.0);
    h.run();
    let img = h.state().viewport_image().unwrap();
    let q = (photo_to_window(&h, Vec2::new(160.0, 4.0)) - rect.min) * ppp;
    assert!(img.get_pixel(q.x as u32, q.y as u32).0[0] < 70);
    h.get_by(|n| n.role() == Role::Slider && n.label().as_deref() == Some("photo opacity"))
        .set_value_accesskit(1.0);
    h.run();

    // An edit after the fit: drag the index fingertip 30 px in the photo view (IK).
    let tip = 8;
    let from = h.state().handle_pos(tip).unwrap();
    h.hover_at(from);
    h.run();
    h.drag_at(from);
    h.step();
    // Towards the wrist, curling the finger.
    let wrist = h.state().handle_pos(0).unwrap();
    let delta = (wrist - from).normalized() * 30.0;
    for i in 1..=5 {
        h.hover_at(from + delta * (i as f32 / 5.0));
        h.step();
    }
    h.drop_at(from + delta);
    h.run();
    let edited = keypoints(&h);
    assert!(edited[tip].distance(fitted[tip]) > 0.003, "the tip moved");
    assert!(edited[0].distance(fitted[0]) < 1e-6, "the wrist stayed");
    assert!(
        h.state().in_photo_view(),
        "a gizmo drag keeps the photo view"
    );
    // Undo the drag, then the fit: the pose before it, exactly.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), fitted);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), rest);
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), fitted);
    assert!(h.state().in_photo_view(), "redo returns to the photo view");

    // Orbiting (a drag on empty space) leaves the photo view; P returns to it.
    let empty = rect.left_top() + egui::vec2(20.0, rect.height() - 20.0);
    h.drag_at(empty);
    h.step();
    h.hover_at(empty + egui::vec2(40.0, 0.0));
    h.step();
    h.drop_at(empty + egui::vec2(40.0, 0.0));
    h.run();
    assert!(!h.state().in_photo_view(), "orbiting leaves the photo view");
    h.get_by_label("Photo view (P)");
    h.key_press(Key::P);
    h.run();
    assert!(h.state().in_photo_view(), "P returns to the photo view");
    // Close photo removes it; the pose stays.
    h.get_by_label("Close photo").click();
    h.run();
    assert!(h.state().backdrop().is_none());
    assert!(!h.state().in_photo_view());
    assert_eq!(keypoints(&h), fitted);
}

#[test]
fn a_personal_models_proportions_bind_the_studios_photo_fit() {
    // A personal model of a hand 15 % larger than the photo's: the studio's fit keeps the
    // model's proportions (as `phrit fit --model` does), so the hand lands 15 % farther away.
    let dir = tempfile::tempdir().unwrap();
    let files = photo_files(dir.path());
    let truth = known_hand();
    let big = truth.map(|p| (p - truth[0]) * 1.15);
    let model = dir.path().join("mine");
    common::personal_model_of(&model, &big);
    let mut h = studio_with(StudioOptions {
        model: Some(model.clone()),
        ..Default::default()
    });
    let ctx = h.ctx.clone();
    h.state_mut().fit_to_photo(&files, &ctx);
    wait_for_fit(&mut h);
    let fitted = keypoints(&h);
    let lengths = |kp: &[Vec3; 21]| Skeleton::new(*kp, Hand::Right).unwrap().bone_lengths();
    for (a, b) in lengths(&fitted).iter().zip(lengths(&big)) {
        assert!((a / b - 1.0).abs() < 0.02, "bone {a} against {b}");
    }
    assert!(
        (fitted[0].z / truth[0].z - 1.15).abs() < 0.03,
        "{}",
        fitted[0].z
    );
    // A personal model whose report cannot be read: the error, and no fit.
    std::fs::write(model.join("personal.json"), b"{ not json").unwrap();
    h.state_mut().fit_to_photo(&files, &ctx);
    h.run();
    assert!(!h.state().fitting());
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(status.1 && status.0.contains("personal.json"), "{status:?}");
    assert_eq!(keypoints(&h), fitted);
}

#[test]
fn bad_photo_files_show_the_error_and_keep_the_session() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let files = photo_files(d);
    let text = std::fs::read_to_string(d.join("k2d.json")).unwrap();
    std::fs::write(d.join("broken.json"), &text[..text.len() / 2]).unwrap();
    std::fs::write(
        d.join("K-big.json"),
        Camera::new(600.0, 600.0, 320.0, 240.0, 640, 480)
            .unwrap()
            .to_json(),
    )
    .unwrap();
    let mut h = studio();
    let ctx = h.ctx.clone();
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Fit to photo…").click();
    h.run();
    let before = h.state().session().clone();
    let cases = [
        (
            PhotoFiles {
                keypoints: d.join("broken.json"),
                ..files.clone()
            },
            "broken.json",
            "JSON",
        ),
        (
            PhotoFiles {
                camera: Some(d.join("K-big.json")),
                ..files.clone()
            },
            "K-big.json",
            "640×480",
        ),
        (
            PhotoFiles {
                image: Some(d.join("missing.png")),
                ..files.clone()
            },
            "missing.png",
            "cannot read",
        ),
    ];
    for (bad, file, needle) in cases {
        h.state_mut().fit_to_photo(&bad, &ctx);
        wait_for_fit(&mut h);
        let (text, error) = h.state().status().expect("a status");
        assert!(error, "{text}");
        assert!(text.contains(file) && text.contains(needle), "{text}");
        // The window shows it too, besides the status bar.
        let message = text.trim_start_matches("fit to photo: ").to_string();
        let shown = h.query_all_by_label_contains(&message).count();
        assert_eq!(shown, 2, "in the window and the status bar: {message}");
        assert_eq!(h.state().session(), &before, "the session is unchanged");
        assert!(h.state().backdrop().is_none());
        assert_eq!(h.state().can_undo_redo(), (false, false));
    }
}

#[test]
fn a_depth_fit_runs_in_the_background_and_lands_on_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let truth = known_hand();
    let t = common::template();
    let m = phrit::lbs::pose(&t, &Skeleton::new(truth, Hand::Right).unwrap());
    let mesh = phrit::geometry::TriMesh {
        positions: m.positions,
        triangles: m.triangles,
    };
    let depth = phrit::render::depth::depth_image(&[&mesh], &camera());
    std::fs::write(d.join("depth.png"), depth.to_png16(MM_SCALE)).unwrap();
    std::fs::write(d.join("K.json"), camera().to_json()).unwrap();
    let mut h = studio();
    let rest = keypoints(&h);
    let ctx = h.ctx.clone();
    // A camera of the wrong size is refused, the session kept.
    std::fs::write(
        d.join("K-big.json"),
        Camera::new(600.0, 600.0, 320.0, 240.0, 640, 480)
            .unwrap()
            .to_json(),
    )
    .unwrap();
    let files = DepthFiles {
        depth: d.join("depth.png"),
        camera: d.join("K-big.json"),
        ..Default::default()
    };
    h.state_mut().fit_to_depth(&files, &ctx);
    h.run();
    let (text, error) = h.state().status().unwrap();
    assert!(error && text.contains("K-big.json"), "{text}");
    assert!(!h.state().fitting() && h.state().backdrop().is_none());
    // The fit: live, through the depth camera, one undo step.
    let files = DepthFiles {
        camera: d.join("K.json"),
        ..files
    };
    h.state_mut().fit_to_depth(&files, &ctx);
    assert!(h.state().fitting());
    h.step();
    assert!(
        h.state().in_photo_view(),
        "the depth picture is behind the fit"
    );
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e));
    assert_eq!(status.as_ref().map(|s| s.1), Some(false), "{status:?}");
    let err = mean_error_mm(&keypoints(&h), &truth);
    assert!(err < 8.0, "depth fit keypoints {err:.1} mm off");
    assert_eq!(
        h.state().backdrop().map(|b| b.kind),
        Some(BackdropKind::Depth)
    );
    assert!(h.state().in_photo_view());
    let fitted = keypoints(&h);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), rest);
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), fitted);
    // No box on a depth picture: the landmark model reads colour photos.
    let b = phrit::detector::HandBox::parse("10,10,100,100").unwrap();
    h.state_mut().find_hand_in_box(b, &ctx);
    h.run();
    assert!(!h.state().fitting());
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(
        status.1 && status.0.contains("not a depth picture"),
        "{status:?}"
    );
    assert_eq!(keypoints(&h), fitted);
}

/// The detector's test data (real photos and a video).
fn detector_data() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/detector")
}

#[test]
fn open_photo_and_open_video_find_the_hands_themselves() {
    let mut h = studio();
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Open photo…");
    h.get_by_label("Open video…");
    h.key_press(Key::Escape);
    h.run();
    // A real photo with two hands: both found, fitted and seen through its camera.
    let ctx = h.ctx.clone();
    let photo = detector_data().join("call_17d804b5-7118-462d-8191-58d764f591b8.jpg");
    h.state_mut().open_photo(&photo, &ctx);
    assert!(h.state().fitting());
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e));
    assert_eq!(status.as_ref().map(|s| s.1), Some(false), "{status:?}");
    let s = h.state().session();
    assert!(s.other.is_some(), "two hands in the scene");
    let mut sides = [s.hand, s.other.as_ref().unwrap().hand];
    sides.sort_by_key(|h| h.name());
    assert_eq!(sides, [Hand::Left, Hand::Right]);
    let b = h.state().backdrop().expect("the photo behind");
    assert_eq!(b.kind, BackdropKind::Photo);
    assert_eq!((b.keypoints.len(), b.confidence.len()), (42, 42));
    assert!(h.state().in_photo_view());
    assert!(
        s.keypoints.iter().all(|p| p.z > 0.1),
        "in front of the camera"
    );
    // Undo returns to the scene before.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(h.state().session().other.is_none());

    // A video: tracked into a clip on the timeline, the frame behind the playhead.
    let video = detector_data().join("pan.mp4");
    h.state_mut().open_video(&video, &ctx);
    assert!(h.state().fitting());
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e));
    assert_eq!(status.as_ref().map(|s| s.1), Some(false), "{status:?}");
    let s = h.state().session();
    let t = s.timeline.as_ref().expect("a clip");
    assert_eq!(t.frames, 24);
    assert!(s.other.as_ref().is_some_and(|o| o.timeline.is_some()));
    assert!(h.state().in_photo_view());
    let first = h.state().backdrop().unwrap().image.clone();
    h.state_mut().seek(20);
    h.run();
    let later = &h.state().backdrop().unwrap().image;
    assert_ne!(&first, later, "the backdrop follows the playhead");
    // Re-detect frame: the hands found there are fitted with the clip's own proportions
    // and keyed, so the clip keeps one skeleton.
    let kp20_now = |h: &Harness<'static, Studio>| {
        h.state()
            .session()
            .timeline
            .as_ref()
            .unwrap()
            .pose_at(20.0)
            .unwrap()
    };
    let lengths = |h: &Harness<'static, Studio>, frame: f32| {
        let s = h.state().session();
        let t = s.timeline.as_ref().unwrap();
        Skeleton::new(t.pose_at(frame).unwrap(), s.hand)
            .unwrap()
            .bone_lengths()
    };
    let before = lengths(&h, 19.0);
    let kp20 = kp20_now(&h);
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Re-detect frame").click();
    h.step();
    let status = h.state().status().map(|(t, e)| (t.to_string(), e));
    assert!(h.state().fitting(), "{status:?}");
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(!status.1 && status.0.contains("re-detected"), "{status:?}");
    let keyed = lengths(&h, 20.0);
    let off = before
        .iter()
        .zip(&keyed)
        .filter(|(a, _)| **a > 1e-3)
        .map(|(a, b)| (b / a - 1.0).abs())
        .fold(0.0f32, f32::max);
    // The main hand's new key stays (the pose shown is not keyed back over it).
    assert_ne!(kp20_now(&h), kp20);
    assert_eq!(h.state().session().keypoints, kp20_now(&h));
    assert!(
        off < 0.02,
        "the keyed frame's bones differ from the clip's by {:.1}%",
        off * 100.0
    );
    // A file that is not a video: one status line, the session kept.
    let before = h.state().session().clone();
    let bad = tempfile::tempdir().unwrap();
    let not_video = bad.path().join("x.mp4");
    std::fs::write(&not_video, b"no").unwrap();
    h.state_mut().open_video(&not_video, &ctx);
    h.run();
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(status.1 && status.0.contains("x.mp4"), "{status:?}");
    assert_eq!(h.state().session(), &before);
}

/// Drags a box around the thumb-up of `image2017.jpg` (512 × 334) shown in the photo view,
/// from its pixel (162, 43) to (238, 197); returns where the drag began.
#[test]
fn a_folder_of_openpose_keypoints_opens_as_a_clip() {
    // OpenPose's own nine frames (2D hands, no image size), as `phrit track FOLDER` lifts them.
    let dir = tempfile::tempdir().unwrap();
    let k = dir.path().join("K.json");
    std::fs::write(
        &k,
        r#"{"fx": 1280, "fy": 1280, "cx": 640, "cy": 360, "width": 1280, "height": 720}"#,
    )
    .unwrap();
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/formats/openpose");
    let mut h = studio();
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Open keypoint folder…");
    h.key_press(Key::Escape);
    h.run();
    let ctx = h.ctx.clone();
    // Without a camera (its files state no size): one status line, the session kept.
    let before = h.state().session().clone();
    h.state_mut().open_keypoint_folder(&folder, None, &ctx);
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(
        status.1 && status.0.contains("choose the camera"),
        "{status:?}"
    );
    assert_eq!(h.state().session(), &before);
    h.state_mut().open_keypoint_folder(&folder, Some(&k), &ctx);
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e));
    assert_eq!(status.as_ref().map(|s| s.1), Some(false), "{status:?}");
    let s = h.state().session();
    assert_eq!(s.timeline.as_ref().expect("a clip").frames, 9);
    assert!(
        s.other.as_ref().is_some_and(|o| o.timeline.is_some()),
        "both hands"
    );
    assert!(h.state().in_photo_view());
    let b = h.state().backdrop().expect("the camera's picture");
    assert_eq!(b.image.dimensions(), (1280, 720));
    let marks = b.keypoints.clone();
    assert!(!marks.is_empty());
    // The marks follow the playhead; there is no frame to re-detect or box.
    h.state_mut().seek(8);
    h.run();
    assert_ne!(h.state().backdrop().unwrap().keypoints, marks);
    h.get_by_label("File").click();
    h.run();
    assert!(h.query_by_label("Re-detect frame").is_none());
    assert!(h.query_by_label("Find a hand in a box…").is_none());
    h.key_press(Key::Escape);
    h.run();
    // Undo returns to the scene before.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(h.state().session().timeline.is_none());
}

fn drag_thumb_up_box(h: &mut Harness<'static, Studio>) -> egui::Pos2 {
    let rect = h.state().viewport_rect().unwrap();
    let half = letterbox(512.0 / 334.0, rect.width() / rect.height());
    let size = egui::vec2(half.x * rect.width(), half.y * rect.height());
    let at = |x: f32, y: f32| {
        rect.center() - size / 2.0 + egui::vec2(x / 512.0 * size.x, y / 334.0 * size.y)
    };
    let (from, to) = (at(162.0, 43.0), at(238.0, 197.0));
    h.drag_at(from);
    h.step();
    for i in 1..=5 {
        h.hover_at(from + (to - from) * (i as f32 / 5.0));
        h.step();
    }
    h.drop_at(to);
    h.step();
    from
}

#[test]
fn a_video_whose_hand_the_detector_misses_is_tracked_from_a_box_on_its_first_frame() {
    // Four frames of the grey thumb-up, in which the palm detector finds no hand.
    let dir = tempfile::tempdir().unwrap();
    let set = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d");
    common::still_video(&set.join("image2017.jpg"), 4, dir.path(), "still.mp4");
    let mut h = studio();
    let ctx = h.ctx.clone();
    let before = keypoints(&h);
    h.state_mut()
        .open_video(&dir.path().join("still.mp4"), &ctx);
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(
        status.1 && status.0.contains("Find a hand in a box"),
        "{status:?}"
    );
    assert!(h.state().backdrop().is_some(), "its first frame is shown");
    assert!(h.state().in_photo_view());
    assert!(h.state().session().timeline.is_none());
    assert_eq!(keypoints(&h), before, "the hands stay as they were");
    // A box on the first frame: the video is tracked again from it.
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Find a hand in a box…").click();
    h.run();
    drag_thumb_up_box(&mut h);
    assert!(h.state().fitting(), "the video is tracked again");
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(!status.1 && status.0.contains("tracked"), "{status:?}");
    let s = h.state().session();
    assert_eq!(s.hand, Hand::Right);
    assert_eq!(s.timeline.as_ref().map(|t| t.frames), Some(4));
    let b = h.state().backdrop().unwrap();
    let wrist = b.camera.project(s.keypoints[0]).unwrap();
    assert!(
        wrist.distance(Vec2::new(176.0, 181.0)) < 25.0,
        "wrist drawn at {wrist}"
    );
    // One edit: undo returns to the hands before.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), before);
    assert!(h.state().session().timeline.is_none());
}

#[test]
fn a_hand_the_detector_misses_is_found_in_a_box_drawn_on_the_photo() {
    // InterHand2.6M's grey thumb-up (512 × 334): the palm detector finds no hand in it.
    let mut h = studio();
    let ctx = h.ctx.clone();
    let set = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d");
    let before = keypoints(&h);
    h.state_mut().open_photo(&set.join("image2017.jpg"), &ctx);
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(
        status.1 && status.0.contains("Find a hand in a box"),
        "{status:?}"
    );
    assert!(
        h.state().backdrop().is_some(),
        "the photo is shown all the same"
    );
    assert!(h.state().in_photo_view());
    assert_eq!(keypoints(&h), before, "the hands stay as they were");

    // File › Find a hand in a box…, then a drag around the hand on the photo.
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Find a hand in a box…").click();
    h.run();
    let from = drag_thumb_up_box(&mut h);
    assert!(h.state().fitting(), "the box's job runs");
    wait_for_fit(&mut h);
    let status = h.state().status().map(|(t, e)| (t.to_string(), e)).unwrap();
    assert!(!status.1 && status.0.contains("in the box"), "{status:?}");
    let s = h.state().session();
    assert_eq!(s.hand, Hand::Right);
    assert!(s.other.is_none());
    let b = h.state().backdrop().unwrap();
    assert_eq!(b.keypoints.len(), 21, "its landmarks marked");
    // Where the truth's wrist is (InterHand2.6M's annotation, projected): about (176, 181).
    let wrist = b.camera.project(s.keypoints[0]).unwrap();
    assert!(
        wrist.distance(Vec2::new(176.0, 181.0)) < 25.0,
        "wrist drawn at {wrist}"
    );
    assert!(h.state().in_photo_view());
    // One edit: undo returns to the hands before.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), before);
    // Esc puts the box away: the next drag orbits, as it does without the tool.
    h.get_by_label("File").click();
    h.run();
    h.get_by_label("Find a hand in a box…").click();
    h.run();
    h.key_press(Key::Escape);
    h.run();
    h.drag_at(from);
    h.step();
    h.hover_at(from + egui::vec2(40.0, 0.0));
    h.step();
    h.drop_at(from + egui::vec2(40.0, 0.0));
    h.run();
    assert!(!h.state().fitting());
    assert!(!h.state().in_photo_view(), "the drag orbited");
}

#[test]
fn a_video_job_reports_the_clips_shape_and_cancels() {
    use phrit::studio::videojob::{JobProgress, VideoJob};
    use std::sync::Arc;
    let rest = common::template().rest;
    let video = detector_data().join("pan.mp4");
    let wait = |job: &VideoJob| loop {
        if let Some(r) = job.poll() {
            break r;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let job = VideoJob::start(
        video.clone(),
        rest.clone(),
        None,
        Vec::new(),
        Arc::new(|| {}),
    )
    .unwrap();
    assert!(matches!(job.progress(), JobProgress::Frames(_, Some(24))));
    let tracked = wait(&job).unwrap();
    let hands: usize = tracked
        .seen
        .iter()
        .map(|(_, f)| f.iter().flatten().count())
        .sum();
    assert!(hands >= 24, "{hands} hands seen");
    // The last stage was the clip's one shape, every hand of every frame fitted again.
    assert_eq!(job.progress(), JobProgress::Shape(hands, hands));
    // Cancelled at once: an error that says so, and nothing else.
    let job = VideoJob::start(video, rest, None, Vec::new(), Arc::new(|| {})).unwrap();
    job.cancel();
    let e = wait(&job).unwrap_err();
    assert!(e.ends_with("cancelled"), "{e}");
}
