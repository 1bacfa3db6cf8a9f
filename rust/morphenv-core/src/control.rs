//! The paper's controllers (equations.md section 6): CFDL-MFAC, PD-MFAC, MMFAC and the
//! rudder-deflection MFAC loop. Each is a SISO loop with a parameter struct that validates its
//! ranges and carries the paper's Tables 3-5 as presets per channel.
//!
//! Start-up (section 6.0): at the first step there is no history, so every difference is 0, no
//! estimate update happens and the previous input is 0. A `step` whose inputs are not finite is
//! refused with [`Error::NonFinite`] and changes nothing.

use crate::error::{Error, Result, check};

/// An attitude channel. The discriminant is the body axis: roll about x1, yaw about y1, pitch about z1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Roll = 0,
    Yaw = 1,
    Pitch = 2,
}

impl Channel {
    /// In body-axis order x, y, z.
    pub const ALL: [Channel; 3] = [Channel::Roll, Channel::Yaw, Channel::Pitch];
    pub const NAMES: [&'static str; 3] = ["roll", "yaw", "pitch"];

    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "pitch" => Ok(Channel::Pitch),
            "yaw" => Ok(Channel::Yaw),
            "roll" => Ok(Channel::Roll),
            other => Err(Error::unknown("channel", other, &Self::NAMES)),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Channel::Pitch => "pitch",
            Channel::Yaw => "yaw",
            Channel::Roll => "roll",
        }
    }

    /// Picks this channel's entry from a `(pitch, yaw, roll)` table row.
    fn pick<T: Copy>(self, pitch_yaw_roll: [T; 3]) -> T {
        match self {
            Channel::Pitch => pitch_yaw_roll[0],
            Channel::Yaw => pitch_yaw_roll[1],
            Channel::Roll => pitch_yaw_roll[2],
        }
    }
}

/// Default reset threshold of every loop but PD-MFAC.
pub const DEFAULT_EPS: f64 = 1e-10;
/// PD-MFAC's default reset threshold. The paper never states it; read literally (`eps ~ 0`) the
/// estimate collapses in yaw and roll, the integral action dies and ATAE reaches ~80, whereas 1e-4
/// gives results close to the paper's (shared/spec/plant.md).
pub const PD_MFAC_DEFAULT_EPS: f64 = 1e-4;
/// The paper's torque limit `kappa`, N m.
pub const PAPER_TORQUE_LIMIT: f64 = 200.0;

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
/// [`RudderBank`] so that the two agree bit for bit.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn cfdl_estimate(phi_hat: f64, eta: f64, mu: f64, eps: f64, phi_init: f64, du_prev: f64, y: f64, y_prev: f64) -> f64 {
    cfdl_reset(estimate_update(phi_hat, eta, mu, du_prev, y - y_prev), phi_init, eps)
}

/// CFDL-MFAC's input (paper eq. 7).
#[inline(always)]
fn cfdl_input(u_prev: f64, rho: f64, phi: f64, lam: f64, u_max: f64, y: f64, y_ref_next: f64) -> f64 {
    clamp_symmetric(u_prev + rho * phi * (y_ref_next - y) / (lam + phi * phi), u_max)
}

/// MMFAC's estimate after rate `x2` (paper eqs. 22-23), shared by [`Mmfac`] and [`MmfacBank`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn mmfac_estimate(phi_hat: f64, eta: f64, mu: f64, eps: f64, phi_init: f64, u_prev: f64, x2: f64, x2_prev: f64) -> f64 {
    let estimate = estimate_update(phi_hat, eta, mu, u_prev, x2 - x2_prev);
    if estimate <= eps { phi_init } else { estimate }
}

/// MMFAC's torque (paper eq. 24).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn mmfac_torque(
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

