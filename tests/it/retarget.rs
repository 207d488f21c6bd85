//! Retargeting onto rigs nobody here wrote (tests/data/rigs: a VRM 1.0 sample, Blender Rigify's
//! metarig, Godot XR Tools' hands, a Quaternius character, and the bundled WebXR hand): the
//! bones found, the clip followed, the file written
//! back with only an animation added and read again by the gltf crate, BVH, bad input.

use std::path::PathBuf;

use glam::{Mat3, Mat4, Quat, Vec3};
use phrit::animate::Clip;
use phrit::retarget::{
    self, HandChoice, RetargetError, RetargetOptions, Rig, SolveOptions, map, write,
};
use phrit::skeleton::kinematics::NamedPose;
use phrit::skeleton::{Finger, Skeleton};
use phrit::{Hand, Template};

use crate::common::{phrit, phrit_json};

fn rigs_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/rigs")
}

const VRM: &str = "VRMC_materials_mtoon_UV_Animation_Test.vrm";
const RIGIFY: &str = "rigify_human_metarig.glb";
/// Godot XR Tools' hands: OpenXR joint names, JSON glTF with its buffer inline.
const GODOT_RIGHT: &str = "godot-xr-tools/hand_r.gltf";
const GODOT_LEFT: &str = "godot-xr-tools/hand_l.gltf";
/// A Quaternius character: numbered names whose first finger bones are metacarpals.
const QUATERNIUS: &str = "quaternius/Adventurer.gltf";

fn template_rig() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/template/generic-hand-right.glb")
}

/// The five rigs, each a different convention.
fn rigs() -> Vec<(&'static str, Rig)> {
    vec![
        ("VRM", Rig::open(&rigs_dir().join(VRM)).expect("VRM rig")),
        (
            "Rigify",
            Rig::open(&rigs_dir().join(RIGIFY)).expect("Rigify rig"),
        ),
        (
            "Godot XR Tools",
            Rig::open(&rigs_dir().join(GODOT_RIGHT)).expect("Godot XR Tools rig"),
        ),
        (
            "Quaternius",
            Rig::open(&rigs_dir().join(QUATERNIUS)).expect("Quaternius rig"),
        ),
        ("WebXR", Rig::open(&template_rig()).expect("template rig")),
    ]
}

/// The synthetic test clip (presets eased into each other, the hand turning), right hand.
fn clip(frames: usize) -> Clip {
    let t = Template::bundled().expect("template");
    let kp = phrit::motion::synthetic::synthetic_frames(&t.rest, 3, frames);
    let times: Vec<f32> = (0..frames).map(|i| i as f32 / 30.0).collect();
    Clip::new(Hand::Right, &kp, &times).expect("clip")
}

fn preset(p: NamedPose) -> Clip {
    let t = Template::bundled().expect("template");
    let s = p.skeleton(&t.rest).expect("preset");
    Clip::new(Hand::Right, &[*s.keypoints()], &[0.0]).expect("clip")
}

fn no_contacts() -> RetargetOptions {
    RetargetOptions {
        solve: SolveOptions {
            contacts: false,
            ..RetargetOptions::default().solve
        },
        ..RetargetOptions::default()
    }
}

