//! The scalar (SISO) loops, CFDL-MFAC, PD-MFAC, MMFAC and the rudder loop, and the law
//! functions they share with the channel banks.

use super::params::{CfdlParams, MmfacParams, PdMfacParams, RudderParams};
use crate::error::{Result, check};

#[inline(always)]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The CFDL reset rule: back to the initial value when the estimate gets tiny or flips sign.
#[inline(always)]
fn cfdl_reset(estimate: f64, initial: f64, eps: f64) -> f64 {
    // `sign(estimate) != sign(initial)` as comparisons that need no branch (NaN has sign 0).
    let flipped = ((estimate > 0.0) != (initial > 0.0)) | ((estimate < 0.0) != (initial < 0.0));
    if (estimate.abs() <= eps) | flipped { initial } else { estimate }
}

/// The projection update of a pseudo partial derivative estimate (paper eqs. 5, 9, 22, 26).
#[inline(always)]
fn estimate_update(estimate: f64, eta: f64, mu: f64, du: f64, dy: f64) -> f64 {
    estimate + eta * du * (dy - estimate * du) / (mu + du * du)
}

/// `x` clamped to `[-limit, limit]` for `limit > 0` (or infinite): [`f64::clamp`]'s comparisons,
/// without its check of the bounds' order, which kept the three channels' lanes from sharing
/// SIMD registers.
#[inline(always)]
fn clamp_symmetric(x: f64, limit: f64) -> f64 {
    let x = if x < -limit { -limit } else { x };
    if x > limit { limit } else { x }
}

/// CFDL-MFAC's estimate after output `y` (paper eqs. 5-6), shared by [`CfdlMfac`] and
/// [`RudderBank`](super::RudderBank) so that the two agree bit for bit.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn cfdl_estimate(phi_hat: f64, eta: f64, mu: f64, eps: f64, phi_init: f64, du_prev: f64, y: f64, y_prev: f64) -> f64 {
    cfdl_reset(estimate_update(phi_hat, eta, mu, du_prev, y - y_prev), phi_init, eps)
}

/// CFDL-MFAC's input (paper eq. 7).
#[inline(always)]
pub(super) fn cfdl_input(u_prev: f64, rho: f64, phi: f64, lam: f64, u_max: f64, y: f64, y_ref_next: f64) -> f64 {
    clamp_symmetric(u_prev + rho * phi * (y_ref_next - y) / (lam + phi * phi), u_max)
}

/// MMFAC's estimate after rate `x2` (paper eqs. 22-23), shared by [`Mmfac`] and [`MmfacBank`](super::MmfacBank).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn mmfac_estimate(phi_hat: f64, eta: f64, mu: f64, eps: f64, phi_init: f64, u_prev: f64, x2: f64, x2_prev: f64) -> f64 {
    let estimate = estimate_update(phi_hat, eta, mu, u_prev, x2 - x2_prev);
    if estimate <= eps { phi_init } else { estimate }
}

/// MMFAC's torque (paper eq. 24).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn mmfac_torque(
    phi: f64,
    rho1: f64,
    rho2: f64,
    lam: f64,
    dt: f64,
    u_max: f64,
    x1: f64,
    x2: f64,
    x1_ref_next: f64,
    x2_ref_next: f64,
) -> f64 {
    let x2d = (x1_ref_next - x1) / dt;
    clamp_symmetric(phi * (rho1 * (x2d - x2) + rho2 * (x2_ref_next - x2)) / (lam + phi * phi), u_max)
}

#[inline(always)]
fn checked_finite(inputs: &[(&str, f64)]) -> Result<()> {
    if inputs.iter().all(|(_, v)| v.is_finite()) {
        return Ok(());
    }
    inputs.iter().try_for_each(|&(name, v)| check::finite(name, v).map(|_| ()))
}

// ---------------------------------------------------------------------------------------------
// CFDL-MFAC

/// CFDL-MFAC: `u(k) = u(k-1) + rho phi (y*(k+1) - y(k)) / (lambda + phi^2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct CfdlMfac {
    pub(super) params: CfdlParams,
    pub(super) phi_hat: f64,
    pub(super) u_prev: f64,
    pub(super) du_prev: f64,
    pub(super) y_prev: f64,
    pub(super) started: bool,
}

