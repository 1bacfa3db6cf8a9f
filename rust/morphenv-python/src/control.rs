//! `morphenv._core` controller classes: thin wrappers over `morphenv_core::control`.

use morphenv_core::control::{
    CfdlMfac, CfdlParams, Channel, DEFAULT_EPS, Mmfac, MmfacParams, PAPER_TORQUE_LIMIT, PD_MFAC_DEFAULT_EPS, PdMfac, PdMfacParams,
    RudderMfac, RudderParams,
};
use morphenv_core::scenario::PAPER_DT;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::utils::guard;

fn params_dict<'py>(py: Python<'py>, fields: Vec<(&'static str, f64)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in fields {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn format_params(class: &str, fields: Vec<(&'static str, f64)>) -> String {
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("{k}={v:?}")).collect();
    format!("{class}({})", body.join(", "))
}

/// Modified MFAC (the paper's method): torque from an angle, its rate and the next references.
#[pyclass(module = "morphenv._core", name = "Mmfac")]
pub struct PyMmfac {
    inner: Mmfac,
}

#[pymethods]
impl PyMmfac {
    #[new]
    #[pyo3(signature = (eta, mu, rho1, rho2, lam, phi_init, u_max=None, dt=None, eps=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        eta: f64,
        mu: f64,
        rho1: f64,
        rho2: f64,
        lam: f64,
        phi_init: f64,
        u_max: Option<f64>,
        dt: Option<f64>,
        eps: Option<f64>,
    ) -> PyResult<Self> {
        let u_max = u_max.unwrap_or(PAPER_TORQUE_LIMIT);
        let dt = dt.unwrap_or(PAPER_DT);
        let eps = eps.unwrap_or(DEFAULT_EPS);
        guard(py, || {
            Mmfac::new(MmfacParams {
                eta,
                mu,
                rho1,
                rho2,
                lam,
                phi_init,
                u_max,
                dt,
                eps,
            })
        })
        .map(|inner| PyMmfac { inner })
    }

    /// The paper's Table 3 gains for `channel` ("pitch", "yaw" or "roll").
    #[staticmethod]
    fn paper(py: Python<'_>, channel: &str) -> PyResult<Self> {
        guard(py, || Mmfac::new(MmfacParams::paper(Channel::by_name(channel)?))).map(|inner| PyMmfac { inner })
    }

    /// Torque `u(k)` (N m) for angle `x1(k)`, rate `x2(k)` and the references at `k+1`.
    fn step(&mut self, py: Python<'_>, x1: f64, x2: f64, x1_ref_next: f64, x2_ref_next: f64) -> PyResult<f64> {
        guard(py, || self.inner.step(x1, x2, x1_ref_next, x2_ref_next))
    }

    #[getter]
    fn phi_hat(&self) -> f64 {
        self.inner.phi_hat()
    }

    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, self.inner.params().fields())
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn __repr__(&self) -> String {
        format_params("Mmfac", self.inner.params().fields())
    }
}

/// PD-MFAC (the paper's baseline): torque from an angle and the next reference.
#[pyclass(module = "morphenv._core", name = "PdMfac")]
pub struct PyPdMfac {
    inner: PdMfac,
}

#[pymethods]
impl PyPdMfac {
    #[new]
    #[pyo3(signature = (eta, mu, rho, lam, k_y, k_dy, xi_init, u_max=None, dt=None, eps=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        eta: f64,
        mu: f64,
        rho: f64,
        lam: f64,
        k_y: f64,
        k_dy: f64,
        xi_init: f64,
        u_max: Option<f64>,
        dt: Option<f64>,
        eps: Option<f64>,
    ) -> PyResult<Self> {
        let u_max = u_max.unwrap_or(PAPER_TORQUE_LIMIT);
        let dt = dt.unwrap_or(PAPER_DT);
        let eps = eps.unwrap_or(PD_MFAC_DEFAULT_EPS);
        guard(py, || {
            PdMfac::new(PdMfacParams {
                eta,
                mu,
                rho,
                lam,
                k_y,
                k_dy,
                xi_init,
                u_max,
                dt,
                eps,
            })
        })
        .map(|inner| PyPdMfac { inner })
    }

    /// The paper's Table 5 gains for `channel` ("pitch", "yaw" or "roll"), with `eps = 1e-4`.
    #[staticmethod]
    fn paper(py: Python<'_>, channel: &str) -> PyResult<Self> {
        guard(py, || PdMfac::new(PdMfacParams::paper(Channel::by_name(channel)?))).map(|inner| PyPdMfac { inner })
    }

    /// Torque `u(k)` (N m) for output `y(k)` and the reference `y_r(k+1)`.
    fn step(&mut self, py: Python<'_>, y: f64, y_ref_next: f64) -> PyResult<f64> {
        guard(py, || self.inner.step(y, y_ref_next))
    }

    #[getter]
    fn xi_hat(&self) -> f64 {
        self.inner.xi_hat()
    }

    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, self.inner.params().fields())
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn __repr__(&self) -> String {
        format_params("PdMfac", self.inner.params().fields())
    }
}

