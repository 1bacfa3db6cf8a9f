//! `morphenv._core.simulate` and `integrate_open_loop`: whole runs in one call, GIL released.

use morphenv_core::scenario::Scenario;
use morphenv_core::sim::{self, Actuation, AttitudeLaw, ControllerConfig, Simulation};
use morphenv_core::{Error, Result};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::utils::enter_core;

/// Scenario and controller overrides, already split into typed fields by the Python layer.
#[derive(Debug, Clone, FromPyObject)]
#[pyo3(from_item_all)]
pub struct RunOptions {
    pub substeps: Option<usize>,
    pub steps: Option<usize>,
    pub actuator: String,
    pub sensor_angle_std: f64,
    pub sensor_rate_std: f64,
    pub delay_steps: usize,
    pub rudder_limit: Option<f64>,
    pub rudder_lag: f64,
    pub rudder_rate_limit: Option<f64>,
    pub inertia_rate_term: bool,
    /// `(loop, channel, name, value)`, e.g. `("mmfac", "pitch", "rho1", 0.02)`.
    pub gains: Vec<(String, String, String, f64)>,
}

fn build(case: u32, controller: &str, options: &RunOptions) -> Result<(Scenario, ControllerConfig)> {
    let mut scenario = Scenario::paper(case)?;
    if let Some(n) = options.substeps {
        scenario.substeps = n;
    }
    if let Some(n) = options.steps {
        scenario.steps = n;
    }
    scenario.sensor_noise.angle_std = options.sensor_angle_std;
    scenario.sensor_noise.rate_std = options.sensor_rate_std;
    scenario.delay_steps = options.delay_steps;
    if let Some(limit) = options.rudder_limit {
        scenario.actuator.limit = limit;
    }
    scenario.actuator.time_constant = options.rudder_lag;
    if let Some(rate) = options.rudder_rate_limit {
        scenario.actuator.rate_limit = rate;
    }
    scenario.plant.options.inertia_rate_term = options.inertia_rate_term;

    let mut config = ControllerConfig::paper(AttitudeLaw::by_name(controller)?);
    config.actuation = Actuation::by_name(&options.actuator)?;
    // The rudder loop's deflection limit follows the actuator's unless a gain sets it.
    for r in config.rudder.iter_mut() {
        r.delta_max = scenario.actuator.limit;
    }
    for (loop_name, channel, name, value) in &options.gains {
        config.set_gain(loop_name, channel, name, *value)?;
    }
    // `Simulation::new` validates both.
    Ok((scenario, config))
}

/// Runs the paper scenario closed loop. Returns `(data, indices, termination)` where `data` is
/// `(len(COLUMNS), rows)` and `indices` is `(ase, atae, tec)`.
#[pyfunction]
#[pyo3(signature = (case, controller, seed, options))]
pub fn simulate<'py>(
    py: Python<'py>,
    case: u32,
    controller: &str,
    seed: u64,
    options: RunOptions,
) -> PyResult<(Bound<'py, PyArray2<f64>>, (f64, f64, f64), &'static str)> {
    let (data, rows, indices, termination) = enter_core(py, || {
        let (scenario, config) = build(case, controller, &options)?;
        let traj = Simulation::new(scenario, config, seed)?.run();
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
    Ok(numpy::PyArray1::from_vec(py, flat).reshape([states.len(), 12])?)
}
