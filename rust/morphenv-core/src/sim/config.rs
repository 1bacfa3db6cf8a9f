//! Which controllers fly a run, and their gains.

use crate::channel::{Channel, PerChannel};
use crate::control::{MmfacParams, PAPER_TORQUE_LIMIT, PdMfacParams, RudderParams};
use crate::error::{Error, Result, check};
use crate::gains::GainSet;
use crate::schema::Named;

/// Which attitude controller flies the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeLaw {
    /// The paper's method.
    Mmfac,
    /// The paper's baseline.
    PdMfac,
}

impl Named for AttitudeLaw {
    /// The one spelling of each controller, in files, the CLI and the API.
    const NAMES: &'static [&'static str] = &["mmfac", "pd-mfac"];

    fn by_name(name: &str) -> Result<Self> {
        match name {
            "mmfac" => Ok(AttitudeLaw::Mmfac),
            "pd-mfac" => Ok(AttitudeLaw::PdMfac),
            other => Err(Error::unknown("controller", other, Self::NAMES)),
        }
    }

    fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// How torque commands become moments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Actuation {
    /// The rudder MFAC loop turns the command into deflections (the paper).
    RudderMfac,
    /// The command acts directly as a moment; the rudders stay at 0.
    Ideal,
}

impl Named for Actuation {
    const NAMES: &'static [&'static str] = &["mfac", "ideal"];

    fn by_name(name: &str) -> Result<Self> {
        match name {
            "mfac" => Ok(Actuation::RudderMfac),
            "ideal" => Ok(Actuation::Ideal),
            other => Err(Error::unknown("actuator", other, Self::NAMES)),
        }
    }

    fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// The controllers of a run. Gains are named ([`GainSet`]); limits and numerical constants
/// come from elsewhere: the torque limit here, the deflection limit from the scenario's actuator
/// (the rudder loop's `delta_max` follows it), the control step from the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Which attitude controller flies.
    pub law: AttitudeLaw,
    /// The gains a run starts with and returns to at every reset (see [`Simulation`](super::Simulation)).
    pub gains: GainSet,
    /// The gains put in force at the scenario's first fault onset (see
    /// [`Simulation`](super::Simulation)); None: a fault leaves the gains alone. Default None.
    pub fault_gains: Option<GainSet>,
    /// The attitude controller's torque limit `kappa` per channel, N m, > 0. Default 200 (the paper's).
    pub torque_limit: PerChannel<f64>,
    /// How torque commands become moments. Default the rudder MFAC loop.
    pub actuation: Actuation,
}

impl ControllerConfig {
    /// The paper's gains (Tables 3-5) for `law`, its torque limit, with the rudder loop.
    pub fn paper(law: AttitudeLaw) -> Self {
        ControllerConfig {
            law,
            gains: GainSet::paper(),
            fault_gains: None,
            torque_limit: PerChannel::from_fn(|_| PAPER_TORQUE_LIMIT),
            actuation: Actuation::RudderMfac,
        }
    }

    /// Refuses (naming the gain or channel; `fault_gains.` before a fault gain) a gain out of its range or a torque limit <= 0.
    pub fn validate(&self) -> Result<()> {
        self.gains.validate()?;
        if let Some(g) = &self.fault_gains {
            g.validate().map_err(|e| e.within("fault_gains"))?;
        }
        for c in Channel::ALL {
            check::positive(format_args!("torque_limit.{}", c.name()), self.torque_limit[c])?;
        }
        Ok(())
    }

    /// MMFAC's full parameters under `gains`, with this config's torque limit and control step `dt`, s.
    pub fn mmfac_params(&self, gains: &GainSet, dt: f64) -> [MmfacParams; 3] {
        Channel::ALL.map(|c| MmfacParams::from_gains(&gains.mmfac[c], self.torque_limit[c], dt))
    }

    /// PD-MFAC's full parameters under `gains`, with this config's torque limit and control step `dt`, s.
    pub fn pd_mfac_params(&self, gains: &GainSet, dt: f64) -> [PdMfacParams; 3] {
        Channel::ALL.map(|c| PdMfacParams::from_gains(&gains.pd_mfac[c], self.torque_limit[c], dt))
    }

    /// The rudder loop's full parameters under `gains`: its deflection limit is the actuator's
    /// `delta_max`, rad (a loop commanding more than the rudders reach would wind up).
    pub fn rudder_params(gains: &GainSet, delta_max: f64) -> [RudderParams; 3] {
        Channel::ALL.map(|c| RudderParams::from_gains(&gains.rudder[c], delta_max))
    }
}
