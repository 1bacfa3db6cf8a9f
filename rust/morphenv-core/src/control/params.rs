//! The controllers' parameter structs: ranges, validation, setting by name, and the paper's
//! Tables 3-5 as presets per channel.

use crate::channel::Channel;
use crate::error::{Error, Result, check};
use crate::gains::{MmfacGains, PdMfacGains, RudderGains, validate_gain_fields};

/// Default reset threshold of every loop but PD-MFAC.
pub const DEFAULT_EPS: f64 = 1e-10;
/// PD-MFAC's default reset threshold. The paper never states it; read literally (`eps ~ 0`) the
/// estimate collapses in yaw and roll, the integral action dies and ATAE reaches ~80, whereas 1e-4
/// gives results close to the paper's (docs/model.md, section 11.2).
pub const PD_MFAC_DEFAULT_EPS: f64 = 1e-4;
/// The paper's torque limit `kappa`, N m.
pub const PAPER_TORQUE_LIMIT: f64 = 200.0;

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
    /// Refuses (naming the parameter and its range) any value outside the ranges above.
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
        if self.u_max.is_nan() || self.u_max <= 0.0 {
            return Err(Error::invalid("u_max", self.u_max, "(0, inf]"));
        }
        Ok(())
    }
}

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
    /// Table 5 of the paper for one channel ([`PdMfacGains::paper`]), the paper's torque limit
    /// and control step.
    pub fn paper(channel: Channel) -> Self {
        Self::from_gains(&PdMfacGains::paper(channel), PAPER_TORQUE_LIMIT, crate::scenario::PAPER_DT)
    }

    /// `gains` with torque limit `u_max` (N m), control step `dt` (s) and the default reset threshold.
    pub fn from_gains(g: &PdMfacGains, u_max: f64, dt: f64) -> Self {
        let PdMfacGains {
            eta,
            mu,
            rho,
            lam,
            k_y,
            k_dy,
            xi_init,
        } = *g;
        PdMfacParams {
            eta,
            mu,
            rho,
            lam,
            k_y,
            k_dy,
            xi_init,
            u_max,
            dt,
            eps: PD_MFAC_DEFAULT_EPS,
        }
    }

    /// The adaptive law's gains (everything but the limit and the numerical constants).
    pub fn gains(&self) -> PdMfacGains {
        PdMfacGains {
            eta: self.eta,
            mu: self.mu,
            rho: self.rho,
            lam: self.lam,
            k_y: self.k_y,
            k_dy: self.k_dy,
            xi_init: self.xi_init,
        }
    }

    /// Refuses (naming the parameter and its range) any value outside the ranges above.
    pub fn validate(&self) -> Result<()> {
        check::positive("u_max", self.u_max)?;
        check::positive("dt", self.dt)?;
        check::non_negative("eps", self.eps)?;
        check::nonzero("xi_init", self.xi_init)?;
        if self.xi_init.abs() <= self.eps {
            return Err(Error::invalid("xi_init", self.xi_init, format!("|xi_init| > eps = {}", self.eps)));
        }
        // The ranges of the gains themselves: their one home is the gain set's schema.
        validate_gain_fields(&self.gains())?;
        Ok(())
    }
}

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
    /// Table 3 of the paper for one channel ([`MmfacGains::paper`]), the paper's torque limit
    /// and control step.
    pub fn paper(channel: Channel) -> Self {
        Self::from_gains(&MmfacGains::paper(channel), PAPER_TORQUE_LIMIT, crate::scenario::PAPER_DT)
    }

    /// `gains` with torque limit `u_max` (N m), control step `dt` (s) and the default reset threshold.
    pub fn from_gains(g: &MmfacGains, u_max: f64, dt: f64) -> Self {
        let MmfacGains {
            eta,
            mu,
            rho1,
            rho2,
            lam,
            phi_init,
        } = *g;
        MmfacParams {
            eta,
            mu,
            rho1,
            rho2,
            lam,
            phi_init,
            u_max,
            dt,
            eps: DEFAULT_EPS,
        }
    }

    /// The adaptive law's gains (everything but the limit and the numerical constants).
    pub fn gains(&self) -> MmfacGains {
        MmfacGains {
            eta: self.eta,
            mu: self.mu,
            rho1: self.rho1,
            rho2: self.rho2,
            lam: self.lam,
            phi_init: self.phi_init,
        }
    }

    /// Refuses (naming the parameter and its range) any value outside the ranges above.
    pub fn validate(&self) -> Result<()> {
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
        // The ranges of the gains themselves: their one home is the gain set's schema.
        validate_gain_fields(&self.gains())?;
        Ok(())
    }
}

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
    /// Table 4 of the paper for one channel ([`RudderGains::paper`]), with the default
    /// actuator's deflection limit.
    pub fn paper(channel: Channel) -> Self {
        Self::from_gains(&RudderGains::paper(channel), crate::scenario::Actuator::default().limit)
    }

    /// `gains` with deflection limit `delta_max` (rad) and the default reset threshold.
    pub fn from_gains(g: &RudderGains, delta_max: f64) -> Self {
        let RudderGains {
            eta,
            mu,
            rho,
            lam,
            phi_init,
        } = *g;
        RudderParams {
            eta,
            mu,
            rho,
            lam,
            phi_init,
            eps: DEFAULT_EPS,
            delta_max,
        }
    }

    /// The adaptive law's gains (everything but the limit and the numerical constant).
    pub fn gains(&self) -> RudderGains {
        RudderGains {
            eta: self.eta,
            mu: self.mu,
            rho: self.rho,
            lam: self.lam,
            phi_init: self.phi_init,
        }
    }

    pub(super) fn as_cfdl(&self) -> CfdlParams {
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

    /// Refuses (naming the parameter and its range) any value outside the ranges above; the limit is
    /// named `delta_max`, as the rudder loop calls it.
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
        // The ranges of the gains themselves: their one home is the gain set's schema.
        validate_gain_fields(&self.gains())?;
        Ok(())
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
