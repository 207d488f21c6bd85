//! Synthetic data: determinism, splits, the accuracy floor on a small set, the on-disk format,
//! real-scan loading and loader errors.

use std::path::Path;

use glam::Vec3;
use phrit::Template;
use phrit::data::disk::{DiskDataset, write_synthetic};
use phrit::data::stats::dataset_stats;
use phrit::data::synth::{SynthConfig, Synthesizer, pose_specs};
use phrit::data::{DataError, ScanSource, Split, ply};

fn small(identities: usize, poses: usize, points: usize) -> SynthConfig {
    SynthConfig {
        identities,
        poses,
        points,
        ..Default::default()
    }
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn same_seed_gives_byte_identical_sets() {
    let t = Template::bundled().unwrap();
    let cfg = SynthConfig {
        levels: 2,
        ..small(3, 8, 2000)
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    write_synthetic(
        &Synthesizer::new(cfg.clone(), t.clone()).unwrap(),
        a.path(),
        &|| {},
    )
    .unwrap();
    write_synthetic(
        &Synthesizer::new(cfg.clone(), t.clone()).unwrap(),
        b.path(),
        &|| {},
    )
    .unwrap();
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert!(fa.len() > 10);
    assert_eq!(fa, fb, "same seed, same bytes");
    // Another seed changes the data.
    let other = Synthesizer::new(SynthConfig { seed: 1, ..cfg }, t).unwrap();
    let c = tempfile::tempdir().unwrap();
    write_synthetic(&other, c.path(), &|| {}).unwrap();
    assert_ne!(files(c.path()), fa);
}

#[test]
fn splits_are_disjoint_and_complete() {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let poses = pose_specs(60, &mut rng);
    let train = poses.iter().filter(|p| p.split == Split::Train).count();
    assert!(train >= 50, "{train} train poses");
    assert!(poses.iter().any(|p| p.split == Split::Test));

    let t = Template::bundled().unwrap();
    let synth = Synthesizer::new(
        SynthConfig {
            levels: 1,
            ..small(40, 20, 100)
        },
        t,
    )
    .unwrap();
    let train_ids: Vec<_> = synth
        .identities
        .iter()
        .filter(|i| i.split == Split::Train)
        .collect();
    assert_eq!(train_ids.len(), 31);
    for m in synth.metas() {
        let id = &synth.identities[m.identity];
        assert_eq!(m.split, id.split, "{}", m.id);
        let pose = &synth.poses[m.pose];
        if m.pose != 0 {
            assert_eq!(
                pose.split, m.split,
                "{}: a test pose in training or the reverse",
                m.id
            );
        }
    }
    for id in &synth.identities {
        assert!(
            synth
                .metas()
                .iter()
                .any(|m| m.identity == id.index && m.pose == 0),
            "identity {} lacks a neutral scan",
            id.index
        );
    }
    // Bone lengths stay within the real (normalised) ranges.
    for id in &synth.identities {
        let l = id.rest.bone_lengths();
        let mid = l[2];
        for f in 1..5 {
            for k in 1..4 {
                let [lo, hi] = phrit::data::synth::LENGTH_RANGES[f][k];
                let r = l[5 + 3 * f + k - 1] / mid;
                let t = Template::bundled().unwrap();
                let rt = t.rest.bone_lengths()[5 + 3 * f + k - 1] / t.rest.bone_lengths()[2];
                assert!(
                    r >= lo.min(rt) - 0.02 && r <= hi.max(rt) + 0.02,
                    "identity {} finger {f} bone {k}: {r}",
                    id.index
                );
            }
        }
    }
}

#[test]
fn the_quantitative_floor_holds_on_a_small_set() {
    let t = Template::bundled().unwrap();
    let synth = Synthesizer::new(small(8, 30, 20_000), t.clone()).unwrap();
    let stats = dataset_stats(&t, &synth, &synth.canonical_mean(), None).unwrap();
    println!("{}", serde_json::to_string_pretty(&stats).unwrap());
    assert!(stats.flexed_scans >= 10);
    assert!(
        stats.lbs_v2s_mm_flexed >= 1.5,
        "LBS is too good on flexed poses: {}",
        stats.lbs_v2s_mm_flexed
    );
    assert!(
        stats.template_v2s_mm_canonical >= 0.3,
        "too little detail: {}",
        stats.template_v2s_mm_canonical
    );
    assert!(
        stats.lbs_v2s_mm_flexed > stats.lbs_v2s_mm_neutral + 0.3,
        "flexion must add error"
    );
}

#[test]
fn scans_carry_everything() {
    let t = Template::bundled().unwrap();
    let synth = Synthesizer::new(
        SynthConfig {
            noise_mm: 0.3,
            holes: 4,
            ..small(2, 6, 100_000)
        },
        t.clone(),
    )
    .unwrap();
    let scan = synth.load(3).unwrap();
    assert!(
        scan.points.len() > 90_000 && scan.points.len() < 100_000,
        "holes remove some points: {}",
        scan.points.len()
    );
    assert_eq!(scan.normals.len(), scan.points.len());
    assert!(scan.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
    assert!(scan.labels.iter().all(|&l| l < 16));
    assert_eq!(scan.registration.len(), t.geometry.positions.len());
    let mesh = scan.mesh.as_ref().unwrap();
    assert!(
        mesh.positions.len() > 70_000,
        "higher resolution than the template"
    );
    assert!(mesh.is_watertight());
    // The registration lies on the ground-truth surface; tips lie on it too.
    let bvh = phrit::geometry::bvh::Bvh::new(mesh.clone());
    assert!(scan.registration.iter().all(|&p| bvh.distance(p) < 1e-6));
    for tip in [4, 8, 12, 16, 20] {
        assert!(
            bvh.distance(scan.keypoints[tip]) < 1.5e-3,
            "tip {tip} off the surface"
        );
    }
    // Clean scans have every point on the surface.
    let clean = Synthesizer::new(small(2, 6, 5_000), t)
        .unwrap()
        .load(3)
        .unwrap();
    let bvh = phrit::geometry::bvh::Bvh::new(clean.mesh.clone().unwrap());
    assert!(clean.points.iter().all(|&p| bvh.distance(p) < 1e-6));
}

#[test]
fn disk_round_trip_and_real_scans() {
    let t = Template::bundled().unwrap();
    let synth = Synthesizer::new(
        SynthConfig {
            levels: 2,
            ..small(2, 5, 3000)
        },
        t.clone(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    write_synthetic(&synth, dir.path(), &|| {}).unwrap();
    let ds = DiskDataset::open(dir.path()).unwrap();
    assert_eq!(ds.metas(), synth.metas());
    let (a, b) = (ds.load(2).unwrap(), synth.load(2).unwrap());
    assert_eq!(a.points, b.points);
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.registration, b.registration);
    assert_eq!(a.keypoints, b.keypoints);
    assert_eq!(
        a.mesh.unwrap().triangles,
        b.mesh.as_ref().unwrap().triangles
    );
    assert!(ds.canonical().unwrap().is_some());

    // A "real" scan: an OBJ mesh without labels, keypoints, an OBJ registration in render
    // topology, listed in a hand-written index.
    let real = tempfile::tempdir().unwrap();
    let gt = b.mesh.clone().unwrap();
    let mut obj = String::new();
    for p in &gt.positions {
        obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for tri in &gt.triangles {
        obj += &format!("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    std::fs::write(real.path().join("scan.obj"), obj).unwrap();
    let mut reg = String::new();
    for &g in &t.render_to_geometry {
        let p = b.registration[g as usize];
        reg += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for tri in &t.render.triangles {
        reg += &format!("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    std::fs::write(real.path().join("reg.obj"), reg).unwrap();
    phrit::pose_file::write(
        &real.path().join("k.json"),
        &b.keypoints,
        phrit::Hand::Right,
        phrit::KeypointOrder::Mano,
        phrit::pose_file::Units::Mm,
    )
    .unwrap();
    let index = r#"{"format": "phrit-dataset", "version": 1, "template": "bundled:webxr-generic-hand",
      "scans": [{"id": "me", "identity": 0, "pose": 0, "pose_name": "relaxed", "split": "test", "flexed": false,
                 "points": "scan.obj", "keypoints": "k.json", "registration": "reg.obj"}]}"#;
    std::fs::write(real.path().join("dataset.json"), index).unwrap();
    let ds = DiskDataset::open(real.path()).unwrap();
    let s = ds.load(0).unwrap();
    assert_eq!(s.points.len(), phrit::data::disk::REAL_SCAN_POINTS);
    assert_eq!(s.registration.len(), t.geometry.positions.len());
    assert!(
        s.registration
            .iter()
            .zip(&b.registration)
            .all(|(x, y)| x.distance(*y) < 1e-6)
    );
    assert!(
        s.keypoints
            .iter()
            .zip(&b.keypoints)
            .all(|(x, y)| x.distance(*y) < 1e-6)
    );
    // Labels from the registration agree with the generator's for most points.
    let synth_labels = phrit::data::disk::labels_from_registration(&t, &b.registration, &b.points);
    let agree = synth_labels
        .iter()
        .zip(&b.labels)
        .filter(|(x, y)| x == y)
        .count();
    assert!(
        agree as f32 > 0.85 * b.points.len() as f32,
        "{agree} of {}",
        b.points.len()
    );
}

fn expect_err(dir: &Path, needle: &str) {
    let e = match DiskDataset::open(dir).and_then(|d| d.load(0)) {
        Ok(_) => panic!("expected an error mentioning {needle:?}"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains(needle), "{e:?} lacks {needle:?}");
}

#[test]
fn bad_datasets_and_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    expect_err(d, "dataset.json: cannot read");
    std::fs::write(d.join("dataset.json"), "{").unwrap();
    expect_err(d, "dataset.json: not a dataset index");
    std::fs::write(
        d.join("dataset.json"),
        r#"{"format": "x", "version": 1, "template": "t", "scans": []}"#,
    )
    .unwrap();
    expect_err(d, "format is \"x\"");
    let entry = |id: &str, points: &str| {
        format!(
            r#"{{"id": "{id}", "identity": 0, "pose": 0, "pose_name": "n", "split": "train", "flexed": false, "points": "{points}", "keypoints": "k.json", "registration": "r.ply"}}"#
        )
    };
    let index = |entries: Vec<String>| {
        format!(
            r#"{{"format": "phrit-dataset", "version": 1, "template": "t", "scans": [{}]}}"#,
            entries.join(",")
        )
    };
    std::fs::write(
        d.join("dataset.json"),
        index(vec![entry("a", "p.ply"), entry("a", "p.ply")]),
    )
    .unwrap();
    expect_err(d, "appears twice");
    std::fs::write(d.join("dataset.json"), index(vec![entry("a", "../p.ply")])).unwrap();
    expect_err(d, "must stay inside the dataset");
    std::fs::write(d.join("dataset.json"), index(vec![entry("a", "p.ply")])).unwrap();
    expect_err(d, "k.json: cannot read");
    let t = Template::bundled().unwrap();
    phrit::pose_file::write(
        &d.join("k.json"),
        t.rest.keypoints(),
        phrit::Hand::Right,
        phrit::KeypointOrder::Mediapipe,
        phrit::pose_file::Units::M,
    )
    .unwrap();
    std::fs::write(
        d.join("r.ply"),
        ply::encode_mesh(&phrit::geometry::TriMesh {
            positions: vec![Vec3::ZERO; 3],
            triangles: vec![[0, 1, 2]],
        }),
    )
    .unwrap();
    expect_err(d, "r.ply: the registration has 3 vertices");
    std::fs::write(d.join("r.ply"), ply::encode_mesh(&t.geometry)).unwrap();
    std::fs::write(d.join("p.ply"), ply::ascii_points(&[Vec3::ZERO, Vec3::X])).unwrap();
    expect_err(d, "p.ply: a point cloud needs normals");
    std::fs::write(d.join("p.ply"), b"ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\nend_header\n").unwrap();
    expect_err(d, "p.ply: too large: 100000000 vertex elements");
    let good = ply::encode_points(&[Vec3::X; 10], &[Vec3::Z; 10], &[1; 10]);
    std::fs::write(d.join("p.ply"), &good[..good.len() - 7]).unwrap();
    expect_err(d, "p.ply: bad vertex data");
    std::fs::write(d.join("p.ply"), "not a ply").unwrap();
    expect_err(d, "p.ply: not a valid PLY header");
    std::fs::write(d.join("p.ply"), &good).unwrap();
    assert!(DiskDataset::open(d).unwrap().load(0).is_ok());
    let e = DiskDataset::open(d).unwrap().load(5).unwrap_err();
    assert!(matches!(e, DataError::NoSuchScan { .. }));
}

#[test]
fn ply_reader_handles_ascii_quads_and_labels() {
    let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nproperty uchar label\nelement face 1\nproperty list uchar int vertex_index\nend_header\n0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n4 0 1 2 3\n";
    let d = ply::parse(text.as_bytes(), "quad.ply").unwrap();
    assert_eq!(d.positions.len(), 4);
    assert_eq!(d.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(d.labels, Some(vec![1, 2, 3, 4]));
    assert!(d.normals.is_none());
    let bad = text.replace("4 0 1 2 3", "3 0 1 9");
    assert!(
        ply::parse(bad.as_bytes(), "bad.ply")
            .unwrap_err()
            .to_string()
            .contains("triangle 0 refers to a vertex beyond")
    );
    let nan = text.replace("1 1 0 3", "nan 1 0 3");
    assert!(ply::parse(nan.as_bytes(), "nan.ply").is_err());
}
