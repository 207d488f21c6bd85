//! Clip clean-up on the synthetic clip: the targets (jitter down 5×, keypoint error
//! at most half the noisy clip's, bone-length spread under 0.5 %), and the CLI round trip.

use crate::common;

use phrit::motion::{
    self, CleanOptions, NoiseOptions, OfflineOptions, OneEuroOptions, Smoothing, add_noise,
    bone_length_cv, jitter, keypoint_error, synthetic_clip,
};

const FRAMES: usize = 300;

struct Scores {
    jitter: f32,
    error: f32,
    max_cv: f32,
}

fn scores(frames: &[motion::Frame], clean: &[motion::Frame]) -> Scores {
    Scores {
        jitter: jitter(frames),
        error: keypoint_error(frames, clean).expect("same length"),
        max_cv: bone_length_cv(frames).into_iter().fold(0.0, f32::max),
    }
}

fn run(smoothing: Smoothing) -> (Scores, Scores, Scores) {
    let clean = synthetic_clip(1, FRAMES).expect("bundled template");
    let noisy = add_noise(&clean, &NoiseOptions::default());
    let opts = CleanOptions {
        smoothing,
        ..CleanOptions::default()
    };
    let (out, report) = motion::clean(&noisy, &opts).expect("cleans");
    assert_eq!(out.frame_count(), FRAMES);
    assert_eq!(out.fps, clean.fps);
    assert!(report.tracks[0].outliers > 0);
    let c = &clean.hands[0].frames;
    (
        scores(c, c),
        scores(&noisy.hands[0].frames, c),
        scores(&out.hands[0].frames, c),
    )
}

fn print(name: &str, s: &Scores) {
    eprintln!(
        "{name:>10}: jitter {:.3} mm, error {:.3} mm, max cv {:.3} %",
        s.jitter * 1e3,
        s.error * 1e3,
        s.max_cv * 100.0
    );
}

#[test]
fn offline_meets_all_three_targets() {
    let (clean, noisy, out) = run(Smoothing::Offline(OfflineOptions::default()));
    print("clean", &clean);
    print("noisy", &noisy);
    print("offline", &out);
    assert!(out.jitter * 5.0 <= noisy.jitter);
    assert!(out.error * 2.0 <= noisy.error);
    assert!(out.max_cv < 0.005);
}

#[test]
fn one_euro_figures() {
    let (_, noisy, out) = run(Smoothing::OneEuro(OneEuroOptions::default()));
    print("noisy", &noisy);
    print("one-euro", &out);
    let (_, _, none) = run(Smoothing::None);
    print("none", &none);
    assert!(out.max_cv < 0.005 && none.max_cv < 0.005);
    assert!(out.jitter < noisy.jitter);
}

#[test]
fn a_left_hand_is_cleaned_as_the_mirror_of_a_right_one() {
    let clean = synthetic_clip(2, 60).expect("bundled template");
    let noisy = add_noise(&clean, &NoiseOptions::default());
    let mut left = noisy.clone();
    left.hands[0].hand = phrit::Hand::Left;
    left.hands[0].frames = left.hands[0]
        .frames
        .iter()
        .map(|f| f.map(|p| phrit::Hand::Left.mirror_point(p)))
        .collect();
    let opts = CleanOptions::default();
    let (r, _) = motion::clean(&noisy, &opts).expect("cleans");
    let (l, _) = motion::clean(&left, &opts).expect("cleans");
    for (fr, fl) in r.hands[0].frames.iter().zip(&l.hands[0].frames) {
        for (pr, pl) in fr.iter().zip(fl) {
            approx::assert_relative_eq!(phrit::Hand::Left.mirror_point(*pl), *pr, epsilon = 1e-4);
        }
    }
}

