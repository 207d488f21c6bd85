//! Call signatures bound by hand, for the calls with more parameters than a Rust function
//! should take (`Model.export`, `Model.animate`, `Model.pose_vjp`, `Model.fit`,
//! `read_keypoints`): such a call takes `*args, **kwargs` and binds them here into an options
//! struct, by pyo3's own rules and with its messages (too many positional arguments, an
//! unexpected or repeated keyword, missing required arguments, `argument 'name': ...` for a
//! value of the wrong type), and its `text_signature` is the one pyo3 would have generated, so
//! Python sees the same signature and the same errors.

use pyo3::conversion::FromPyObjectOwned;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};

/// A call's parameters: all positional-or-keyword, the first `required` of them without a
/// default.
pub struct Signature {
    /// The name errors give the call: `Model.fit` or `read_keypoints`.
    pub name: &'static str,
    /// The parameters, in order.
    pub params: &'static [&'static str],
    /// How many leading parameters are required.
    pub required: usize,
}

/// A call's arguments bound to its [`Signature`]'s parameters.
pub struct Args<'py> {
    params: &'static [&'static str],
    values: Vec<Option<Bound<'py, PyAny>>>,
}

impl Signature {
    /// Binds `args` and `kwargs` to the parameters as pyo3's generated code does: positional
    /// arguments first, then keywords in order, then the check for missing required ones.
    pub fn bind<'py>(
        &self,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Args<'py>> {
        let n = self.params.len();
        if args.len() > n {
            return Err(self.too_many_positional(args.len()));
        }
        let mut values: Vec<Option<Bound<'py, PyAny>>> = args.iter().map(Some).collect();
        values.resize_with(n, || None);
        for (key, value) in kwargs.into_iter().flat_map(|k| k.iter()) {
            let name = key.cast::<PyString>().ok().and_then(|k| k.to_cow().ok());
            let Some(i) = name.and_then(|k| self.params.iter().position(|p| *p == k)) else {
                return Err(PyTypeError::new_err(format!(
                    "{}() got an unexpected keyword argument '{key}'",
                    self.name
                )));
            };
            if values[i].replace(value).is_some() {
                return Err(PyTypeError::new_err(format!(
                    "{}() got multiple values for argument '{}'",
                    self.name, self.params[i]
                )));
            }
        }
        let missing: Vec<&str> = self.params[..self.required]
            .iter()
            .zip(&values)
            .filter(|(_, v)| v.is_none())
            .map(|(p, _)| *p)
            .collect();
        if !missing.is_empty() {
            return Err(self.missing_positional(&missing));
        }
        Ok(Args {
            params: self.params,
            values,
        })
    }

    /// pyo3's message for too many positional arguments.
    fn too_many_positional(&self, given: usize) -> PyErr {
        let was = if given == 1 { "was" } else { "were" };
        let n = self.params.len();
        let takes = if self.required == n {
            format!("{n}")
        } else {
            format!("from {} to {n}", self.required)
        };
        PyTypeError::new_err(format!(
            "{}() takes {takes} positional arguments but {given} {was} given",
            self.name
        ))
    }

    /// pyo3's message for missing required positional arguments.
    fn missing_positional(&self, missing: &[&str]) -> PyErr {
        let plural = if missing.len() == 1 { "" } else { "s" };
        let mut msg = format!(
            "{}() missing {} required positional argument{plural}: ",
            self.name,
            missing.len()
        );
        for (i, p) in missing.iter().enumerate() {
            if i != 0 {
                if missing.len() > 2 {
                    msg.push(',');
                }
                msg.push_str(if i == missing.len() - 1 { " and " } else { " " });
            }
            msg.push_str(&format!("'{p}'"));
        }
        PyTypeError::new_err(msg)
    }
}

impl<'py> Args<'py> {
    /// The value given for `name` (`None` when it was not given).
    fn given(&self, name: &str) -> Option<&Bound<'py, PyAny>> {
        let i = self.params.iter().position(|p| *p == name);
        self.values[i.expect("a parameter of the signature")].as_ref()
    }

    /// `name`'s value as a `T`, or `default` when it was not given.
    pub fn or<T: FromPyObjectOwned<'py>>(&self, name: &str, default: T) -> PyResult<T> {
        match self.given(name) {
            Some(v) => v
                .extract::<T>()
                .map_err(|e| extraction_error(v.py(), name, e.into())),
            None => Ok(default),
        }
    }

    /// A required parameter's value as a `T`.
    pub fn req<T: FromPyObjectOwned<'py>>(&self, name: &str) -> PyResult<T> {
        let v = self.given(name).expect("required arguments are bound");
        v.extract::<T>()
            .map_err(|e| extraction_error(v.py(), name, e.into()))
    }
}

/// pyo3's error for an argument it cannot convert: a `TypeError` gains the argument's name.
fn extraction_error(py: Python<'_>, name: &str, error: PyErr) -> PyErr {
    if error.get_type(py).is(py.get_type::<PyTypeError>()) {
        let remapped = PyTypeError::new_err(format!("argument '{name}': {}", error.value(py)));
        remapped.set_cause(py, error.cause(py));
        remapped
    } else {
        error
    }
}