#[test]
fn the_bones_of_real_rigs_are_found_by_their_conventions() {
    let names = |rig: &Rig, n: usize| rig.nodes[n].name.clone();
    let vrm = Rig::open(&rigs_dir().join(VRM)).expect("VRM");
    let m = map::find(&vrm).expect("VRM map");
    assert_eq!(m.found_by, "VRM 1.0 humanoid");
    assert_eq!(m.hands.len(), 2);
    let right = m.hand(Hand::Right).expect("right hand");
    assert_eq!(names(&vrm, right.wrist), "hand.R");
    // VRM 1.0's thumbMetacarpal is the node this model names "thumb.proximal.R".
    assert_eq!(names(&vrm, right.fingers[0][0]), "thumb.proximal.R");
    assert_eq!(names(&vrm, right.fingers[4][2]), "little.distal.R");

    let rigify = Rig::open(&rigs_dir().join(RIGIFY)).expect("Rigify");
    let m = map::find(&rigify).expect("Rigify map");
    assert_eq!(m.found_by, "names (Rigify)");
    let left = m.hand(Hand::Left).expect("left hand");
    assert_eq!(names(&rigify, left.wrist), "hand.L");
    assert_eq!(names(&rigify, left.fingers[0][0]), "thumb.01.L");
    assert_eq!(names(&rigify, left.fingers[1][2]), "f_index.03.L");
    // Geometry agrees with the names' sides.
    for h in &m.hands {
        assert_eq!(map::chirality(&rigify, h), Some(h.hand));
    }

    let webxr = Rig::open(&template_rig()).expect("template");
    let m = map::find(&webxr).expect("WebXR map");
    assert_eq!(m.found_by, "names (WebXR)");
    assert_eq!(m.hands.len(), 1);
    assert_eq!(m.hands[0].hand, Hand::Right);
    assert_eq!(names(&webxr, m.hands[0].wrist), "wrist");
    assert!(m.hands[0].tips.iter().all(Option::is_some));

    // OpenXR's joint names (Godot XR Tools), one hand a file, each found on its side.
    for (file, hand, wrist, thumb, little) in [
        (
            GODOT_RIGHT,
            Hand::Right,
            "Wrist_R",
            "Thumb_Metacarpal_R",
            "Little_Distal_R",
        ),
        (
            GODOT_LEFT,
            Hand::Left,
            "Wrist_L",
            "Thumb_Metacarpal_L",
            "Little_Distal_L",
        ),
    ] {
        let godot = Rig::open(&rigs_dir().join(file)).expect("Godot XR Tools");
        let m = map::find(&godot).expect("Godot XR Tools map");
        assert_eq!(m.found_by, "names (humanoid)");
        assert_eq!(m.hands.len(), 1);
        let h = &m.hands[0];
        assert_eq!(h.hand, hand);
        assert_eq!(map::chirality(&godot, h), Some(hand));
        assert_eq!(names(&godot, h.wrist), wrist);
        assert_eq!(names(&godot, h.fingers[0][0]), thumb);
        assert_eq!(names(&godot, h.fingers[4][2]), little);
        assert!(
            h.tips.iter().all(Option::is_some),
            "{file}: the _Tip joints"
        );
    }

    // Quaternius' numbered names: `Index1` is the metacarpal (by the wrist), so each finger
    // starts at `Index2` and its last bone, `Index4`, has no tip node; the thumb's three
    // bones start at the CMC, as Mixamo's do.
    let quaternius = Rig::open(&rigs_dir().join(QUATERNIUS)).expect("Quaternius");
    let m = map::find(&quaternius).expect("Quaternius map");
    assert_eq!(m.found_by, "names (generic)");
    assert_eq!(m.hands.len(), 2);
    for (hand, s) in [(Hand::Right, "R"), (Hand::Left, "L")] {
        let h = m.hand(hand).expect("both hands");
        assert_eq!(map::chirality(&quaternius, h), Some(hand));
        assert_eq!(names(&quaternius, h.wrist), format!("Wrist.{s}"));
        let chain = |f: usize| h.fingers[f].map(|n| names(&quaternius, n));
        assert_eq!(
            chain(0),
            ["Thumb1", "Thumb2", "Thumb3"].map(|b| format!("{b}.{s}"))
        );
        assert_eq!(
            chain(1),
            ["Index2", "Index3", "Index4"].map(|b| format!("{b}.{s}"))
        );
        assert_eq!(
            chain(4),
            ["Pinky2", "Pinky3", "Pinky4"].map(|b| format!("{b}.{s}"))
        );
        assert!(h.tips[1..].iter().all(Option::is_none));
    }

    // Without names, the hierarchy: the Rigify rig with every bone renamed.
    let mut anonymous = rigify.clone();
    for (i, n) in anonymous.nodes.iter_mut().enumerate() {
        n.name = format!("bone{i}");
    }
    let m = map::find(&anonymous).expect("hierarchy map");
    assert_eq!(m.found_by, "hierarchy");
    let by_names = map::find(&rigify).expect("Rigify map");
    for hand in [Hand::Right, Hand::Left] {
        assert_eq!(
            m.hand(hand).map(|h| h.fingers),
            by_names.hand(hand).map(|h| h.fingers),
            "{hand} hand: the hierarchy's fingers are the names' fingers"
        );
    }
}

