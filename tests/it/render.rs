//! `phrit render`: a pose as a PNG that shows a hand (views and modes differ), clips as frame
//! folders, GIFs and MP4s (through ffmpeg) with one image per frame, and bad input refused
//! with a one-line error and no file left behind.

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use crate::common::{assert_fails, files};
use image::RgbImage;

fn phrit(args: &[&str], dir: &Path) -> Output {
    phrit_with_path(args, dir, None)
}

/// Runs phrit, with `PATH` replaced when `path` is given.
fn phrit_with_path(args: &[&str], dir: &Path, path: Option<&Path>) -> Output {
    let mut c = common::phrit_command();
    c.args(args).current_dir(dir);
    if let Some(p) = path {
        c.env("PATH", p);
    }
    c.output().expect("run phrit")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "phrit failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The studio's background as its window shows it (linear 0.035, 0.04, 0.05 × 255).
const BACKGROUND: [u8; 3] = [9, 10, 13];

fn load(path: &Path) -> RgbImage {
    image::open(path).expect("a PNG").to_rgb8()
}

/// The pixels that are not background.
fn covered(img: &RgbImage) -> Vec<[u8; 3]> {
    img.pixels()
        .map(|p| p.0)
        .filter(|p| *p != BACKGROUND)
        .collect()
}

/// How many pixels two images of one size differ in.
fn differing(a: &RgbImage, b: &RgbImage) -> usize {
    assert_eq!(a.dimensions(), b.dimensions());
    a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
}

fn has_ffmpeg() -> bool {
    ["ffmpeg", "ffprobe"].iter().all(|tool| {
        Command::new(tool)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

#[test]
fn a_pose_renders_a_hand_in_every_view_and_mode() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&phrit(
        &["template", "--preset", "ok", "--out", "ok.json"],
        d,
    ));
    let render = |name: &str, extra: &[&str]| -> RgbImage {
        let mut args = vec![
            "render",
            "--keypoints",
            "ok.json",
            "--out",
            name,
            "--size",
            "96x72",
        ];
        args.extend_from_slice(extra);
        ok(&phrit(&args, d));
        load(&d.join(name))
    };
    let plain = render("plain.png", &["--no-grid"]);
    assert_eq!(plain.dimensions(), (96, 72));
    // A hand: a good part of the image but not all of it, and skin-coloured (r > g > b).
    let hand = covered(&plain);
    let share = hand.len() as f32 / (96.0 * 72.0);
    assert!((0.05..0.6).contains(&share), "hand covers {share}");
    let mean = |k: usize| hand.iter().map(|p| p[k] as f32).sum::<f32>() / hand.len() as f32;
    assert!(
        mean(0) > mean(1) && mean(1) > mean(2),
        "not skin: {}",
        mean(0)
    );
    assert!(mean(0) > 60.0, "too dark: {}", mean(0));
    // The corners are the studio's background.
    assert_eq!(plain.get_pixel(0, 0).0, BACKGROUND);

    // The ground grid adds lines; views and modes change the picture.
    let grid = render("grid.png", &[]);
    assert!(differing(&plain, &grid) > 200);
    let views: Vec<RgbImage> = ["back", "palm", "side", "three-quarter"]
        .iter()
        .map(|v| render(&format!("{v}.png"), &["--no-grid", "--view", v]))
        .collect();
    assert!(
        differing(&views[3], &plain) == 0,
        "three-quarter is the default"
    );
    for i in 0..views.len() {
        for j in i + 1..views.len() {
            let n = differing(&views[i], &views[j]);
            assert!(n > 500, "views {i} and {j} differ in {n} pixels only");
        }
    }
    let parts = render("parts.png", &["--no-grid", "--mode", "parts"]);
    let normals = render("normals.png", &["--no-grid", "--mode", "normals"]);
    for (a, b) in [(&plain, &parts), (&plain, &normals), (&parts, &normals)] {
        assert!(differing(a, b) > 500);
    }
    // The part colours are many hues, not one skin colour.
    let mut hues: Vec<[u8; 3]> = covered(&parts).iter().map(|p| p.map(|c| c / 64)).collect();
    hues.sort();
    hues.dedup();
    assert!(hues.len() >= 6, "{} colour bins", hues.len());

    // A texture replaces the skin colour: a blue one makes a blue hand.
    RgbImage::from_pixel(8, 8, image::Rgb([20, 40, 230]))
        .save(d.join("blue.png"))
        .unwrap();
    let blue = render("blue-hand.png", &["--no-grid", "--texture", "blue.png"]);
    let hand = covered(&blue);
    let mean = |k: usize| hand.iter().map(|p| p[k] as f32).sum::<f32>() / hand.len() as f32;
    assert!(mean(2) > 2.0 * mean(0), "not blue: {} {}", mean(0), mean(2));

    // --camera takes the camera a --json summary printed (or the studio's session file, where
    // it sits under session.camera) and gives the same picture; another camera another one.
    let out = phrit(
        &[
            "render",
            "--keypoints",
            "ok.json",
            "--out",
            "j.png",
            "--size",
            "96x72",
            "--no-grid",
            "--json",
        ],
        d,
    );
    ok(&out);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let session = serde_json::json!({ "session": { "camera": summary["camera"] } });
    std::fs::write(d.join("session.json"), session.to_string()).unwrap();
    let same = render("same.png", &["--no-grid", "--camera", "session.json"]);
    assert_eq!(same, plain);
    let mut moved = summary["camera"].clone();
    moved["yaw"] = serde_json::json!(moved["yaw"].as_f64().unwrap() + 1.0);
    std::fs::write(d.join("moved.json"), moved.to_string()).unwrap();
    let other = render("moved.png", &["--no-grid", "--camera", "moved.json"]);
    assert!(differing(&other, &plain) > 500);
    std::fs::write(d.join("nocam.json"), r#"{"session": {}}"#).unwrap();
    assert_fails(
        &phrit(
            &[
                "render",
                "--keypoints",
                "ok.json",
                "--out",
                "x.png",
                "--camera",
                "nocam.json",
            ],
            d,
        ),
        "nocam.json: no camera",
    );

    // A one-frame "sequence" (a pose file: no fps, nothing to smooth) is one image.
    ok(&phrit(
        &[
            "render",
            "--sequence",
            "ok.json",
            "--out",
            "seq.png",
            "--size",
            "96x72",
            "--no-grid",
        ],
        d,
    ));
    assert_eq!(load(&d.join("seq.png")), plain);

    // The LBS baseline and presets render too; a left hand is the mirror image of the right.
    let right = render("right.png", &["--no-grid", "--lbs", "--view", "back"]);
    ok(&phrit(
        &[
            "render",
            "--preset",
            "ok",
            "--hand",
            "left",
            "--lbs",
            "--no-grid",
            "--view",
            "back",
            "--out",
            "left.png",
            "--size",
            "96x72",
        ],
        d,
    ));
    let left = load(&d.join("left.png"));
    // The lights are not symmetric, so compare where the hand is, not its shading.
    let mirrored = image::imageops::flip_horizontal(&left);
    let outline =
        |img: &RgbImage| -> Vec<bool> { img.pixels().map(|p| p.0 != BACKGROUND).collect() };
    let apart = outline(&right)
        .iter()
        .zip(outline(&mirrored))
        .filter(|(a, b)| **a != *b)
        .count();
    assert!(
        apart < 96 * 72 / 50,
        "the left hand is not the right one mirrored ({apart} pixels)"
    );
    assert!(differing(&right, &left) > 500);
}

#[test]
fn a_clip_renders_one_image_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&phrit(
        &["sequence", "demo", "--out", "clip.json", "--frames", "12"],
        d,
    ));
    let render = |out: &str, seq: &str, extra: &[&str]| {
        let mut args = vec!["render", "--sequence", seq, "--out", out];
        args.push("--template-resolution");
        if !extra.contains(&"--size") {
            args.extend_from_slice(&["--size", "32x24"]);
        }
        args.extend_from_slice(extra);
        phrit(&args, d)
    };
    // A folder of frames.
    ok(&render("frames/", "clip.json", &[]));
    let names = files(&d.join("frames"));
    let expect: Vec<String> = (0..12).map(|i| format!("frame_{i:05}.png")).collect();
    assert_eq!(names, expect);
    let first = load(&d.join("frames/frame_00000.png"));
    let last = load(&d.join("frames/frame_00011.png"));
    assert_eq!(first.dimensions(), (32, 24));
    assert!(differing(&first, &last) > 20, "the hand does not move");
    // Rendering a shorter clip into the same folder leaves exactly its frames.
    ok(&phrit(
        &["sequence", "demo", "--out", "short.json", "--frames", "5"],
        d,
    ));
    ok(&render("frames", "short.json", &[]));
    assert_eq!(files(&d.join("frames")), expect[..5]);

    // The clip is cleaned up first: its smoother changes the (noisy) frames shown.
    let big = ["--size", "96x72", "--no-grid"];
    ok(&render("offline/", "clip.json", &big));
    ok(&render(
        "raw/",
        "clip.json",
        &[&big[..], &["--smooth", "none"]].concat(),
    ));
    let frame = |dir: &str| load(&d.join(dir).join("frame_00006.png"));
    assert!(differing(&frame("offline"), &frame("raw")) > 100);

    // A GIF: one image per frame, at the clip's 30 fps (delays in hundredths of a second).
    let out = render("clip.gif", "clip.json", &["--json"]);
    ok(&out);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["frames"], 12);
    assert_eq!(summary["fps"], 30.0);
    assert_eq!(summary["kind"], "gif");
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts
        .read_info(std::fs::File::open(d.join("clip.gif")).unwrap())
        .unwrap();
    assert_eq!((dec.width(), dec.height()), (32, 24));
    let (mut frames, mut delay) = (0, 0u32);
    while let Some(f) = dec.read_next_frame().unwrap() {
        frames += 1;
        delay += f.delay as u32;
    }
    assert_eq!(frames, 12);
    assert_eq!(delay, 40, "12 frames at 30 fps last 0.4 s");
    // --fps overrides the clip's rate.
    ok(&render("slow.gif", "clip.json", &["--fps", "10"]));
    let dec = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(d.join("slow.gif")).unwrap())
        .unwrap();
    let delays: Vec<u16> = dec.into_iter().map(|f| f.unwrap().delay).collect();
    assert_eq!(delays, vec![10; 12]);

    // Both hands of a two-hand clip (the left one the right's mirror image, 20 cm over) are
    // shown, in one camera; --hand keeps one.
    let one: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("clip.json")).unwrap()).unwrap();
    let mirror = |f: &serde_json::Value| {
        let kp: Vec<Vec<f64>> = serde_json::from_value(f["keypoints"].clone()).unwrap();
        let kp: Vec<Vec<f64>> = kp.iter().map(|p| vec![0.2 - p[0], p[1], p[2]]).collect();
        serde_json::json!({ "keypoints": kp })
    };
    let frames = one["frames"].as_array().unwrap();
    let two = serde_json::json!({
        "fps": 30,
        "hands": { "right": frames, "left": frames.iter().map(mirror).collect::<Vec<_>>() },
    });
    std::fs::write(d.join("two.json"), two.to_string()).unwrap();
    let wide = ["--no-grid", "--size", "64x32"];
    ok(&render("both/", "two.json", &wide));
    ok(&render(
        "right/",
        "two.json",
        &[&wide[..], &["--hand", "right"]].concat(),
    ));
    // Runs of image columns with hand pixels in them: two hands side by side, or one.
    let runs = |path: &str| {
        let img = load(&d.join(path));
        let cols: Vec<bool> = (0..img.width())
            .map(|x| (0..img.height()).any(|y| img.get_pixel(x, y).0 != BACKGROUND))
            .collect();
        cols.windows(2).filter(|w| w[1] && !w[0]).count() + usize::from(cols[0])
    };
    assert_eq!(runs("both/frame_00000.png"), 2);
    assert_eq!(runs("right/frame_00000.png"), 1);

    // No temporary files are left beside the outputs.
    assert!(
        files(d).iter().all(|n| !n.starts_with(".phrit")),
        "{:?}",
        files(d)
    );
}

