//! Errors: the crate's failures as [`Fail`] (its message and which Python exception it
//! becomes) and the exception classes `phrit.Error`, `InputError`, `MissingFileError` and
//! `FileError`, made once per interpreter.

use std::path::Path;

use phrit::engine::EngineError;
use phrit::export::ExportError;
use phrit::fit::FitError;
use phrit::formats::FormatError;
use phrit::skeleton::SkeletonError;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// Which Python exception a failure becomes.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// `phrit.InputError` (a `ValueError`): bad arrays, names, or file contents.
    Input,
    /// `phrit.MissingFileError` (a `FileNotFoundError`).
    Missing,
    /// `phrit.FileError` (an `OSError`): reading or writing failed.
    File,
    /// `phrit.Error`.
    Other,
}

/// A failure with the crate's message, convertible to a Python exception (and `Send`, so
/// work without the GIL can return it).
#[derive(Debug)]
pub struct Fail {
    /// The exception it becomes.
    pub kind: Kind,
    /// The crate's message.
    pub msg: String,
}

/// A result whose error converts to a Python exception.
pub type Res<T> = Result<T, Fail>;

/// A `phrit.InputError` with `msg`.
pub fn input(msg: impl Into<String>) -> Fail {
    Fail {
        kind: Kind::Input,
        msg: msg.into(),
    }
}

/// The exception classes, made once: `Error(Exception)` and its subclasses that are also the
/// matching built-in exceptions.
pub struct Errors {
    /// `phrit.Error`.
    pub base: Py<PyType>,
    /// `phrit.InputError`.
    pub input: Py<PyType>,
    /// `phrit.MissingFileError`.
    pub missing: Py<PyType>,
    /// `phrit.FileError`.
    pub file: Py<PyType>,
}

static ERRORS: PyOnceLock<Errors> = PyOnceLock::new();

/// The exception classes (made on first use).
pub fn errors(py: Python<'_>) -> PyResult<&'static Errors> {
    ERRORS.get_or_try_init(py, || {
        let builtins = py.import("builtins")?;
        let ty = builtins.getattr("type")?;
        let make = |name: &str, doc: &str, bases: Bound<'_, PyTuple>| -> PyResult<Py<PyType>> {
            let d = PyDict::new(py);
            d.set_item("__module__", "phrit")?;
            d.set_item("__doc__", doc)?;
            Ok(ty.call1((name, bases, d))?.cast_into::<PyType>()?.unbind())
        };
        let base = make(
            "Error",
            "Base class of every error phrit raises.",
            PyTuple::new(py, [py.get_type::<PyException>()])?,
        )?;
        let sub = |name: &str, doc: &str, builtin: &str| -> PyResult<Py<PyType>> {
            make(
                name,
                doc,
                PyTuple::new(py, [base.bind(py).as_any(), &builtins.getattr(builtin)?])?,
            )
        };
        Ok(Errors {
            input: sub(
                "InputError",
                "Bad input: an array's shape, dtype or values, a name, or a file's contents.",
                "ValueError",
            )?,
            missing: sub(
                "MissingFileError",
                "A file or folder does not exist.",
                "FileNotFoundError",
            )?,
            file: sub("FileError", "Reading or writing a file failed.", "OSError")?,
            base,
        })
    })
}

impl From<Fail> for PyErr {
    fn from(f: Fail) -> PyErr {
        Python::attach(|py| match errors(py) {
            Ok(e) => {
                let ty = match f.kind {
                    Kind::Input => &e.input,
                    Kind::Missing => &e.missing,
                    Kind::File => &e.file,
                    Kind::Other => &e.base,
                };
                PyErr::from_type(ty.bind(py).clone(), f.msg)
            }
            Err(err) => err,
        })
    }
}

/// The kind of a file error: `Missing` for a file that is not there, `File` for one that
/// could not be read or written, else `invalid` (for unusable content).
fn file_kind(f: &phrit::files::FileError, invalid: Kind) -> Kind {
    match f.io_kind() {
        Some(std::io::ErrorKind::NotFound) => Kind::Missing,
        Some(_) => Kind::File,
        None => invalid,
    }
}

/// `Missing` when `path` does not exist, else `otherwise`.
pub fn missing_or(path: &Path, otherwise: Kind) -> Kind {
    if path.exists() {
        otherwise
    } else {
        Kind::Missing
    }
}

impl From<EngineError> for Fail {
    fn from(e: EngineError) -> Fail {
        let kind = match &e {
            EngineError::File(f) => file_kind(f, Kind::File),
            EngineError::Input(_) => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

impl From<phrit::posing::PosingError> for Fail {
    fn from(e: phrit::posing::PosingError) -> Fail {
        match e {
            phrit::posing::PosingError::Engine(x) => x.into(),
            other => input(other.to_string()),
        }
    }
}

impl From<SkeletonError> for Fail {
    fn from(e: SkeletonError) -> Fail {
        input(e.to_string())
    }
}

impl From<FormatError> for Fail {
    fn from(e: FormatError) -> Fail {
        let kind = match &e {
            FormatError::File(f) => file_kind(f, Kind::Input),
            _ => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

impl From<ExportError> for Fail {
    fn from(e: ExportError) -> Fail {
        let kind = match &e {
            ExportError::File(f) => file_kind(f, Kind::Input),
            _ => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

impl From<phrit::animate::AnimateError> for Fail {
    fn from(e: phrit::animate::AnimateError) -> Fail {
        use phrit::animate::AnimateError as A;
        match e {
            A::Export(x) => x.into(),
            A::Model(x) => x.into(),
            other => input(other.to_string()),
        }
    }
}

impl From<FitError> for Fail {
    fn from(e: FitError) -> Fail {
        match e {
            FitError::Engine(e) => e.into(),
            FitError::Cancelled => Fail {
                kind: Kind::Other,
                msg: e.to_string(),
            },
            FitError::Data(_) => Fail {
                kind: Kind::File,
                msg: e.to_string(),
            },
            _ => input(e.to_string()),
        }
    }
}

/// An I/O failure on `path`, as the crate's writers word it.
pub fn io_fail(path: &Path, e: std::io::Error) -> Fail {
    Fail {
        kind: Kind::File,
        msg: format!("{}: cannot write: {e}", path.display()),
    }
}

/// A `phrit.Error` with `e`'s message.
pub fn other(e: impl std::fmt::Display) -> Fail {
    Fail {
        kind: Kind::Other,
        msg: e.to_string(),
    }
}