/// Parameters of CFDL-MFAC (paper eqs. 5-7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CfdlParams {
    /// Estimate step size, in (0, 1].
    pub eta: f64,
    /// Estimate regularisation, > 0.
    pub mu: f64,
    /// Control step size, in (0, 1].
    pub rho: f64,
    /// Control regularisation `lambda`, > 0.
    pub lam: f64,
    /// Initial estimate `phi_hat(1)`, nonzero with `|phi_init| > eps`; its sign is the control direction.
    pub phi_init: f64,
    /// Reset threshold, >= 0. Default 1e-10.
    pub eps: f64,
    /// Output limit, > 0 (infinite for none).
    pub u_max: f64,
}

impl CfdlParams {
    pub fn validate(&self) -> Result<()> {
        check::in_left_open("eta", self.eta, 0.0, 1.0)?;
        check::positive("mu", self.mu)?;
        check::in_left_open("rho", self.rho, 0.0, 1.0)?;
        check::positive("lam", self.lam)?;
        check::non_negative("eps", self.eps)?;
        check::nonzero("phi_init", self.phi_init)?;
        if self.phi_init.abs() <= self.eps {
            return Err(Error::invalid(
                "phi_init",
                self.phi_init,
                format!("|phi_init| > eps = {}", self.eps),
            ));
        }
        if !(self.u_max > 0.0) {
            return Err(Error::invalid("u_max", self.u_max, "(0, inf]"));
        }
        Ok(())
    }
}

/// CFDL-MFAC: `u(k) = u(k-1) + rho phi (y*(k+1) - y(k)) / (lambda + phi^2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct CfdlMfac {
    params: CfdlParams,
    phi_hat: f64,
    u_prev: f64,
    du_prev: f64,
    y_prev: f64,
    started: bool,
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

/// Parameters of the PD-MFAC baseline (paper eqs. 9-10, Table 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdMfacParams {
    /// Estimate step size `eta1`, in (0, 1].
    pub eta: f64,
    /// Estimate regularisation `mu1`, > 0.
    pub mu: f64,
    /// Control step size, in (0, 1].
    pub rho: f64,
    /// Control regularisation `lambda1`, > 0.
    pub lam: f64,
    /// Proportional damping gain `K_y`, >= 0.
    pub k_y: f64,
    /// Derivative damping gain `K_dy`, >= 0.
    pub k_dy: f64,
    /// Initial estimate `xi_hat(1)`, `|xi_init| > eps`.
    pub xi_init: f64,
    /// Torque limit `kappa`, N m, > 0. Default 200.
    pub u_max: f64,
    /// Control step `T`, s, > 0. Default 0.01.
    pub dt: f64,
    /// Reset threshold, >= 0. Default [`PD_MFAC_DEFAULT_EPS`].
    pub eps: f64,
}

impl PdMfacParams {
    /// Table 5 of the paper for one channel.
    pub fn paper(channel: Channel) -> Self {
        PdMfacParams {
            eta: channel.pick([0.5, 0.1, 0.1]),
            mu: 1.0,
            rho: channel.pick([0.4, 0.9, 0.9]),
            lam: channel.pick([2e-7, 5e-7, 1e-5]),
            k_y: channel.pick([5e4, 6.5e4, 9e3]),
            k_dy: channel.pick([6.5e3, 8e3, 8e2]),
            xi_init: channel.pick([3.5e-4, 1.8e-3, 1.7e-2]),
            u_max: PAPER_TORQUE_LIMIT,
            dt: crate::scenario::PAPER_DT,
            eps: PD_MFAC_DEFAULT_EPS,
        }
    }

    pub fn validate(&self) -> Result<()> {
        check::in_left_open("eta", self.eta, 0.0, 1.0)?;
        check::positive("mu", self.mu)?;
        check::in_left_open("rho", self.rho, 0.0, 1.0)?;
        check::positive("lam", self.lam)?;
        check::non_negative("k_y", self.k_y)?;
        check::non_negative("k_dy", self.k_dy)?;
        check::positive("u_max", self.u_max)?;
        check::positive("dt", self.dt)?;
        check::non_negative("eps", self.eps)?;
        check::nonzero("xi_init", self.xi_init)?;
        if self.xi_init.abs() <= self.eps {
            return Err(Error::invalid("xi_init", self.xi_init, format!("|xi_init| > eps = {}", self.eps)));
        }
        Ok(())
    }
}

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

