//! `morphenv._core.SCHEMAS`: the core's config schemas as Python data, so the package reads
//! defaults, units, ranges and docs from here instead of restating them. (Config values
//! themselves convert in `convert`.)

use morphenv_core::env::{EnvConfig, RewardWeights};
use morphenv_core::gains::{GainSet, MmfacGains, PdMfacGains, RudderGains};
use morphenv_core::randomize::Randomization;
use morphenv_core::schema::{Configurable, Field, Kind, Value, doc_text};
use morphenv_core::sim::RunOptions;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::value_to_py;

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
