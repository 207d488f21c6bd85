//! Personal models (`phrit personalise`): a scan of a hand beyond the training distribution
//! fitted closer than the plain fit, the folder usable as a model, a killed run resumed, and
//! bad input refused with nothing written.

use std::path::Path;
use std::sync::OnceLock;
use std::time::Duration;

use phrit::KeypointOrder;
use phrit::data::synth::{SynthConfig, Synthesizer};
use phrit::data::{Scan, ScanSource};
use phrit::engine::LoadedModel;
use phrit::fit::Cloud;
use phrit::personal::texture::{self, ColouredPoints};
use phrit::personal::{self, PersonalError, PersonaliseOptions, RefineConfig, ScanInput, Stage};
use phrit::pose_file::Units;
use phrit::{Hand, Template};

use crate::common::phrit;

/// Small settings: the same code paths, a fraction of the work.
fn options() -> PersonaliseOptions {
    PersonaliseOptions {
        fit_resolution: 40,
        resolution: 48,
        fit_time_limit: Duration::from_secs(30),
        points_per_scan: 6000,
        refine: RefineConfig {
            steps: 40,
            points: 1024,
            domain: 512,
            ..RefineConfig::default()
        },
        checkpoint_every: 10,
        ..PersonaliseOptions::default()
    }
}

/// Hands beyond the training set (seed 7, `beyond` 1), 20k points a scan.
fn synth() -> &'static Synthesizer {
    static S: OnceLock<Synthesizer> = OnceLock::new();
    S.get_or_init(|| {
        let config = SynthConfig {
            identities: 3,
            poses: 12,
            seed: 7,
            points: 20_000,
            levels: 2,
            beyond: 1.0,
            ..SynthConfig::default()
        };
        Synthesizer::new(config, Template::bundled().unwrap()).unwrap()
    })
}

fn scan(identity: usize, pose: &str) -> Scan {
    let s = synth();
    let i = s
        .metas()
        .iter()
        .position(|m| m.identity == identity && m.pose_name == pose)
        .unwrap();
    s.load(i).unwrap()
}

fn input(scan: &Scan) -> ScanInput {
    ScanInput {
        name: scan.meta.id.clone(),
        cloud: Cloud::from_points(
            &scan.meta.id,
            scan.points.clone(),
            Some(scan.normals.clone()),
        )
        .unwrap(),
        keypoints: Some(scan.keypoints),
        hand: Hand::Right,
        seen_from: None,
        colours: None,
    }
}

/// A smooth colour field over the hand (m → sRGB 0-1), a coloured scan's colours.
fn colour_field(p: glam::Vec3) -> glam::Vec3 {
    glam::Vec3::new(
        0.5 + 0.4 * (p.x * 40.0).sin(),
        0.5 + 0.4 * (p.y * 30.0).cos(),
        0.5 + 0.4 * (p.z * 50.0).sin(),
    )
}

/// The personal model of identity 0's relaxed (coloured) scan, made once (its folder kept for the
/// tests that use it).
pub(crate) fn made() -> &'static (tempfile::TempDir, personal::PersonalReport) {
    static M: OnceLock<(tempfile::TempDir, personal::PersonalReport)> = OnceLock::new();
    M.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("myhand");
        let work = personal::work_folder(&out);
        let model = LoadedModel::bundled().unwrap();
        // A coloured scan: its texture is baked too.
        let mut scan_input = input(&scan(0, "relaxed"));
        scan_input.colours = Some(ColouredPoints {
            points: scan_input.cloud.points.clone(),
            colours: scan_input
                .cloud
                .points
                .iter()
                .map(|p| colour_field(*p))
                .collect(),
        });
        let opts = PersonaliseOptions {
            texture_size: 256,
            ..options()
        };
        let report =
            personal::personalise(&model, &[scan_input], &opts, &work, &mut |_, _| true).unwrap();
        personal::finish(&work, &out).unwrap();
        (dir, report)
    })
}