/// Parameters of MMFAC (paper eqs. 16, 22-24, Table 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MmfacParams {
    /// Estimate step size, in (0, 1].
    pub eta: f64,
    /// Estimate regularisation, > 0.
    pub mu: f64,
    /// Weight of the external loop's rate demand, in (0, 1].
    pub rho1: f64,
    /// Weight of the reference rate, in (0, 1].
    pub rho2: f64,
    /// Control regularisation `lambda`, > 0.
    pub lam: f64,
    /// Initial estimate `phi_hat(1)` (about `T / J`), > eps.
    pub phi_init: f64,
    /// Torque limit `kappa`, N m, > 0. Default 200.
    pub u_max: f64,
    /// Control step `T`, s, > 0. Default 0.01.
    pub dt: f64,
    /// Reset threshold, >= 0. Default 1e-10.
    pub eps: f64,
}

impl MmfacParams {
    /// Table 3 of the paper for one channel.
    pub fn paper(channel: Channel) -> Self {
        MmfacParams {
            eta: channel.pick([0.01, 0.05, 0.05]),
            mu: 1.0,
            rho1: channel.pick([0.01, 0.01, 0.008]),
            rho2: channel.pick([0.8, 0.9, 0.9]),
            lam: channel.pick([8e-11, 12e-11, 1e-8]),
            phi_init: channel.pick([1e-5, 2e-5, 2e-4]),
            u_max: PAPER_TORQUE_LIMIT,
            dt: crate::scenario::PAPER_DT,
            eps: DEFAULT_EPS,
        }
    }

    pub fn validate(&self) -> Result<()> {
        check::in_left_open("eta", self.eta, 0.0, 1.0)?;
        check::positive("mu", self.mu)?;
        check::in_left_open("rho1", self.rho1, 0.0, 1.0)?;
        check::in_left_open("rho2", self.rho2, 0.0, 1.0)?;
        check::positive("lam", self.lam)?;
        check::positive("u_max", self.u_max)?;
        check::positive("dt", self.dt)?;
        check::non_negative("eps", self.eps)?;
        check::finite("phi_init", self.phi_init)?;
        if self.phi_init <= self.eps {
            return Err(Error::invalid(
                "phi_init",
                self.phi_init,
                format!("(eps, inf) = ({}, inf)", self.eps),
            ));
        }
        Ok(())
    }
}

/// MMFAC: the two-loop data model, external loop `x2d = (x1*(k+1) - x1(k)) / T`, inner loop on the rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Mmfac {
    params: MmfacParams,
    phi_hat: f64,
    u_prev: f64,
    x2_prev: f64,
    started: bool,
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

/// Parameters of the rudder-deflection MFAC loop (paper eqs. 25-28, Table 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RudderParams {
    /// `eta2`, in (0, 1].
    pub eta: f64,
    /// `mu2`, > 0.
    pub mu: f64,
    /// `rho3`, in (0, 1].
    pub rho: f64,
    /// `lambda2`, > 0.
    pub lam: f64,
    /// `phi_c(1)`: the moment per radian of deflection, in magnitude, N m/rad; > eps.
    pub phi_init: f64,
    /// Reset threshold, >= 0. Default 1e-10.
    pub eps: f64,
    /// Deflection limit, rad, > 0 (infinite for none).
    pub delta_max: f64,
}

impl RudderParams {
    /// Table 4 of the paper for one channel, with the default 0.52 rad deflection limit.
    pub fn paper(channel: Channel) -> Self {
        RudderParams {
            eta: 0.5,
            mu: 1.0,
            rho: channel.pick([0.75, 0.5, 0.5]),
            lam: 1.0,
            phi_init: channel.pick([3.1e3, 9.5e2, 8e2]),
            eps: DEFAULT_EPS,
            delta_max: crate::scenario::Actuator::default().limit,
        }
    }

