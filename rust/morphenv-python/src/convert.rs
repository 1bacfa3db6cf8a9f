//! Python values to the core's and back, in one place: config values (a Python `None`, `bool`,
//! `int`, `float`, `str` or `dict` as a [`Value`], by one rule), configs and gain tables, seeds,
//! and numeric arrays (borrowed when they already are what the core reads). The core's schemas
//! check every name, type and range; these functions only convert, naming the argument when a
//! value cannot be converted at all.

use morphenv_core::gains::GainSet;
use morphenv_core::schema::{Configurable, Value};
use morphenv_core::{Error, Result};
use numpy::{PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use crate::errors::to_pyerr;

/// The one rule for Python types, everywhere: `bool` is a flag (never a number), `int` a whole
/// number (also where a float is expected), `float` a real number, `str` a name, `dict` a table,
/// `None` "the default". NumPy scalars convert through `__index__` / `__float__`. Anything else
/// is refused naming `name`.
pub fn value_from_py(name: &str, v: &Bound<'_, PyAny>) -> Result<Value> {
    if v.is_none() {
        return Ok(Value::None);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(v.extract::<bool>().expect("a bool")));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i128>()
            .map(Value::Int)
            .map_err(|_| Error::invalid(name, v.to_string(), "an integer that fits in 128 bits"));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(v.extract::<f64>().expect("a float")));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Value::Str(s.to_string().into()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut entries = Vec::with_capacity(d.len());
        for (k, x) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| Error::invalid_value(name, format!("keys must be strings, got {}", type_name(&k))))?;
            let scoped = format!("{name}.{key}");
            entries.push((key, value_from_py(&scoped, &x)?));
        }
        return Ok(Value::Table(entries));
    }
    // NumPy and other number-likes: integers first (numpy.int64 has `__index__`), then reals.
    if v.hasattr("__index__").unwrap_or(false)
        && let Ok(i) = v.call_method0("__index__").and_then(|i| i.extract::<i128>())
    {
        return Ok(Value::Int(i));
    }
    if v.hasattr("__float__").unwrap_or(false)
        && !v.hasattr("__len__").unwrap_or(false)
        && let Ok(x) = v.call_method0("__float__").and_then(|x| x.extract::<f64>())
    {
        return Ok(Value::Float(x));
    }
    Err(Error::invalid_value(
        name,
        format!("expected None, a bool, a number, a string or a dict, got {}", type_name(v)),
    ))
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// A [`Value`] as a Python object (a table as a dict).
pub fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::None => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Int(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(x) => x.into_pyobject(py)?.into_any(),
        Value::Str(s) => PyString::new(py, s).into_any(),
        Value::Table(entries) => {
            let d = PyDict::new(py);
            for (k, x) in entries {
                d.set_item(k, value_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A config from a Python dict of field values (`None` or missing: the default), validated
/// as a whole; `None` gives the defaults.
pub fn config_from_py<T: Configurable + Default + Clone>(
    dict: Option<&Bound<'_, PyDict>>,
    validate: impl FnOnce(&T) -> Result<()>,
) -> Result<T> {
    let mut config = T::default();
    if let Some(d) = dict {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| Error::invalid_value("config", format!("keys must be strings, got {}", type_name(&k))))?;
            let value = value_from_py(&key, &v)?;
            if value == Value::None {
                // Still refuse a name that is not a field.
                config.get(&key)?;
                continue;
            }
            config.set(&key, &value)?;
        }
    }
    validate(&config)?;
    Ok(config)
}

/// Every field of `config` as a dict (tables as dicts), which [`config_from_py`] takes back.
pub fn config_to_py<'py, T: Configurable>(py: Python<'py>, config: &T) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in config.values() {
        d.set_item(k, value_to_py(py, &v)?)?;
    }
    Ok(d)
}

/// The paper's gains with the table `overrides` (None: none) applied, validated. A value that is
/// not a table is refused under `name`; a bad gain under its own dotted name.
pub fn gains_from_py(name: &str, overrides: Option<&Bound<'_, PyAny>>) -> morphenv_core::Result<GainSet> {
    let mut g = GainSet::paper();
    if let Some(o) = overrides {
        match value_from_py(name, o)? {
            Value::None => {}
            Value::Table(entries) => {
                for (k, v) in &entries {
                    g.set(k, v)?;
                }
            }
            other => {
                return Err(Error::invalid_value(
                    name,
                    format!("expected a table {{loop: {{channel: {{gain: value}}}}}}, got {}", other.type_name()),
                ));
            }
        }
    }
    g.validate()?;
    Ok(g)
}

