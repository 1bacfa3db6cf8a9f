//! `morphenv._core.Env` and `EnvBatch`: thin wrappers over `morphenv_core::env` and
//! `morphenv_core::batch` for the Gymnasium layer.
//!
//! Both take a config dict: the fields of the core's `EnvConfig` (`SCHEMAS["env config"]` lists
//! each with its meaning, unit, default and range), every one optional, `None` meaning the
//! default. Unknown keys, values of the wrong type and out-of-range values raise
//! `ParameterError` naming the key.

use morphenv_core::batch::{AutoReset, EnvBatch, TERMINATIONS, termination_code};
use morphenv_core::env::{Env, EnvConfig, OBS_DIM, frame_dim, observation_names};
use morphenv_core::{Error, Result};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyTuple};

use crate::convert::{config_from_py, config_to_py, indices_dict, matrix, seed_arg, with_f64_slice};
use crate::utils::{enter_core, guard};

/// `TERMINATION_NAMES` as Python strings, indexed by termination code, made once.
fn termination_names(py: Python<'_>) -> &'static [Py<PyAny>] {
    static NAMES: PyOnceLock<Vec<Py<PyAny>>> = PyOnceLock::new();
    NAMES.get_or_init(py, || {
        TERMINATIONS
            .iter()
            .map(|t| PyString::intern(py, t.as_str()).into_any().unbind())
            .collect()
    })
}

/// Parses a config dict (see the module docs) into an [`EnvConfig`] and validates it.
fn parse_config(config: Option<&Bound<'_, PyDict>>) -> Result<EnvConfig> {
    config_from_py(config, EnvConfig::validate)
}

/// One environment of the paper's vehicle. `config`: see the module docs.
///
/// `reset(seed=None)` returns the first observation (float32, shape `(obs_dim,)`); `step(action)`
/// returns `(obs, reward, terminated, truncated, info)` with `info["termination"]` always and
/// `info["ase"]`, `info["atae"]`, `info["tec"]` at the end of an episode.
#[pyclass(module = "morphenv._core", name = "Env")]
pub struct PyEnv {
    inner: Env,
    /// The observation written in place each step before numpy copies it out (no allocation a step).
    obs: Vec<f32>,
}

impl PyEnv {
    /// The current observation as a new numpy array.
    fn obs_array<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.inner.observe(&mut self.obs);
        PyArray1::from_slice(py, &self.obs)
    }
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        guard(py, || {
            let inner = Env::new(parse_config(config)?)?;
            let obs = vec![0.0; inner.obs_dim()];
            Ok(PyEnv { inner, obs })
        })
    }

    /// Starts an episode: `seed` (a non-negative int) reseeds the env's episode stream, `None`
    /// continues it. Returns the first observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let seed = guard(py, || seed_arg(seed))?;
        guard(py, || {
            self.inner.start(seed);
            Ok(())
        })?;
        Ok(self.obs_array(py))
    }

    /// Applies `action` (any float array-like of shape `(act_dim,)`, values clipped to [-1, 1]).
    /// A NaN, an infinity or a wrong shape raises ParameterError and changes nothing.
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.inner.act_dim();
        let inner = &mut self.inner;
        let r = with_f64_slice("action", action, &[n], |a| guard(py, || inner.step(a)))?;
        let obs = self.obs_array(py);
        let info = PyDict::new(py);
        info.set_item(pyo3::intern!(py, "termination"), r.termination.as_str())?;
        if r.terminated || r.truncated {
            let i = self.inner.indices();
            info.set_item(pyo3::intern!(py, "ase"), i.ase)?;
            info.set_item(pyo3::intern!(py, "atae"), i.atae)?;
            info.set_item(pyo3::intern!(py, "tec"), i.tec)?;
        }
        PyTuple::new(
            py,
            [
                obs.into_any(),
                r.reward.into_pyobject(py)?.into_any(),
                PyBool::new(py, r.terminated).to_owned().into_any(),
                PyBool::new(py, r.truncated).to_owned().into_any(),
                info.into_any(),
            ],
        )
    }

    /// The episode stream's state just before the current episode was drawn (four ints); with
    /// `reset_from_stream_state` it restarts this very episode and the stream then continues
    /// exactly as it did. Used to pickle an env.
    fn episode_stream_state(&self) -> (u64, u64, u64, u64) {
        let [a, b, c, d] = self.inner.episode_stream_state();
        (a, b, c, d)
    }

    /// Resets to the episode that `episode_stream_state()` described.
    fn reset_from_stream_state<'py>(&mut self, py: Python<'py>, state: (u64, u64, u64, u64)) -> Bound<'py, PyArray1<f32>> {
        let obs = self.inner.reset_from_stream_state([state.0, state.1, state.2, state.3]);
        PyArray1::from_slice(py, &obs)
    }

    /// The hidden conditions of the current episode as a dict (None without a dispersion): what
    /// the Python envs put in `info["conditions"]` at reset, never in the observation.
    fn conditions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::conditions::conditions_to_py(py, self.inner.conditions())
    }

    /// The current observation (float32, `(obs_dim,)`).
    fn observe<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.obs_array(py)
    }

    /// For rendering: `t` (s), `state` (12 values, `STATE_NAMES` order), `attitude` and
    /// `reference` (`gamma, psi, phi`: body-axis order roll, yaw, pitch, rad), `deflection` and `torque_command` (of the last control
    /// step, body-axis order roll, yaw, pitch; rad and N m) and `span`.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        use morphenv_core::dynamics::idx;
        let sim = self.inner.simulation();
        let s = sim.state();
        let d = PyDict::new(py);
        d.set_item("t", sim.time())?;
        d.set_item("state", s.to_vec())?;
        d.set_item("attitude", (s[idx::GAMMA], s[idx::PSI], s[idx::PHI]))?;
        let r = sim.reference_at(sim.step_index());
        d.set_item("reference", (r[0], r[1], r[2]))?;
        let defl = sim.deflection();
        d.set_item("deflection", (defl[0], defl[1], defl[2]))?;
        let u = self.inner.last_torque();
        d.set_item("torque_command", (u[0], u[1], u[2]))?;
        d.set_item("span", sim.scenario().morphing.at(sim.time()).0)?;
        Ok(d)
    }

    /// Observation values: `frame_dim` times the config's `history`.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    #[getter]
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }

    /// `{"ase", "atae", "tec"}` over the current episode so far.
    #[getter]
    fn indices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        indices_dict(py, self.inner.indices())
    }

    /// Time of the next control step, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Control steps done in the current episode.
    #[getter]
    fn step_index(&self) -> usize {
        self.inner.step_index()
    }

    /// Env steps in an episode that runs to its end (the time limit included).
    #[getter]
    fn episode_steps(&self) -> usize {
        self.inner.config().env_steps_per_episode()
    }

    /// Control steps of the current episode's scenario.
    #[getter]
    fn episode_control_steps(&self) -> usize {
        self.inner.simulation().scenario().steps
    }

    /// The current episode's seed (drawn from the episode stream at reset).
    #[getter]
    fn episode_seed(&self) -> u64 {
        self.inner.episode_seed()
    }

    #[getter]
    fn episode_return(&self) -> f64 {
        self.inner.episode_return()
    }

    /// True before the first reset and after the episode ended: `step` raises until `reset`.
    #[getter]
    fn needs_reset(&self) -> bool {
        self.inner.needs_reset()
    }

    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind().name()
    }

    #[getter]
    fn action_names(&self) -> Vec<&'static str> {
        self.inner.kind().action_names().to_vec()
    }

    /// Torque limit per channel, body-axis order (roll, yaw, pitch), N m.
    #[getter]
    fn torque_limit(&self) -> (f64, f64, f64) {
        let t = self.inner.torque_limit();
        (t.roll, t.yaw, t.pitch)
    }

    /// The full config (every key), which `Env(config)` accepts back.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_to_py(py, self.inner.config())
    }

    fn __repr__(&self) -> String {
        format!(
            "Env(kind={:?}, episode_steps={})",
            self.inner.kind().name(),
            self.inner.config().env_steps_per_episode()
        )
    }
}

