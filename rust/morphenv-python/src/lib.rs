//! `morphenv._core`: the Python face of `morphenv-core`. One file per core module it exposes;
//! wrappers only convert arguments and results (`convert`), the work happens in the core, and
//! every call into it goes through the choke points of `utils` (errors, panics, the GIL, Ctrl-C).

// Every `unsafe` block says, in a `// SAFETY:` comment, why it is sound.
#![deny(clippy::undocumented_unsafe_blocks)]

mod conditions;
mod control;
mod convert;
mod env;
mod errors;
mod evaluate;
mod schema;
mod sim;
mod utils;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<control::PyMmfac>()?;
    m.add_class::<control::PyPdMfac>()?;
    m.add_class::<control::PyCfdlMfac>()?;
    m.add_class::<control::PyRudderMfac>()?;
    m.add_class::<env::PyEnv>()?;
    m.add_class::<env::PyEnvBatch>()?;
    env::add_constants(m)?;
    schema::add_schemas(m)?;
    conditions::add_conditions(m)?;
    m.add_function(wrap_pyfunction!(sim::gain_set, m)?)?;
    m.add_function(wrap_pyfunction!(env::env_info, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::integrate_open_loop, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate_gains, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate_runs, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::scenario_fingerprint, m)?)?;
    m.add("COLUMNS", morphenv_core::sim::COLUMNS.to_vec())?;
    m.add("STATE_NAMES", morphenv_core::dynamics::STATE_NAMES.to_vec())?;
    m.add("DEFAULT_SUBSTEPS", morphenv_core::scenario::DEFAULT_SUBSTEPS)?;
    m.add("TORQUE_LIMIT", morphenv_core::control::PAPER_TORQUE_LIMIT)?;
    // From the schema, so the names and values have one home.
    let limits = morphenv_core::scenario::DivergenceLimits::default();
    m.add("DIVERGENCE_LIMITS", convert::config_to_py(m.py(), &limits)?)?;
    m.add("CONTROL_STEP", morphenv_core::scenario::PAPER_DT)?;
    m.add("MAX_STEPS", morphenv_core::scenario::MAX_STEPS)?;
    m.add("MAX_SUBSTEPS", morphenv_core::scenario::MAX_SUBSTEPS)?;
    m.add("MAX_DELAY_STEPS", morphenv_core::scenario::MAX_DELAY_STEPS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