#[test]
fn mp4_goes_through_ffmpeg() {
    if !has_ffmpeg() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must test MP4 output: install ffmpeg (with ffprobe)"
        );
        eprintln!("skipping: ffmpeg or ffprobe is not on PATH");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&phrit(
        &["sequence", "demo", "--out", "clip.json", "--frames", "9"],
        d,
    ));
    ok(&phrit(
        &[
            "render",
            "--sequence",
            "clip.json",
            "--out",
            "clip.mp4",
            "--size",
            "48x32",
            "--template-resolution",
            "--fps",
            "15",
        ],
        d,
    ));
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=nb_read_frames,width,height,pix_fmt,r_frame_rate",
            "-of",
            "json",
            "clip.mp4",
        ])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(probe.status.success());
    let v: serde_json::Value = serde_json::from_slice(&probe.stdout).unwrap();
    let s = &v["streams"][0];
    assert_eq!(s["nb_read_frames"], "9", "{v}");
    assert_eq!(
        (s["width"].as_u64(), s["height"].as_u64()),
        (Some(48), Some(32))
    );
    assert_eq!(s["pix_fmt"], "yuv420p");
    assert_eq!(s["r_frame_rate"], "15/1");
    assert_eq!(files(d), ["clip.json", "clip.mp4"]);
}