fn phrit_cmd(args: &[&str]) -> String {
    let out = common::phrit_command()
        .args(args)
        .output()
        .expect("runs phrit");
    assert!(
        out.status.success(),
        "phrit {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_cli_round_trip_meets_the_targets_from_files() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = |n: &str| dir.path().join(n).display().to_string();
    phrit_cmd(&[
        "sequence",
        "demo",
        "--out",
        &p("noisy.json"),
        "--clean-out",
        &p("clean.json"),
    ]);
    phrit_cmd(&[
        "sequence",
        "clean",
        &p("noisy.json"),
        "--out",
        &p("offline.json"),
    ]);
    let info = |f: &str| -> serde_json::Value {
        let text = phrit_cmd(&[
            "sequence",
            "info",
            &p(f),
            "--json",
            "--compare",
            &p("clean.json"),
        ]);
        serde_json::from_str(&text).expect("JSON")
    };
    let (noisy, out) = (info("noisy.json"), info("offline.json"));
    assert_eq!(out["frames"], 300);
    assert_eq!(out["fps"], 30.0);
    let v = |d: &serde_json::Value, k: &str| d["hands"][0][k].as_f64().expect("a number");
    assert!(v(&out, "jitter_mm") * 5.0 <= v(&noisy, "jitter_mm"));
    assert!(v(&out, "keypoint_error_mm") * 2.0 <= v(&noisy, "keypoint_error_mm"));
    assert!(v(&out, "max_bone_cv_percent") < 0.5);
    assert!(v(&out, "refilled_keypoints") > 0.0);
}

fn phrit_fails(args: &[&str]) -> String {
    let out = common::phrit_command()
        .args(args)
        .output()
        .expect("runs phrit");
    assert!(!out.status.success(), "phrit {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn animate_writes_every_kind_with_a_summary_and_refuses_bad_input() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = |n: &str| dir.path().join(n).display().to_string();
    phrit_cmd(&[
        "sequence",
        "demo",
        "--out",
        &p("demo.json"),
        "--frames",
        "12",
    ]);
    let run = |out: &str, extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["animate", "--sequence", &p("demo.json")]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
        args.extend(["--out".into(), p(out), "--json".into()]);
        args.extend(extra.iter().map(|s| s.to_string()));
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        serde_json::from_str(&phrit_cmd(&a)).expect("JSON summary")
    };
    for (out, extra, kind, files) in [
        ("skin.glb", &["--lbs"][..], "skin", 1),
        (
            "morph.gltf",
            &["--mode", "morph", "--template-resolution"][..],
            "morph",
            1,
        ),
        ("clip.bvh", &["--lbs"][..], "bvh", 1),
        ("cache.pc2", &["--lbs", "--smooth", "none"][..], "pc2", 3),
    ] {
        let s = run(out, extra);
        assert_eq!(s["kind"], kind, "{out}");
        assert_eq!(s["frames"], 12, "{out}");
        assert_eq!(s["fps"], 30.0, "{out}");
        assert_eq!(s["files"].as_array().expect("files").len(), files, "{out}");
        let size = std::fs::metadata(p(out)).expect("written").len();
        assert!(s["bytes"].as_u64().expect("bytes") >= size, "{out}");
    }
    let s = run("slow.glb", &["--lbs", "--fps", "12"]);
    assert_eq!(s["fps"], 12.0);
    assert!((s["duration_s"].as_f64().expect("duration") - 11.0 / 12.0).abs() < 1e-5);

    let err = phrit_fails(&[
        "animate",
        "--sequence",
        &p("demo.json"),
        "--out",
        &p("x.fbx"),
    ]);
    assert!(err.contains("unknown animation format"), "{err}");
    let err = phrit_fails(&[
        "animate",
        "--sequence",
        &p("demo.json"),
        "--out",
        &p("x.bvh"),
        "--mode",
        "morph",
    ]);
    assert!(err.contains("--mode morph is for glTF"), "{err}");
    let err = phrit_fails(&[
        "animate",
        "--sequence",
        &p("missing.json"),
        "--out",
        &p("y.glb"),
    ]);
    assert!(err.contains("missing.json"), "{err}");
    let err = phrit_fails(&[
        "animate",
        "--sequence",
        &p("demo.json"),
        "--out",
        &p("z.glb"),
        "--fps",
        "0",
    ]);
    assert!(err.contains("--fps"), "{err}");
    for f in ["x.fbx", "x.bvh", "y.glb", "z.glb"] {
        assert!(!dir.path().join(f).exists(), "{f} left behind");
    }
}

#[test]
fn animate_takes_both_hands_of_a_two_hand_clip() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = |n: &str| dir.path().join(n).display().to_string();
    let mut rec = synthetic_clip(2, 8).expect("bundled template");
    let left: Vec<motion::Frame> = rec.hands[0]
        .frames
        .iter()
        .map(|k| k.map(|q| glam::Vec3::new(-q.x - 0.25, q.y, q.z)))
        .collect();
    rec.hands
        .push(phrit::formats::Track::new(phrit::Hand::Left, left));
    phrit::formats::write(
        std::path::Path::new(&p("two.json")),
        &rec,
        phrit::formats::Format::Phrit,
    )
    .expect("written");
    let run = |out: &str, extra: &[&str]| -> serde_json::Value {
        let seq = p("two.json");
        let mut args = vec!["animate", "--sequence", &seq, "--lbs", "--json"];
        let o = p(out);
        args.extend(["--out", &o]);
        args.extend(extra);
        serde_json::from_str(&phrit_cmd(&args)).expect("JSON summary")
    };
    let s = run("both.glb", &[]);
    assert_eq!(s["hands"], serde_json::json!(["right", "left"]));
    assert_eq!(s["files"].as_array().expect("files").len(), 1);
    let (doc, _, _) = gltf::import(p("both.glb")).expect("readable glTF");
    assert_eq!((doc.skins().count(), doc.animations().count()), (2, 1));
    let s = run("both.bvh", &[]);
    assert_eq!(s["files"].as_array().expect("files").len(), 2);
    assert!(dir.path().join("both-left.bvh").exists());
    let s = run("one.glb", &["--hand", "left"]);
    assert_eq!(s["hands"], serde_json::json!(["left"]));
}
