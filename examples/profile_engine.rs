//! Runs the fast engine's per-frame path on the bundled model at the default resolution, for
//! profilers: `perf record target/release/examples/profile_engine 300`, then `perf report`.
//! Prints the mean ms per frame and the DeformNets' GFLOP per frame.

use phrit::engine::{DEFAULT_RESOLUTION, Engine, LoadedModel, extract_canonical};
use phrit::skeleton::kinematics::NamedPose;
use phrit::{Skeleton, Template};

fn main() {
    let frames: usize = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 200,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("usage: profile_engine [FRAMES > 0]");
            std::process::exit(2);
        }
    };
    let t = Template::bundled().expect("bundled template");
    let model = LoadedModel::bundled().expect("bundled model");
    let gamma = model.weights.mean_code();
    let s = Skeleton::new(NamedPose::Fist.keypoints(&t.rest), phrit::Hand::Right)
        .expect("the fist preset is a valid skeleton");
    let canonical = extract_canonical(&model.weights, &t, DEFAULT_RESOLUTION);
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
