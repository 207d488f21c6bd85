//! glTF/GLB and OBJ export: content read back by the gltf and tobj crates, skinning that
//! re-poses, textures, and atomic failure.

use crate::common;

use glam::{Mat4, Quat, Vec3};
use phrit::export::{self, ExportError, ExportMesh, Texture};
use phrit::lbs;
use phrit::skeleton::kinematics::NamedPose;

fn png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 8, |x, y| image::Rgb([x as u8 * 16, y as u8 * 32, 90]));
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .unwrap();
    bytes
}

fn fist() -> (
    phrit::Template,
    phrit::Skeleton,
    phrit::template::RenderMesh,
) {
    let t = common::template();
    let s = NamedPose::Fist.skeleton(&t.rest).unwrap();
    let m = lbs::pose(&t, &s);
    (t, s, m)
}

#[test]
fn glb_round_trips_with_skin_and_texture() {
    let (t, s, mesh) = fist();
    let skin = export::skin_for(&t, &s);
    let tex = Texture::from_bytes(png()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fist.glb");
    let written = export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: Some(&skin),
            texture: Some(&tex),
        },
    )
    .unwrap();
    assert_eq!(written, vec![path.clone()]);

    let (doc, buffers, images) = gltf::import(&path).unwrap();
    assert_eq!(images.len(), 1);
    assert_eq!((images[0].width, images[0].height), (16, 8));
    let node = doc.nodes().find(|n| n.mesh().is_some()).unwrap();
    let prim = node.mesh().unwrap().primitives().next().unwrap();
    let r = prim.reader(|b| Some(&buffers[b.index()]));
    let pos: Vec<Vec3> = r.read_positions().unwrap().map(Vec3::from).collect();
    assert_eq!(pos, mesh.positions);
    let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx.len(), mesh.triangles.len() * 3);
    assert!(
        prim.material()
            .pbr_metallic_roughness()
            .base_color_texture()
            .is_some()
    );

    // The skin: 16 MANO-named joints and 5 tips; at the bind pose, skinning reproduces the vertices.
    let gskin = node.skin().unwrap();
    let names: Vec<String> = gskin
        .joints()
        .map(|j| j.name().unwrap().to_string())
        .collect();
    assert_eq!(names.len(), 21);
    assert_eq!(names[20], "pinky4");
    assert_eq!(names[0], "wrist");
    assert_eq!(names[4], "index1");
    let sr = gskin.reader(|b| Some(&buffers[b.index()]));
    let ibm: Vec<Mat4> = sr
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    let globals = global_transforms(&doc, &names, None);
    let joints: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
    let skinned = skin_vertices(&pos, &joints, &weights, &globals, &ibm);
    for (a, b) in skinned.iter().zip(&pos) {
        assert!(a.distance(*b) < 1e-5, "bind pose must be the exported pose");
    }

    // Re-posing: bend the index finger at its knuckle; the index tip moves, the pinky doesn't.
    let bent = global_transforms(&doc, &names, Some(("index1", Quat::from_rotation_y(0.6))));
    let moved = skin_vertices(&pos, &joints, &weights, &bent, &ibm);
    let part_of = t.dominant_parts();
    let mut index_moved = 0.0f32;
    let mut pinky_moved = 0.0f32;
    for (r_i, &g) in t.render_to_geometry.iter().enumerate() {
        let d = moved[r_i].distance(pos[r_i]);
        match part_of[g as usize] {
            6 => index_moved = index_moved.max(d),
            15 => pinky_moved = pinky_moved.max(d),
            _ => {}
        }
    }
    assert!(index_moved > 0.01, "index tip moved {index_moved}");
    assert!(pinky_moved < 1e-6, "pinky moved {pinky_moved}");
}

fn global_transforms(
    doc: &gltf::Document,
    names: &[String],
    edit: Option<(&str, Quat)>,
) -> Vec<Mat4> {
    fn walk(
        n: gltf::Node,
        parent: Mat4,
        edit: Option<(&str, Quat)>,
        out: &mut std::collections::HashMap<String, Mat4>,
    ) {
        let (t, r, s) = n.transform().decomposed();
        let mut rot = Quat::from_array(r);
        if let Some((name, q)) = edit
            && n.name() == Some(name)
        {
            rot *= q;
        }
        let local = Mat4::from_scale_rotation_translation(Vec3::from(s), rot, Vec3::from(t));
        let g = parent * local;
        out.insert(n.name().unwrap_or("").to_string(), g);
        for c in n.children() {
            walk(c, g, edit, out);
        }
    }
    let mut map = std::collections::HashMap::new();
    for n in doc.default_scene().unwrap().nodes() {
        walk(n, Mat4::IDENTITY, edit, &mut map);
    }
    names.iter().map(|n| map[n]).collect()
}

