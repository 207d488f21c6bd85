//! The `phrit` binary: commands, outputs, exit codes and one-line errors with no files left.

use crate::common;

use std::process::Output;

use crate::common::{assert_fails, files, phrit};

#[test]
fn template_skeleton_and_pose() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(
        phrit(&["template", "--out", "rest.json"], d)
            .status
            .success()
    );
    let out = phrit(&["skeleton", "--keypoints", "rest.json"], d);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let parts = v["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 16);
    assert_eq!(parts[0]["theta"].as_array().unwrap().len(), 17);
    assert_eq!(parts[1]["theta"].as_array().unwrap().len(), 4);
    assert_eq!(parts[3]["theta"].as_array().unwrap().len(), 2);
    assert_eq!(v["bone_lengths"].as_array().unwrap().len(), 20);

    for out_name in ["hand.glb", "hand.gltf", "hand.obj"] {
        let o = phrit(
            &[
                "pose",
                "--keypoints",
                "rest.json",
                "--out",
                out_name,
                "--skinned",
            ],
            d,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(
        files(d),
        ["hand.glb", "hand.gltf", "hand.mtl", "hand.obj", "rest.json"]
    );
    let (doc, _, _) = gltf::import(d.join("hand.glb")).unwrap();
    assert_eq!(doc.skins().next().unwrap().joints().count(), 21);

    // Left hands, presets and other orders/units.
    assert!(
        phrit(
            &[
                "template",
                "--out",
                "left.json",
                "--hand",
                "left",
                "--order",
                "mano",
                "--units",
                "mm"
            ],
            d
        )
        .status
        .success()
    );
    let text = std::fs::read_to_string(d.join("left.json")).unwrap();
    assert!(text.contains("\"order\": \"mano\"") && text.contains("\"hand\": \"left\""));
    assert!(
        phrit(
            &["pose", "--keypoints", "left.json", "--out", "left.glb"],
            d
        )
        .status
        .success()
    );
    assert!(
        phrit(
            &[
                "pose", "--preset", "fist", "--hand", "left", "--out", "fist.glb"
            ],
            d
        )
        .status
        .success()
    );
    // The baseline, and the bundled model deforming the template mesh itself.
    for extra in [&["--lbs"][..], &["--template-resolution"][..]] {
        let mut args = vec!["pose", "--preset", "pinch", "--out", "b.obj"];
        args.extend_from_slice(extra);
        let o = phrit(&args, d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let presets = phrit(&["presets"], d);
    assert!(String::from_utf8_lossy(&presets.stdout).contains("thumbs-up"));
}

#[test]
fn bad_input_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(
        phrit(&["template", "--out", "rest.json"], d)
            .status
            .success()
    );

    assert_fails(
        &phrit(&["pose", "--keypoints", "nope.json", "--out", "a.glb"], d),
        "nope.json: cannot read",
    );
    std::fs::write(d.join("bad.json"), "{\"keypoints\": [[0, 0, 0]]}").unwrap();
    assert_fails(
        &phrit(&["pose", "--keypoints", "bad.json", "--out", "a.glb"], d),
        "bad.json: expected 21 keypoints, found 1",
    );
    let rest = std::fs::read_to_string(d.join("rest.json")).unwrap();
    let lines: Vec<&str> = rest.lines().collect();
    // Make the index PIP coincide with the MCP: a zero-length bone.
    let mut broken = lines.clone();
    broken[11] = lines[10];
    std::fs::write(d.join("zero.json"), broken.join("\n")).unwrap();
    assert_fails(
        &phrit(&["skeleton", "--keypoints", "zero.json"], d),
        "zero length",
    );
    assert_fails(
        &phrit(&["pose", "--keypoints", "rest.json", "--out", "a.stl"], d),
        "unknown output format",
    );
    std::fs::write(d.join("tex.png"), "not a png").unwrap();
    assert_fails(
        &phrit(
            &[
                "pose",
                "--keypoints",
                "rest.json",
                "--out",
                "a.glb",
                "--texture",
                "tex.png",
            ],
            d,
        ),
        "tex.png: not a PNG or JPEG",
    );
    assert_fails(
        &phrit(&["pose", "--preset", "wave", "--out", "a.glb"], d),
        "unknown preset \"wave\"",
    );
    assert_fails(
        &phrit(
            &["pose", "--keypoints", "rest.json", "--out", "no/dir/a.glb"],
            d,
        ),
        "cannot write",
    );
    assert_fails(
        &phrit(
            &[
                "pose",
                "--keypoints",
                "rest.json",
                "--out",
                "a.glb",
                "--template",
                "rest.json",
            ],
            d,
        ),
        "rest.json: not a valid glTF",
    );
    assert_eq!(
        files(d),
        ["bad.json", "rest.json", "tex.png", "zero.json"],
        "no output left behind"
    );

    let usage = phrit(&["pose", "--out", "a.glb"], d);
    assert_eq!(usage.status.code(), Some(2), "usage errors exit 2");
}

#[test]
fn data_commands() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = phrit(
        &[
            "data",
            "synth",
            "--out",
            "ds",
            "--identities",
            "2",
            "--poses",
            "5",
            "--points",
            "3000",
            "--levels",
            "2",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let list = phrit(&["data", "list", "ds", "--json"], d);
    let v: serde_json::Value = serde_json::from_slice(&list.stdout).unwrap();
    let scans = v.as_array().unwrap();
    assert!(scans.len() >= 4);
    let id = scans[1]["id"].as_str().unwrap().to_string();
    let table = String::from_utf8_lossy(&phrit(&["data", "list", "ds"], d).stdout).into_owned();
    assert!(table.contains(&id) && table.contains("flexed"));

    let o = phrit(
        &[
            "data",
            "show",
            "ds",
            &id,
            "--out",
            "gt.glb",
            "--keypoints-out",
            "k.json",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(gltf::import(d.join("gt.glb")).is_ok());
    assert!(
        phrit(
            &["pose", "--keypoints", "k.json", "--lbs", "--out", "lbs.glb"],
            d
        )
        .status
        .success()
    );
    assert!(
        phrit(&["data", "export-scan", "ds", &id, "--out", "scan.ply"], d)
            .status
            .success()
    );
    let ply = phrit::data::ply::read(&d.join("scan.ply")).unwrap();
    assert_eq!(ply.positions.len(), 3000);
    assert!(ply.normals.is_some() && ply.labels.is_some());
    let stats = phrit(&["data", "stats", "--data", "ds", "--json"], d);
    let v: serde_json::Value = serde_json::from_slice(&stats.stdout).unwrap();
    for key in [
        "lbs_v2s_mm_flexed",
        "lbs_v2s_mm_all",
        "template_v2s_mm_canonical",
    ] {
        assert!(v.get(key).is_some(), "stats lack {key}");
    }
    assert!(
        phrit(
            &[
                "data", "render", "ds", &id, "--out", "cmp.png", "--size", "64"
            ],
            d
        )
        .status
        .success()
    );
    assert_eq!(image::open(d.join("cmp.png")).unwrap().width(), 3 * 64);
    // With a model: PHRIT, its error, the textured reconstruction and the canonical mesh.
    let o = phrit(
        &[
            "data",
            "render",
            "ds",
            &id,
            "--out",
            "phrit.png",
            "--size",
            "64",
            "--model",
            "bundled",
            "--resolution",
            "32",
            "--fit-steps",
            "2",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("PHRIT"));
    let img = image::open(d.join("phrit.png")).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (7 * 64, 2 * 64));
    // The textured panel (6th) shows the checker's saturated colours.
    let saturated = img
        .enumerate_pixels()
        .filter(|(x, _, _)| (5 * 64..6 * 64).contains(x))
        .filter(|(_, _, p)| {
            let (hi, lo) = (p.0.iter().max().unwrap(), p.0.iter().min().unwrap());
            hi - lo > 80
        })
        .count();
    assert!(saturated > 100, "only {saturated} textured pixels");
    std::fs::write(d.join("bad.png"), b"not an image").unwrap();
    assert_fails(
        &phrit(
            &[
                "data",
                "render",
                "ds",
                &id,
                "--out",
                "x.png",
                "--model",
                "bundled",
                "--texture",
                "bad.png",
            ],
            d,
        ),
        "bad.png: not a readable image",
    );
    assert!(!d.join("x.png").exists());

    assert_fails(
        &phrit(&["data", "show", "ds", "nope", "--out", "x.glb"], d),
        "no scan \"nope\"",
    );
    assert_fails(
        &phrit(&["data", "list", "missing"], d),
        "dataset.json: cannot read",
    );
    assert!(!d.join("x.glb").exists());
}

#[test]
fn pose_with_a_trained_model() {
    use phrit::data::synth::{SynthConfig, Synthesizer};
    use phrit::model::{PhritConfig, RefNetConfig};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let set = Synthesizer::new(
        SynthConfig {
            identities: 2,
            poses: 3,
            points: 2000,
            levels: 1,
            ..Default::default()
        },
        phrit::Template::bundled().unwrap(),
    )
    .unwrap();
    let mut cfg = phrit::train::TrainConfig::new(2, 2);
    let model = PhritConfig::new(RefNetConfig::new().with_width(32).with_hidden(3), 2)
        .with_deform_width(8)
        .with_deform_stages(1);
    cfg.model = serde_json::to_value(&model).unwrap();
    cfg.batch_scans = 1;
    cfg.sizes.points = 64;
    cfg.sizes.registration = 16;
    cfg.sizes.domain = 64;
    cfg.warmup_steps = 80;
    phrit::train::train(&set, &d.join("m"), &cfg, false, None, &mut |_, _| {}).unwrap();

    let o = phrit(
        &[
            "pose",
            "--preset",
            "fist",
            "--model",
            "m",
            "--resolution",
            "40",
            "--out",
            "fist.glb",
            "--skinned",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (doc, _, _) = gltf::import(d.join("fist.glb")).unwrap();
    assert!(doc.skins().next().is_some());
    let o = phrit(
        &[
            "pose",
            "--preset",
            "fist",
            "--model",
            "m",
            "--resolution",
            "40",
            "--identity",
            "1",
            "--hand",
            "left",
            "--out",
            "left.obj",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_fails(
        &phrit(
            &[
                "pose",
                "--preset",
                "fist",
                "--model",
                "m",
                "--identity",
                "7",
                "--out",
                "x.glb",
            ],
            d,
        ),
        "has 2 training identities",
    );
    std::fs::write(d.join("code.json"), "[1, 2, 3]").unwrap();
    assert_fails(
        &phrit(
            &[
                "pose",
                "--preset",
                "fist",
                "--model",
                "m",
                "--shape-code",
                "code.json",
                "--out",
                "x.glb",
            ],
            d,
        ),
        "expected 128 finite numbers, found 3",
    );
    assert_fails(
        &phrit(
            &[
                "pose", "--preset", "fist", "--model", "nope", "--out", "x.glb",
            ],
            d,
        ),
        "config.json",
    );
    assert!(!d.join("x.glb").exists());

    // Textured through the dense correspondence.
    std::fs::write(d.join("tex.png"), {
        let img = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 150, 120]));
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
        bytes
    })
    .unwrap();
    let o = phrit(
        &[
            "pose",
            "--preset",
            "ok",
            "--model",
            "m",
            "--resolution",
            "40",
            "--texture",
            "tex.png",
            "--out",
            "tex.glb",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (doc, _, images) = gltf::import(d.join("tex.glb")).unwrap();
    assert_eq!(images.len(), 1);
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert!(prim.get(&gltf::Semantic::TexCoords(0)).is_some());

    // Evaluation on a small synthetic set.
    let o = phrit(
        &[
            "data",
            "synth",
            "--out",
            "ds",
            "--identities",
            "2",
            "--poses",
            "8",
            "--points",
            "3000",
            "--levels",
            "1",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = phrit(
        &[
            "eval",
            "--model",
            "m",
            "--data",
            "ds",
            "--resolution",
            "32",
            "--fit-steps",
            "3",
            "--json",
        ],
        d,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for setting in ["skeleton_only", "fitted_shape"] {
        for method in ["phrit", "lbs"] {
            let s = &v[setting][method];
            for key in [
                "iou",
                "chamfer_l1_mm",
                "normal_consistency",
                "v2v_recon_to_scan_mm",
                "v2s_recon_to_scan_mm",
                "v2v_scan_to_recon_mm",
                "v2s_scan_to_recon_mm",
            ] {
                assert!(
                    s[key].as_f64().is_some_and(f64::is_finite),
                    "{setting}.{method}.{key}: {}",
                    s[key]
                );
            }
        }
    }
    // The baseline is a decent hand: high IoU, millimetre-scale distances.
    let lbs = &v["skeleton_only"]["lbs"];
    assert!(lbs["iou"].as_f64().unwrap() > 0.7, "{lbs}");
    assert!(lbs["v2s_scan_to_recon_mm"].as_f64().unwrap() < 5.0, "{lbs}");
    assert_fails(
        &phrit(
            &["eval", "--model", "m", "--data", "ds", "--split", "val"],
            d,
        ),
        "unknown split",
    );
    // Without --model (or with `--model bundled`), eval scores the bundled model, as every other
    // command that takes --model does.
    for model in [None, Some("bundled")] {
        let mut args = vec![
            "eval",
            "--data",
            "ds",
            "--resolution",
            "32",
            "--fit-steps",
            "1",
        ];
        args.extend(["--max-scans", "1", "--json"]);
        if let Some(m) = model {
            args.extend(["--model", m]);
        }
        let o = phrit(&args, d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let iou = v["skeleton_only"]["phrit"]["iou"].as_f64().unwrap();
        assert!(iou > 0.7, "bundled model IoU {iou}");
    }
}

#[test]
fn pose_on_the_gpu_matches_the_cpu_engine() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |extra: &[&str], out: &str| {
        let mut args = vec![
            "pose",
            "--preset",
            "pinch",
            "--resolution",
            "48",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        let o = common::phrit_command()
            .args(&args)
            .current_dir(d)
            .env("XDG_CACHE_HOME", d.join("cache"))
            // No desktop session: stderr must still hold only phrit's own words.
            .env_remove("XDG_RUNTIME_DIR")
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    run(&[], "cpu.obj");
    let log = run(&["--gpu"], "gpu.obj");
    let read = |name: &str| -> Vec<[f32; 3]> {
        std::fs::read_to_string(d.join(name))
            .unwrap()
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .map(|l| {
                let v: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
            .collect()
    };
    let (cpu, gpu) = (read("cpu.obj"), read("gpu.obj"));
    assert_eq!(cpu.len(), gpu.len());
    let worst = cpu
        .iter()
        .zip(&gpu)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "GPU and CPU differ by {worst} m");
    // Either the GPU ran (and said on which adapter), or the fallback said why not.
    assert!(
        log.contains("GPU engine:") || log.contains("no GPU adapter"),
        "{log}"
    );
    if std::env::var_os("CI").is_some() {
        assert!(log.contains("GPU engine:"), "CI installs lavapipe: {log}");
    }
    assert!(
        log.lines()
            .all(|l| l.starts_with("GPU engine:") || l.contains("no GPU adapter")),
        "stderr holds someone else's words: {log:?}"
    );
}

#[test]
fn keypoints_in_other_formats() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ok = |o: Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    ok(phrit(&["template", "--out", "rest.json"], d));
    // `phrit formats` lists every reader, with its order and units.
    let o = ok(phrit(&["formats", "--json"], d));
    let list: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    for name in [
        "phrit",
        "mediapipe",
        "openpose",
        "freihand",
        "ho3d",
        "interhand",
        "dexycb",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    // Out to MediaPipe's layout and back: the same keypoints.
    ok(phrit(
        &[
            "convert",
            "rest.json",
            "--out",
            "mp.json",
            "--to",
            "mediapipe",
        ],
        d,
    ));
    let mp = std::fs::read_to_string(d.join("mp.json")).unwrap();
    assert!(
        mp.contains("worldLandmarks") || mp.contains("hand_world_landmarks"),
        "{mp}"
    );
    ok(phrit(&["convert", "mp.json", "--out", "back.json"], d));
    let keypoints = |name: &str| -> Vec<f64> {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap();
        v["keypoints"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    };
    let (a, b) = (keypoints("rest.json"), keypoints("back.json"));
    assert_eq!(a.len(), 63);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "round trip off by {worst} m");
    // Every command that takes --keypoints reads the other format directly.
    ok(phrit(
        &["pose", "--keypoints", "mp.json", "--out", "a.obj", "--lbs"],
        d,
    ));
    ok(phrit(
        &[
            "skeleton",
            "--keypoints",
            "mp.json",
            "--format",
            "mediapipe",
        ],
        d,
    ));
    // A two-hand file: the hand must be chosen, and then it is that hand.
    let rest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("rest.json")).unwrap()).unwrap();
    let right = rest["keypoints"].clone();
    let left: Vec<Vec<f64>> = right
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let p: Vec<f64> = p
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            vec![-p[0] - 0.3, p[1], p[2]]
        })
        .collect();
    let two = serde_json::json!({"fps": 30, "hands": {
        "right": [{"keypoints": right}], "left": [{"keypoints": left}]}});
    std::fs::write(d.join("two.json"), two.to_string()).unwrap();
    assert_fails(
        &phrit(&["skeleton", "--keypoints", "two.json"], d),
        "both hands",
    );
    // `phrit pose` writes both hands into one file unless --hand picks one.
    ok(phrit(
        &[
            "pose",
            "--keypoints",
            "two.json",
            "--out",
            "both.glb",
            "--lbs",
            "--skinned",
        ],
        d,
    ));
    let (doc, _, _) = gltf::import(d.join("both.glb")).unwrap();
    let names: Vec<String> = doc
        .meshes()
        .map(|m| m.name().unwrap_or("").to_string())
        .collect();
    assert_eq!(names, ["right hand", "left hand"]);
    assert_eq!(doc.skins().count(), 2);
    ok(phrit(
        &[
            "pose",
            "--keypoints",
            "two.json",
            "--out",
            "both.obj",
            "--lbs",
        ],
        d,
    ));
    let obj = std::fs::read_to_string(d.join("both.obj")).unwrap();
    assert_eq!(obj.lines().filter(|l| l.starts_with("g ")).count(), 2);
    let (models, _) = tobj::load_obj(d.join("both.obj"), &tobj::LoadOptions::default()).unwrap();
    assert_eq!(models.len(), 2);
    assert_eq!(
        models[0].mesh.positions.len(),
        models[1].mesh.positions.len()
    );
    ok(phrit(
        &[
            "pose",
            "--keypoints",
            "two.json",
            "--hand",
            "left",
            "--out",
            "left.glb",
            "--lbs",
        ],
        d,
    ));
    let (doc, _, _) = gltf::import(d.join("left.glb")).unwrap();
    assert_eq!(doc.meshes().count(), 1);
    let o = ok(phrit(
        &["skeleton", "--keypoints", "two.json", "--hand", "left"],
        d,
    ));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["hand"], "left");
    // Joint angles out, for retargeting: per bone in the JSON, per frame in the CSV.
    let o = ok(phrit(
        &[
            "skeleton",
            "--keypoints",
            "two.json",
            "--hand",
            "left",
            "--angles",
        ],
        d,
    ));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let joints = s["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 20);
    assert!(s["joint_convention"].as_str().unwrap().contains("parent"));
    ok(phrit(
        &[
            "convert",
            "two.json",
            "--out",
            "angles.csv",
            "--to",
            "angles-csv",
        ],
        d,
    ));
    let csv = std::fs::read_to_string(d.join("angles.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(
        rows[0].starts_with("frame,t,hand,bone,joint,flexion"),
        "{csv}"
    );
    assert_eq!(rows.len(), 1 + 2 * 20, "one row per hand and bone");
    // A finger bone (the palmar bones' angles are zero by definition) agrees in both.
    let bone = joints[6]["bone"].as_str().unwrap();
    let row = rows
        .iter()
        .find(|r| r.contains(",left,") && r.split(',').nth(3) == Some(bone))
        .unwrap();
    let flexion: f64 = row.split(',').nth(5).unwrap().parse().unwrap();
    let want = joints[6]["flexion"].as_f64().unwrap();
    assert!(
        want.abs() > 1e-3 && (flexion - want).abs() < 1e-5,
        "{flexion} vs {want}"
    );
    // Bad requests say what is wrong.
    assert_fails(
        &phrit(
            &[
                "convert",
                "rest.json",
                "--out",
                "x.json",
                "--to",
                "freihand",
            ],
            d,
        ),
        "writes only",
    );
    assert_fails(
        &phrit(&["skeleton", "--keypoints", "rest.json", "--frame", "3"], d),
        "--frame 3",
    );
}

#[test]
fn a_closed_stdout_ends_quietly() {
    // The reader goes away before phrit prints (as `phrit formats | head -0` would).
    let dir = tempfile::tempdir().unwrap();
    for args in [&["formats"][..], &["presets"], &["--help"]] {
        let mut child = common::phrit_command()
            .args(args)
            .current_dir(dir.path())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("run phrit");
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            out.status.success() || out.status.code() == Some(141),
            "{args:?}: {:?} {err}",
            out.status
        );
    }
}