    fn as_cfdl(&self) -> CfdlParams {
        CfdlParams {
            eta: self.eta,
            mu: self.mu,
            rho: self.rho,
            lam: self.lam,
            phi_init: self.phi_init,
            eps: self.eps,
            u_max: self.delta_max,
        }
    }

    pub fn validate(&self) -> Result<()> {
        self.as_cfdl().validate().map_err(|e| match e {
            Error::InvalidParameter { name, value, valid } if name == "u_max" => Error::InvalidParameter {
                name: "delta_max".into(),
                value,
                valid,
            },
            other => other,
        })?;
        if self.phi_init < 0.0 {
            return Err(Error::invalid(
                "phi_init",
                self.phi_init,
                "(eps, inf): positive deflection gives negative moment",
            ));
        }
        Ok(())
    }
}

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

// ---------------------------------------------------------------------------------------------
// The three channels at once

/// Lanes of a channel bank: the three channels and an idle fourth that repeats the first, so
/// that a bank's arrays fill 256-bit registers and its arithmetic runs once for all channels.
const LANES: usize = 4;

/// Channel values in bank lanes (the idle lane repeats channel 0, so it never computes anything
/// the channels do not).
#[inline(always)]
fn lanes([a, b, c]: [f64; 3]) -> [f64; LANES] {
    [a, b, c, a]
}

#[inline(always)]
fn channels(x: &[f64; LANES]) -> [f64; 3] {
    [x[0], x[1], x[2]]
}

/// Whether every value is finite.
#[inline(always)]
fn all_finite(values: &[[f64; 3]]) -> bool {
    values.iter().flatten().fold(true, |finite, v| finite & v.is_finite())
}

/// Three [`Mmfac`] loops in axis order, stored lane by lane and stepped together: the same
/// arithmetic as three [`Mmfac::step`] calls, bit for bit (tests compare them).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MmfacBank {
    params: [MmfacParams; 3],
    eta: [f64; LANES],
    mu: [f64; LANES],
    rho1: [f64; LANES],
    rho2: [f64; LANES],
    lam: [f64; LANES],
    phi_init: [f64; LANES],
    u_max: [f64; LANES],
    dt: [f64; LANES],
    eps: [f64; LANES],
    phi_hat: [f64; LANES],
    u_prev: [f64; LANES],
    x2_prev: [f64; LANES],
    started: [bool; 3],
}

impl MmfacBank {
    pub fn new(params: [MmfacParams; 3]) -> Result<Self> {
        for (c, p) in params.iter().enumerate() {
            p.validate().map_err(|e| e.within(&format!("mmfac.{}", Channel::ALL[c].name())))?;
        }
        let gain = |f: fn(&MmfacParams) -> f64| lanes(params.each_ref().map(f));
        Ok(MmfacBank {
            params,
            eta: gain(|p| p.eta),
            mu: gain(|p| p.mu),
            rho1: gain(|p| p.rho1),
            rho2: gain(|p| p.rho2),
            lam: gain(|p| p.lam),
            phi_init: gain(|p| p.phi_init),
            u_max: gain(|p| p.u_max),
            dt: gain(|p| p.dt),
            eps: gain(|p| p.eps),
            phi_hat: gain(|p| p.phi_init),
            u_prev: [0.0; LANES],
            x2_prev: [0.0; LANES],
            started: [false; 3],
        })
    }

    pub fn phi_hat(&self) -> [f64; 3] {
        channels(&self.phi_hat)
    }

    /// The torque limits in force, axis order: the latest [`MmfacBank::set_params`]'s.
    pub fn u_max(&self) -> [f64; 3] {
        channels(&self.u_max)
    }

    /// Replaces one channel's gains mid-run, keeping its estimate and history.
    pub fn set_params(&mut self, channel: usize, params: MmfacParams) -> Result<()> {
        params.validate()?;
        let mut all = self.params;
        all[channel] = params;
        let state = (self.phi_hat, self.u_prev, self.x2_prev, self.started);
        *self = Self::new(all)?;
        (self.phi_hat, self.u_prev, self.x2_prev, self.started) = state;
        Ok(())
    }