fn skin_vertices(
    pos: &[Vec3],
    joints: &[[u16; 4]],
    weights: &[[f32; 4]],
    globals: &[Mat4],
    ibm: &[Mat4],
) -> Vec<Vec3> {
    pos.iter()
        .zip(joints.iter().zip(weights))
        .map(|(&p, (j, w))| {
            let mut m = Mat4::ZERO;
            for k in 0..4 {
                m += (globals[j[k] as usize] * ibm[j[k] as usize]) * w[k];
            }
            m.transform_point3(p)
        })
        .collect()
}

#[test]
fn gltf_json_is_self_contained() {
    let (_, _, mesh) = fist();
    let tex = Texture::from_bytes(png()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fist.gltf");
    export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: None,
            texture: Some(&tex),
        },
    )
    .unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "one file, no side files"
    );
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("data:application/octet-stream;base64,"));
    let (doc, _, images) = gltf::import(&path).unwrap();
    assert_eq!(images.len(), 1);
    assert_eq!(doc.meshes().count(), 1);
    assert!(doc.skins().next().is_none());
}

#[test]
fn obj_with_mtl_and_texture_copy() {
    let (_, _, mesh) = fist();
    let bytes = png();
    let tex = Texture::from_bytes(bytes.clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fist.obj");
    let files = export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: None,
            texture: Some(&tex),
        },
    )
    .unwrap();
    assert_eq!(files.len(), 3);
    assert_eq!(
        std::fs::read(dir.path().join("fist_albedo.png")).unwrap(),
        bytes
    );
    let (models, materials) = tobj::load_obj(
        &path,
        &tobj::LoadOptions {
            single_index: true,
            triangulate: true,
            ..Default::default()
        },
    )
    .unwrap();
    let materials = materials.unwrap();
    assert_eq!(
        materials[0].diffuse_texture.as_deref(),
        Some("fist_albedo.png")
    );
    let m = &models[0].mesh;
    assert_eq!(m.positions.len(), mesh.positions.len() * 3);
    assert_eq!(m.indices.len(), mesh.triangles.len() * 3);
    // v is flipped for OBJ.
    assert!((m.texcoords[1] - (1.0 - mesh.uvs[0].y)).abs() < 1e-6);
}

#[test]
fn failed_exports_leave_nothing_behind() {
    let (_, _, mesh) = fist();
    let dir = tempfile::tempdir().unwrap();
    let ok = ExportMesh {
        mesh: &mesh,
        skin: None,
        texture: None,
    };

    let e = export::export(&dir.path().join("hand.stl"), &ok).unwrap_err();
    assert!(matches!(e, ExportError::UnknownFormat { .. }));
    let e = export::export(&dir.path().join("missing/hand.glb"), &ok).unwrap_err();
    assert!(
        e.to_string().contains("missing/hand.glb: cannot write"),
        "{e}"
    );

    // A previous file survives a failed export to the same path.
    let path = dir.path().join("hand.glb");
    export::export(&path, &ok).unwrap();
    let before = std::fs::read(&path).unwrap();
    let mut bad = mesh.clone();
    bad.positions[10].x = f32::NAN;
    let e = export::export(
        &path,
        &ExportMesh {
            mesh: &bad,
            skin: None,
            texture: None,
        },
    )
    .unwrap_err();
    assert!(matches!(e, ExportError::BadMesh(_)));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporary files: {names:?}");

    assert!(Texture::from_bytes(b"not an image".to_vec()).is_err());
    let gif = b"GIF89a\x01\x00\x01\x00\x00\x00\x00;".to_vec();
    assert!(
        Texture::from_bytes(gif)
            .unwrap_err()
            .to_string()
            .contains("not supported")
    );
}

/// The numbers of a `.usda` array attribute's first value list after `key`.
/// Asserts that two USD layers hold the same specs with the same fields and values.
fn assert_same_layer(a: &dyn openusd::sdf::AbstractData, b: &dyn openusd::sdf::AbstractData) {
    let sorted = |d: &dyn openusd::sdf::AbstractData| {
        let mut paths = d.spec_paths();
        paths.sort_by_key(|p| p.to_string());
        paths
    };
    let paths = sorted(a);
    assert_eq!(paths, sorted(b));
    assert!(paths.len() > 20, "{} specs", paths.len());
    for p in &paths {
        let mut fields = a.list_fields(p).unwrap_or_default();
        fields.sort();
        let mut other = b.list_fields(p).unwrap_or_default();
        other.sort();
        assert_eq!(fields, other, "{p}");
        for f in &fields {
            assert_eq!(
                a.get_field(p, f).unwrap(),
                b.get_field(p, f).unwrap(),
                "{p} {f}"
            );
        }
    }
}

