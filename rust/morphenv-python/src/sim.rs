//! `morphenv._core.simulate` and `integrate_open_loop`: whole runs in one call, GIL released.

use morphenv_core::Error;
use morphenv_core::evaluate::ScenarioRef;
use morphenv_core::scenario::Scenario;
use morphenv_core::schema::Named;
use morphenv_core::sim::{self, AttitudeLaw, RunOptions, Simulation};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{config_from_py, gains_from_py, value_to_py};
use crate::utils::{enter_core, guard};

/// The paper's gains with `overrides` (a gains table `{loop: {channel: {gain: value}}}`, any
/// subset; None: none), validated: the whole gain set as a table. How a gains file is checked.
#[pyfunction]
#[pyo3(signature = (overrides=None))]
pub fn gain_set<'py>(py: Python<'py>, overrides: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
    let gains = guard(py, || gains_from_py("gains", overrides))?;
    value_to_py(py, &morphenv_core::schema::FieldType::to_value(&gains))
}

/// What [`simulate`] returns: `(data, (ase, atae, tec), termination)`.
type SimulateOutput<'py> = (Bound<'py, PyArray2<f64>>, (f64, f64, f64), &'static str);

/// Runs one scenario closed loop: the paper's Case `case` (sensor noise seeded `seed`), or with
/// `scenario="random"` the random scenario an env's reset with `seed` draws. Returns `(data,
/// indices, termination)` where `data` is `(len(COLUMNS), rows)` and `indices` is `(ase, atae, tec)`.
#[pyfunction]
#[pyo3(signature = (case, controller, seed, options, scenario="paper"))]
pub fn simulate<'py>(
    py: Python<'py>,
    case: u32,
    controller: &str,
    seed: u64,
    options: Option<&Bound<'py, PyDict>>,
    scenario: &str,
) -> PyResult<SimulateOutput<'py>> {
    let (options, law, reference) = guard(py, || {
        let options: RunOptions = config_from_py(options, |_| Ok(()))?;
        Ok((
            options,
            AttitudeLaw::by_name(controller)?,
            ScenarioRef::by_name(scenario, case, seed)?,
        ))
    })?;
    let (data, rows, indices, termination) = enter_core(py, || {
        let (scenario, config, noise_seed) = reference.build(&options, law)?;
        let traj = Simulation::new(scenario, config, noise_seed)?.run();
        let (i, rows, termination) = (traj.indices, traj.rows(), traj.termination.as_str());
        Ok((traj.into_column_major(), rows, (i.ase, i.atae, i.tec), termination))
    })?;
    let array = numpy::PyArray1::from_vec(py, data).reshape([sim::COLUMNS.len(), rows])?;
    Ok((array, indices, termination))
}

/// States after each step of the paper scenario's plant with `deflections` `(N, 3)` held, no
/// controllers: `(N + 1, 12)`.
#[pyfunction]
#[pyo3(signature = (case, deflections, substeps=None))]
pub fn integrate_open_loop<'py>(
    py: Python<'py>,
    case: u32,
    deflections: PyReadonlyArray2<'py, f64>,
    substeps: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let view = deflections.as_array();
    if view.ncols() != 3 {
        return Err(crate::errors::to_pyerr(
            py,
            Error::invalid_value("deflections", format!("must have shape (N, 3), got {:?}", view.shape())),
        ));
    }
    let rows: Vec<[f64; 3]> = view.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let states = enter_core(py, || {
        let mut scenario = Scenario::paper(case)?;
        if let Some(n) = substeps {
            scenario.substeps = n;
        }
        sim::integrate_open_loop(&scenario, &rows)
    })?;
    let flat: Vec<f64> = states.iter().flatten().copied().collect();
    numpy::PyArray1::from_vec(py, flat).reshape([states.len(), 12])
}