#[test]
fn a_rig_without_finger_bones_is_refused_clearly() {
    let rig = Rig::open(&rigs_dir().join("VRMC_vrm_expressions_isBinary_Overridden.vrm"))
        .expect("VRM without fingers");
    let e = map::find(&rig).expect_err("no fingers");
    assert!(matches!(e, RetargetError::NoFingers { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("its VRM humanoid has hand bones but no finger bones"),
        "{e}"
    );
}

/// Per finger bone and frame, the angle between the bone's direction on the posed rig
/// (`world`: every node's matrix) and the clip's, each in its own palm frame.
fn direction_errors(
    world: &dyn Fn(usize) -> Vec<Mat4>,
    hand: &retarget::RigHand,
    clip: &Clip,
) -> Vec<f32> {
    let mut out = Vec::new();
    for (k, s) in clip.frames.iter().enumerate() {
        let w = world(k);
        let p = retarget::solve::joint_points(&w, &hand.bones, &hand.tip_in_distal)
            .map(|p| hand.bones.hand.mirror_point(p));
        let q = s.hand_points();
        let palm = |p: &[Vec3; 21]| {
            phrit::skeleton::frames::palm_frame(p[5] - p[0], p[9] - p[0]).expect("palm")
        };
        let (fr, fc): (Mat3, Mat3) = (palm(&p), palm(q));
        for f in Finger::ALL {
            for level in 0..3 {
                let (a, b) = (f.keypoint(level), f.keypoint(level + 1));
                let dr = fr.transpose() * (p[b] - p[a]).normalize();
                let dc = fc.transpose() * (q[b] - q[a]).normalize();
                out.push(dr.angle_between(dc).to_degrees());
            }
        }
    }
    out
}

/// Every node's world matrix at each keyframe of the file's last animation, read back by the
/// gltf crate (an independent reader of what was written).
fn read_back(bytes: &[u8]) -> (usize, Vec<Vec<Mat4>>) {
    let (doc, buffers, _) = gltf::import_slice(bytes).expect("the written file imports");
    let anim = doc.animations().last().expect("an animation");
    assert_eq!(anim.name(), Some(write::ANIMATION_NAME));
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut parent = vec![None; nodes.len()];
    for n in &nodes {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    let mut trs: Vec<(Vec3, Quat, Vec3)> = nodes
        .iter()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            (Vec3::from(t), Quat::from_array(r), Vec3::from(s))
        })
        .collect();
    let mut frames: Option<usize> = None;
    let mut keyed: Vec<(usize, Vec<Quat>, Option<Vec<Vec3>>)> = Vec::new();
    for ch in anim.channels() {
        let reader = ch.reader(|b| Some(&buffers[b.index()]));
        let n = ch.target().node().index();
        let count = reader.read_inputs().expect("times").count();
        frames = Some(frames.map_or(count, |f: usize| f.max(count)));
        match reader.read_outputs().expect("outputs") {
            gltf::animation::util::ReadOutputs::Rotations(r) => {
                let q: Vec<Quat> = r.into_f32().map(Quat::from_array).collect();
                match keyed.iter_mut().find(|k| k.0 == n) {
                    Some(k) => k.1 = q,
                    None => keyed.push((n, q, None)),
                }
            }
            gltf::animation::util::ReadOutputs::Translations(t) => {
                let t: Vec<Vec3> = t.map(Vec3::from).collect();
                match keyed.iter_mut().find(|k| k.0 == n) {
                    Some(k) => k.2 = Some(t),
                    None => keyed.push((n, Vec::new(), Some(t))),
                }
            }
            _ => panic!("only rotations and translations are written"),
        }
    }
    let frames = frames.expect("channels");
    let mut out = Vec::with_capacity(frames);
    for f in 0..frames {
        for (n, q, t) in &keyed {
            if let Some(q) = q.get(f) {
                trs[*n].1 = *q;
            }
            if let Some(t) = t.as_ref().and_then(|t| t.get(f)) {
                trs[*n].0 = *t;
            }
        }
        let local: Vec<Mat4> = trs
            .iter()
            .map(|(t, r, s)| Mat4::from_scale_rotation_translation(*s, *r, *t))
            .collect();
        let world: Vec<Mat4> = (0..nodes.len())
            .map(|i| {
                let mut chain = vec![i];
                while let Some(p) = parent[*chain.last().expect("chain")] {
                    chain.push(p);
                }
                chain
                    .iter()
                    .rev()
                    .fold(Mat4::IDENTITY, |m, &n| m * local[n])
            })
            .collect();
        out.push(world);
    }
    (doc.animations().count(), out)
}

#[test]
fn every_rig_follows_the_clip_and_its_file_keeps_everything_else() {
    let clip = clip(24);
    for (convention, rig) in rigs() {
        let m = map::find(&rig).expect("map");
        let result = retarget::retarget(&rig, &m, std::slice::from_ref(&clip), &no_contacts())
            .expect("retarget");
        assert_eq!(result.hands.len(), 1, "{convention}: the clip's one hand");
        let a = &result.hands[0].agreement;
        assert!(
            a.median_deg < 0.05 && a.worst_deg < 0.5,
            "{convention}: bone directions {a:?}"
        );
        let bytes = write::with_animation(&rig, &result.tracks, &result.times).expect("write");
        let (animations, worlds) = read_back(&bytes);
        let before = rig.animation_count();
        // A character with clips of its own is told where phrit's goes.
        assert_eq!(
            result
                .notes
                .iter()
                .any(|n| n.contains(&format!("{before} animation(s) of its own"))),
            before > 0,
            "{convention}: {:?}",
            result.notes
        );
        assert_eq!(animations, before + 1, "{convention}: one animation added");
        assert_eq!(worlds.len(), clip.frames.len());
        let errors = direction_errors(&|k| worlds[k].clone(), &result.hands[0].rig, &clip);
        let worst = errors.iter().copied().fold(0.0f32, f32::max);
        assert!(
            worst < 0.5,
            "{convention}: read back, a bone is {worst:.2}° off"
        );
        // Everything else as it was: the written JSON less what was added is the rig's.
        let again = Rig::from_bytes(&bytes, "written").expect("the written file reads");
        for key in [
            "meshes",
            "materials",
            "skins",
            "extensions",
            "extensionsUsed",
            "scenes",
        ] {
            assert_eq!(
                again.json.get(key),
                rig.json.get(key),
                "{convention}: {key} changed"
            );
        }
        assert_eq!(again.nodes.len(), rig.nodes.len());
        for (a, b) in again.nodes.iter().zip(&rig.nodes) {
            assert_eq!(a.name, b.name);
            assert!((a.translation - b.translation).length() < 1e-6);
            assert!(a.rotation.dot(b.rotation).abs() > 1.0 - 1e-6);
        }
        let old_views = rig.json["bufferViews"].as_array().map_or(0, Vec::len);
        assert_eq!(
            again.json["bufferViews"].as_array().expect("views")[..old_views],
            rig.json["bufferViews"].as_array().expect("views")[..],
            "{convention}: the rig's buffer views moved"
        );
        if let (Some(a), Some(b)) = (&again.bin, &rig.bin) {
            assert_eq!(
                &a[..b.len()],
                &b[..],
                "{convention}: the rig's binary data changed"
            );
        }
    }
}

#[test]
fn pinch_and_fist_close_on_each_rig() {
    for (convention, rig) in rigs() {
        let m = map::find(&rig).expect("map");
        for pose in [NamedPose::Pinch, NamedPose::Ok, NamedPose::Fist] {
            let c = preset(pose);
            let r = retarget::retarget(&rig, &m, std::slice::from_ref(&c), &Default::default())
                .expect("retarget");
            let a = &r.hands[0].agreement;
            let name = pose.name();
            // Contacts keep the thumb-index gap in palm lengths; the fist's fingertips come
            // in as far as the clip's (the rigs' proportions differ).
            if pose == NamedPose::Fist {
                assert!(
                    (a.rig_reach[0] - a.clip_reach[0]).abs() < 0.15,
                    "{convention} {name}: reach {:.3} on the rig, {:.3} in the clip",
                    a.rig_reach[0],
                    a.clip_reach[0]
                );
            } else {
                assert!(
                    (a.rig_pinch[0] - a.clip_pinch[0]).abs() < 0.02,
                    "{convention} {name}: pinch gap {:.3} on the rig, {:.3} in the clip",
                    a.rig_pinch[0],
                    a.clip_pinch[0]
                );
            }
            assert!(a.median_deg < 1.0, "{convention} {name}: {a:?}");
        }
    }
}

#[test]
fn a_rig_hand_of_the_other_side_follows_mirrored() {
    let rig = Rig::open(&rigs_dir().join(RIGIFY)).expect("Rigify");
    let m = map::find(&rig).expect("map");
    let c = clip(12);
    let opts = RetargetOptions {
        hands: HandChoice::Both,
        ..no_contacts()
    };
    let r = retarget::retarget(&rig, &m, std::slice::from_ref(&c), &opts).expect("retarget");
    assert_eq!(r.hands.len(), 2);
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("left hand follows the clip's right hand"))
    );
    for d in &r.hands {
        assert!(
            d.agreement.worst_deg < 0.5,
            "{}: {:?}",
            d.rig.bones.hand,
            d.agreement
        );
    }
    // The template has only a right hand.
    let webxr = Rig::open(&template_rig()).expect("template");
    let wm = map::find(&webxr).expect("map");
    let left = RetargetOptions {
        hands: HandChoice::One(Hand::Left),
        ..Default::default()
    };
    let e = retarget::retarget(&webxr, &wm, std::slice::from_ref(&c), &left).expect_err("no left");
    assert!(
        e.to_string().contains("has no left hand (it has: right)"),
        "{e}"
    );
}