/// Compact-form dynamic-linearisation MFAC: input from an output and the next reference.
#[pyclass(module = "morphenv._core", name = "CfdlMfac")]
pub struct PyCfdlMfac {
    inner: CfdlMfac,
}

#[pymethods]
impl PyCfdlMfac {
    #[new]
    #[pyo3(signature = (eta, mu, rho, lam, phi_init, eps=None, u_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(py: Python<'_>, eta: f64, mu: f64, rho: f64, lam: f64, phi_init: f64, eps: Option<f64>, u_max: Option<f64>) -> PyResult<Self> {
        let u_max = u_max.unwrap_or(f64::INFINITY);
        let eps = eps.unwrap_or(DEFAULT_EPS);
        guard(py, || {
            CfdlMfac::new(CfdlParams {
                eta,
                mu,
                rho,
                lam,
                phi_init,
                eps,
                u_max,
            })
        })
        .map(|inner| PyCfdlMfac { inner })
    }

    /// Input `u(k)` for output `y(k)` and the reference `y*(k+1)`.
    fn step(&mut self, py: Python<'_>, y: f64, y_ref_next: f64) -> PyResult<f64> {
        guard(py, || self.inner.step(y, y_ref_next))
    }

    #[getter]
    fn phi_hat(&self) -> f64 {
        self.inner.phi_hat()
    }

    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, self.inner.params().fields())
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn __repr__(&self) -> String {
        format_params("CfdlMfac", self.inner.params().fields())
    }
}

/// The rudder-deflection MFAC loop: deflection (rad) from the measured and commanded moment.
#[pyclass(module = "morphenv._core", name = "RudderMfac")]
pub struct PyRudderMfac {
    inner: RudderMfac,
}

#[pymethods]
impl PyRudderMfac {
    #[new]
    #[pyo3(signature = (eta, mu, rho, lam, phi_init, eps=None, delta_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        eta: f64,
        mu: f64,
        rho: f64,
        lam: f64,
        phi_init: f64,
        eps: Option<f64>,
        delta_max: Option<f64>,
    ) -> PyResult<Self> {
        let delta_max = delta_max.unwrap_or(f64::INFINITY);
        let eps = eps.unwrap_or(DEFAULT_EPS);
        guard(py, || {
            RudderMfac::new(RudderParams {
                eta,
                mu,
                rho,
                lam,
                phi_init,
                eps,
                delta_max,
            })
        })
        .map(|inner| PyRudderMfac { inner })
    }

    /// The paper's Table 4 gains for `channel`, with the default 0.52 rad deflection limit.
    #[staticmethod]
    fn paper(py: Python<'_>, channel: &str) -> PyResult<Self> {
        guard(py, || RudderMfac::new(RudderParams::paper(Channel::by_name(channel)?))).map(|inner| PyRudderMfac { inner })
    }

    /// Deflection `delta(k)` (rad) from the measured moment `M(k)` and the command `M_d(k)` (N m).
    fn step(&mut self, py: Python<'_>, torque: f64, torque_cmd: f64) -> PyResult<f64> {
        guard(py, || self.inner.step(torque, torque_cmd))
    }

    #[getter]
    fn phi_hat(&self) -> f64 {
        self.inner.phi_hat()
    }

    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, self.inner.params().fields())
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn __repr__(&self) -> String {
        format_params("RudderMfac", self.inner.params().fields())
    }
}