    /// The torques for angles `x1(k)`, rates `x2(k)` and the next references, axis order. A
    /// channel with a non-finite input gets 0 and keeps its state (its [`Mmfac::step`] refuses).
    #[inline(always)]
    pub fn step(&mut self, x1: [f64; 3], x2: [f64; 3], x1_ref_next: [f64; 3], x2_ref_next: [f64; 3]) -> [f64; 3] {
        if self.started == [true; 3] && all_finite(&[x1, x2, x1_ref_next, x2_ref_next]) {
            let [x1, x2, x1_ref_next, x2_ref_next] = [x1, x2, x1_ref_next, x2_ref_next].map(lanes);
            let mut u = [0.0; LANES];
            for c in 0..LANES {
                let phi = mmfac_estimate(
                    self.phi_hat[c],
                    self.eta[c],
                    self.mu[c],
                    self.eps[c],
                    self.phi_init[c],
                    self.u_prev[c],
                    x2[c],
                    self.x2_prev[c],
                );
                u[c] = mmfac_torque(
                    phi,
                    self.rho1[c],
                    self.rho2[c],
                    self.lam[c],
                    self.dt[c],
                    self.u_max[c],
                    x1[c],
                    x2[c],
                    x1_ref_next[c],
                    x2_ref_next[c],
                );
                self.phi_hat[c] = phi;
            }
            self.u_prev = u;
            self.x2_prev = x2;
            return channels(&u);
        }
        self.step_each(x1, x2, x1_ref_next, x2_ref_next)
    }

    /// [`MmfacBank::step`] channel by channel: the first step, and any with a non-finite input.
    #[cold]
    #[inline(never)]
    fn step_each(&mut self, x1: [f64; 3], x2: [f64; 3], x1_ref_next: [f64; 3], x2_ref_next: [f64; 3]) -> [f64; 3] {
        let mut u = [0.0; 3];
        for c in 0..3 {
            if ![x1[c], x2[c], x1_ref_next[c], x2_ref_next[c]].iter().all(|v| v.is_finite()) {
                continue;
            }
            let mut one = Mmfac {
                params: self.params[c],
                phi_hat: self.phi_hat[c],
                u_prev: self.u_prev[c],
                x2_prev: self.x2_prev[c],
                started: self.started[c],
            };
            u[c] = one.step_finite(x1[c], x2[c], x1_ref_next[c], x2_ref_next[c]);
            self.phi_hat[c] = one.phi_hat;
            self.u_prev[c] = one.u_prev;
            self.x2_prev[c] = one.x2_prev;
            self.started[c] = true;
        }
        // The idle lane follows channel 0.
        self.phi_hat[3] = self.phi_hat[0];
        self.u_prev[3] = self.u_prev[0];
        self.x2_prev[3] = self.x2_prev[0];
        u
    }
}

/// Three [`RudderMfac`] loops in axis order, stored lane by lane and stepped together: the same
/// arithmetic as three [`RudderMfac::step`] calls, bit for bit (tests compare them).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RudderBank {
    params: [RudderParams; 3],
    eta: [f64; LANES],
    mu: [f64; LANES],
    rho: [f64; LANES],
    lam: [f64; LANES],
    phi_init: [f64; LANES],
    eps: [f64; LANES],
    delta_max: [f64; LANES],
    phi_hat: [f64; LANES],
    u_prev: [f64; LANES],
    du_prev: [f64; LANES],
    y_prev: [f64; LANES],
    started: [bool; 3],
}