/// `key` holds a value of the wrong Python type.
fn wrong_type(key: &str, expected: &str, v: &Bound<'_, PyAny>) -> Error {
    Error::invalid_value(key, format!("expected {expected}, got {}", type_name(v)))
}

/// `{"ase", "atae", "tec"}` as a dict.
pub fn indices_dict<'py>(py: Python<'py>, i: morphenv_core::indices::Indices) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ase", i.ase)?;
    d.set_item("atae", i.atae)?;
    d.set_item("tec", i.tec)?;
    Ok(d)
}

/// A `seed` argument: None (continue the stream) or an integer in `[0, 2**64)`; a bool is refused.
pub fn seed_arg(seed: Option<&Bound<'_, PyAny>>) -> Result<Option<u64>> {
    match seed {
        None => Ok(None),
        Some(s) if s.is_none() => Ok(None),
        Some(s) => {
            if s.is_instance_of::<PyBool>() {
                return Err(wrong_type("seed", "None or an integer in [0, 2**64)", s));
            }
            s.extract::<u64>()
                .map(Some)
                .map_err(|_| Error::invalid_value("seed", "must be None or an integer in [0, 2**64)"))
        }
    }
}

/// `numpy.asarray(x, dtype=numpy.float64)`.
fn as_f64_array<'py>(name: &str, x: &Bound<'py, PyAny>) -> Result<Bound<'py, PyArrayDyn<f64>>> {
    static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let py = x.py();
    let convert = || -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let asarray = ASARRAY.get_or_try_init(py, || py.import("numpy")?.getattr("asarray").map(Bound::unbind))?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", "float64")?;
        Ok(asarray.bind(py).call((x,), Some(&kwargs))?.cast_into::<PyArrayDyn<f64>>()?)
    };
    convert().map_err(|e| Error::invalid_value(name, format!("could not convert to a float64 array: {e}")))
}

/// `name` has `got`, not the `expected` shape, both written as numpy writes shapes.
fn shape_error(name: &str, expected: &[usize], got: &[usize]) -> Error {
    let fmt = |s: &[usize]| {
        format!(
            "({})",
            s.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ") + if s.len() == 1 { "," } else { "" }
        )
    };
    Error::invalid_value(name, format!("must have shape {}, got {}", fmt(expected), fmt(got)))
}

/// Runs `f` on `x` as a contiguous `f64` slice of the given shape, without a copy when `x` is a
/// C-contiguous float64 array; float32 arrays (what most agents emit) are widened directly; other
/// inputs go through `numpy.asarray(x, dtype=float64)`.
pub fn with_f64_slice<T>(name: &str, x: &Bound<'_, PyAny>, shape: &[usize], f: impl FnOnce(&[f64]) -> PyResult<T>) -> PyResult<T> {
    let py = x.py();
    let err = |e: Error| to_pyerr(py, e);
    let borrow_error = |e: numpy::BorrowError| err(Error::invalid_value(name, e.to_string()));
    if let Ok(a) = x.cast::<PyArrayDyn<f32>>() {
        if a.shape() != shape {
            return Err(err(shape_error(name, shape, a.shape())));
        }
        let ro = a.try_readonly().map_err(borrow_error)?;
        let wide: Vec<f64> = match ro.as_slice() {
            Ok(s) => s.iter().map(|v| *v as f64).collect(),
            Err(_) => ro.as_array().iter().map(|v| *v as f64).collect(),
        };
        return f(&wide);
    }
    let owned;
    let array = match x.cast::<PyArrayDyn<f64>>() {
        Ok(a) => a,
        Err(_) => {
            owned = as_f64_array(name, x).map_err(err)?;
            &owned
        }
    };
    if array.shape() != shape {
        return Err(err(shape_error(name, shape, array.shape())));
    }
    let ro = array.try_readonly().map_err(borrow_error)?;
    match ro.as_slice() {
        Ok(s) => f(s),
        Err(_) => f(&ro.as_array().iter().copied().collect::<Vec<f64>>()),
    }
}

/// A new C-contiguous `(data.len() / cols, cols)` array holding a copy of `data` (numpy copies a
/// contiguous view with one `memcpy`).
pub fn matrix<'py, T: numpy::Element + Copy>(py: Python<'py>, data: &[T], cols: usize) -> PyResult<Bound<'py, PyArray2<T>>> {
    let view = numpy::ndarray::ArrayView2::from_shape((data.len() / cols, cols), data).map_err(|e| {
        let message = format!("a buffer of {} values is not rows of {cols}: {e}", data.len());
        to_pyerr(py, Error::Internal { message })
    })?;
    Ok(PyArray2::from_array(py, &view))
}
