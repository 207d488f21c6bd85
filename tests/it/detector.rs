//! The detector against MediaPipe's own Python package on real photos
//! (`tests/data/detector`: the photos, `reference.json` and the script that wrote it): the same
//! number of hands, the same handedness (MediaPipe's labels assume a mirrored image; phrit
//! reports the subject's hand), landmarks within 2 px median on a 640 px image, and the
//! `phrit detect` command's JSON read back by the 2D fit's reader.

use std::path::{Path, PathBuf};

use glam::Vec2;
use phrit::Hand;
use phrit::detector::{Detector, DetectorOptions};
use phrit::files::read_image;
use serde_json::Value;

use crate::common::{assert_fails, files, phrit};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/detector")
}

fn reference() -> Value {
    let text = std::fs::read_to_string(data().join("reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Per image: (name, long side, pixel distances of every landmark, world distances in mm).
fn compare() -> Vec<(String, u32, Vec<f32>, Vec<f32>)> {
    let detector = Detector::new(DetectorOptions::default()).unwrap();
    let mut out = Vec::new();
    for entry in reference()["images"].as_array().unwrap() {
        let name = entry["image"].as_str().unwrap().to_string();
        let image = read_image(&data().join(&name)).unwrap();
        assert_eq!(
            image.dimensions(),
            (
                entry["width"].as_u64().unwrap() as u32,
                entry["height"].as_u64().unwrap() as u32
            )
        );
        let found = detector.detect(&image).unwrap();
        let theirs = entry["hands"].as_array().unwrap();
        assert_eq!(found.len(), theirs.len(), "{name}: number of hands");
        let mut px = Vec::new();
        let mut mm = Vec::new();
        for (ours, ref_hand) in found.iter().zip(theirs) {
            let label = ref_hand["label"].as_str().unwrap();
            let subject = if label == "Left" {
                Hand::Right
            } else {
                Hand::Left
            };
            assert_eq!(
                ours.hand, subject,
                "{name}: handedness ({label} in MediaPipe)"
            );
            let lm = ref_hand["landmarks"].as_array().unwrap();
            let world = ref_hand["world"].as_array().unwrap();
            for k in 0..21 {
                let r = Vec2::new(
                    lm[k][0].as_f64().unwrap() as f32,
                    lm[k][1].as_f64().unwrap() as f32,
                );
                px.push((ours.keypoints[k].truncate() - r).length());
                let w = glam::Vec3::new(
                    world[k][0].as_f64().unwrap() as f32,
                    world[k][1].as_f64().unwrap() as f32,
                    world[k][2].as_f64().unwrap() as f32,
                );
                mm.push((ours.world[k] - w).length() * 1000.0);
            }
        }
        let long = image.width().max(image.height());
        out.push((name, long, px, mm));
    }
    out
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

#[test]
fn landmarks_match_mediapipe_on_real_photos() {
    let rows = compare();
    let mut all = Vec::new();
    for (name, long, px, mm) in &rows {
        if px.is_empty() {
            continue;
        }
        // On a 640 px image.
        let at640: Vec<f32> = px.iter().map(|d| d * 640.0 / *long as f32).collect();
        let (m, worst) = (
            median(at640.clone()),
            at640.iter().cloned().fold(0.0, f32::max),
        );
        eprintln!(
            "{name}: median {m:.3} px, worst {worst:.3} px (640 px image); world median {:.3} mm",
            median(mm.clone())
        );
        all.extend(at640);
    }
    let m = median(all.clone());
    eprintln!("all: median {m:.3} px over {} landmarks", all.len());
    assert!(
        m <= 2.0,
        "median landmark difference {m} px on a 640 px image"
    );
}

/// Runs `phrit detect INPUT --out DIR/OUT ARGS…`, asserts that it succeeded, and returns the
/// JSON it wrote.
fn detect_json(input: &Path, dir: &Path, out: &str, args: &[&str]) -> Value {
    let out = dir.join(out);
    let mut all = vec![
        "detect",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = phrit(&all, dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

#[test]
fn phrit_detect_writes_what_the_2d_fit_reads() {
    let dir = tempfile::tempdir().unwrap();
    let photo = data().join("call_17d804b5-7118-462d-8191-58d764f591b8.jpg");
    let out = dir.path().join("hands.json");
    let overlay = dir.path().join("overlay.png");
    let doc = detect_json(
        &photo,
        dir.path(),
        "hands.json",
        &["--overlay", overlay.to_str().unwrap()],
    );
    let hands = doc["hands"].as_array().unwrap();
    assert_eq!(hands.len(), 2);
    assert_eq!(hands[0]["world"].as_array().unwrap().len(), 21);
    let overlay_png = image::open(&overlay).unwrap();
    assert_eq!((overlay_png.width(), overlay_png.height()), (384, 512));
    // The 2D fit's reader picks each hand by side.
    for side in [Hand::Right, Hand::Left] {
        let k = phrit::fit::photo::keypoints2d::Keypoints2d::load(
            &out,
            &phrit::fit::photo::keypoints2d::Read2dOptions {
                hand: Some(side),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(k.hand, side);
        assert_eq!(k.image_size, Some((384, 512)));
        assert!(k.confident(0.3) == 21);
        // Known as the detector's, so fitted with its noise, as `fit --image` fits them.
        assert!(k.from_detector);
    }
    // Another tool's file in the same layout is not the detector's.
    let mut other = doc.clone();
    other["detector"] = "some other detector".into();
    let other_path = dir.path().join("other.json");
    std::fs::write(&other_path, other.to_string()).unwrap();
    let k = phrit::fit::photo::keypoints2d::Keypoints2d::load(&other_path, &Default::default())
        .unwrap();
    assert!(!k.from_detector);
    std::fs::remove_file(&other_path).unwrap();
    assert_eq!(files(dir.path()).len(), 2);
}

#[test]
fn no_hand_is_an_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hands.json");
    let detect = |input: &Path| {
        let args = [
            "detect",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        phrit(&args, dir.path())
    };
    let photo = data().join("call_143f8b21-1dc3-4383-bf36-0a54244dfbc0.jpg");
    assert_fails(&detect(&photo), "no hand found");
    assert!(files(dir.path()).is_empty());
    let bad = dir.path().join("bad.jpg");
    std::fs::write(&bad, b"\xff\xd8\xff\xe0 not really").unwrap();
    assert_fails(&detect(&bad), "bad.jpg");
    let video = dir.path().join("empty.mp4");
    std::fs::write(&video, b"").unwrap();
    assert_fails(&detect(&video), "empty.mp4");
    assert_eq!(files(dir.path()), ["bad.jpg", "empty.mp4"]);
}

#[test]
fn tracking_a_video_matches_mediapipe_frame_by_frame() {
    // `pan.mp4`: 24 frames panning over one of the photos (made with ffmpeg from it);
    // `reference_video.json`: MediaPipe's tracking mode on the same frames.
    let dir = tempfile::tempdir().unwrap();
    let ours = detect_json(&data().join("pan.mp4"), dir.path(), "pan.json", &[]);
    assert_eq!(ours["fps"], 24.0);
    let text = std::fs::read_to_string(data().join("reference_video.json")).unwrap();
    let theirs: Value = serde_json::from_str(&text).unwrap();
    let (ours, theirs) = (
        ours["frames"].as_array().unwrap(),
        theirs["frames"].as_array().unwrap(),
    );
    assert_eq!(ours.len(), theirs.len());
    let mut px = Vec::new();
    for (i, (o, t)) in ours.iter().zip(theirs).enumerate() {
        assert_eq!(o["frame"], i);
        assert!((o["time"].as_f64().unwrap() - i as f64 / 24.0).abs() < 1e-9);
        let (oh, th) = (
            o["hands"].as_array().unwrap(),
            t["hands"].as_array().unwrap(),
        );
        assert_eq!(oh.len(), th.len(), "frame {i}: number of hands");
        let point =
            |v: &Value| Vec2::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32);
        for h in th {
            let wrist = point(&h["landmarks"][0]);
            let mine = oh
                .iter()
                .min_by(|a, b| {
                    let da = (point(&a["keypoints"][0]) - wrist).length();
                    let db = (point(&b["keypoints"][0]) - wrist).length();
                    da.total_cmp(&db)
                })
                .unwrap();
            let subject = if h["label"] == "Left" {
                "right"
            } else {
                "left"
            };
            assert_eq!(mine["hand"], subject, "frame {i}");
            for k in 0..21 {
                let d = (point(&mine["keypoints"][k]) - point(&h["landmarks"][k])).length();
                px.push(d * 640.0 / 400.0);
            }
        }
    }
    let m = median(px);
    eprintln!("video: median {m:.3} px on a 640 px image");
    assert!(m <= 2.0, "median {m} px");
}

#[test]
fn fit_from_a_photo_detects_and_fits_both_hands_into_one_scene() {
    let dir = tempfile::tempdir().unwrap();
    let photo = data().join("call_17d804b5-7118-462d-8191-58d764f591b8.jpg");
    let out = dir.path().join("hands.glb");
    let o = phrit(
        &[
            "fit",
            "--image",
            photo.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--overlay",
            dir.path().join("fit.png").to_str().unwrap(),
            "--lbs",
            "--json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let hands = summary["hands"].as_array().unwrap();
    assert_eq!(hands.len(), 2);
    for h in hands {
        // In front of the camera, a plausible distance for a person at a desk.
        let z = h["wrist_camera_m"][2].as_f64().unwrap();
        assert!((0.2..3.0).contains(&z), "{h}");
        assert!(h["mean_reprojection_px"].as_f64().unwrap() < 10.0, "{h}");
    }
    let (doc, _, _) = gltf::import(&out).unwrap();
    let mut names: Vec<String> = doc
        .meshes()
        .map(|m| m.name().unwrap_or("").to_string())
        .collect();
    names.sort();
    assert_eq!(names, ["left hand", "right hand"]);
    let pose: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("hands.pose.json")).unwrap())
            .unwrap();
    assert!(pose["hands"]["right"].is_array() && pose["hands"]["left"].is_array());
    assert_eq!(
        files(dir.path()),
        [
            "fit.png",
            "hands.camera.json",
            "hands.glb",
            "hands.keypoints2d.json",
            "hands.pose.json"
        ]
    );
    // The pose file reads back as the two hands.
    let o = phrit(
        &[
            "pose",
            "--keypoints",
            dir.path().join("hands.pose.json").to_str().unwrap(),
            "--lbs",
            "--out",
            dir.path().join("again.glb").to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn phrit_track_follows_both_hands_into_one_skeleton_clip() {
    // `pan.mp4`'s two hands, tracked, fitted and cleaned into a sequence, then as BVH and
    // as the video with the hands drawn over it.
    let dir = tempfile::tempdir().unwrap();
    let video = data().join("pan.mp4");
    let clip = dir.path().join("clip.json");
    let summary = crate::common::phrit_json(
        &[
            "track",
            video.to_str().unwrap(),
            "--out",
            clip.to_str().unwrap(),
            "--palm-interval",
            "1",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(summary["frames"], 24);
    let hands = summary["hands"].as_array().unwrap();
    assert_eq!(hands.len(), 2, "{summary}");
    for h in hands {
        assert!(h["frames_fitted"].as_u64().unwrap() >= 23, "{h}");
        assert!(h["mean_reprojection_px"].as_f64().unwrap() < 8.0, "{h}");
    }
    // The clip reads back: two hands, 24 frames at the video's times, one skeleton each.
    let rec = phrit::formats::read(&clip, &Default::default()).unwrap();
    assert_eq!(rec.frame_count(), 24);
    assert_eq!(rec.hands.len(), 2);
    let times = rec.times.clone().unwrap();
    assert!((times[23] - 23.0 / 24.0).abs() < 1e-4, "{times:?}");
    for t in &rec.hands {
        let cv = phrit::motion::bone_length_cv(&t.frames);
        assert!(cv.iter().all(|&c| c < 1e-3), "{cv:?}");
        // In front of the camera throughout.
        assert!(t.frames.iter().all(|f| f[0].z > 0.1), "{}", t.hand);
    }
    let bvh = dir.path().join("clip.bvh");
    let o = phrit(
        &[
            "track",
            video.to_str().unwrap(),
            "--out",
            bvh.to_str().unwrap(),
            "--frames",
            "6",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mp4 = dir.path().join("overlay.mp4");
    let o = phrit(
        &[
            "track",
            video.to_str().unwrap(),
            "--out",
            mp4.to_str().unwrap(),
            "--frames",
            "6",
            "--lbs",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let probe = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
        .arg(&mp4)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "6");
    assert_eq!(
        files(dir.path()),
        [
            "clip-left.bvh",
            "clip-right.bvh",
            "clip.json",
            "overlay.mp4"
        ]
    );
    // A file that is not a video: one line naming it, nothing written.
    let bad = dir.path().join("not-a-video.mp4");
    std::fs::write(&bad, b"no video here").unwrap();
    let o = phrit(
        &["track", bad.to_str().unwrap(), "--out", "x.json"],
        dir.path(),
    );
    assert_fails(&o, "not-a-video.mp4");
    assert!(!dir.path().join("x.json").exists());
}

/// The photo `name` of `tests/data/photos3d`, its first hand's projected true keypoints and
/// their bounds (px).
fn truth_photo(
    name: &str,
) -> (
    phrit::fit::photo::photo_eval::TruthPhoto,
    [Vec2; 21],
    (Vec2, Vec2),
) {
    let set = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d");
    let photos = phrit::fit::photo::photo_eval::read_photo_set(&set).unwrap();
    let photo = photos.into_iter().find(|p| p.path.ends_with(name)).unwrap();
    let pts = photo.hands[0]
        .keypoints
        .map(|p| photo.camera.project(p).unwrap());
    let bounds = pts
        .iter()
        .fold((pts[0], pts[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    (photo, pts, bounds)
}

#[test]
fn a_hand_the_palm_detector_misses_is_found_in_its_box() {
    // InterHand2.6M's thumb-up: a grey close-up that MediaPipe's palm detector (and its own
    // package) misses; a box around the hand lets the landmark model find it.
    let (photo, pts, (lo, hi)) = truth_photo("image2017.jpg");
    let set = photo.path.parent().unwrap().to_path_buf();
    let truth = &photo.hands[0];
    let image = read_image(&photo.path).unwrap();
    let detector = Detector::new(DetectorOptions::default()).unwrap();
    assert!(detector.detect(&image).unwrap().is_empty());
    let b = phrit::detector::HandBox::new(lo, hi).unwrap();
    let found = detector.hand_in_box(&image, &b).unwrap().unwrap();
    assert_eq!(found.hand, Hand::Right);
    let px = median(
        pts.iter()
            .zip(found.points())
            .map(|(p, q)| p.distance(q))
            .collect(),
    );
    assert!(px < 10.0, "{px} px from the truth");

    // The CLI: `fit --image --box` fits it in the photo's camera, `detect --box` writes it.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("K.json"), photo.camera.to_json()).unwrap();
    let photo_arg = photo.path.to_str().unwrap();
    let box_arg = b.to_string();
    let o = phrit(
        &[
            "fit", "--image", photo_arg, "--box", &box_arg, "--camera", "K.json", "--out",
            "hand.glb", "--lbs", "--json",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let hands = summary["hands"].as_array().unwrap();
    assert_eq!(hands.len(), 1);
    assert_eq!(hands[0]["hand"], "right");
    let z = hands[0]["wrist_camera_m"][2].as_f64().unwrap() as f32;
    assert!(
        (z / truth.keypoints[0].z - 1.0).abs() < 0.15,
        "wrist at {z} m"
    );
    let doc = detect_json(&photo.path, d, "hand.json", &["--box", &box_arg]);
    assert_eq!(doc["hands"].as_array().unwrap().len(), 1);
    assert_eq!(doc["hands"][0]["hand"], "right");
    // `--hand` names a single box's side, whatever the model says.
    let o = phrit(
        &[
            "fit", "--image", photo_arg, "--box", &box_arg, "--hand", "left", "--out", "left.glb",
            "--lbs", "--json",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["hands"][0]["hand"], "left");
    let before = files(d);

    // Bad boxes: one clear line, nothing written.
    let empty = "0,0,8,8";
    let hint = "no hand found (a hand the palm detector misses can be given with --box";
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["detect", photo_arg], hint),
        (vec!["fit", "--image", photo_arg], hint),
        (
            vec!["detect", photo_arg, "--box", empty],
            "no hand in the box 0,0,8,8",
        ),
        (
            vec!["detect", photo_arg, "--box", "600,0,700,50"],
            "outside the 512×334 image",
        ),
        (
            vec!["detect", set.to_str().unwrap(), "--box", &box_arg],
            "--box is for one photo",
        ),
        (vec!["detect", photo_arg, "--box", "1,2,3"], "four numbers"),
        (
            vec!["fit", "--image", photo_arg, "--box", empty],
            "no hand in the box 0,0,8,8",
        ),
        (
            vec![
                "fit", "--image", photo_arg, "--box", &box_arg, "--box", &box_arg, "--box",
                &box_arg,
            ],
            "at most two hands",
        ),
        (
            vec![
                "fit", "--image", photo_arg, "--box", &box_arg, "--box", &box_arg,
            ],
            "both hold a right hand",
        ),
        (
            vec![
                "fit",
                "--image",
                photo_arg,
                "--box",
                &box_arg,
                "--pixel-sigma",
                "0",
            ],
            "--pixel-sigma must be a positive number",
        ),
    ];
    for (mut args, needle) in cases {
        args.extend(["--out", "bad.glb"]);
        if args[0] == "fit" {
            args.push("--lbs");
        }
        let o = phrit(&args, d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(files(d), before, "{args:?} wrote something");
    }
}

#[test]
fn phrit_track_follows_a_hand_from_a_box_on_the_first_frame() {
    // Six frames of the grey thumb-up: a video in which the palm detector finds no hand.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d/image2017.jpg");
    crate::common::still_video(&still, 6, d, "still.mp4");
    let track = |extra: &[&str]| {
        let mut args = vec!["track", "still.mp4", "--out", "clip.json", "--json"];
        args.extend_from_slice(extra);
        phrit(&args, d)
    };
    assert_fails(
        &track(&[]),
        "no hand found in any frame (a hand the palm detector misses can be given with --box X0,Y0,X1,Y1 on the first frame)",
    );
    assert_fails(
        &track(&["--box", "0,0,8,8"]),
        "frame 0: no hand in the box 0,0,8,8",
    );
    assert_eq!(files(d), ["still.mp4"]);
    let o = track(&["--box", "162,43,238,197"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let hands = summary["hands"].as_array().unwrap();
    assert_eq!(hands.len(), 1, "{summary}");
    assert_eq!(hands[0]["hand"], "right");
    assert_eq!(hands[0]["frames_fitted"], 6);
    let rec = phrit::formats::read(&d.join("clip.json"), &Default::default()).unwrap();
    assert_eq!(rec.frame_count(), 6);
    // Given the hand's own skeleton (its truth, as a personal model would know it), every
    // frame keeps its bone lengths, as near as the fit's skeleton holds them.
    let truth: Value =
        serde_json::from_slice(&std::fs::read(still.with_file_name("truth.json")).unwrap())
            .unwrap();
    let entry = truth["images"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["image"] == "image2017.jpg")
        .unwrap();
    let own: [glam::Vec3; 21] = std::array::from_fn(|k| {
        let p = &entry["hands"][0]["keypoints"][k];
        glam::Vec3::new(
            p[0].as_f64().unwrap() as f32,
            p[1].as_f64().unwrap() as f32,
            p[2].as_f64().unwrap() as f32,
        )
    });
    phrit::pose_file::write(
        &d.join("own.json"),
        &own,
        Hand::Right,
        phrit::skeleton::KeypointOrder::Mediapipe,
        phrit::pose_file::Units::M,
    )
    .unwrap();
    let bones = |kp: &[glam::Vec3; 21]| {
        phrit::Skeleton::new(*kp, Hand::Right)
            .unwrap()
            .bone_lengths()
    };
    let off = |rec: &phrit::formats::Recording| {
        let frames = &rec.hands[0].frames;
        frames
            .iter()
            .flat_map(|f| {
                bones(f)
                    .into_iter()
                    .zip(bones(&own))
                    .map(|(a, b)| (a / b - 1.0).abs())
            })
            .sum::<f32>()
            / (20 * frames.len()) as f32
    };
    let free = off(&rec);
    let o = track(&["--box", "162,43,238,197", "--proportions", "own.json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = phrit::formats::read(&d.join("clip.json"), &Default::default()).unwrap();
    let bound = off(&rec);
    assert!(bound < 0.02 && free > 3.0 * bound, "{bound} against {free}");
}

#[test]
fn phrit_track_lifts_a_folder_of_openpose_2d_keypoints_to_a_clip() {
    // Nine frames of a video as OpenPose itself wrote them (2D hands only, no image size): each
    // hand fitted frame by frame from its last fit in the camera given, then cleaned.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/formats/openpose");
    let f = folder.to_str().unwrap();
    std::fs::write(
        d.join("K.json"),
        r#"{"fx": 1280, "fy": 1280, "cx": 640, "cy": 360, "width": 1280, "height": 720}"#,
    )
    .unwrap();
    let track = |input: &str, extra: &[&str]| {
        let mut args = vec!["track", input, "--out"];
        args.extend_from_slice(extra);
        phrit(&args, d)
    };
    assert_fails(
        &track(f, &["clip.json"]),
        "its files do not state the image's size: give the camera with --camera K.json",
    );
    assert_fails(
        &track(f, &["clip.mp4", "--camera", "K.json"]),
        "a keypoint folder has none",
    );
    assert_fails(
        &track(f, &["clip.json", "--camera", "K.json", "--box", "0,0,9,9"]),
        "--box is for a video's first frame",
    );
    std::fs::create_dir(d.join("empty")).unwrap();
    assert_fails(
        &track(
            d.join("empty").to_str().unwrap(),
            &["clip.json", "--camera", "K.json"],
        ),
        "no 2D keypoint files",
    );
    let bad = d.join("bad");
    std::fs::create_dir(&bad).unwrap();
    std::fs::copy(
        folder.join("video_000000000000_keypoints.json"),
        bad.join("f_000_keypoints.json"),
    )
    .unwrap();
    std::fs::write(bad.join("f_001_keypoints.json"), r#"{"people": 3}"#).unwrap();
    assert_fails(
        &track(bad.to_str().unwrap(), &["clip.json", "--camera", "K.json"]),
        "f_001_keypoints.json: \"people\" is not an array",
    );
    assert_eq!(files(d), ["K.json", "bad", "empty"], "nothing written");

    let o = track(
        f,
        &["clip.json", "--camera", "K.json", "--fps", "25", "--json"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["frames"], 9);
    let hands = summary["hands"].as_array().unwrap();
    assert_eq!(hands.len(), 2, "{summary}");
    for h in hands {
        assert!(h["frames_fitted"].as_u64().unwrap() >= 6, "{h}");
        assert!(h["mean_reprojection_px"].as_f64().unwrap() < 5.0, "{h}");
    }
    let rec = phrit::formats::read(&d.join("clip.json"), &Default::default()).unwrap();
    assert_eq!(rec.frame_count(), 9);
    let times = rec.times.as_ref().unwrap();
    assert!((times[1] - 0.04).abs() < 1e-4, "{times:?}");
    // Each hand's wrist in front of the camera, drawn where OpenPose saw it on frame 0.
    let first: Value = serde_json::from_slice(
        &std::fs::read(folder.join("video_000000000000_keypoints.json")).unwrap(),
    )
    .unwrap();
    let camera = phrit::fit::Camera::load(&d.join("K.json")).unwrap();
    for t in &rec.hands {
        let key = format!("hand_{}_keypoints_2d", t.hand.name());
        let k = &first["people"][0][key.as_str()];
        let seen = Vec2::new(k[0].as_f64().unwrap() as f32, k[1].as_f64().unwrap() as f32);
        let wrist = t.frames[0][0];
        assert!(
            (0.3..10.0).contains(&wrist.z),
            "{} wrist at {wrist}",
            t.hand
        );
        let drawn = camera.project(wrist).unwrap();
        assert!(
            drawn.distance(seen) < 20.0,
            "{} wrist drawn at {drawn}, seen at {seen}",
            t.hand
        );
    }
}

#[test]
fn fit_image_takes_each_hands_own_proportions_from_a_two_hand_file() {
    // InterHand2.6M's left hand seen from its back, fitted from a box around it, with a
    // proportions file holding both of a person's hands: the left hand its true skeleton,
    // the right a smaller one. The photo's left hand must take the left's.
    let (photo, _, (lo, hi)) = truth_photo("image29590.jpg");
    let truth = &photo.hands[0];
    assert_eq!(truth.hand, Hand::Left);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("K.json"), photo.camera.to_json()).unwrap();
    let rows = |kp: Vec<glam::Vec3>| -> Value { kp.iter().map(|p| vec![p.x, p.y, p.z]).collect() };
    let smaller_right: Vec<glam::Vec3> = truth
        .keypoints
        .iter()
        .map(|p| *p * glam::Vec3::new(-0.8, 0.8, 0.8))
        .collect();
    let file = serde_json::json!({
        "order": "mediapipe",
        "units": "m",
        "hands": {
            "right": [{"keypoints": rows(smaller_right)}],
            "left": [{"keypoints": rows(truth.keypoints.to_vec())}],
        }
    });
    std::fs::write(d.join("both.json"), file.to_string()).unwrap();
    let mut one = file.clone();
    one["hands"].as_object_mut().unwrap().remove("left");
    std::fs::write(d.join("right.json"), one.to_string()).unwrap();
    let bones =
        |kp: &[glam::Vec3; 21], hand| phrit::Skeleton::new(*kp, hand).unwrap().bone_lengths();
    let fit = |proportions: &str| {
        let b = phrit::detector::HandBox::new(lo, hi).unwrap().to_string();
        let args = [
            "fit",
            "--image",
            photo.path.to_str().unwrap(),
            "--camera",
            "K.json",
            "--box",
            b.as_str(),
            "--proportions",
            proportions,
            "--out",
            "hand.glb",
            "--lbs",
        ];
        let o = phrit(&args, d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let rec = phrit::formats::read(&d.join("hand.pose.json"), &Default::default()).unwrap();
        let left = rec.hands.iter().find(|t| t.hand == Hand::Left).unwrap();
        let own = bones(&truth.keypoints, Hand::Left);
        let got = bones(&left.frames[0], Hand::Left);
        got.iter().zip(own).map(|(a, b)| a / b).sum::<f32>() / 20.0
    };
    let each = fit("both.json");
    assert!(
        (each - 1.0).abs() < 0.03,
        "the left hand's bones at {each} of its own"
    );
    // A file of the right hand alone binds the left too, mirrored.
    let mirrored = fit("right.json");
    assert!((mirrored - 0.8).abs() < 0.03, "{mirrored}");
}

#[test]
fn phrit_track_gives_each_hand_its_own_sides_proportions() {
    // `pan.mp4`'s two hands, tracked with a proportions file holding both of a person's
    // hands: the right InterHand2.6M's thumb-up's true skeleton, the left that hand mirrored
    // and made smaller. Each side's frames must keep its own side's bones.
    let (photo, _, _) = truth_photo("image2017.jpg");
    let right = photo.hands[0].keypoints;
    let left = right.map(|p| p * glam::Vec3::new(-0.85, 0.85, 0.85));
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rows =
        |kp: &[glam::Vec3; 21]| -> Value { kp.iter().map(|p| vec![p.x, p.y, p.z]).collect() };
    let file = serde_json::json!({
        "order": "mediapipe",
        "units": "m",
        "hands": {"right": [{"keypoints": rows(&right)}], "left": [{"keypoints": rows(&left)}]},
    });
    std::fs::write(d.join("both.json"), file.to_string()).unwrap();
    let video = data().join("pan.mp4");
    let args = [
        "track",
        video.to_str().unwrap(),
        "--out",
        "clip.json",
        "--frames",
        "6",
        "--palm-interval",
        "1",
        "--proportions",
        "both.json",
    ];
    let o = phrit(&args, d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = phrit::formats::read(&d.join("clip.json"), &Default::default()).unwrap();
    assert_eq!(rec.hands.len(), 2);
    for (hand, own) in [(Hand::Right, right), (Hand::Left, left)] {
        let own = phrit::Skeleton::new(own, hand).unwrap().bone_lengths();
        let track = rec.hands.iter().find(|t| t.hand == hand).unwrap();
        let ratio = track
            .frames
            .iter()
            .map(|f| {
                let got = phrit::Skeleton::new(*f, hand).unwrap().bone_lengths();
                got.iter().zip(own).map(|(a, b)| a / b).sum::<f32>() / 20.0
            })
            .sum::<f32>()
            / track.frames.len() as f32;
        // 1.00 and 0.96 (the right hand is half out of the frame); taking the other side's,
        // mirrored, would be 0.85 or 1.18.
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "the {hand} hand's bones at {ratio} of its own"
        );
    }
}
