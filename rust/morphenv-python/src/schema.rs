//! Config values between Python and the core, mechanically: a Python `None`, `bool`, `int`,
//! `float`, `str` or `dict` becomes a [`Value`], and back; the core's schemas check every name,
//! type and range. `morphenv._core.SCHEMAS` exposes those schemas to Python, so the package reads
//! defaults, units, ranges and docs from here instead of restating them.

use morphenv_core::env::{EnvConfig, RewardWeights};
use morphenv_core::gains::{GainSet, MmfacGains, PdMfacGains, RudderGains};
use morphenv_core::randomize::Randomization;
use morphenv_core::schema::{Configurable, Field, Kind, Value, doc_text};
use morphenv_core::sim::RunOptions;
use morphenv_core::{Error, Result};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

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

/// One field's schema as a dict: `name, doc, unit, type, optional, valid, choices, table, default`.
fn field_dict<'py>(py: Python<'py>, f: &Field, default: Option<Value>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", f.name)?;
    d.set_item("doc", doc_text(f.doc))?;
    d.set_item("unit", f.unit)?;
    d.set_item("type", f.kind.name())?;
    d.set_item("optional", f.optional)?;
    d.set_item("valid", f.valid_text())?;
    match f.kind {
        Kind::Choice(names) => d.set_item("choices", names.to_vec())?,
        _ => d.set_item("choices", py.None())?,
    }
    match f.kind {
        Kind::Table(t) => d.set_item("table", t)?,
        _ => d.set_item("table", py.None())?,
    }
    match default {
        Some(v) => d.set_item("default", value_to_py(py, &v)?)?,
        None => d.set_item("default", py.None())?,
    }
    Ok(d)
}

fn schema_of<'py, T: Configurable>(py: Python<'py>, defaults: Option<&T>) -> PyResult<Bound<'py, PyList>> {
    let fields: PyResult<Vec<_>> = T::FIELDS
        .iter()
        .map(|f| field_dict(py, f, defaults.map(|d| d.get(f.name).expect("a declared field"))))
        .collect();
    PyList::new(py, fields?)
}

/// `SCHEMAS`: every config's fields, by config name. A table field's `table` names its schema
/// here. Gain structs have no defaults of their own (the paper's differ per channel: see the
/// `gains` schema's default).
pub fn add_schemas(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let s = PyDict::new(py);
    s.set_item("env config", schema_of(py, Some(&EnvConfig::default()))?)?;
    s.set_item("run option", schema_of(py, Some(&RunOptions::default()))?)?;
    s.set_item("randomization", schema_of(py, Some(&Randomization::default()))?)?;
    s.set_item("reward_weights", schema_of(py, Some(&RewardWeights::default()))?)?;
    s.set_item("gains", schema_of(py, Some(&GainSet::paper()))?)?;
    s.set_item("vehicle", schema_of(py, Some(&morphenv_core::vehicle::Vehicle::paper_surrogate()))?)?;
    s.set_item(
        "vehicle_scale",
        schema_of(py, Some(&morphenv_core::vehicle::VehicleScale::default()))?,
    )?;
    s.set_item("sensor_bias", schema_of(py, Some(&morphenv_core::scenario::SensorBias::default()))?)?;
    s.set_item("mmfac gains by channel", schema_of::<MmfacGains>(py, None)?)?;
    s.set_item("pd-mfac gains by channel", schema_of::<PdMfacGains>(py, None)?)?;
    s.set_item("rudder gains by channel", schema_of::<RudderGains>(py, None)?)?;
    m.add("SCHEMAS", s)?;
    m.add("CHANNELS", morphenv_core::channel::Channel::NAMES.to_vec())?;
    m.add("GAIN_LOOPS", GainSet::LOOPS.to_vec())?;
    Ok(())
}