#[test]
fn bad_rigs_and_maps_are_refused_with_the_file_named() {
    let bytes = std::fs::read(rigs_dir().join(VRM)).expect("VRM");
    let e = Rig::from_bytes(&bytes[..bytes.len() / 2], "half.vrm").expect_err("truncated");
    assert!(e.to_string().starts_with("half.vrm: not a GLB"), "{e}");
    let e = Rig::from_bytes(b"{\"nodes\": []}", "x.gltf").expect_err("no asset");
    assert!(e.to_string().contains("not a glTF document"), "{e}");
    let cyclic =
        br#"{"asset": {"version": "2.0"}, "nodes": [{"children": [1]}, {"children": [0]}]}"#;
    let e = Rig::from_bytes(cyclic, "c.gltf").expect_err("cycle");
    assert!(e.to_string().contains("c.gltf"), "{e}");
    let nan = br#"{"asset": {"version": "2.0"}, "nodes": [{"translation": [0, 1e999, 0]}]}"#;
    assert!(Rig::from_bytes(nan, "n.gltf").is_err());

    let rig = Rig::open(&rigs_dir().join(RIGIFY)).expect("Rigify");
    let e = map::from_map_file(&rig, "{\"right\": 3}", "m.json").expect_err("bad map");
    assert!(e.to_string().starts_with("m.json: not a bone map"), "{e}");
    let two = r#"{"right": {"wrist": "hand.R", "thumb": ["thumb.01.R", "thumb.02.R"],
        "index": [], "middle": [], "ring": [], "pinky": []}}"#;
    let e = map::from_map_file(&rig, two, "m.json").expect_err("two bones");
    assert!(e.to_string().contains("right thumb: give 3 bones"), "{e}");
    // The found map, written and read back, is the same map.
    let found = map::find(&rig).expect("map");
    let text = serde_json::to_string(&found.to_file(&rig)).expect("json");
    let back = map::from_map_file(&rig, &text, "m.json").expect("round trip");
    assert_eq!(back.hands, found.hands);
    let wrong = text.replace("f_index.02.L", "f_index.02.X");
    let e = map::from_map_file(&rig, &wrong, "m.json").expect_err("unknown node");
    assert!(
        e.to_string().contains("no node named \"f_index.02.X\""),
        "{e}"
    );
}

