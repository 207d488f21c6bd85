//! Speed: `bench_engine` (the Rust engine's `phrit bench` rows, measured in this process) and
//! `threads` (the Rust thread pool's size).

use phrit::Template;
use pyo3::prelude::*;

use crate::errors::{Res, other};

/// The Rust engine's `phrit bench` rows (a JSON string) for `resolutions`, measured in this
/// process by the crate's `phrit::bench::run`, as `phrit bench --json` prints them.
#[pyfunction]
#[pyo3(signature = (resolutions=vec![160], frames=20))]
pub fn bench_engine(py: Python<'_>, resolutions: Vec<usize>, frames: usize) -> PyResult<String> {
    Ok(py.detach(|| -> Res<String> {
        let device = burn::tensor::Device::flex();
        let folder = phrit::engine::ModelFolder::open(None).map_err(other)?;
        let (framework, _, _) = phrit::train::load_model(folder.path(), &device).map_err(other)?;
        let weights = phrit::engine::Weights::load(folder.path())?;
        let t = Template::bundled().map_err(other)?;
        let opts = phrit::bench::BenchOptions {
            resolutions,
            frames,
            print_machine: false,
            ..Default::default()
        };
        let rows = phrit::bench::run(&weights, &framework, &t, &opts, None);
        serde_json::to_string(&rows).map_err(other)
    })?)
}

/// The number of threads the Rust side runs batches on.
#[pyfunction]
pub fn threads() -> usize {
    rayon::current_num_threads()
}
