//! The paper's controllers (docs/model.md section 11): CFDL-MFAC, PD-MFAC, MMFAC and the
//! rudder-deflection MFAC loop. Each is a SISO loop with a parameter struct that validates its
//! ranges and carries the paper's Tables 3-5 as presets per channel.
//!
//! Start-up (docs/model.md section 11): at the first step there is no history, so every difference is 0, no
//! estimate update happens and the previous input is 0. A `step` whose inputs are not finite is
//! refused with [`Error::NonFinite`](crate::Error::NonFinite) and changes nothing.
//!
//! Files: `scalar` (the loops and their laws), `params` (their parameters, the paper's tables and
//! constants), `bank` (the three channels lane by lane, for the closed loop).

mod bank;
mod params;
mod scalar;

pub(crate) use bank::{MmfacBank, RudderBank};
pub use params::{CfdlParams, DEFAULT_EPS, MmfacParams, PAPER_TORQUE_LIMIT, PD_MFAC_DEFAULT_EPS, PdMfacParams, RudderParams};
pub use scalar::{CfdlMfac, Mmfac, PdMfac, RudderMfac};

// The channels are the ground floor every per-channel module stands on; re-exported where they
// were first declared.
pub use crate::channel::Channel;