#[test]
fn a_personal_model_fits_its_scan_closer_and_is_a_model_everywhere() {
    let (dir, report) = made();
    let out = dir.path().join("myhand");
    let s = &report.scans[0];
    let after = s.after.unwrap();
    assert!(
        after.v2s_scan_to_fit_mm < 0.9 * s.before.v2s_scan_to_fit_mm
            && after.v2s_fit_to_scan_mm < 0.9 * s.before.v2s_fit_to_scan_mm,
        "before {:?}, after {after:?}",
        s.before
    );
    // An ordinary model folder with one shape code, this hand's.
    assert!(!personal::work_folder(&out).exists());
    assert!(out.join(personal::PERSONAL_FILE).is_file());
    let m = LoadedModel::from_dir(&out).unwrap();
    assert_eq!(m.weights.codes.len(), 1);
    let g = m.gamma(None).unwrap();
    assert!(g.iter().zip(&s.gamma).all(|(a, b)| (a - b).abs() < 1e-6));
    // Its skeleton, whose proportions a photo's fit with it keeps, is the scan's as carried.
    let own = personal::proportions(&out)
        .unwrap()
        .expect("a personal model");
    for (a, b) in own.bone_lengths().iter().zip(&report.bone_lengths) {
        assert!((a - b).abs() < 1e-5, "{a} against {b}");
    }
    assert!(
        personal::proportions(dir.path()).unwrap().is_none(),
        "not a personal model"
    );
    // Its canonical surface is closed, and it poses in a pose it was not scanned in.
    let canonical = m.canonical(&Template::bundled().unwrap(), 40).unwrap();
    assert!(canonical.mesh.is_watertight());
    let o = phrit(
        &[
            "pose",
            "--model",
            out.to_str().unwrap(),
            "--preset",
            "fist",
            "--resolution",
            "40",
            "--out",
            "fist.obj",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("fist.obj").is_file());
    // The scan's colours, baked into the model's own texture, which pose uses by default.
    let t = report.texture.as_ref().unwrap();
    assert!(t.from_scan > 0.9 && t.mean_distance_mm < 1.5, "{t:?}");
    let texture = phrit::files::read_image(&out.join(&t.file)).unwrap();
    assert_eq!(texture.dimensions(), (256, 256));
    assert!(dir.path().join("fist_albedo.png").is_file());
    // Posed as scanned, the personal surface read through its texture has the scan's colours.
    let posing = phrit::posing::Posing::phrit(&m, &Template::bundled().unwrap(), Some(48)).unwrap();
    let skel = phrit::skeleton::Skeleton::new(scan(0, "relaxed").keypoints, Hand::Right).unwrap();
    let surface = posing.pose(&skel, &g).unwrap();
    let err = |flip: bool| {
        let e: f32 = surface
            .positions
            .iter()
            .zip(&surface.uvs)
            .map(|(p, uv)| {
                let uv = if flip {
                    glam::Vec2::new(uv.x, 1.0 - uv.y)
                } else {
                    *uv
                };
                let c = texture::sample_bilinear(&texture, uv);
                (c - colour_field(*p)).abs().max_element()
            })
            .sum();
        e / surface.positions.len() as f32
    };
    let (right, flipped) = (err(false), err(true));
    assert!(
        right < 0.06 && flipped > 3.0 * right,
        "{right} (v flipped: {flipped})"
    );
}

#[test]
fn a_killed_run_resumes_from_its_last_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let work = personal::work_folder(&dir.path().join("hand"));
    let model = LoadedModel::bundled().unwrap();
    let scans = [input(&scan(0, "relaxed"))];
    let mut opts = options();
    opts.refine.steps = 30;
    let stop = personal::personalise(&model, &scans, &opts, &work, &mut |stage, _| {
        !matches!(stage, Stage::Refine { step: 25, .. })
    });
    assert!(matches!(stop, Err(PersonalError::Cancelled)), "{stop:?}");
    assert_eq!(
        std::fs::read_to_string(work.join("refnet-step.json")).unwrap(),
        "20"
    );
    // The rerun fits nothing and refines from step 20.
    let mut stages = Vec::new();
    let report = personal::personalise(&model, &scans, &opts, &work, &mut |stage, _| {
        stages.push(stage);
        true
    })
    .unwrap();
    assert!(!stages.iter().any(|s| matches!(s, Stage::Fit { .. })));
    let first = stages.iter().find_map(|s| match s {
        Stage::Refine { step, .. } => Some(*step),
        _ => None,
    });
    assert_eq!(first, Some(21));
    assert!(report.scans[0].after.is_some());
}