/// `num_envs` environments stepped together in Rust, the GIL released, across `threads` threads
/// (0: automatic); results do not depend on the thread count. `autoreset`: `"next_step"`
/// (Gymnasium's default) or `"same_step"`. Sub-env `i` of a batch reset with seed `s` follows
/// the single `Env` reset with seed `s + i`.
#[pyclass(module = "morphenv._core", name = "EnvBatch")]
pub struct PyEnvBatch {
    inner: EnvBatch,
    threads: usize,
}

impl PyEnvBatch {
    fn obs_array<'py>(&self, py: Python<'py>, data: &[f32]) -> PyResult<Bound<'py, PyArray2<f32>>> {
        matrix(py, data, self.inner.obs_dim())
    }
}

#[pymethods]
impl PyEnvBatch {
    #[new]
    #[pyo3(signature = (config=None, num_envs=1, threads=0, autoreset="next_step"))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyDict>>, num_envs: usize, threads: usize, autoreset: &str) -> PyResult<Self> {
        let config = guard(py, || parse_config(config))?;
        let mode = guard(py, || AutoReset::by_name(autoreset))?;
        let inner = enter_core(py, move || EnvBatch::new(config, num_envs, mode))?;
        Ok(PyEnvBatch { inner, threads })
    }

    /// Resets every sub-env (sub-env `i` with `seed + i`, or each continuing its stream when
    /// `seed` is None) and returns the observations, float32 `(num_envs, obs_dim)`.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let seed = guard(py, || seed_arg(seed))?;
        let threads = self.threads;
        let inner = &mut self.inner;
        enter_core(py, || {
            inner.reset(seed, threads);
            Ok(())
        })?;
        self.obs_array(py, self.inner.observations())
    }

    /// Resets sub-env `i` with `seeds[i]` (one non-negative int per sub-env).
    fn reset_each<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let threads = self.threads;
        let inner = &mut self.inner;
        enter_core(py, || inner.reset_each(&seeds, threads))?;
        self.obs_array(py, self.inner.observations())
    }

    /// Steps every sub-env with its row of `actions` (float array-like, `(num_envs, act_dim)`).
    /// Returns `(obs, rewards, terminated, truncated)`: float32 `(num_envs, obs_dim)`, float64,
    /// bool, bool (copies). A NaN or infinity anywhere, or a wrong shape, raises ParameterError
    /// and changes nothing.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let shape = [self.inner.len(), self.inner.act_dim()];
        let threads = self.threads;
        let inner = &mut self.inner;
        with_f64_slice("actions", actions, &shape, |a| enter_core(py, || inner.step(a, threads)))?;
        let b = &self.inner;
        PyTuple::new(
            py,
            [
                self.obs_array(py, b.observations())?.into_any(),
                PyArray1::from_slice(py, b.rewards()).into_any(),
                PyArray1::from_slice(py, b.terminated()).into_any(),
                PyArray1::from_slice(py, b.truncated()).into_any(),
            ],
        )
    }

    /// `same_step`: the last observation of each episode that ended this step (rows where
    /// `has_final()`; other rows are stale), float32 `(num_envs, obs_dim)`.
    fn final_observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.obs_array(py, self.inner.final_observations())
    }

    /// Which rows of `final_observations()` hold an episode that ended this step (`same_step`
    /// only; all False under `next_step`).
    fn has_final<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, self.inner.has_final())
    }

    /// `(ase, atae, tec)` of each sub-env's last finished episode, float64 `(num_envs, 3)`; NaN
    /// rows before a sub-env's first episode ends.
    fn episode_indices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, self.inner.episode_indices(), 3)
    }

    /// True attitude error (reference - attitude, rad; roll, yaw, pitch) of each sub-env at its
    /// next control step, float64 `(num_envs, 3)`: what `evaluate_runs` records before that step.
    fn attitude_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut out = vec![0.0; 3 * self.inner.len()];
        guard(py, || self.inner.attitude_errors(&mut out))?;
        matrix(py, &out, 3)
    }

    /// Return of each sub-env's last finished episode (NaN before the first), float64.
    fn episode_returns<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.episode_returns())
    }

    /// Length, in control steps, of each sub-env's last finished episode (0 before the first), uint64.
    fn episode_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_slice(py, self.inner.episode_lengths())
    }

    /// The termination reason of each sub-env that ended this step, in index order (aligned with
    /// `numpy.flatnonzero(terminated | truncated)`): "none" for a truncation.
    fn terminations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let b = &self.inner;
        let ended = (0..b.len())
            .filter(|&i| b.terminated()[i] || b.truncated()[i])
            .map(|i| b.terminations()[i].as_str());
        PyList::new(py, ended)
    }

    /// Termination code per sub-env this step (0: none), uint8; `TERMINATION_NAMES[code]` names it.
    fn termination_codes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let codes: Vec<u8> = self.inner.terminations().iter().map(|t| termination_code(*t)).collect();
        PyArray1::from_vec(py, codes)
    }

    /// The hidden conditions of each sub-env's current episode: a list of dicts (None without a
    /// dispersion), for the reset info, never the observation.
    fn conditions<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        (0..self.inner.len())
            .map(|i| crate::conditions::conditions_to_py(py, self.inner.env(i).conditions()))
            .collect()
    }

    /// `next_step` only: the info dict of the last step, keys, masks and values exactly as
    /// Gymnasium's SyncVectorEnv over single envs gives it (`MorphVectorEnv.step` returns it):
    /// `termination`, the reason of each sub-env that stepped (None for one the step reset);
    /// `ase`, `atae`, `tec` of the episodes that ended (0.0 elsewhere); `episode_seed` of the
    /// sub-envs the step reset (0 elsewhere); each with its `_key` mask, and a key only where its
    /// mask has a true. Built here in one call: under early terminations most steps of a large
    /// batch end or reset some sub-env, and the same info built with NumPy calls cost a tenth of
    /// the batch step.
    fn next_step_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let b = &self.inner;
        guard(py, || match b.autoreset() {
            AutoReset::NextStep => Ok(()),
            AutoReset::SameStep => Err(Error::state("next_step_info", "applies only to autoreset=\"next_step\"")),
        })?;
        let n = b.len();
        let reset = b.was_reset();
        let info = PyDict::new(py);
        let stepped: Vec<bool> = reset.iter().map(|r| !r).collect();
        if stepped.contains(&true) {
            let names = termination_names(py);
            let reasons: Vec<Py<PyAny>> = (0..n)
                .map(|i| match reset[i] {
                    true => py.None(),
                    false => names[termination_code(b.terminations()[i]) as usize].clone_ref(py),
                })
                .collect();
            info.set_item(pyo3::intern!(py, "termination"), PyArray1::from_vec(py, reasons))?;
            info.set_item(pyo3::intern!(py, "_termination"), PyArray1::from_vec(py, stepped))?;
        }
        let done: Vec<bool> = b.terminated().iter().zip(b.truncated()).map(|(a, t)| a | t).collect();
        if done.contains(&true) {
            let indices = b.episode_indices();
            for (j, (key, mask)) in [("ase", "_ase"), ("atae", "_atae"), ("tec", "_tec")].into_iter().enumerate() {
                let column: Vec<f64> = (0..n).map(|i| if done[i] { indices[3 * i + j] } else { 0.0 }).collect();
                info.set_item(key, PyArray1::from_vec(py, column))?;
                info.set_item(mask, PyArray1::from_slice(py, &done))?;
            }
        }
        if reset.contains(&true) {
            let seeds: Vec<u64> = (0..n).map(|i| if reset[i] { b.env(i).episode_seed() } else { 0 }).collect();
            info.set_item(pyo3::intern!(py, "episode_seed"), PyArray1::from_vec(py, seeds))?;
            info.set_item(pyo3::intern!(py, "_episode_seed"), PyArray1::from_slice(py, reset))?;
        }
        Ok(info)
    }

    /// The seed of each sub-env's current episode, uint64.
    fn episode_seeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        let seeds: Vec<u64> = (0..self.inner.len()).map(|i| self.inner.env(i).episode_seed()).collect();
        PyArray1::from_vec(py, seeds)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.len()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    #[getter]
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }

    /// The thread count a step uses (`threads=0` resolved).
    #[getter]
    fn threads(&self) -> usize {
        self.inner.resolve_threads(self.threads)
    }

    #[getter]
    fn autoreset(&self) -> &'static str {
        self.inner.autoreset().name()
    }

    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.config().kind.name()
    }

    /// Env steps in an episode that runs to its end (the time limit included).
    #[getter]
    fn episode_steps(&self) -> usize {
        self.inner.config().env_steps_per_episode()
    }

    #[getter]
    fn action_names(&self) -> Vec<&'static str> {
        self.inner.config().kind.action_names().to_vec()
    }

    /// The full config (every key), which `EnvBatch(config, ...)` accepts back.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_to_py(py, self.inner.config())
    }

    fn __repr__(&self) -> String {
        format!(
            "EnvBatch(kind={:?}, num_envs={}, threads={}, autoreset={:?})",
            self.inner.config().kind.name(),
            self.inner.len(),
            self.threads(),
            self.inner.autoreset().name()
        )
    }
}