/// Positions of every joint of a BVH file's frame `f`, by name (its own forward kinematics).
fn bvh_positions(text: &str, f: usize) -> std::collections::HashMap<String, Vec3> {
    let (hier, motion) = text.split_once("MOTION").expect("MOTION");
    let mut joints: Vec<(String, Option<usize>, Vec3, usize)> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut pending: Option<String> = None;
    let mut in_end = false;
    for line in hier.lines().map(str::trim) {
        if let Some(n) = line.strip_prefix("ROOT ").or(line.strip_prefix("JOINT ")) {
            pending = Some(n.to_string());
        } else if line == "End Site" {
            in_end = true;
        } else if line == "{" {
            if let Some(n) = pending.take() {
                joints.push((n, stack.last().copied(), Vec3::ZERO, 0));
                stack.push(joints.len() - 1);
            }
        } else if line == "}" {
            if in_end {
                in_end = false;
            } else {
                stack.pop();
            }
        } else if let Some(o) = line.strip_prefix("OFFSET ") {
            if !in_end {
                let v: Vec<f32> = o
                    .split_whitespace()
                    .map(|x| x.parse().expect("offset"))
                    .collect();
                let j = *stack.last().expect("joint");
                joints[j].2 = Vec3::new(v[0], v[1], v[2]);
            }
        } else if let Some(c) = line.strip_prefix("CHANNELS ") {
            let j = *stack.last().expect("joint");
            joints[j].3 = c
                .split_whitespace()
                .next()
                .expect("count")
                .parse()
                .expect("n");
        }
    }
    let row: Vec<f32> = motion
        .lines()
        .skip(3)
        .nth(f)
        .expect("row")
        .split_whitespace()
        .map(|x| x.parse().expect("value"))
        .collect();
    let mut at = 0;
    let mut rot = vec![Quat::IDENTITY; joints.len()];
    let mut pos = vec![Vec3::ZERO; joints.len()];
    let mut out = std::collections::HashMap::new();
    for (j, (name, parent, offset, channels)) in joints.iter().enumerate() {
        let mut t = *offset;
        if *channels == 6 {
            t = Vec3::new(row[at], row[at + 1], row[at + 2]);
            at += 3;
        }
        let (z, x, y) = (row[at], row[at + 1], row[at + 2]);
        at += 3;
        let local = Quat::from_euler(
            glam::EulerRot::ZXY,
            z.to_radians(),
            x.to_radians(),
            y.to_radians(),
        );
        match parent {
            Some(p) => {
                pos[j] = pos[*p] + rot[*p] * t;
                rot[j] = rot[*p] * local;
            }
            None => {
                pos[j] = t;
                rot[j] = local;
            }
        }
        out.insert(name.clone(), pos[j]);
    }
    out
}