#[test]
fn scans_of_two_hands_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let work = personal::work_folder(&dir.path().join("hand"));
    let model = LoadedModel::bundled().unwrap();
    let scans = [input(&scan(0, "relaxed")), input(&scan(1, "relaxed"))];
    let e = personal::personalise(&model, &scans, &options(), &work, &mut |_, _| true).unwrap_err();
    assert!(matches!(e, PersonalError::DifferentHands { .. }), "{e}");
    assert!(e.to_string().contains("not the same hand"), "{e}");
}

fn write_ply(path: &Path, points: &[glam::Vec3]) {
    std::fs::write(path, phrit::data::ply::ascii_points(points)).unwrap();
}

#[test]
fn bad_input_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let s = scan(0, "relaxed");
    write_ply(&d.join("hand.ply"), &s.points[..2000]);
    let kp = phrit::pose_file::to_json(
        &s.keypoints,
        Hand::Right,
        KeypointOrder::Mediapipe,
        Units::M,
    );
    std::fs::write(d.join("hand.pose.json"), kp).unwrap();
    let run = |args: &[&str]| {
        let o = phrit(args, d);
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    // A folder that is not a model.
    std::fs::create_dir(d.join("photos")).unwrap();
    std::fs::write(d.join("photos/a.png"), b"x").unwrap();
    let e = run(&["personalise", "--points", "hand.ply", "--out", "photos"]);
    assert!(
        e.contains("photos") && e.contains("not a personal model"),
        "{e}"
    );
    assert!(!d.join("photos.partial").exists());
    // Keypoints for some scans only.
    let e = run(&[
        "personalise",
        "--points",
        "hand.ply",
        "--points",
        "hand.ply",
        "--keypoints",
        "hand.pose.json",
        "--out",
        "a",
    ]);
    assert!(e.contains("--keypoints"), "{e}");
    // NaN points.
    let mut bad = s.points[..2000].to_vec();
    bad[7].y = f32::NAN;
    write_ply(&d.join("nan.ply"), &bad);
    let e = run(&["personalise", "--points", "nan.ply", "--out", "b"]);
    assert!(e.contains("nan.ply"), "{e}");
    // Not a hand: a ball of the hand's size.
    let ball: Vec<glam::Vec3> = (0..3000)
        .map(|i| {
            let (t, p) = (
                i as f32 * 2.399,
                (1.0 - 2.0 * (i as f32 + 0.5) / 3000.0).acos(),
            );
            glam::Vec3::new(p.sin() * t.cos(), p.sin() * t.sin(), p.cos()) * 0.05
        })
        .collect();
    write_ply(&d.join("ball.ply"), &ball);
    let e = run(&[
        "personalise",
        "--points",
        "ball.ply",
        "--out",
        "c",
        "--fit-time-limit",
        "8",
    ]);
    assert!(
        e.contains("ball.ply") && e.contains("does not look like a hand"),
        "{e}"
    );
    for out in ["a", "b", "c", "a.partial", "b.partial", "c.partial"] {
        assert!(!d.join(out).exists(), "{out} was written");
    }
}

