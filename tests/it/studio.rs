//! The studio's GUI-free core on the bundled model (poser levels of detail, left hands, the LBS
//! fallback, the shape space), and, where Xvfb is installed, the real window: start, screenshot,
//! exit.

use crate::common;

use phrit::skeleton::kinematics::NamedPose;
use phrit::studio::{Mode, Poser, ShapeSpace};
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
    let right = poser
        .pose(&kp, Hand::Right, Mode::Phrit, &gamma, false)
        .unwrap();
    let coarse = poser
        .pose(&kp, Hand::Right, Mode::Phrit, &gamma, true)
        .unwrap();
    assert!(coarse.coarse && !right.coarse);
    assert!(right.mesh.positions.len() > coarse.mesh.positions.len());
    for m in [&right.mesh, &coarse.mesh] {
        assert!(m.positions.iter().all(|p| p.is_finite()));
        assert_eq!(m.positions.len(), m.uvs.len());
    }
    // The left hand is the mirror image.
    let mirrored = kp.map(|p| Hand::Left.mirror_point(p));
    let left = poser
        .pose(&mirrored, Hand::Left, Mode::Phrit, &gamma, false)
        .unwrap();
    for (a, b) in left.mesh.positions.iter().zip(&right.mesh.positions) {
        assert!((Hand::Left.mirror_point(*a) - *b).length() < 1e-5);
    }
    // The LBS baseline on the template (γ unused).
    let lbs = poser
        .pose(&kp, Hand::Right, Mode::Lbs, &gamma, false)
        .unwrap();
    assert_eq!(lbs.mesh.positions.len(), t.render.positions.len());
    // A degenerate skeleton is an error, not a panic.
    let mut bad = kp;
    bad[5] = bad[0];
    assert!(
        poser
            .pose(&bad, Hand::Right, Mode::Phrit, &gamma, false)
            .is_err()
    );
}

/// Whether the commands `tools` are installed: CI must have them (see .ci/run); elsewhere the
/// window tests are skipped.
fn installed(tools: &[&str]) -> bool {
    let script = tools
        .iter()
        .map(|t| format!("command -v {t}"))
        .collect::<Vec<_>>()
        .join(" && ");
    let have = std::process::Command::new("sh")
        .args(["-c", &script])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install {tools:?} (see .ci/run)"
        );
        eprintln!("skipped: one of {tools:?} is not installed");
    }
    have
}

/// Whether `xvfb-run` is installed.
/// A scratch folder for one studio run: `xdg` for its `XDG_RUNTIME_DIR`, `state` for its
/// `XDG_STATE_HOME`, and where the session autosave lands there.
struct Scratch {
    dir: tempfile::TempDir,
    xdg: std::path::PathBuf,
    state: std::path::PathBuf,
    autosave: std::path::PathBuf,
}

fn scratch() -> Scratch {
    let dir = tempfile::tempdir().unwrap();
    let xdg = dir.path().join("xdg");
    std::fs::create_dir(&xdg).unwrap();
    let state = dir.path().join("state");
    let autosave = state.join("phrit").join("studio-session.json");
    Scratch {
        dir,
        xdg,
        state,
        autosave,
    }
}

fn xvfb_available() -> bool {
    installed(&["xvfb-run"])
}