#[test]
fn the_cli_retargets_and_its_bvh_moves_the_rig_bones() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let rig = rigs_dir().join(RIGIFY);
    let r = rig.to_str().expect("path");
    let v = phrit_json(
        &[
            "retarget",
            "--preset",
            "fist",
            "--rig",
            r,
            "--out",
            "fist.glb",
            "--bvh",
            "fist.bvh",
            "--write-map",
            "map.json",
            "--no-contacts",
            "--json",
        ],
        d,
    );
    assert_eq!(v["found_by"], "names (Rigify)");
    assert_eq!(v["frames"], 1);
    assert_eq!(v["hands"][0]["hand"], "right");
    assert!(
        v["hands"][0]["agreement"]["worst_deg"]
            .as_f64()
            .expect("worst")
            < 0.5
    );
    assert_eq!(v["map"]["right"]["index"][0], "f_index.01.R");
    assert!(d.join("fist.glb").exists() && d.join("map.json").exists());
    // BVH: the rig's own bone names, and its forward kinematics bends the index finger as the
    // clip does.
    let text = std::fs::read_to_string(d.join("fist.bvh")).expect("bvh");
    let p = bvh_positions(&text, 0);
    let c = preset(NamedPose::Fist);
    let s: &Skeleton = &c.frames[0];
    let q = s.hand_points();
    let palm = |w: Vec3, i: Vec3, m: Vec3| {
        phrit::skeleton::frames::palm_frame(i - w, m - w).expect("palm")
    };
    let fr = palm(p["hand.R"], p["f_index.01.R"], p["f_middle.01.R"]);
    let fc = palm(q[0], q[5], q[9]);
    for (a, b, ka, kb) in [
        ("f_index.01.R", "f_index.02.R", 5, 6),
        ("f_index.02.R", "f_index.03.R", 6, 7),
        ("thumb.02.R", "thumb.03.R", 2, 3),
    ] {
        let dr = fr.transpose() * (p[b] - p[a]).normalize();
        let dc = fc.transpose() * (q[kb] - q[ka]).normalize();
        let angle = dr.angle_between(dc).to_degrees();
        assert!(angle < 0.5, "BVH {a}→{b}: {angle:.2}° off the clip");
    }
    // A binary rig is written back as binary; the map flag refuses a missing file.
    let out = phrit(
        &[
            "retarget", "--preset", "fist", "--rig", r, "--out", "x.gltf",
        ],
        d,
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("x.gltf: the rig is binary glTF, so the output is too"),
        "{err}"
    );
    assert!(!d.join("x.gltf").exists());
    let vrm = rigs_dir().join("VRMC_vrm_expressions_isBinary_Overridden.vrm");
    let out = phrit(
        &[
            "retarget",
            "--preset",
            "fist",
            "--rig",
            vrm.to_str().expect("p"),
            "--out",
            "y.vrm",
        ],
        d,
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no finger bones found"));
    assert!(!d.join("y.vrm").exists());
}