impl RudderBank {
    pub fn new(params: [RudderParams; 3]) -> Result<Self> {
        for (c, p) in params.iter().enumerate() {
            p.validate().map_err(|e| e.within(&format!("rudder.{}", Channel::ALL[c].name())))?;
        }
        let gain = |f: fn(&RudderParams) -> f64| lanes(params.each_ref().map(f));
        Ok(RudderBank {
            params,
            eta: gain(|p| p.eta),
            mu: gain(|p| p.mu),
            rho: gain(|p| p.rho),
            lam: gain(|p| p.lam),
            phi_init: gain(|p| p.phi_init),
            eps: gain(|p| p.eps),
            delta_max: gain(|p| p.delta_max),
            phi_hat: gain(|p| p.phi_init),
            u_prev: [0.0; LANES],
            du_prev: [0.0; LANES],
            y_prev: [0.0; LANES],
            started: [false; 3],
        })
    }

    /// The estimates `phi_c`, axis order (tests compare them with single loops).
    #[cfg(test)]
    pub fn phi_hat(&self) -> [f64; 3] {
        channels(&self.phi_hat)
    }

    /// The deflections from the measured moments and the commanded ones, axis order. A channel
    /// with a non-finite input gets `otherwise` and keeps its state (its [`RudderMfac::step`]
    /// refuses).
    #[inline(always)]
    pub fn step(&mut self, torque: [f64; 3], torque_cmd: [f64; 3], otherwise: [f64; 3]) -> [f64; 3] {
        if self.started == [true; 3] && all_finite(&[torque, torque_cmd]) {
            let [torque, torque_cmd] = [torque, torque_cmd].map(lanes);
            let mut u = [0.0; LANES];
            let mut y = [0.0; LANES];
            for c in 0..LANES {
                // CFDL-MFAC on the torque error with reference 0 (RudderMfac::step).
                y[c] = torque_cmd[c] - torque[c];
                let phi = cfdl_estimate(
                    self.phi_hat[c],
                    self.eta[c],
                    self.mu[c],
                    self.eps[c],
                    self.phi_init[c],
                    self.du_prev[c],
                    y[c],
                    self.y_prev[c],
                );
                u[c] = cfdl_input(self.u_prev[c], self.rho[c], phi, self.lam[c], self.delta_max[c], y[c], 0.0);
                self.phi_hat[c] = phi;
                self.du_prev[c] = u[c] - self.u_prev[c];
            }
            self.u_prev = u;
            self.y_prev = y;
            return channels(&u);
        }
        self.step_each(torque, torque_cmd, otherwise)
    }

    /// [`RudderBank::step`] channel by channel: the first step, and any with a non-finite input.
    #[cold]
    #[inline(never)]
    fn step_each(&mut self, torque: [f64; 3], torque_cmd: [f64; 3], otherwise: [f64; 3]) -> [f64; 3] {
        let mut u = otherwise;
        for c in 0..3 {
            if !(torque[c].is_finite() && torque_cmd[c].is_finite()) {
                continue;
            }
            let mut one = CfdlMfac {
                params: self.params[c].as_cfdl(),
                phi_hat: self.phi_hat[c],
                u_prev: self.u_prev[c],
                du_prev: self.du_prev[c],
                y_prev: self.y_prev[c],
                started: self.started[c],
            };
            u[c] = one.step_finite(torque_cmd[c] - torque[c], 0.0);
            self.phi_hat[c] = one.phi_hat;
            self.u_prev[c] = one.u_prev;
            self.du_prev[c] = one.du_prev;
            self.y_prev[c] = one.y_prev;
            self.started[c] = true;
        }
        self.phi_hat[3] = self.phi_hat[0];
        self.u_prev[3] = self.u_prev[0];
        self.du_prev[3] = self.du_prev[0];
        self.y_prev[3] = self.y_prev[0];
        u
    }
}

// ---------------------------------------------------------------------------------------------
// Setting parameters by name (overrides from Python, gain tuning)

macro_rules! named_fields {
    ($ty:ty { $($field:ident),* $(,)? }) => {
        impl $ty {
            /// Field names accepted by [`Self::set`].
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($field)),*];

            /// Sets one field by name. The result is not validated here: call `validate`.
            pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
                match name {
                    $(stringify!($field) => self.$field = value,)*
                    other => return Err(Error::unknown("parameter", other, Self::FIELDS)),
                }
                Ok(())
            }

            /// `(name, value)` of every field.
            pub fn fields(&self) -> Vec<(&'static str, f64)> {
                vec![$((stringify!($field), self.$field)),*]
            }
        }
    };
}