#[test]
fn mp4_without_ffmpeg_says_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&phrit(&["template", "--out", "rest.json"], d));
    let empty = tempfile::tempdir().unwrap();
    let out = phrit_with_path(
        &[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "a.mp4",
            "--lbs",
        ],
        d,
        Some(empty.path()),
    );
    assert_fails(&out, "needs ffmpeg");
    assert_fails(&out, "apt install ffmpeg");
    assert_eq!(files(d), ["rest.json"]);

    // An ffmpeg that fails mid-way: its message comes through, and no file is left.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let fake = empty.path().join("ffmpeg");
        std::fs::write(
            &fake,
            "#!/bin/sh\n[ \"$1\" = -version ] && exit 0\necho 'encoder exploded' >&2\nexit 3\n",
        )
        .unwrap();
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
        let out = phrit_with_path(
            &[
                "render",
                "--keypoints",
                "rest.json",
                "--out",
                "a.mp4",
                "--lbs",
            ],
            d,
            Some(empty.path()),
        );
        assert_fails(&out, "encoder exploded");
        assert_eq!(files(d), ["rest.json"]);
    }
}

#[test]
fn bad_input_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&phrit(&["template", "--out", "rest.json"], d));
    ok(&phrit(
        &["sequence", "demo", "--out", "clip.json", "--frames", "4"],
        d,
    ));
    std::fs::write(d.join("junk.json"), b"{\"frames\": [1, 2").unwrap();
    std::fs::write(d.join("plainfile"), b"not a folder").unwrap();
    let before = files(d);
    let run = |args: &[&str]| phrit(args, d);
    assert_fails(
        &run(&["render", "--keypoints", "missing.json", "--out", "a.png"]),
        "missing.json",
    );
    assert_fails(
        &run(&["render", "--sequence", "missing.json", "--out", "a.gif"]),
        "missing.json",
    );
    assert_fails(
        &run(&["render", "--sequence", "junk.json", "--out", "a.gif"]),
        "junk.json",
    );
    assert_fails(
        &run(&["render", "--keypoints", "rest.json", "--out", "a.avi"]),
        "a.avi: unknown output .avi",
    );
    // A clip does not fit one PNG.
    assert_fails(
        &run(&[
            "render",
            "--sequence",
            "clip.json",
            "--out",
            "a.png",
            "--lbs",
        ]),
        "clip.json: 4 frames",
    );
    assert_fails(
        &run(&[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "a.mp4",
            "--size",
            "33x24",
        ]),
        "even width and height",
    );
    assert_fails(
        &run(&[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "a.png",
            "--texture",
            "missing.png",
        ]),
        "missing.png",
    );
    assert_fails(
        &run(&[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "a.png",
            "--texture",
            "rest.json",
        ]),
        "rest.json",
    );
    assert_fails(
        &run(&[
            "render",
            "--sequence",
            "clip.json",
            "--out",
            "a.gif",
            "--fps",
            "0",
        ]),
        "--fps",
    );
    assert_fails(
        &run(&[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "no/such/dir/a.png",
            "--lbs",
        ]),
        "no/such/dir/a.png",
    );
    assert_fails(
        &run(&[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "plainfile",
            "--lbs",
        ]),
        "plainfile: exists and is not a folder",
    );
    // Sizes are checked by the argument parser (its own, multi-line message).
    for size in ["0x10", "10", "64x0", "99999x64"] {
        let out = run(&[
            "render",
            "--keypoints",
            "rest.json",
            "--out",
            "a.png",
            "--size",
            size,
        ]);
        assert!(!out.status.success(), "--size {size} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(size) && err.contains("--size"), "{err}");
    }
    assert_eq!(files(d), before, "a failed render left files behind");
}
