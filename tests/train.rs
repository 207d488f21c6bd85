//! The trainer on a tiny model and set: every supervised term falls, checkpoints resume to the
//! same state as an uninterrupted run, and bad weight files give clear errors.
//!
//! A test binary of its own, not a module of `tests/it`: training draws from the backend's
//! process-wide random generator, which the other tests' model initialisations would draw
//! from between two runs that must see the same numbers.

#[path = "it/common.rs"]
#[allow(dead_code)]
mod common;

use burn::tensor::Device;
use phrit::data::synth::{SynthConfig, Synthesizer};
use phrit::model::{PhritConfig, RefNetConfig};
use phrit::train::{LossValues, TrainConfig, load_model, train};

/// Reads one loss term.
type Term = fn(&LossValues) -> f32;

fn tiny_set() -> Synthesizer {
    let cfg = SynthConfig {
        identities: 2,
        poses: 4,
        points: 3000,
        levels: 1,
        ..Default::default()
    };
    Synthesizer::new(cfg, phrit::Template::bundled().unwrap()).unwrap()
}

fn tiny_config(steps: usize) -> TrainConfig {
    let mut c = TrainConfig::new(2, steps);
    let model = PhritConfig::new(RefNetConfig::new().with_width(24).with_hidden(2), 2)
        .with_deform_width(16)
        .with_deform_stages(2)
        .with_deform_hidden(1);
    c.model = serde_json::to_value(&model).unwrap();
    c.batch_scans = 2;
    c.sizes.points = 256;
    c.sizes.registration = 64;
    c.sizes.domain = 256;
    c.checkpoint_every = 10;
    c.log_every = 1;
    c.lr = 2e-3;
    c.warmup_steps = 60;
    c
}

#[test]
fn a_tiny_model_learns() {
    let set = tiny_set();
    let dir = tempfile::tempdir().unwrap();
    let mut log: Vec<LossValues> = Vec::new();
    train(
        &set,
        dir.path(),
        &tiny_config(200),
        false,
        None,
        &mut |_, v| log.push(*v),
    )
    .unwrap();
    let mean = |r: std::ops::Range<usize>, f: Term| {
        r.clone().map(|i| f(&log[i])).sum::<f32>() / r.len() as f32
    };
    let (first, last) = (0..20, 180..200);
    let terms: [(&str, Term); 4] = [
        ("total", |v| v.total),
        ("sdf", |v| v.sdf),
        ("norm", |v| v.norm),
        ("mano", |v| v.mano),
    ];
    for (name, f) in terms {
        let (a, b) = (mean(first.clone(), f), mean(last.clone(), f));
        println!("{name}: {a} → {b}");
        assert!(b < a, "{name} did not fall: {a} → {b}");
    }
    // The regularisers start near their floor (RefNet is warmed up as a distance field): they
    // must stay there. E_regu grows as the codes learn the identities.
    assert!(
        mean(last.clone(), |v| v.igr) < 0.2,
        "Eikonal term left its floor"
    );
    assert!(
        mean(last.clone(), |v| v.off_surface) < 0.1,
        "off-surface term left its floor"
    );
    // E_cycle starts at exactly 0 (g and g⁻¹ both start as the identity) and must stay small.
    assert!(
        mean(last.clone(), |v| v.cycle) < 2.0,
        "cycle error above 2 mm"
    );
    let csv = std::fs::read_to_string(dir.path().join("losses.csv")).unwrap();
    assert_eq!(csv.lines().count(), 201, "a header and one row per step");
}

