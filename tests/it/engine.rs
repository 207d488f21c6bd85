//! The fast engine against the reference (training-framework) inference: same weights, same
//! canonical mesh, same poses, to ≤ 1e-4 m per vertex; weights read from safetensors equal the
//! in-memory ones; bad files and inputs give errors.

use burn::module::{Module, ModuleMapper, Param};
use burn::tensor::{Device, Distribution, Tensor};
use phrit::engine::{Engine, EngineError, Weights, refnet_sdf};
use phrit::model::infer::{Canonical, pose};
use phrit::model::{Phrit, PhritConfig, RefNetConfig};
use phrit::skeleton::kinematics::NamedPose;
use phrit::{Hand, Skeleton, Template};

struct Noise(f64);

impl ModuleMapper for Noise {
    fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let t = p.val();
        let noise = Tensor::random(t.shape(), Distribution::Normal(0.0, self.0), &t.device());
        Param::from_tensor(t + noise)
    }
}

fn config() -> PhritConfig {
    PhritConfig::new(RefNetConfig::new().with_width(32).with_hidden(3), 3).with_deform_width(32)
}

/// A small model whose DeformNets are far from the identity.
fn random_model(d: &Device) -> Phrit {
    d.seed(11);
    config().init(d).map(&mut Noise(0.08)).with_stable_ids()
}

fn skeletons(t: &Template) -> Vec<Skeleton> {
    let mut out = Vec::new();
    for (k, preset) in [
        NamedPose::Fist,
        NamedPose::Spread,
        NamedPose::Pinch,
        NamedPose::Open,
    ]
    .into_iter()
    .enumerate()
    {
        let mut kp = preset.keypoints(&t.rest);
        let s = 0.9 + 0.1 * k as f32;
        for p in &mut kp {
            *p *= s;
        }
        out.push(Skeleton::new(kp, Hand::Right).unwrap());
    }
    out
}

#[test]
fn engine_matches_the_reference_inference() {
    let d = Device::flex();
    let model = random_model(&d);
    let t = Template::bundled().unwrap();
    let canonical = Canonical::template(&t);
    let weights = Weights::from_model(&model);
    // Two shape codes in turn: the engine caches γ's fold into the first layers.
    let codes: [Vec<f32>; 2] =
        [0.7f32, 0.3].map(|f| (0..128).map(|i| (i as f32 * f).sin() * 0.3).collect());
    let engine = Engine::new(weights, &t.rest, canonical.clone()).unwrap();
    assert!(engine.pairs() >= canonical.mesh.positions.len());
    for (k, s) in skeletons(&t).into_iter().enumerate() {
        let gamma = &codes[k % 2];
        let reference = pose(&model, &t, &canonical, &s, gamma, &d);
        let fast = engine.pose(&s, gamma).unwrap();
        let lbs = phrit::lbs::pose_geometry(&t, &s);
        let worst = fast
            .positions
            .iter()
            .zip(&reference)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        let moved = reference
            .iter()
            .zip(&lbs)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-4, "engine is {worst} m from the reference");
        // The comparison is meaningful: the nets deform well away from the baseline.
        assert!(
            moved > 2e-3,
            "the random nets only moved vertices {moved} m"
        );
        assert!(fast.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
    }
}

#[test]
fn fast_sdf_matches_refnet() {
    let d = Device::flex();
    let model = random_model(&d);
    let weights = Weights::from_model(&model);
    let pts: Vec<glam::Vec3> = (0..1000)
        .map(|i| {
            let f = i as f32;
            glam::Vec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.07).sin()) * 0.12
        })
        .collect();
    let flat: Vec<f32> = pts.iter().flat_map(|p| p.to_array()).collect();
    let x = Tensor::<1>::from_floats(flat.as_slice(), &d).reshape([pts.len(), 3]);
    let reference: Vec<f32> = model.refnet.forward(x).into_data().try_to_vec().unwrap();
    let fast = refnet_sdf(&weights, &pts);
    for (a, b) in fast.iter().zip(&reference) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
}

