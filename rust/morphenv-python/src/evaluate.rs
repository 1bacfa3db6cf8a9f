//! `morphenv._core.evaluate_gains` and `scenario_fingerprint`: batches of episodes, indices only.

use morphenv_core::evaluate::{self, ScenarioRef};
use morphenv_core::scenario::termination_code;
use morphenv_core::schema::Named;
use morphenv_core::sim::{AttitudeLaw, RunOptions};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{config_from_py, gains_from_py};
use crate::utils::{enter_core_interruptibly, guard};

/// What [`evaluate_gains`] returns: indices `(G, S, 3)`, termination codes `(G, S)`, steps `(G, S)`.
type EvaluateOutput<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<u8>>, Bound<'py, PyArray2<u64>>);

/// Flies every gain table of `gain_sets` (each overriding the paper's gains) on every scenario
/// `(kind, case, seed)` of `scenarios` with `controller` and the run `options`, on `threads`
/// threads (0: one per core), GIL released. Returns `(indices, terminations, steps)`: `(ase,
/// atae, tec)` per `(gain set, scenario)`, the termination code (`TERMINATION_NAMES[code]`) and
/// the control steps flown. Ctrl-C stops it between episodes (KeyboardInterrupt).
#[pyfunction]
#[pyo3(signature = (controller, gain_sets, scenarios, options=None, threads=0))]
pub fn evaluate_gains<'py>(
    py: Python<'py>,
    controller: &str,
    gain_sets: Vec<Bound<'py, PyAny>>,
    scenarios: Vec<(String, u32, u64)>,
    options: Option<&Bound<'py, PyDict>>,
    threads: usize,
) -> PyResult<EvaluateOutput<'py>> {
    let (law, options, gains, refs) = guard(py, || {
        let options: RunOptions = config_from_py(options, |_| Ok(()))?;
        let gains = gain_sets
            .iter()
            .enumerate()
            .map(|(g, table)| gains_from_py("gains", Some(table)).map_err(|e| e.within(&format!("gain_sets[{g}]"))))
            .collect::<morphenv_core::Result<Vec<_>>>()?;
        let refs = scenarios
            .iter()
            .enumerate()
            .map(|(s, (kind, case, seed))| ScenarioRef::by_name(kind, *case, *seed).map_err(|e| e.within(&format!("scenarios[{s}]"))))
            .collect::<morphenv_core::Result<Vec<_>>>()?;
        Ok((AttitudeLaw::by_name(controller)?, options, gains, refs))
    })?;
    let outcomes = enter_core_interruptibly(py, |cancel| evaluate::evaluate_gains(law, &options, &gains, &refs, threads, cancel))?;
    let (g, s) = (gains.len(), refs.len());
    let indices: Vec<f64> = outcomes
        .iter()
        .flat_map(|o| [o.indices.ase, o.indices.atae, o.indices.tec])
        .collect();
    let codes: Vec<u8> = outcomes.iter().map(|o| termination_code(o.termination)).collect();
    let steps: Vec<u64> = outcomes.iter().map(|o| o.steps as u64).collect();
    Ok((
        PyArray1::from_vec(py, indices).reshape([g, s, 3])?,
        PyArray1::from_vec(py, codes).reshape([g, s])?,
        PyArray1::from_vec(py, steps).reshape([g, s])?,
    ))
}

/// One run as Python gives it: `((kind, case, seed), run options)`.
type PyRun<'py> = ((String, u32, u64), Option<Bound<'py, PyDict>>);

/// What [`evaluate_runs`] returns: indices `(R, 3)`, termination codes `(R,)`, steps `(R,)`, peak
/// errors `(R, 3)` and, when recorded, the attitude errors `(R, T, 3)`.
type RunsOutput<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<u64>>,
    Bound<'py, PyArray2<f64>>,
    Option<Bound<'py, PyArray3<f32>>>,
);

/// Flies every run `((kind, case, seed), options)` of `runs` with `controller`, each with its own
/// run options (gains included), on `threads` threads (0: one per core), GIL released. Returns
/// `(indices, terminations, steps, peak_error, errors)`: `(ase, atae, tec)` per run, the
/// termination code, the control steps flown, the largest `|attitude error|` per channel, and
/// with `record_every > 0` the signed attitude error every `record_every` control steps as
/// float32 `(R, T, 3)`, NaN past a run's end (else None). Ctrl-C stops it between runs.
#[pyfunction]
#[pyo3(signature = (controller, runs, threads=0, record_every=0))]
pub fn evaluate_runs<'py>(
    py: Python<'py>,
    controller: &str,
    runs: Vec<PyRun<'py>>,
    threads: usize,
    record_every: usize,
) -> PyResult<RunsOutput<'py>> {
    let (law, specs) = guard(py, || {
        let specs = runs
            .iter()
            .enumerate()
            .map(|(r, ((kind, case, seed), options))| {
                let scope = format!("runs[{r}]");
                let options: RunOptions = config_from_py(options.as_ref(), |_| Ok(())).map_err(|e| e.within(&scope))?;
                let scenario = ScenarioRef::by_name(kind, *case, *seed).map_err(|e| e.within(&scope))?;
                Ok(evaluate::RunSpec { scenario, options })
            })
            .collect::<morphenv_core::Result<Vec<_>>>()?;
        Ok((AttitudeLaw::by_name(controller)?, specs))
    })?;
    let outcomes = enter_core_interruptibly(py, |cancel| evaluate::evaluate_runs(law, &specs, threads, record_every, cancel))?;
    let r = outcomes.len();
    let indices: Vec<f64> = outcomes
        .iter()
        .flat_map(|o| [o.episode.indices.ase, o.episode.indices.atae, o.episode.indices.tec])
        .collect();
    let codes: Vec<u8> = outcomes.iter().map(|o| termination_code(o.episode.termination)).collect();
    let steps: Vec<u64> = outcomes.iter().map(|o| o.episode.steps as u64).collect();
    let peak: Vec<f64> = outcomes.iter().flat_map(|o| o.peak_error).collect();
    let errors = if record_every > 0 {
        let t = outcomes.iter().map(|o| o.errors.len()).max().unwrap_or(0);
        let mut flat = vec![f32::NAN; r * t * 3];
        for (i, o) in outcomes.iter().enumerate() {
            for (k, e) in o.errors.iter().enumerate() {
                flat[(i * t + k) * 3..(i * t + k) * 3 + 3].copy_from_slice(e);
            }
        }
        Some(PyArray1::from_vec(py, flat).reshape([r, t, 3])?)
    } else {
        None
    };
    Ok((
        PyArray1::from_vec(py, indices).reshape([r, 3])?,
        PyArray1::from_vec(py, codes),
        PyArray1::from_vec(py, steps),
        PyArray1::from_vec(py, peak).reshape([r, 3])?,
        errors,
    ))
}

/// A 64-bit digest of the scenario `(kind, case, seed)` with the run `options` (see the core's
/// `scenario_fingerprint`): what a suite's fingerprint test pins.
#[pyfunction]
#[pyo3(signature = (scenario, options=None))]
pub fn scenario_fingerprint(py: Python<'_>, scenario: (String, u32, u64), options: Option<&Bound<'_, PyDict>>) -> PyResult<u64> {
    guard(py, || {
        let options: RunOptions = config_from_py(options, |_| Ok(()))?;
        let reference = ScenarioRef::by_name(&scenario.0, scenario.1, scenario.2)?;
        let (built, _, _, conditions) = reference.build_with_conditions(&options, AttitudeLaw::Mmfac)?;
        Ok(evaluate::scenario_fingerprint_with(&built, conditions.as_ref()))
    })
}