#[test]
fn resume_matches_an_uninterrupted_run() {
    let set = tiny_set();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut none = |_: usize, _: &LossValues| {};
    train(&set, a.path(), &tiny_config(20), false, None, &mut none).unwrap();
    // Run b stops after its checkpoint at step 10 (as if killed there), then resumes.
    train(&set, b.path(), &tiny_config(20), false, Some(10), &mut none).unwrap();
    train(&set, b.path(), &tiny_config(20), true, None, &mut none).unwrap();
    let d = Device::flex();
    let (ma, _, sa) = load_model(a.path(), &d).unwrap();
    let (mb, _, sb) = load_model(b.path(), &d).unwrap();
    assert_eq!(sa.step, 20);
    assert_eq!(sb.step, 20);
    let wa = ma
        .refnet
        .mlp
        .output
        .weight
        .val()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let wb = mb
        .refnet
        .mlp
        .output
        .weight
        .val()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let diff = wa
        .iter()
        .zip(&wb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    assert!(diff < 1e-5, "resumed weights differ by {diff}");
    let ca = std::fs::read_to_string(a.path().join("losses.csv")).unwrap();
    let cb = std::fs::read_to_string(b.path().join("losses.csv")).unwrap();
    assert_eq!(ca.lines().count(), cb.lines().count());
}

#[test]
fn bad_weights_give_clear_errors() {
    let set = tiny_set();
    let dir = tempfile::tempdir().unwrap();
    train(
        &set,
        dir.path(),
        &tiny_config(10),
        false,
        None,
        &mut |_, _| {},
    )
    .unwrap();
    let d = Device::flex();
    assert!(load_model(dir.path(), &d).is_ok());
    let weights = dir.path().join("model.safetensors");
    let good = std::fs::read(&weights).unwrap();
    std::fs::write(&weights, b"garbage").unwrap();
    let e = load_model(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("model.safetensors"), "{e}");
    // Weights of a differently shaped model.
    std::fs::write(&weights, &good).unwrap();
    let mut cfg: TrainConfig =
        serde_json::from_slice(&std::fs::read(dir.path().join("config.json")).unwrap()).unwrap();
    let mut m: PhritConfig = cfg.model_config().unwrap();
    m.deform_width = 8;
    cfg.model = serde_json::to_value(&m).unwrap();
    std::fs::write(
        dir.path().join("config.json"),
        serde_json::to_vec(&cfg).unwrap(),
    )
    .unwrap();
    let e = load_model(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("model.safetensors") && e.contains("fit"), "{e}");
    std::fs::remove_file(&weights).unwrap();
    assert!(
        load_model(dir.path(), &d)
            .unwrap_err()
            .to_string()
            .contains("no such file")
    );
}

#[test]
fn resume_without_optimiser_state() {
    let set = tiny_set();
    let dir = tempfile::tempdir().unwrap();
    let mut none = |_: usize, _: &LossValues| {};
    train(
        &set,
        dir.path(),
        &tiny_config(20),
        false,
        Some(10),
        &mut none,
    )
    .unwrap();
    std::fs::remove_file(dir.path().join("optimizer.bin")).unwrap();
    let state = train(&set, dir.path(), &tiny_config(20), true, None, &mut none).unwrap();
    assert_eq!(state.step, 20);
    assert_eq!(load_model(dir.path(), &Device::flex()).unwrap().2.step, 20);
}

#[test]
fn training_killed_at_random_moments_resumes_to_the_uninterrupted_state() {
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let phrit = common::PHRIT;
    let synth = std::process::Command::new(phrit)
        .args([
            "data",
            "synth",
            "--identities",
            "3",
            "--poses",
            "4",
            "--points",
            "3000",
        ])
        .args(["--levels", "1", "--out"])
        .arg(&data)
        .output()
        .unwrap();
    assert!(
        synth.status.success(),
        "{}",
        String::from_utf8_lossy(&synth.stderr)
    );
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("dataset.json")).unwrap()).unwrap();
    let mut train_ids: Vec<u64> = index["scans"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["split"] == "train")
        .map(|e| e["identity"].as_u64().unwrap())
        .collect();
    train_ids.sort_unstable();
    train_ids.dedup();
    let steps = 90;
    let mut cfg = tiny_config(steps);
    let mut model: PhritConfig = cfg.model_config().unwrap();
    model.identities = train_ids.len();
    cfg.model = serde_json::to_value(&model).unwrap();
    cfg.checkpoint_every = 5;
    cfg.warmup_steps = 20;
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for d in [&a, &b] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("config.json"), serde_json::to_vec(&cfg).unwrap()).unwrap();
    }
    let train = |out: &std::path::Path| {
        let mut c = std::process::Command::new(phrit);
        c.args(["train", "--resume", "--steps", &steps.to_string(), "--data"])
            .arg(&data)
            .arg("--out")
            .arg(out)
            .stderr(std::process::Stdio::null());
        c
    };
    let t0 = std::time::Instant::now();
    assert!(train(&a).status().unwrap().success());
    // Kill within the run's span (start-up included).
    let span = t0.elapsed().as_millis().max(300) as u64;
    // Run b is killed with SIGKILL at random moments, then resumed, until it finishes.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut kills = 0;
    loop {
        let mut child = train(&b).spawn().unwrap();
        let wait = std::time::Duration::from_millis(rng.random_range(span / 20..span * 35 / 100));
        let start = std::time::Instant::now();
        let finished = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break Some(status);
            }
            if start.elapsed() > wait {
                break None;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        };
        match finished {
            Some(status) => {
                assert!(status.success(), "a resumed run failed");
                break;
            }
            None if kills < 8 => {
                child.kill().unwrap();
                child.wait().unwrap();
                kills += 1;
            }
            None => {
                assert!(child.wait().unwrap().success());
                break;
            }
        }
    }
    let d = Device::flex();
    let (ma, _, sa) = load_model(&a, &d).unwrap();
    let (mb, _, sb) = load_model(&b, &d).unwrap();
    assert_eq!((sa.step, sb.step), (steps, steps), "after {kills} kills");
    let w = |m: &phrit::model::Phrit| {
        m.deform[3].stages[0]
            .output
            .weight
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    };
    let diff = w(&ma)
        .iter()
        .zip(&w(&mb))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    assert!(
        diff < 1e-5,
        "after {kills} kills the weights differ by {diff}"
    );
    let la = std::fs::read_to_string(a.join("losses.csv")).unwrap();
    let lb = std::fs::read_to_string(b.join("losses.csv")).unwrap();
    assert_eq!(
        la.lines().count(),
        lb.lines().count(),
        "after {kills} kills"
    );
    assert!(kills >= 2, "only {kills} kills: the runs finished too fast");
    eprintln!("{kills} kills");
}

