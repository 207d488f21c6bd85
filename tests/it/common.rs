//! Shared helpers for the integration tests: running the `phrit` binary, random plausible
//! hands and rigid motions.

use glam::{Quat, Vec3};
use phrit::skeleton::kinematics::{Articulation, forward};
use phrit::skeleton::{Finger, NUM_BONES, NUM_KEYPOINTS, Skeleton};
use phrit::{Hand, Template};
use proptest::prelude::*;

/// The `phrit` binary under test.
pub const PHRIT: &str = env!("CARGO_BIN_EXE_phrit");

/// The `phrit` binary as a command, to add arguments, environment or a kill to.
pub fn phrit_command() -> std::process::Command {
    std::process::Command::new(PHRIT)
}

/// Runs the `phrit` binary with `args` in `dir`.
pub fn phrit(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    phrit_command()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run phrit")
}

/// Runs the `phrit` binary with `args` (a `--json` command) in `dir`, asserts that it
/// succeeded, and returns the JSON it printed.
pub fn phrit_json(args: &[&str], dir: &std::path::Path) -> serde_json::Value {
    let o = phrit(args, dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("phrit printed JSON")
}

/// The bundled template (loaded once per call; it takes about a millisecond).
pub fn template() -> Template {
    Template::bundled().expect("bundled template")
}

/// Random joint-angle changes within the usual ranges, in degrees: per finger
/// [MCP flex, MCP abd, PIP flex, DIP flex].
pub fn angle_deltas() -> impl Strategy<Value = [[f32; 4]; 5]> {
    let finger = (-30.0f32..90.0, -20.0f32..20.0, 0.0f32..110.0, 0.0f32..90.0)
        .prop_map(|(a, b, c, d)| [a, b, c, d]);
    prop::array::uniform5(finger)
}

/// Random per-bone length factors in [0.8, 1.25].
pub fn length_factors() -> impl Strategy<Value = [f32; NUM_BONES]> {
    prop::array::uniform20(0.8f32..1.25)
}

/// A random rigid motion: rotation (axis, angle) and translation in a 2 m cube.
pub fn rigid() -> impl Strategy<Value = (Quat, Vec3)> {
    (
        prop::array::uniform3(-1.0f32..1.0),
        -3.1f32..3.1,
        prop::array::uniform3(-1.0f32..1.0),
    )
        .prop_map(|(axis, angle, t)| {
            let axis = Vec3::from(axis).try_normalize().unwrap_or(Vec3::Z);
            (Quat::from_axis_angle(axis, angle), Vec3::from(t))
        })
}

/// Applies angle deltas (degrees) to the rest articulation of `rest`.
pub fn articulate(rest: &Skeleton, deltas: &[[f32; 4]; 5]) -> Articulation {
    let mut art = Articulation::of(rest);
    for (f, d) in deltas.iter().enumerate() {
        art.angles[f][0].flexion += d[0].to_radians();
        art.angles[f][0].abduction += d[1].to_radians();
        art.angles[f][1].flexion += d[2].to_radians();
        art.angles[f][2].flexion += d[3].to_radians();
    }
    art
}

/// World keypoints of a random right hand: the template rest palm, articulated fingers with
/// scaled finger bones.
pub fn hand_keypoints(
    rest: &Skeleton,
    deltas: &[[f32; 4]; 5],
    factors: &[f32; NUM_BONES],
) -> [Vec3; NUM_KEYPOINTS] {
    let mut lengths = rest.bone_lengths();
    for (l, f) in lengths.iter_mut().zip(factors) {
        *l *= f;
    }
    forward(rest, &articulate(rest, deltas), Some(&lengths))
}

/// Applies a rigid motion to keypoints.
pub fn moved(kp: &[Vec3; NUM_KEYPOINTS], (q, t): (Quat, Vec3)) -> [Vec3; NUM_KEYPOINTS] {
    kp.map(|p| q * p + t)
}

/// Mirrors keypoints across x = 0.
pub fn mirrored(kp: &[Vec3; NUM_KEYPOINTS]) -> [Vec3; NUM_KEYPOINTS] {
    kp.map(|p| Hand::Left.mirror_point(p))
}

/// All fingertip keypoint indices.
pub fn tips() -> [usize; 5] {
    Finger::ALL.map(|f| f.keypoint(3))
}

/// Asserts that a `phrit` run failed with one `error: …` line that mentions `needle`.
pub fn assert_fails(out: &std::process::Output, needle: &str) {
    assert!(!out.status.success(), "expected failure");
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one-line error, got {err:?}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(err.contains(needle), "{err:?} lacks {needle:?}");
}

/// The names of the entries of `dir`, sorted.
pub fn files(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A video of `frames` frames of the photo `still` (ffmpeg, MPEG-4 at 10 frames/s) at
/// `dir/name`.
pub fn still_video(still: &std::path::Path, frames: usize, dir: &std::path::Path, name: &str) {
    let made = std::process::Command::new("ffmpeg")
        .args(["-loglevel", "error", "-loop", "1", "-i"])
        .arg(still)
        .args([
            "-frames:v",
            &frames.to_string(),
            "-r",
            "10",
            "-c:v",
            "mpeg4",
            "-q:v",
            "2",
            name,
        ])
        .current_dir(dir)
        .status()
        .expect("ffmpeg runs");
    assert!(made.success(), "ffmpeg made {name}");
}

/// A personal model folder at `dir` for a hand with skeleton `keypoints` (a right hand): the
/// bundled model's files with a `personal.json` whose one scan was carried through them, as
/// `phrit personalise` writes it (without running it).
pub fn personal_model_of(dir: &std::path::Path, keypoints: &[glam::Vec3; 21]) {
    std::fs::create_dir_all(dir).unwrap();
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/model");
    for f in ["config.json", "model.safetensors", "state.json"] {
        std::fs::copy(bundled.join(f), dir.join(f)).unwrap();
    }
    let lengths = phrit::Skeleton::new(*keypoints, phrit::Hand::Right)
        .unwrap()
        .bone_lengths();
    let scan = phrit::personal::ScanFit {
        name: "scan.ply".into(),
        hand: "right".into(),
        keypoints: keypoints.map(|p| (p + glam::Vec3::X).to_array()).to_vec(),
        carried: keypoints.map(|p| p.to_array()).to_vec(),
        gamma: vec![0.0; 8],
        fit_seconds: 1.0,
        before: phrit::personal::Scores::default(),
        after: None,
        cycle_mm: None,
    };
    let report = phrit::personal::PersonalReport {
        base_model: "bundled".into(),
        scans: vec![scan],
        bone_lengths: lengths.to_vec(),
        canonical_points: 1,
        refine: phrit::personal::RefineConfig::default(),
        losses: None,
        seconds: 1.0,
        fit_seconds: 1.0,
        refine_seconds: 0.0,
        texture: None,
    };
    std::fs::write(
        dir.join(phrit::personal::PERSONAL_FILE),
        serde_json::to_vec(&report).unwrap(),
    )
    .unwrap();
}