fn usda_count(text: &str, key: &str) -> usize {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("{key} in the layer"));
    let rest = &text[at..];
    let open = rest.find("= [").expect("= [") + 3;
    let close = open + rest[open..].find(']').expect("]");
    rest[open..close]
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .count()
}

#[test]
fn usd_skinned_animated_point_cache_and_packaged() {
    let (t, s, m) = fist();
    let dir = tempfile::tempdir().unwrap();
    let skin = export::skin_for(&t, &t.rest);
    let rest_mesh = lbs::pose(&t, &t.rest);
    let texture = Texture::from_bytes(png()).unwrap();
    let e = ExportMesh {
        mesh: &rest_mesh,
        skin: Some(&skin),
        texture: Some(&texture),
    };
    // A UsdSkel clip: the skeleton, the binding, and two frames of joint motion.
    let animation = export::JointAnimation {
        times: vec![0.0, 0.5],
        world_from_joint: vec![
            export::joint_transforms(&t.rest),
            export::joint_transforms(&s),
        ],
    };
    let path = dir.path().join("clip.usda");
    let files = export::export_animated(&path, &e, &animation).unwrap();
    assert_eq!(files, vec![path.clone(), dir.path().join("clip.png")]);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("#usda 1.0\n"));
    for needle in [
        "def SkelRoot \"Hand\"",
        "def Skeleton \"Skeleton\"",
        "def SkelAnimation \"Motion\"",
        "rel skel:skeleton = </Hand/Skeleton>",
        "timeCodesPerSecond = 2",
        "asset inputs:file = @clip.png@",
        "upAxis = \"Y\"",
    ] {
        assert!(text.contains(needle), "{needle}");
    }
    assert_eq!(
        usda_count(&text, "uniform token[] joints"),
        skin.names.len()
    );
    assert_eq!(
        usda_count(&text, "int[] faceVertexIndices"),
        3 * rest_mesh.triangles.len()
    );
    assert_eq!(
        usda_count(&text, "int[] primvars:skel:jointIndices"),
        4 * rest_mesh.positions.len()
    );
    assert_eq!(
        text.matches("                0: [").count(),
        2,
        "frame 0: translations, rotations"
    );
    assert_eq!(
        text.matches("                1: [").count(),
        2,
        "frame 1 at time code 1"
    );
    // A point cache: every frame's points.
    let cache = export::usd::PointCache {
        times: vec![0.0, 1.0 / 30.0],
        positions: vec![rest_mesh.positions.clone(), m.positions.clone()],
        normals: vec![rest_mesh.normals.clone(), m.normals.clone()],
    };
    let plain = ExportMesh {
        mesh: &rest_mesh,
        skin: None,
        texture: None,
    };
    let p = dir.path().join("cache.usda");
    export::usd::write(&p, &plain, export::usd::Motion::Points(&cache), 30.0).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("def Xform \"Hand\"") && text.contains("point3f[] points.timeSamples"));
    assert!(!text.contains("Skeleton"));
    // A short cache is refused, and leaves nothing.
    let short = export::usd::PointCache {
        positions: vec![rest_mesh.positions.clone()],
        ..cache.clone()
    };
    let bad = dir.path().join("bad.usda");
    assert!(export::usd::write(&bad, &plain, export::usd::Motion::Points(&short), 30.0).is_err());
    assert!(!bad.exists());
    // An animation without a skin, and a scene without hands, are refused by name.
    let e3 = export::export_animated(&bad, &plain, &animation).unwrap_err();
    assert!(e3.to_string().contains("an animation needs a skin"), "{e3}");
    let e3 = export::export_animated_scene(
        &bad,
        &[(plain.clone(), &animation, phrit::hand::Hand::Right)],
    )
    .unwrap_err();
    assert!(e3.to_string().contains("an animation needs a skin"), "{e3}");
    let e3 = export::export_scene(&bad, &[]).unwrap_err();
    assert!(e3.to_string().contains("the scene has no hands"), "{e3}");
    assert!(!bad.exists());
    // USDZ: an uncompressed zip, the layer first, every file's data 64-byte aligned.
    let z = dir.path().join("pose.usdz");
    export::export(&z, &e).unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&z).unwrap()).unwrap();
    assert_eq!(archive.len(), 2);
    for i in 0..archive.len() {
        let f = archive.by_index(i).unwrap();
        assert_eq!(f.compression(), zip::CompressionMethod::Stored);
        let name = f.name().unwrap().to_string();
        assert_eq!(f.data_start().unwrap() % 64, 0, "{name} is aligned");
        if i == 0 {
            assert_eq!(name, "pose.usdc");
        }
    }
    // Binary USD: the same clip as .usdc holds the same layer as the text, spec for spec and
    // field for field (read back by openusd; usd-core checks it in CI).
    let crate_path = dir.path().join("clip.usdc");
    export::export_animated(&crate_path, &e, &animation).unwrap();
    let bytes = std::fs::read(&crate_path).unwrap();
    assert!(bytes.starts_with(b"PXR-USDC"));
    assert!(bytes.len() * 2 < std::fs::metadata(&path).unwrap().len() as usize);
    std::fs::create_dir(dir.path().join("again")).unwrap();
    let again = dir.path().join("again/clip.usdc");
    export::export_animated(&again, &e, &animation).unwrap();
    assert!(
        std::fs::read(&again).unwrap() == bytes,
        "the crate layer is reproducible"
    );
    assert_same_layer(
        &openusd::usda::read_file(&path).unwrap(),
        &*openusd::usdc::read_file(&crate_path).unwrap(),
    );
    // Two hands in one layer: a prim each under /Hands, each with its own skeleton, binding,
    // material and texture file.
    let two = dir.path().join("two.usda");
    let files =
        export::export_scene(&two, &[(e.clone(), "right hand"), (e.clone(), "left hand")]).unwrap();
    assert_eq!(
        files,
        vec![
            two.clone(),
            dir.path().join("two-righthand.png"),
            dir.path().join("two-lefthand.png")
        ]
    );
    let text = std::fs::read_to_string(&two).unwrap();
    for needle in [
        "defaultPrim = \"Hands\"",
        "def Xform \"Hands\" (\n    kind = \"assembly\"",
        "    def SkelRoot \"RightHand\"",
        "    def SkelRoot \"LeftHand\"",
        "rel skel:skeleton = </Hands/RightHand/Skeleton>",
        "rel skel:skeleton = </Hands/LeftHand/Skeleton>",
        "rel material:binding = </Hands/LeftHand/Materials/Skin>",
        "asset inputs:file = @two-lefthand.png@",
    ] {
        assert!(text.contains(needle), "{needle}");
    }
    assert!(!text.contains("</Hand/"), "no path of a one-hand layer");
    assert_eq!(
        text.matches("uniform token[] joints").count(),
        2,
        "a skeleton per hand"
    );
    // Animated, both hands move in one layer; a hand without a skin is refused, leaving nothing.
    let anim = dir.path().join("two-clip.usdz");
    let items = [
        (e.clone(), &animation, phrit::hand::Hand::Right),
        (e.clone(), &animation, phrit::hand::Hand::Left),
    ];
    assert_eq!(
        export::export_animated_scene(&anim, &items).unwrap(),
        vec![anim.clone()]
    );
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&anim).unwrap()).unwrap();
    assert_eq!(archive.len(), 3, "the layer and a texture per hand");
    // The package's binary layer is the text layer, re-encoded.
    let inner = dir.path().join("two-clip-inner.usdc");
    std::io::copy(
        &mut archive.by_index(0).unwrap(),
        &mut std::fs::File::create(&inner).unwrap(),
    )
    .unwrap();
    let text = dir.path().join("two-clip.usda");
    export::export_animated_scene(&text, &items).unwrap();
    assert_same_layer(
        &openusd::usda::read_file(&text).unwrap(),
        &*openusd::usdc::read_file(&inner).unwrap(),
    );
    let layer = std::fs::read_to_string(&text).unwrap();
    assert_eq!(
        layer.matches("def SkelAnimation \"Motion\"").count(),
        2,
        "an animation per hand"
    );
    assert!(layer.contains("rel skel:animationSource = </Hands/LeftHand/Skeleton/Motion>"));
    let unskinned = ExportMesh {
        skin: None,
        ..e.clone()
    };
    let bad = dir.path().join("bad-two.usda");
    let items = [
        (e.clone(), &animation, phrit::hand::Hand::Right),
        (unskinned, &animation, phrit::hand::Hand::Left),
    ];
    assert!(export::export_animated_scene(&bad, &items).is_err());
    assert!(!bad.exists());
}
