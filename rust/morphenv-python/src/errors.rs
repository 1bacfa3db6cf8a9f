//! Core errors and caught panics as Python exceptions. The classes live in `morphenv/errors.py`
//! (so one can inherit from both `MorphenvError` and `ValueError`); this module only maps to them.

use morphenv_core::Error;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

fn exception_class<'py>(py: Python<'py>, cell: &'static PyOnceLock<Py<PyType>>, name: &str) -> Option<Bound<'py, PyType>> {
    cell.get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let class = py.import("morphenv.errors")?.getattr(name)?;
        Ok(class.cast_into::<PyType>()?.unbind())
    })
    .ok()
    .map(|c| c.bind(py).clone())
}

/// `morphenv.errors.ParameterError` (a `ValueError`) for every refused parameter, with `.name`
/// (the parameter) and `.valid` (its valid range or choices, None where the message says it);
/// `morphenv.errors.StateError` (a `RuntimeError`) for a call the object's state refuses (a step
/// before `reset`); `morphenv.errors.InternalError` (a `RuntimeError`) for [`Error::Internal`]: a bug.
pub fn to_pyerr(py: Python<'_>, err: Error) -> PyErr {
    static PARAMETER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    static STATE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    static INTERNAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    if let Error::Internal { .. } = err {
        return match exception_class(py, &INTERNAL_ERROR, "InternalError") {
            Some(class) => PyErr::from_type(class, err.to_string()),
            None => PyRuntimeError::new_err(err.to_string()),
        };
    }
    let (cell, class_name) = match err {
        Error::State { .. } => (&STATE_ERROR, "StateError"),
        _ => (&PARAMETER_ERROR, "ParameterError"),
    };
    let Some(class) = exception_class(py, cell, class_name) else {
        return PyValueError::new_err(err.to_string());
    };
    let made = (|| -> PyResult<PyErr> {
        let exc = class.call1((err.to_string(),))?;
        exc.setattr("name", err.name())?;
        exc.setattr("valid", err.valid())?;
        Ok(PyErr::from_value(exc))
    })();
    made.unwrap_or_else(|e| e)
}

/// `morphenv.errors.InternalError` for a panic caught at the boundary.
pub fn panic_to_pyerr(py: Python<'_>, payload: Box<dyn std::any::Any + Send>) -> PyErr {
    to_pyerr(py, Error::from_panic(&*payload))
}