/// What a config dict means for an env, without building one: `config` (every field, validated),
/// `act_dim`, `action_names`, `obs_dim`, `obs_names` (every value's name, oldest frame first),
/// `frame_dim` (values per frame), `episode_control_steps` (of its scenario),
/// `control_steps_per_env_step` and `env_steps_per_episode` (an episode that runs to its end,
/// the time limit included).
#[pyfunction]
#[pyo3(signature = (config=None))]
pub fn env_info<'py>(py: Python<'py>, config: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    let c = guard(py, || parse_config(config))?;
    let d = PyDict::new(py);
    d.set_item("config", config_to_py(py, &c)?)?;
    d.set_item("act_dim", c.kind.act_dim())?;
    d.set_item("action_names", c.kind.action_names().to_vec())?;
    let frame = frame_dim(c.kind, c.observation);
    d.set_item("frame_dim", frame)?;
    d.set_item("obs_dim", frame * c.history)?;
    d.set_item("obs_names", observation_names(c.kind, c.observation, c.history))?;
    d.set_item("episode_control_steps", guard(py, || c.episode_control_steps())?)?;
    d.set_item("control_steps_per_env_step", c.control_steps_per_env_step())?;
    d.set_item("env_steps_per_episode", c.env_steps_per_episode())?;
    Ok(d)
}