impl CfdlMfac {
    pub fn new(params: CfdlParams) -> Result<Self> {
        params.validate()?;
        Ok(CfdlMfac {
            params,
            phi_hat: params.phi_init,
            u_prev: 0.0,
            du_prev: 0.0,
            y_prev: 0.0,
            started: false,
        })
    }

    pub fn params(&self) -> &CfdlParams {
        &self.params
    }

    /// Replaces the parameters mid-run, keeping the estimate and the history.
    pub fn set_params(&mut self, params: CfdlParams) -> Result<()> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    pub fn phi_hat(&self) -> f64 {
        self.phi_hat
    }

    pub fn reset(&mut self) {
        *self = CfdlMfac {
            params: self.params,
            phi_hat: self.params.phi_init,
            u_prev: 0.0,
            du_prev: 0.0,
            y_prev: 0.0,
            started: false,
        };
    }

    /// The input `u(k)` for output `y(k)` and the next reference `y*(k+1)`.
    pub fn step(&mut self, y: f64, y_ref_next: f64) -> Result<f64> {
        checked_finite(&[("y", y), ("y_ref_next", y_ref_next)])?;
        Ok(self.step_finite(y, y_ref_next))
    }

    /// [`CfdlMfac::step`] for inputs the caller knows to be finite.
    // Always inlined: the rudder loop calls it once per channel per step and it is a few flops.
    #[inline(always)]
    pub fn step_finite(&mut self, y: f64, y_ref_next: f64) -> f64 {
        let p = &self.params;
        if self.started {
            self.phi_hat = cfdl_estimate(self.phi_hat, p.eta, p.mu, p.eps, p.phi_init, self.du_prev, y, self.y_prev);
        }
        let u = cfdl_input(self.u_prev, p.rho, self.phi_hat, p.lam, p.u_max, y, y_ref_next);
        self.du_prev = u - self.u_prev;
        self.u_prev = u;
        self.y_prev = y;
        self.started = true;
        u
    }
}

// ---------------------------------------------------------------------------------------------
// PD-MFAC

/// PD-MFAC: an MFAC increment plus PD damping on the output increments.
#[derive(Debug, Clone, PartialEq)]
pub struct PdMfac {
    params: PdMfacParams,
    xi_hat: f64,
    u_prev: f64,
    du_prev: f64,
    y_prev: f64,
    dy_prev: f64,
    started: bool,
}

impl PdMfac {
    pub fn new(params: PdMfacParams) -> Result<Self> {
        params.validate()?;
        Ok(Self::fresh(params))
    }

    fn fresh(params: PdMfacParams) -> Self {
        PdMfac {
            params,
            xi_hat: params.xi_init,
            u_prev: 0.0,
            du_prev: 0.0,
            y_prev: 0.0,
            dy_prev: 0.0,
            started: false,
        }
    }

    pub fn params(&self) -> &PdMfacParams {
        &self.params
    }

    /// Replaces the parameters mid-run, keeping the estimate and the history.
    pub fn set_params(&mut self, params: PdMfacParams) -> Result<()> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    pub fn xi_hat(&self) -> f64 {
        self.xi_hat
    }

    pub fn reset(&mut self) {
        *self = Self::fresh(self.params);
    }

    /// The torque `u(k)` for output `y(k)` and the next reference `y_r(k+1)`.
    pub fn step(&mut self, y: f64, y_ref_next: f64) -> Result<f64> {
        checked_finite(&[("y", y), ("y_ref_next", y_ref_next)])?;
        Ok(self.step_finite(y, y_ref_next))
    }

    /// [`PdMfac::step`] for inputs the caller knows to be finite.
    #[inline]
    pub fn step_finite(&mut self, y: f64, y_ref_next: f64) -> f64 {
        let p = &self.params;
        let dy = if self.started { y - self.y_prev } else { 0.0 };
        if self.started {
            let estimate = estimate_update(self.xi_hat, p.eta, p.mu, self.du_prev, dy);
            self.xi_hat = cfdl_reset(estimate, p.xi_init, p.eps);
        }
        let xi = self.xi_hat;
        let du = p.rho * xi * (y_ref_next - y) / (p.lam + xi * xi) - sign(xi) * (p.k_y * dy + p.k_dy * (dy - self.dy_prev) / p.dt);
        let u = (self.u_prev + du).clamp(-p.u_max, p.u_max);
        self.du_prev = u - self.u_prev;
        self.u_prev = u;
        self.y_prev = y;
        self.dy_prev = dy;
        self.started = true;
        u
    }
}