/// E_mano+ (`--dense-mano`): the registration is upsampled ×k by barycentric samples on the
/// template's faces, each deformed point paired with the same mix of canonical positions; on a
/// scan whose registration is the template itself (rest pose) every pair coincides and lies on
/// the template surface.
#[test]
fn dense_registration_samples_lie_on_the_registered_surface() {
    use phrit::data::ScanSource;
    use phrit::geometry::bvh::Bvh;
    use phrit::train::batch::{BatchSizes, build};
    use rand::SeedableRng;
    let t = phrit::Template::bundled().unwrap();
    let bvh = Bvh::new(t.geometry.clone());
    let mut scan = tiny_set().load(0).unwrap();
    scan.keypoints = *t.rest.keypoints();
    scan.registration = t.geometry.positions.clone();
    let sizes = |dense| BatchSizes {
        points: 16,
        registration: 50,
        dense_upsample: dense,
        dense_mean: false,
        domain: 8,
    };
    let mean_sizes = BatchSizes {
        dense_mean: true,
        ..sizes(10)
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let count =
        |b: &phrit::train::batch::Batch| -> usize { b.parts.iter().map(|p| p.reg_x.len()).sum() };
    let sparse = build(&t, &bvh, &[scan.clone()], &[0], sizes(0), &mut rng).unwrap();
    assert_eq!(count(&sparse), 50);
    let dense = build(&t, &bvh, &[scan.clone()], &[0], sizes(10), &mut rng).unwrap();
    assert_eq!(count(&dense), 500);
    // Eq. 2 sums over correspondences: E_mano+ is normalised by the registration's 50, so its
    // 500 points weigh 10× (or by its own 500 with `dense_mean`, the weight of E_mano).
    assert_eq!((sparse.mano_norm, dense.mano_norm), (50, 50));
    let averaged = build(&t, &bvh, &[scan.clone()], &[0], mean_sizes, &mut rng).unwrap();
    assert_eq!((count(&averaged), averaged.mano_norm), (500, 500));
    let mut off_vertex = 0;
    for (p, part) in dense.parts.iter().enumerate() {
        let lcs = t.rest.lcs(p);
        for (x, y) in part.reg_x.iter().zip(&part.reg_y) {
            let (x, y) = (glam::Vec3::from(*x), glam::Vec3::from(*y));
            assert!(x.distance(y) < 1e-5, "part {p}: {x} is paired with {y}");
            let world = lcs.rotation * x + lcs.origin;
            assert!(
                bvh.distance(world) < 1e-5,
                "part {p}: {world} is off the surface"
            );
            let nearest = t
                .geometry
                .positions
                .iter()
                .map(|v| v.distance(world))
                .fold(f32::INFINITY, f32::min);
            off_vertex += usize::from(nearest > 1e-4);
        }
    }
    assert!(
        off_vertex > 400,
        "only {off_vertex} of 500 samples are between vertices"
    );
}

/// `--lbs-registration` replaces exact registrations by the LBS-posed template: same
/// topology, near the scan but not on it (a parametric fit's pseudo ground truth).
#[test]
fn lbs_registrations_are_approximate_correspondences() {
    use phrit::data::ScanSource;
    let t = phrit::Template::bundled().unwrap();
    let set = tiny_set();
    let mut scan = set.load(1).unwrap();
    let exact = scan.registration.clone();
    phrit::train::pseudo_register(&t, &mut scan).unwrap();
    assert_eq!(scan.registration.len(), exact.len());
    let s = phrit::Skeleton::new(scan.keypoints, phrit::Hand::Right).unwrap();
    assert_eq!(scan.registration, phrit::lbs::pose_geometry(&t, &s));
    let mean_mm = 1000.0
        * scan
            .registration
            .iter()
            .zip(&exact)
            .map(|(a, b)| a.distance(*b))
            .sum::<f32>()
        / exact.len() as f32;
    assert!(
        (0.2..10.0).contains(&mean_mm),
        "LBS registration {mean_mm} mm from the exact one"
    );
    // A degenerate skeleton is an error naming the scan.
    scan.keypoints = [glam::Vec3::ZERO; 21];
    let e = phrit::train::pseudo_register(&t, &mut scan).unwrap_err();
    assert!(e.to_string().contains(&scan.meta.id), "{e}");
}