#[test]
fn the_studio_job_makes_the_hand_and_a_poser_on_it() {
    use phrit::studio::personaljob::{PersonalJob, PersonalMessage, PersonalRequest};
    let dir = tempfile::tempdir().unwrap();
    let s = scan(0, "relaxed");
    let mut opts = options();
    opts.refine.steps = 10;
    opts.texture_size = 128;
    // The scan's file has vertex colours: the job reads them and bakes the texture.
    let file = dir.path().join("scan.ply");
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        s.points.len()
    );
    for p in &s.points {
        let c = (colour_field(*p) * 255.0).round();
        ply += &format!("{} {} {} {} {} {}\n", p.x, p.y, p.z, c.x, c.y, c.z);
    }
    std::fs::write(&file, ply).unwrap();
    let request = PersonalRequest {
        scan: std::sync::Arc::new(input(&s).cloud),
        name: "scan.ply".into(),
        colour_file: Some(file),
        hand: Hand::Right,
        keypoints: Some(s.keypoints),
        seen_from: None,
        model: LoadedModel::bundled().unwrap(),
        out: dir.path().join("hand"),
        options: opts,
    };
    let job = PersonalJob::start(request, Box::new(|| {}));
    let mut stages = 0;
    let hand = loop {
        match job.wait().expect("the job ends with Done") {
            PersonalMessage::Progress(..) => stages += 1,
            PersonalMessage::Done(r) => break (*r).unwrap(),
        }
    };
    assert!(stages > 10);
    assert_eq!(hand.dir, dir.path().join("hand"));
    let t = hand
        .report
        .texture
        .as_ref()
        .expect("a texture from the scan's colours");
    assert_eq!(t.size, 128);
    assert!(t.from_scan > 0.9, "{t:?}");
    assert_eq!(
        hand.poser.model.as_ref().unwrap().texture_file(),
        Some(hand.dir.join(&t.file))
    );
    let img = hand.texture.as_ref().unwrap().as_ref().unwrap();
    assert_eq!(img.dimensions(), (128, 128));
    let m = hand.poser.model.as_ref().unwrap();
    assert_eq!(m.weights.codes.len(), 1);
    assert_eq!(hand.gamma, m.gamma(None).unwrap());
    // The hand is on its scan: the keypoints it was carried through.
    assert!(
        hand.keypoints
            .iter()
            .zip(&s.keypoints)
            .all(|(a, b)| a.distance(*b) < 1e-6)
    );
}

#[test]
fn a_left_hand_given_as_a_right_one_is_named() {
    let s = scan(0, "relaxed");
    let mirror = |v: &glam::Vec3| glam::Vec3::new(-v.x, v.y, v.z);
    let left = ScanInput {
        name: "left.ply".into(),
        cloud: Cloud::from_points(
            "left.ply",
            s.points.iter().map(mirror).collect(),
            Some(s.normals.iter().map(mirror).collect()),
        )
        .unwrap(),
        keypoints: None,
        hand: Hand::Right,
        seen_from: None,
        colours: None,
    };
    let dir = tempfile::tempdir().unwrap();
    let work = personal::work_folder(&dir.path().join("hand"));
    let mut opts = options();
    // The fits end on their step counts; the limit only guards a stuck machine.
    opts.fit_time_limit = Duration::from_secs(120);
    let model = LoadedModel::bundled().unwrap();
    let e = personal::personalise(&model, &[left], &opts, &work, &mut |_, _| true).unwrap_err();
    assert!(
        e.to_string().contains("left.ply") && e.to_string().contains("looks like a left hand"),
        "{e}"
    );
}

#[test]
fn the_personal_bench_names_its_poses_when_asked_for_another() {
    // Refused before any work, with the poses it has.
    let dir = tempfile::tempdir().unwrap();
    let bench = |pose: &str| phrit(&["bench", "--personal", "--other-poses", pose], dir.path());
    crate::common::assert_fails(
        &bench("nope"),
        "no pose \"nope\" among the bench's scans; the poses: neutral, open, relaxed, fist, point, pinch, peace, spread, claw, thumbs-up, random-11",
    );
    crate::common::assert_fails(
        &bench("ok"),
        "no pose \"ok\" among the bench's scans (a held-out pose)",
    );
}