// ---------------------------------------------------------------------------------------------
// MMFAC

/// MMFAC: the two-loop data model, external loop `x2d = (x1*(k+1) - x1(k)) / T`, inner loop on the rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Mmfac {
    pub(super) params: MmfacParams,
    pub(super) phi_hat: f64,
    pub(super) u_prev: f64,
    pub(super) x2_prev: f64,
    pub(super) started: bool,
}

impl Mmfac {
    pub fn new(params: MmfacParams) -> Result<Self> {
        params.validate()?;
        Ok(Self::fresh(params))
    }

    fn fresh(params: MmfacParams) -> Self {
        Mmfac {
            params,
            phi_hat: params.phi_init,
            u_prev: 0.0,
            x2_prev: 0.0,
            started: false,
        }
    }

    pub fn params(&self) -> &MmfacParams {
        &self.params
    }

    /// Replaces the gains mid-run, keeping the estimate and the history (gain scheduling, tuning).
    pub fn set_params(&mut self, params: MmfacParams) -> Result<()> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    pub fn phi_hat(&self) -> f64 {
        self.phi_hat
    }

    pub fn reset(&mut self) {
        *self = Self::fresh(self.params);
    }

    /// The torque for angle `x1(k)`, its rate `x2(k)`, and the next references `x1*(k+1)`, `x2*(k+1)`.
    pub fn step(&mut self, x1: f64, x2: f64, x1_ref_next: f64, x2_ref_next: f64) -> Result<f64> {
        checked_finite(&[("x1", x1), ("x2", x2), ("x1_ref_next", x1_ref_next), ("x2_ref_next", x2_ref_next)])?;
        Ok(self.step_finite(x1, x2, x1_ref_next, x2_ref_next))
    }

    /// [`Mmfac::step`] for inputs the caller knows to be finite.
    #[inline]
    pub fn step_finite(&mut self, x1: f64, x2: f64, x1_ref_next: f64, x2_ref_next: f64) -> f64 {
        let p = &self.params;
        if self.started {
            self.phi_hat = mmfac_estimate(self.phi_hat, p.eta, p.mu, p.eps, p.phi_init, self.u_prev, x2, self.x2_prev);
        }
        let u = mmfac_torque(self.phi_hat, p.rho1, p.rho2, p.lam, p.dt, p.u_max, x1, x2, x1_ref_next, x2_ref_next);
        self.u_prev = u;
        self.x2_prev = x2;
        self.started = true;
        u
    }
}

// ---------------------------------------------------------------------------------------------
// Rudder loop

/// The rudder loop: CFDL-MFAC on the torque error `e_M = M_d - M` with reference 0, so
/// `delta(k) = delta(k-1) - rho3 phi_c e_M / (lambda2 + phi_c^2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct RudderMfac {
    params: RudderParams,
    inner: CfdlMfac,
}

impl RudderMfac {
    pub fn new(params: RudderParams) -> Result<Self> {
        params.validate()?;
        Ok(RudderMfac {
            params,
            inner: CfdlMfac::new(params.as_cfdl())?,
        })
    }

    pub fn params(&self) -> &RudderParams {
        &self.params
    }

    /// Replaces the parameters mid-run, keeping the estimate and the history.
    pub fn set_params(&mut self, params: RudderParams) -> Result<()> {
        params.validate()?;
        self.inner.set_params(params.as_cfdl())?;
        self.params = params;
        Ok(())
    }

    pub fn phi_hat(&self) -> f64 {
        self.inner.phi_hat()
    }

    pub fn reset(&mut self) {
        self.inner.reset();
    }

    /// The deflection `delta(k)` (rad) from the measured moment `M(k)` and the commanded `M_d(k)`.
    pub fn step(&mut self, torque: f64, torque_cmd: f64) -> Result<f64> {
        checked_finite(&[("torque", torque), ("torque_cmd", torque_cmd)])?;
        Ok(self.step_finite(torque, torque_cmd))
    }

    /// [`RudderMfac::step`] for inputs the caller knows to be finite.
    #[inline]
    pub fn step_finite(&mut self, torque: f64, torque_cmd: f64) -> f64 {
        self.inner.step_finite(torque_cmd - torque, 0.0)
    }
}
