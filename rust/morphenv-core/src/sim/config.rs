//! Which controllers fly a run, and their gains.

use crate::control::{Channel, MmfacParams, PdMfacParams, RudderParams};
use crate::error::{Error, Result};

/// Which attitude controller flies the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeLaw {
    /// The paper's method.
    Mmfac,
    /// The paper's baseline.
    PdMfac,
}

impl AttitudeLaw {
    pub const NAMES: [&'static str; 2] = ["mmfac", "pd-mfac"];

    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "mmfac" => Ok(AttitudeLaw::Mmfac),
            "pd-mfac" => Ok(AttitudeLaw::PdMfac),
            other => Err(Error::unknown("controller", other, &Self::NAMES)),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            AttitudeLaw::Mmfac => "mmfac",
            AttitudeLaw::PdMfac => "pd-mfac",
        }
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

impl Actuation {
    pub const NAMES: [&'static str; 2] = ["mfac", "ideal"];

    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "mfac" => Ok(Actuation::RudderMfac),
            "ideal" => Ok(Actuation::Ideal),
            other => Err(Error::unknown("actuator", other, &Self::NAMES)),
        }
    }
}

/// The controllers of a run: gains per channel in body-axis order `[roll, yaw, pitch]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    pub law: AttitudeLaw,
    pub mmfac: [MmfacParams; 3],
    pub pd_mfac: [PdMfacParams; 3],
    pub rudder: [RudderParams; 3],
    pub actuation: Actuation,
}

impl ControllerConfig {
    /// The paper's gains (Tables 3-5) for `law`, with the rudder loop.
    pub fn paper(law: AttitudeLaw) -> Self {
        ControllerConfig {
            law,
            mmfac: Channel::ALL.map(MmfacParams::paper),
            pd_mfac: Channel::ALL.map(PdMfacParams::paper),
            rudder: Channel::ALL.map(RudderParams::paper),
            actuation: Actuation::RudderMfac,
        }
    }

    pub fn validate(&self) -> Result<()> {
        for c in Channel::ALL {
            let i = c as usize;
            self.mmfac[i].validate().map_err(|e| e.within(&format!("mmfac.{}", c.name())))?;
            self.pd_mfac[i].validate().map_err(|e| e.within(&format!("pd_mfac.{}", c.name())))?;
            self.rudder[i].validate().map_err(|e| e.within(&format!("rudder.{}", c.name())))?;
        }
        Ok(())
    }
}

impl ControllerConfig {
    /// Loops accepted by [`ControllerConfig::set_gain`].
    pub const LOOPS: [&'static str; 3] = ["mmfac", "pd_mfac", "rudder"];

    /// Sets one gain, e.g. `("mmfac", "pitch", "rho1", 0.02)`, and validates the result.
    /// Refused (config unchanged) with an error naming `loop.channel.name`.
    pub fn set_gain(&mut self, loop_name: &str, channel: &str, name: &str, value: f64) -> Result<()> {
        let c = Channel::by_name(channel)? as usize;
        let mut next = self.clone();
        let scope = format!("{loop_name}.{channel}");
        let result = match loop_name {
            "mmfac" => next.mmfac[c].set(name, value).and_then(|_| next.mmfac[c].validate()),
            "pd_mfac" => next.pd_mfac[c].set(name, value).and_then(|_| next.pd_mfac[c].validate()),
            "rudder" => next.rudder[c].set(name, value).and_then(|_| next.rudder[c].validate()),
            other => return Err(Error::unknown("controller loop", other, &Self::LOOPS)),
        };
        result.map_err(|e| e.within(&scope))?;
        *self = next;
        Ok(())
    }
}
