//! Criterion benchmarks of the per-frame path on the bundled model: the fast engine at the drag
//! level of detail and at the default resolution, LBS on the same mesh, RefNet extraction at
//! 128³, the engine's GEMM kernel, and one fitting step's pass through PHRIT and back (the
//! hand-written reverse pass on the fit's 64³ mesh). `phrit bench` reports the README's table (with the
//! training framework's forward pass beside it); this is the statistically careful view.

use criterion::{Criterion, criterion_group, criterion_main};
use phrit::engine::{DEFAULT_RESOLUTION, DRAG_RESOLUTION, Engine, LoadedModel, extract_canonical};
use phrit::skeleton::kinematics::NamedPose;
use phrit::{Skeleton, Template};

fn engine(c: &mut Criterion) {
    let t = Template::bundled().unwrap();
    let model = LoadedModel::bundled().unwrap();
    let gamma = model.weights.mean_code();
    let s = Skeleton::new(NamedPose::Fist.keypoints(&t.rest), phrit::Hand::Right).unwrap();
    for (name, r) in [("drag", DRAG_RESOLUTION), ("default", DEFAULT_RESOLUTION)] {
        let canonical = extract_canonical(&model.weights, &t, r);
        let e = Engine::new(model.weights.clone(), &t.rest, canonical.clone()).unwrap();
        c.bench_function(&format!("phrit frame {name} ({r}³)"), |b| {
            b.iter(|| e.pose(&s, &gamma).unwrap())
        });
        c.bench_function(&format!("lbs frame {name} ({r}³)"), |b| {
            b.iter(|| {
                let tr = phrit::lbs::part_transforms(&t.rest, &s);
                let p = phrit::lbs::blend(&canonical.mesh.positions, &canonical.weights, &tr);
                phrit::geometry::vertex_normals(&p, &canonical.mesh.triangles)
            })
        });
    }
    let mut g = c.benchmark_group("extraction");
    g.sample_size(10);
    g.bench_function("refnet extraction 128³", |b| {
        b.iter(|| extract_canonical(&model.weights, &t, 128))
    });
    g.finish();
    c.bench_function("gemm 256x96x96", |b| {
        let a = vec![0.01f32; 256 * 96];
        let w = vec![0.02f32; 96 * 96];
        let mut out = vec![0.0f32; 256 * 96];
        b.iter(|| phrit::engine::kernel::matmul_t(256, 96, 96, &a, &w, &mut out))
    });
}

fn fit_step(c: &mut Criterion) {
    use phrit::fit::shared::surface::{DiffSurface, Features};
    let t = Template::bundled().unwrap();
    let model = LoadedModel::bundled().unwrap();
    let gamma = model.weights.mean_code();
    let s = Skeleton::new(NamedPose::Relaxed.keypoints(&t.rest), phrit::Hand::Right).unwrap();
    let canonical = model.canonical(&t, 64).unwrap();
    let surface = DiffSurface::phrit_fast(&model.weights, &canonical, &t.rest);
    let feats = Features::of(&t.rest, &s);
    let dv = vec![glam::Vec3::new(0.3, -0.2, 0.1); surface.vertices()];
    c.bench_function("fit step: phrit forward + reverse (64³)", |b| {
        b.iter(|| {
            let f = surface.forward(&feats, &gamma);
            surface.backward(&feats, f, &dv)
        })
    });
}

criterion_group!(benches, engine, fit_step);
criterion_main!(benches);
