//! The studio's GUI-free core on the bundled model (poser levels of detail, left hands, the LBS
//! fallback, the shape space), and, where Xvfb is installed, the real window: start, screenshot,
//! exit.

use phrit::skeleton::kinematics::NamedPose;
use phrit::studio::{Poser, ShapeSpace};
use phrit::{Hand, Template};

#[test]
fn poser_poses_both_levels_of_detail_and_both_hands() {
    let t = Template::bundled().unwrap();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let space = ShapeSpace::from_codes(&model.weights.codes, 10);
    assert_eq!(space.directions.len(), 10);
    let gamma = space.code(&[1.0, -1.0], None);
    let poser = Poser::new(t.clone(), Some(model)).unwrap();
    let (full, drag) = poser.vertex_counts().unwrap();
    assert!(full > 3 * drag, "{full} vs {drag}");
    let kp = NamedPose::Fist.keypoints(&t.rest);
    let right = poser.pose(&kp, Hand::Right, Some(&gamma), false).unwrap();
    let coarse = poser.pose(&kp, Hand::Right, Some(&gamma), true).unwrap();
    assert!(coarse.coarse && !right.coarse);
    assert!(right.mesh.positions.len() > coarse.mesh.positions.len());
    for m in [&right.mesh, &coarse.mesh] {
        assert!(m.positions.iter().all(|p| p.is_finite()));
        assert_eq!(m.positions.len(), m.uvs.len());
    }
    // The left hand is the mirror image.
    let mirrored = kp.map(|p| Hand::Left.mirror_point(p));
    let left = poser
        .pose(&mirrored, Hand::Left, Some(&gamma), false)
        .unwrap();
    for (a, b) in left.mesh.positions.iter().zip(&right.mesh.positions) {
        assert!((Hand::Left.mirror_point(*a) - *b).length() < 1e-5);
    }
    // No shape code: the LBS baseline on the template.
    let lbs = poser.pose(&kp, Hand::Right, None, false).unwrap();
    assert_eq!(lbs.mesh.positions.len(), t.render.positions.len());
    // A degenerate skeleton is an error, not a panic.
    let mut bad = kp;
    bad[5] = bad[0];
    assert!(poser.pose(&bad, Hand::Right, Some(&gamma), false).is_err());
}

/// Whether `xvfb-run` is installed (CI must have it; elsewhere the window tests are skipped).
fn xvfb_available() -> bool {
    let have = std::process::Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install xvfb (see .ci/run)"
        );
        eprintln!("skipped: xvfb-run is not installed");
    }
    have
}

#[test]
fn studio_window_starts_screenshots_and_exits() {
    if !xvfb_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("studio.png");
    let xdg = dir.path().join("xdg");
    std::fs::create_dir(&xdg).unwrap();
    let out = std::process::Command::new("timeout")
        .arg("300")
        .args(["xvfb-run", "-a", "-s", "-screen 0 1024x700x24"])
        .arg(env!("CARGO_BIN_EXE_phrit"))
        .args(["studio", "--preset", "peace", "--screenshot"])
        .arg(&shot)
        .arg("--exit-after-screenshot")
        .env("XDG_RUNTIME_DIR", &xdg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (1024, 700));
    // The viewport (centre) shows a lit, skin-coloured hand.
    let skin = img
        .enumerate_pixels()
        .filter(|(x, y, _)| (300..700).contains(x) && (150..550).contains(y))
        .filter(|(_, _, p)| p[0] > p[1] && p[1] > p[2] && p[0] > 90 && p[0] - p[2] > 30)
        .count();
    assert!(skin > 2000, "only {skin} skin-coloured pixels");
}