named_fields!(CfdlParams {
    eta,
    mu,
    rho,
    lam,
    phi_init,
    eps,
    u_max
});
named_fields!(PdMfacParams {
    eta,
    mu,
    rho,
    lam,
    k_y,
    k_dy,
    xi_init,
    u_max,
    dt,
    eps
});
named_fields!(MmfacParams {
    eta,
    mu,
    rho1,
    rho2,
    lam,
    phi_init,
    u_max,
    dt,
    eps
});
named_fields!(RudderParams {
    eta,
    mu,
    rho,
    lam,
    phi_init,
    eps,
    delta_max
});

#[cfg(test)]
mod tests {
    use super::*;

    /// Inputs for step `k` of channel `c`: smooth, with a NaN now and then in one channel.
    fn input(k: usize, c: usize, which: usize) -> f64 {
        if k % 37 == 11 && c == k % 3 && which == k % 2 {
            return f64::NAN;
        }
        let t = k as f64 * 0.01;
        (1.0 + c as f64) * 1e-2 * (t * (2.0 + which as f64 + c as f64)).sin() + 1e-3 * which as f64
    }

    #[test]
    fn mmfac_bank_is_three_mmfac_loops_bit_for_bit() {
        let params = Channel::ALL.map(MmfacParams::paper);
        let mut bank = MmfacBank::new(params).unwrap();
        let mut loops = params.map(|p| Mmfac::new(p).unwrap());
        for k in 0..500 {
            if k == 250 {
                // New gains mid-run keep the estimate and history, in the bank as in one loop.
                let tuned = MmfacParams { rho1: 0.3, ..params[1] };
                bank.set_params(1, tuned).unwrap();
                loops[1].set_params(tuned).unwrap();
            }
            let [x1, x2, r1] = [0, 1, 2].map(|which| [0, 1, 2].map(|c| input(k, c, which)));
            let u = bank.step(x1, x2, r1, [0.0; 3]);
            for c in 0..3 {
                let one = loops[c].step(x1[c], x2[c], r1[c], 0.0).unwrap_or(0.0);
                assert_eq!(u[c].to_bits(), one.to_bits(), "step {k}, channel {c}");
                assert_eq!(bank.phi_hat()[c].to_bits(), loops[c].phi_hat().to_bits());
            }
        }
    }

    #[test]
    fn rudder_bank_is_three_rudder_loops_bit_for_bit() {
        let params = Channel::ALL.map(RudderParams::paper);
        let mut bank = RudderBank::new(params).unwrap();
        let mut loops = params.map(|p| RudderMfac::new(p).unwrap());
        let mut held = [0.0; 3];
        for k in 0..500 {
            let [torque, command] = [0, 1].map(|which| [0, 1, 2].map(|c| 300.0 * input(k, c, which)));
            let delta = bank.step(torque, command, held);
            for c in 0..3 {
                let one = loops[c].step(torque[c], command[c]).unwrap_or(held[c]);
                assert_eq!(delta[c].to_bits(), one.to_bits(), "step {k}, channel {c}");
                assert_eq!(bank.phi_hat()[c].to_bits(), loops[c].phi_hat().to_bits());
            }
            held = delta;
        }
    }

    #[test]
    fn banks_name_the_channel_of_a_bad_gain() {
        let mut params = Channel::ALL.map(MmfacParams::paper);
        params[2].mu = -1.0;
        let err = MmfacBank::new(params).unwrap_err().to_string();
        assert!(err.contains("mmfac.pitch.mu"), "{err}");
        let mut bank = MmfacBank::new(Channel::ALL.map(MmfacParams::paper)).unwrap();
        let before = bank.clone();
        assert!(bank.set_params(0, MmfacParams { eta: 2.0, ..params[0] }).is_err());
        assert_eq!(bank, before, "a refused change leaves the bank as it was");
    }
}
