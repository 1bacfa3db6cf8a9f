//! `morphenv._core`'s view of the core's hidden conditions: the dispersible quantities, the named
//! dispersions' specs, a spec checked and normalised, and the conditions a scenario draws.

use morphenv_core::conditions::{Conditions, Dispersion, FAULTS, quantities};
use morphenv_core::evaluate::ScenarioRef;
use morphenv_core::scenario::{FAULT_FRACTION_RANGE, FAULT_SCALE_RANGE, FAULT_TORQUE_RANGE};
use morphenv_core::sim::{AttitudeLaw, RunOptions};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{config_from_py, value_from_py, value_to_py};
use crate::utils::guard;

/// The drawn conditions as a dict (None for none): what `info["conditions"]` holds.
pub fn conditions_to_py<'py>(py: Python<'py>, c: Option<&Conditions>) -> PyResult<Bound<'py, PyAny>> {
    match c {
        None => Ok(py.None().into_bound(py)),
        Some(c) => value_to_py(py, &c.to_value()),
    }
}

/// `spec` (a name or a spec dict) checked by the core and returned as a spec dict: a named one's
/// table, a dict's entries normalised (every distribution a table, in the core's order).
#[pyfunction]
pub fn dispersion_spec<'py>(py: Python<'py>, spec: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let value = guard(py, || {
        let v = value_from_py("dispersion", spec)?;
        let d = Dispersion::parse(&v)?;
        Ok(match d.name {
            Some(name) => Dispersion::spec_of(name)?,
            None => d.to_value(),
        })
    })?;
    value_to_py(py, &value)
}

/// The conditions the scenario `(kind, case, seed)` draws with the run `options` (None without a
/// dispersion): exactly those `simulate` and `evaluate_gains` fly.
#[pyfunction]
#[pyo3(signature = (scenario, options=None))]
pub fn scenario_conditions<'py>(
    py: Python<'py>,
    scenario: (String, u32, u64),
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let c = guard(py, || {
        let options: RunOptions = config_from_py(options, |_| Ok(()))?;
        let (_, _, _, c) =
            ScenarioRef::by_name(&scenario.0, scenario.1, scenario.2)?.build_with_conditions(&options, AttitudeLaw::Mmfac)?;
        Ok(c)
    })?;
    conditions_to_py(py, c.as_ref())
}

/// `CONDITION_QUANTITIES` (each quantity's name, nominal, valid range, unit, integer, doc),
/// `DISPERSIONS` (each named dispersion's spec), `FAULTS` (the fault entries a spec may hold) and
/// `FAULT_RANGES`.
pub fn add_conditions(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let list = PyList::empty(py);
    for q in quantities() {
        let d = PyDict::new(py);
        d.set_item("name", &q.name)?;
        d.set_item("nominal", q.nominal)?;
        d.set_item("valid", q.valid.to_string())?;
        d.set_item("unit", q.unit)?;
        d.set_item("integer", q.integer)?;
        d.set_item("doc", morphenv_core::schema::doc_text(q.doc))?;
        list.append(d)?;
    }
    m.add("CONDITION_QUANTITIES", list)?;
    let specs = PyDict::new(py);
    for name in Dispersion::NAMES {
        let spec = Dispersion::spec_of(name).expect("a named dispersion");
        specs.set_item(name, value_to_py(py, &spec)?)?;
    }
    m.add("DISPERSIONS", specs)?;
    m.add("FAULTS", FAULTS.to_vec())?;
    let faults = PyDict::new(py);
    faults.set_item("effectiveness_fault.fraction", FAULT_FRACTION_RANGE.to_string())?;
    faults.set_item("disturbance_fault.scale", FAULT_SCALE_RANGE.to_string())?;
    faults.set_item("disturbance_fault.torque", FAULT_TORQUE_RANGE.to_string())?;
    m.add("FAULT_RANGES", faults)?;
    m.add_function(wrap_pyfunction!(dispersion_spec, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_conditions, m)?)?;
    Ok(())
}