#[test]
fn weights_load_from_a_model_directory() {
    let d = Device::flex();
    let model = random_model(&d);
    let dir = tempfile::tempdir().unwrap();
    phrit::train::save_weights(&model, &dir.path().join("model.safetensors")).unwrap();
    let cfg = serde_json::json!({ "model": config() });
    std::fs::write(dir.path().join("config.json"), cfg.to_string()).unwrap();
    let loaded = Weights::load(dir.path()).unwrap();
    let memory = Weights::from_model(&model);
    assert_eq!(loaded.codes, memory.codes);
    assert_eq!(
        loaded.refnet.layers[1].weight,
        memory.refnet.layers[1].weight
    );
    for p in 0..16 {
        for (a, b) in loaded.deform[p].iter().zip(&memory.deform[p]) {
            assert_eq!(a.layers[0].weight, b.layers[0].weight);
            assert_eq!(a.output.bias, b.output.bias);
        }
        for (a, b) in loaded.inverse[p].iter().zip(&memory.inverse[p]) {
            assert_eq!(a.layers[1].weight, b.layers[1].weight);
        }
    }
    assert_eq!(loaded.bones.output.weight, memory.bones.output.weight);
}

#[test]
fn bad_weights_and_inputs_give_errors() {
    let d = Device::flex();
    let model = random_model(&d);
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("model.safetensors");
    phrit::train::save_weights(&model, &st).unwrap();
    // A model of another shape.
    let other = serde_json::json!({ "model": config().with_deform_width(48) });
    std::fs::write(dir.path().join("config.json"), other.to_string()).unwrap();
    let e = Weights::load(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("model.safetensors") && e.contains("shape"),
        "{e}"
    );
    // Truncated file.
    let bytes = std::fs::read(&st).unwrap();
    std::fs::write(&st, &bytes[..bytes.len() / 2]).unwrap();
    let cfg = serde_json::json!({ "model": config() });
    std::fs::write(dir.path().join("config.json"), cfg.to_string()).unwrap();
    let e = Weights::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("model.safetensors"), "{e}");
    // Garbage config.
    std::fs::write(dir.path().join("config.json"), "{ nope").unwrap();
    let e = Weights::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("config.json"), "{e}");
    // Shape code of the wrong width, or NaN.
    let t = Template::bundled().unwrap();
    let engine = Engine::new(
        Weights::from_model(&model),
        &t.rest,
        Canonical::template(&t),
    )
    .unwrap();
    // A DeformNet whose first layer takes one input too many.
    let mut w = Weights::from_model(&model);
    let l = &mut w.deform[3][1].layers[0];
    l.d_in += 1;
    l.weight.extend(vec![0.0; l.d_out]);
    let e = Engine::new(w, &t.rest, Canonical::template(&t))
        .err()
        .expect("a wrong first layer is an error")
        .to_string();
    assert!(e.contains("part 3") && e.contains("inputs"), "{e}");
    let s = &skeletons(&t)[0];
    assert!(matches!(
        engine.pose(s, &[0.0; 5]),
        Err(EngineError::Input(_))
    ));
    let mut g = vec![0.0; 128];
    g[3] = f32::NAN;
    assert!(matches!(engine.pose(s, &g), Err(EngineError::Input(_))));
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_path_matches_the_cpu_engine() {
    use phrit::engine::gpu::GpuEngine;
    let d = Device::flex();
    let model = random_model(&d);
    let t = Template::bundled().unwrap();
    let engine = Engine::new(
        Weights::from_model(&model),
        &t.rest,
        Canonical::template(&t),
    )
    .unwrap();
    let Some(gpu) = GpuEngine::new(&engine) else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI installs Mesa's lavapipe, so wgpu must find an adapter"
        );
        eprintln!("skipped: no wgpu adapter");
        return;
    };
    eprintln!("wgpu adapter: {}", gpu.adapter);
    let gamma: Vec<f32> = (0..128).map(|i| (i as f32 * 0.3).cos() * 0.2).collect();
    for s in skeletons(&t) {
        let cpu = engine.pose_positions(&s, &gamma).unwrap();
        let gpu = gpu.pose_positions(&engine, &s, &gamma).unwrap();
        let worst = cpu
            .iter()
            .zip(&gpu)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-4, "GPU is {worst} m from the CPU engine");
    }
}