#[test]
fn a_json_gltf_rig_is_written_back_as_json_with_its_data_inline() {
    // The Rigify GLB as JSON glTF, its binary chunk in a data URI (as exporters write
    // "glTF Embedded").
    use base64::Engine as _;
    let glb = Rig::open(&rigs_dir().join(RIGIFY)).expect("Rigify");
    let mut json = glb.json.clone();
    let bin = glb.bin.clone().expect("a binary chunk");
    json["buffers"][0]["uri"] = serde_json::json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    let text = serde_json::to_vec(&json).expect("json");
    let rig = Rig::from_bytes(&text, "rigify.gltf").expect("JSON rig");
    let m = map::find(&rig).expect("map");
    let c = clip(6);
    let r =
        retarget::retarget(&rig, &m, std::slice::from_ref(&c), &no_contacts()).expect("retarget");
    let out = write::with_animation(&rig, &r.tracks, &r.times).expect("write");
    assert_eq!(out[0], b'{', "JSON glTF stays JSON");
    let back: serde_json::Value = serde_json::from_slice(&out).expect("JSON");
    assert_eq!(
        back["buffers"].as_array().map(Vec::len),
        Some(2),
        "a second, inline buffer"
    );
    let (_, worlds) = read_back(&out);
    let errors = direction_errors(&|k| worlds[k].clone(), &r.hands[0].rig, &c);
    assert!(
        errors.iter().all(|&e| e < 0.5),
        "{:?}",
        errors.iter().copied().fold(0.0f32, f32::max)
    );
    // Written elsewhere, a JSON rig that refers to files beside it is refused.
    let mut external = glb.json.clone();
    external["buffers"][0]["uri"] = serde_json::json!("rigify.bin");
    let ext =
        Rig::from_bytes(&serde_json::to_vec(&external).expect("json"), "r.gltf").expect("rig");
    let dir = tempfile::tempdir().expect("tmp");
    let e = write::check_destination(&ext, &rigs_dir().join("r.gltf"), &dir.path().join("o.gltf"))
        .expect_err("elsewhere");
    assert!(e.to_string().contains("same folder"), "{e}");
}