#[test]
fn studio_fits_a_scan_and_shows_the_error_heat_map() {
    if !xvfb_available() {
        return;
    }
    use rand::SeedableRng;
    let t = phrit::Template::bundled().unwrap();
    let skel = phrit::skeleton::kinematics::NamedPose::Relaxed
        .skeleton(&t.rest)
        .unwrap();
    let scan = phrit::mesh::geometry_view(
        &t,
        &phrit::lbs::pose_geometry(&t, &skel),
        phrit::Hand::Right,
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let zeros = vec![0u8; scan.positions.len()];
    let (points, normals, labels) =
        phrit::data::synth::sample_surface(&scan, &zeros, 6000, &mut rng);
    let dir = tempfile::tempdir().unwrap();
    let scan_path = dir.path().join("scan.ply");
    std::fs::write(
        &scan_path,
        phrit::data::ply::encode_points(&points, &normals, &labels),
    )
    .unwrap();
    let shot = dir.path().join("fit.png");
    let xdg = dir.path().join("xdg");
    std::fs::create_dir(&xdg).unwrap();
    let out = std::process::Command::new("timeout")
        .arg("300")
        .args(["xvfb-run", "-a", "-s", "-screen 0 1024x700x24"])
        .arg(env!("CARGO_BIN_EXE_phrit"))
        .args(["studio", "--lbs", "--fit"])
        .arg(&scan_path)
        .arg("--screenshot")
        .arg(&shot)
        .arg("--exit-after-screenshot")
        .env("XDG_RUNTIME_DIR", &xdg)
        .env("XDG_STATE_HOME", dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    // After the fit the hand is drawn as a heat map: blue where it lies on the scan.
    let blue = img
        .enumerate_pixels()
        .filter(|(x, y, _)| (300..760).contains(x) && (100..600).contains(y))
        .filter(|(_, _, p)| p[2] as i32 > p[0] as i32 + 40)
        .count();
    assert!(blue > 2000, "only {blue} heat-map-blue pixels");
}

#[test]
fn a_crashed_studio_session_is_restored() {
    use std::os::unix::process::CommandExt;
    if !xvfb_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let xdg = dir.path().join("xdg");
    std::fs::create_dir(&xdg).unwrap();
    let state = dir.path().join("state");
    let autosave = state.join("phrit").join("studio-session.json");
    let studio = |args: &[&str]| {
        let mut c = std::process::Command::new("xvfb-run");
        c.args(["-a", "-s", "-screen 0 1024x700x24"])
            .arg(env!("CARGO_BIN_EXE_phrit"))
            .arg("studio")
            .args(args)
            .env("XDG_RUNTIME_DIR", &xdg)
            .env("XDG_STATE_HOME", &state)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        c
    };
    // Start on the fist preset, wait for the autosave, then kill everything (a crash).
    let mut child = studio(&["--preset", "fist"])
        .process_group(0)
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !autosave.exists() && start.elapsed().as_secs() < 240 {
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    // SIGKILL the whole group (xvfb-run, Xvfb and the studio).
    let _ = std::process::Command::new("kill")
        .args(["-KILL", "--", &format!("-{}", child.id())])
        .status();
    let _ = child.kill();
    let _ = child.wait();
    assert!(autosave.exists(), "the studio never autosaved");
    // Restart without a pose: it must come back on the fist, and keep it on a clean exit.
    let shot = dir.path().join("restored.png");
    let status = studio(&[
        "--screenshot",
        shot.to_str().unwrap(),
        "--exit-after-screenshot",
    ])
    .status()
    .unwrap();
    assert!(status.success());
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&autosave).unwrap()).unwrap();
    let t = phrit::Template::bundled().unwrap();
    let fist = phrit::skeleton::kinematics::NamedPose::Fist.keypoints(&t.rest);
    let kp = saved["session"]["keypoints"].as_array().unwrap();
    for (i, p) in kp.iter().enumerate() {
        let p: Vec<f32> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect();
        let d = glam::Vec3::new(p[0], p[1], p[2]).distance(fist[i]);
        assert!(d < 1e-5, "keypoint {i} is not the fist's after the restart");
    }
}

#[test]
fn the_poser_can_run_on_the_gpu_with_the_same_result() {
    let t = Template::bundled().unwrap();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let gamma = model.gamma(None).unwrap();
    let mut poser = Poser::new(t.clone(), Some(model)).unwrap();
    let kp = NamedPose::Peace.keypoints(&t.rest);
    let cpu = poser.pose(&kp, Hand::Right, Some(&gamma), true).unwrap();
    match poser.set_gpu(true) {
        Ok(adapter) => {
            assert!(adapter.is_some());
            assert!(poser.gpu_on());
            let gpu = poser.pose(&kp, Hand::Right, Some(&gamma), true).unwrap();
            let worst = cpu
                .mesh
                .positions
                .iter()
                .zip(&gpu.mesh.positions)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "GPU and CPU differ by {worst} m");
            assert_eq!(poser.set_gpu(false), Ok(None));
            assert!(!poser.gpu_on());
        }
        Err(e) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI installs lavapipe, so the GPU path must start: {e}"
            );
            assert!(!poser.gpu_on());
        }
    }
}
