//! Runs the fast engine's per-frame path on the bundled model, for profilers:
//! `perf record target/release/examples/profile_engine [FRAMES [RESOLUTION]]`, then
//! `perf report` (200 frames at the default resolution by default). Prints the mean ms per
//! frame and the DeformNets' GFLOP per frame.

use phrit::engine::{DEFAULT_RESOLUTION, Engine, LoadedModel, extract_canonical};

fn arg(i: usize, default: usize) -> usize {
    match std::env::args().nth(i).map(|a| a.parse::<usize>()) {
        None => default,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("usage: profile_engine [FRAMES > 0 [RESOLUTION 8..=512]]");
            std::process::exit(2);
        }
    }
}
use phrit::skeleton::kinematics::NamedPose;
use phrit::{Skeleton, Template};

fn main() {
    let frames = arg(1, 200);
    let resolution = arg(2, DEFAULT_RESOLUTION).clamp(8, 512);
    let t = Template::bundled().expect("bundled template");
    let model = LoadedModel::bundled().expect("bundled model");
    let gamma = model.weights.mean_code();
    let s = Skeleton::new(NamedPose::Fist.keypoints(&t.rest), phrit::Hand::Right)
        .expect("the fist preset is a valid skeleton");
    let canonical = extract_canonical(&model.weights, &t, resolution);
    let e = Engine::new(model.weights.clone(), &t.rest, canonical).expect("engine");
    let t0 = std::time::Instant::now();
    for _ in 0..frames {
        std::hint::black_box(e.pose(&s, &gamma).expect("pose"));
    }
    println!(
        "{:.2} ms/frame, {:.3} GFLOP/frame",
        t0.elapsed().as_secs_f64() * 1e3 / frames as f64,
        e.flops_per_frame() as f64 * 1e-9
    );
}
