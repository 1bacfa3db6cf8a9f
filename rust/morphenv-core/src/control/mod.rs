//! The paper's controllers (docs/model.md section 11): CFDL-MFAC, PD-MFAC, MMFAC and the
//! rudder-deflection MFAC loop. Each is a SISO loop with a parameter struct that validates its
//! ranges and carries the paper's Tables 3-5 as presets per channel.
//!
//! Start-up (docs/model.md section 11): at the first step there is no history, so every difference is 0, no
//! estimate update happens and the previous input is 0. A `step` whose inputs are not finite is
//! refused with [`Error::NonFinite`] and changes nothing.
//!
//! Files: `scalar` (the loops and their laws), `params` (their parameters, the paper's tables and
//! constants), `bank` (the three channels lane by lane, for the closed loop).

mod bank;
mod params;
mod scalar;

pub(crate) use bank::{MmfacBank, RudderBank};
pub use params::{CfdlParams, DEFAULT_EPS, MmfacParams, PAPER_TORQUE_LIMIT, PD_MFAC_DEFAULT_EPS, PdMfacParams, RudderParams};
pub use scalar::{CfdlMfac, Mmfac, PdMfac, RudderMfac};

use crate::error::{Error, Result};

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
}
