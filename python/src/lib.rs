//! `phrit._phrit`: the Python extension module. A thin layer over the `phrit` crate: every
//! computation is a call into its library (the engine, the skeleton, the readers and writers,
//! the fitter, the VJP); these modules convert arrays and errors, and release the GIL around
//! the work. The Python package (`python/phrit/__init__.py`) re-exports it.
//!
//! One module per concept: `model` (`Model`: posing, shape codes), `posed` (`Posed`),
//! `export` (writing meshes and clips), `vjp` (`Model.pose_vjp`), `fitting`
//! (`Model.fit`, `read_scan`), `detect` (hands in images), `formats` (keypoint files),
//! `skeleton` (the skeleton and presets), `retarget` (onto a character's rig), `bench`
//! (speed), `errors` (exceptions), `convert` (arguments and arrays) and `signature` (calls
//! with many parameters).

mod bench;
mod convert;
mod detect;
mod errors;
mod export;
mod fitting;
mod formats;
mod model;
mod posed;
mod retarget;
mod signature;
mod skeleton;
mod track;
mod vjp;

use pyo3::prelude::*;

// The module: the exception classes, `Model`, `Posed`, the functions and two constants (a
// plain comment: a doc comment here would become the module's `__doc__`).
#[pymodule]
fn _phrit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let e = errors::errors(py)?;
    m.add("Error", e.base.bind(py))?;
    m.add("InputError", e.input.bind(py))?;
    m.add("MissingFileError", e.missing.bind(py))?;
    m.add("FileError", e.file.bind(py))?;
    m.add_class::<model::Model>()?;
    m.add_class::<posed::Posed>()?;
    m.add_function(wrap_pyfunction!(skeleton::skeleton, m)?)?;
    m.add_function(wrap_pyfunction!(formats::read_keypoints, m)?)?;
    m.add_function(wrap_pyfunction!(formats::write_pose, m)?)?;
    m.add_function(wrap_pyfunction!(export::export, m)?)?;
    m.add_function(wrap_pyfunction!(bench::bench_engine, m)?)?;
    m.add_function(wrap_pyfunction!(fitting::read_scan, m)?)?;
    m.add_function(wrap_pyfunction!(detect::detect, m)?)?;
    m.add_function(wrap_pyfunction!(detect::read_image, m)?)?;
    m.add_function(wrap_pyfunction!(track::track, m)?)?;
    m.add_function(wrap_pyfunction!(retarget::retarget, m)?)?;
    m.add_function(wrap_pyfunction!(bench::threads, m)?)?;
    m.add_function(wrap_pyfunction!(skeleton::preset, m)?)?;
    m.add_function(wrap_pyfunction!(skeleton::presets, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_RESOLUTION", phrit::engine::DEFAULT_RESOLUTION)?;
    Ok(())
}