/// Module constants of the env API.
pub fn add_constants(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("OBS_NAMES", morphenv_core::env::OBS_NAMES.to_vec())?;
    m.add("OBS_DIM", OBS_DIM)?;
    m.add("OBS_CLIP", morphenv_core::env::OBS_CLIP)?;
    m.add("MAX_HISTORY", morphenv_core::env::MAX_HISTORY)?;
    m.add("OBS_SCALES", {
        use morphenv_core::env::{ERROR_SCALE, MORPH_RATE_SCALE, RATE_SCALE, REFERENCE_RATE_SCALE};
        let d = PyDict::new(m.py());
        d.set_item("error", ERROR_SCALE)?;
        d.set_item("rate", RATE_SCALE)?;
        d.set_item("ref_rate", REFERENCE_RATE_SCALE)?;
        d.set_item("morph_rate", MORPH_RATE_SCALE)?;
        d
    })?;
    m.add("GAIN_TUNING_SPANS", morphenv_core::env::GAIN_TUNING_SPANS.to_vec())?;
    m.add("MAX_NUM_ENVS", morphenv_core::batch::MAX_NUM_ENVS)?;
    m.add("TERMINATION_NAMES", TERMINATIONS.iter().map(|t| t.as_str()).collect::<Vec<_>>())?;
    let failures = TERMINATIONS.iter().filter(|t| t.is_failure()).map(|t| t.as_str());
    m.add("FAILURE_TERMINATIONS", failures.collect::<Vec<_>>())?;
    Ok(())
}