#[test]
fn studio_window_starts_screenshots_and_exits() {
    if !xvfb_available() {
        return;
    }
    let Scratch { dir, xdg, .. } = scratch();
    let shot = dir.path().join("studio.png");
    let out = std::process::Command::new("timeout")
        .arg("300")
        .args(["xvfb-run", "-a", "-s", "-screen 0 1024x700x24"])
        .arg(common::PHRIT)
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
    let Scratch { dir, xdg, .. } = scratch();
    let scan_path = dir.path().join("scan.ply");
    std::fs::write(
        &scan_path,
        phrit::data::ply::encode_points(&points, &normals, &labels),
    )
    .unwrap();
    let shot = dir.path().join("fit.png");
    let out = std::process::Command::new("timeout")
        .arg("300")
        .args(["xvfb-run", "-a", "-s", "-screen 0 1024x700x24"])
        .arg(common::PHRIT)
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
    let Scratch {
        dir,
        xdg,
        state,
        autosave,
    } = scratch();
    let studio = |args: &[&str]| {
        let mut c = std::process::Command::new("xvfb-run");
        c.args(["-a", "-s", "-screen 0 1024x700x24"])
            .arg(common::PHRIT)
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
#[cfg(feature = "gpu")]
fn the_poser_can_run_on_the_gpu_with_the_same_result() {
    let t = Template::bundled().unwrap();
    let model = phrit::engine::LoadedModel::bundled().unwrap();
    let gamma = model.gamma(None).unwrap();
    let mut poser = Poser::new(t.clone(), Some(model)).unwrap();
    let kp = NamedPose::Peace.keypoints(&t.rest);
    let cpu = poser
        .pose(&kp, Hand::Right, Mode::Phrit, &gamma, true)
        .unwrap();
    match poser.set_gpu(true) {
        Ok(adapter) => {
            assert!(adapter.is_some());
            assert!(poser.gpu_on());
            let gpu = poser
                .pose(&kp, Hand::Right, Mode::Phrit, &gamma, true)
                .unwrap();
            let worst = cpu
                .mesh
                .positions
                .iter()
                .zip(&gpu.mesh.positions)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "GPU and CPU differ by {worst} m");
            assert!(matches!(poser.set_gpu(false), Ok(None)));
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

/// Polls `f` every 100 ms for up to `secs` seconds.
fn wait_for<T>(secs: u64, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let start = std::time::Instant::now();
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if start.elapsed().as_secs() >= secs {
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

fn read_json(path: &std::path::Path) -> Option<serde_json::Value> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

fn keypoints_of(autosave: &serde_json::Value) -> Option<Vec<glam::Vec3>> {
    autosave["session"]["keypoints"]
        .as_array()?
        .iter()
        .map(|p| {
            let c = p.as_array()?;
            Some(glam::Vec3::new(
                c.first()?.as_f64()? as f32,
                c.get(1)?.as_f64()? as f32,
                c.get(2)?.as_f64()? as f32,
            ))
        })
        .collect()
}

fn handle_of(probe: &serde_json::Value, k: usize) -> Option<glam::Vec2> {
    let h = probe["handles"].get(k)?.as_array()?;
    Some(glam::Vec2::new(
        h.first()?.as_f64()? as f32,
        h.get(1)?.as_f64()? as f32,
    ))
}

/// The X server, studio and their cleanup for the mouse test.
struct Display {
    xvfb: std::process::Child,
    studio: Option<std::process::Child>,
    name: String,
}

impl Drop for Display {
    fn drop(&mut self) {
        if let Some(s) = &mut self.studio {
            let _ = s.kill();
            let _ = s.wait();
        }
        let _ = self.xvfb.kill();
        let _ = self.xvfb.wait();
    }
}

impl Display {
    fn xdotool(&self, args: &[String]) {
        let out = std::process::Command::new("xdotool")
            .args(args)
            .env("DISPLAY", &self.name)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "xdotool {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// Presses the left button at `from`, moves to `to` in steps, releases.
    fn drag(&self, window: &str, from: glam::Vec2, to: glam::Vec2) {
        let at = |p: glam::Vec2| {
            vec![
                "mousemove".into(),
                "--window".into(),
                window.to_string(),
                format!("{}", p.x.round()),
                format!("{}", p.y.round()),
            ]
        };
        let pause = || std::thread::sleep(std::time::Duration::from_millis(150));
        self.xdotool(&at(from));
        pause();
        self.xdotool(&["mousedown".into(), "1".into()]);
        pause();
        for i in 1..=12 {
            self.xdotool(&at(from.lerp(to, i as f32 / 12.0)));
            pause();
        }
        pause();
        self.xdotool(&["mouseup".into(), "1".into()]);
    }
}

/// Drives the studio window with real X input events (xdotool on Xvfb): a fingertip drag poses
/// the finger by IK and leaves the rest of the hand alone, a drag on empty space orbits the
/// camera, and Ctrl+Z undoes the pose edit; every step is read back from the autosave.
#[test]
fn mouse_drags_in_the_window_pose_the_hand() {
    use std::io::BufRead;
    if !installed(&["xdotool", "Xvfb"]) {
        return;
    }
    let Scratch {
        dir,
        xdg,
        state,
        autosave,
    } = scratch();
    let probe = dir.path().join("probe.json");
    // Xvfb picks a free display and prints its number.
    let mut xvfb = std::process::Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1024x700x24",
            "-nolisten",
            "tcp",
        ])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(xvfb.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let mut display = Display {
        xvfb,
        studio: None,
        name: format!(":{}", line.trim()),
    };
    assert!(display.name.len() > 1, "Xvfb printed no display");
    display.studio = Some(
        common::phrit_command()
            .args(["studio", "--lbs"])
            .env("DISPLAY", &display.name)
            .env_remove("WAYLAND_DISPLAY")
            .env("XDG_RUNTIME_DIR", &xdg)
            .env("XDG_STATE_HOME", &state)
            .env("PHRIT_STUDIO_PROBE", &probe)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    // The window is up, the hand drawn and the first autosave written.
    let ready = wait_for(240, || {
        let p = read_json(&probe)?;
        (p["mesh_ready"].as_bool()? && autosave.exists()).then_some(p)
    })
    .expect("the studio never showed the hand");
    let before = wait_for(30, || keypoints_of(&read_json(&autosave)?)).unwrap();
    let window = wait_for(30, || {
        let out = std::process::Command::new("xdotool")
            .args(["search", "--name", "PHRIT Studio"])
            .env("DISPLAY", &display.name)
            .output()
            .ok()?;
        let id = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()?
            .trim()
            .to_string();
        (!id.is_empty()).then_some(id)
    })
    .expect("no studio window");

    // 1. Drag the index fingertip (keypoint 8) 40 px towards the wrist: IK curls the finger.
    let tip = handle_of(&ready, 8).unwrap();
    let wrist = handle_of(&ready, 0).unwrap();
    let dir_px = (wrist - tip).normalize();
    let goal = tip + dir_px * 40.0;
    display.drag(&window, tip, goal);
    let after = wait_for(30, || {
        let kp = keypoints_of(&read_json(&autosave)?)?;
        (kp[8].distance(before[8]) > 1e-3).then_some(kp)
    })
    .expect("dragging the fingertip did not move it");
    for k in (0..=4).chain(9..=20) {
        assert!(
            after[k].distance(before[k]) < 1e-6,
            "keypoint {k} moved when only the index finger was dragged"
        );
    }
    let bone = |kp: &[glam::Vec3], a: usize, b: usize| kp[a].distance(kp[b]);
    for (a, b) in [(5, 6), (6, 7), (7, 8)] {
        assert!(
            (bone(&after, a, b) - bone(&before, a, b)).abs() < 1e-4,
            "IK changed the bone {a}-{b}"
        );
    }
    let (moved, checksum) = wait_for(30, || {
        let p = read_json(&probe)?;
        (p["dragging"].is_null() && p["mesh_ready"].as_bool()?)
            .then_some((handle_of(&p, 8)?, p["mesh_checksum"].as_f64()?))
    })
    .unwrap();
    let checksum0 = ready["mesh_checksum"].as_f64().unwrap();
    assert!(
        (checksum - checksum0).abs() > 1e-4,
        "the mesh did not change with the pose ({checksum0} → {checksum})"
    );
    let along = (moved - tip).dot(dir_px);
    assert!(
        along > 15.0,
        "the fingertip handle moved {along:.1} px of the 40 px drag ({tip} → {moved})"
    );

    // 2. Drag on empty space (the viewport's top-left corner) orbits the camera.
    let yaw = |v: &serde_json::Value| v["session"]["camera"]["yaw"].as_f64();
    let yaw0 = yaw(&read_json(&autosave).unwrap()).unwrap();
    // (Selecting a keypoint widens the side panel: read the viewport as it is now.)
    let now = read_json(&probe).unwrap();
    let vp = &now["viewport"];
    let corner = glam::Vec2::new(
        vp[0].as_f64().unwrap() as f32 + 30.0,
        vp[1].as_f64().unwrap() as f32 + 30.0,
    );
    display.drag(&window, corner, corner + glam::Vec2::new(120.0, 0.0));
    let orbit = wait_for(30, || {
        let y = yaw(&read_json(&autosave)?)?;
        ((y - yaw0).abs() > 0.05).then_some(())
    });
    assert!(
        orbit.is_some(),
        "dragging on empty space did not orbit the camera: {} (probe {})",
        read_json(&autosave).unwrap()["session"]["camera"],
        read_json(&probe).unwrap()
    );
    let orbited = keypoints_of(&read_json(&autosave).unwrap()).unwrap();
    assert_eq!(orbited, after, "orbiting changed the pose");

    // 3. Ctrl+Z undoes the fingertip drag.
    display.xdotool(&["windowfocus".into(), window.clone()]);
    display.xdotool(&["key".into(), "ctrl+z".into()]);
    wait_for(30, || {
        let kp = keypoints_of(&read_json(&autosave)?)?;
        (kp.iter().zip(&before).all(|(a, b)| a.distance(*b) < 1e-6)).then_some(())
    })
    .expect("Ctrl+Z did not undo the drag");
    // ... and the mesh comes back with the pose.
    wait_for(30, || {
        let p = read_json(&probe)?;
        let c = p["mesh_checksum"].as_f64()?;
        (p["mesh_ready"].as_bool()? && (c - checksum0).abs() < 1e-6 * checksum0.abs().max(1.0))
            .then_some(())
    })
    .expect("the mesh did not come back with the undone pose");
}

/// Without a display (no X11 or Wayland session), `phrit studio` fails at once with one line
/// that says what to do, not a raw winit error with a source path.
#[cfg(all(feature = "gui", target_os = "linux"))]
#[test]
fn the_studio_without_a_display_says_so_in_one_line() {
    let Scratch { xdg, state, .. } = scratch();
    let out = std::process::Command::new("timeout")
        .arg("60")
        .arg(common::PHRIT)
        .arg("studio")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .env("XDG_RUNTIME_DIR", &xdg)
        .env("XDG_STATE_HOME", &state)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr.trim_end(),
        "error: PHRIT Studio needs a display (no X11 or Wayland session found): run it from a \
         desktop session, under xvfb-run (xvfb-run -a phrit studio), or use the headless \
         commands (phrit pose, phrit skeleton, phrit bench)"
    );
    for raw in ["winit", "registry", ".cargo", ".rs:"] {
        assert!(!stderr.contains(raw), "{raw:?} in {stderr}");
    }
}
