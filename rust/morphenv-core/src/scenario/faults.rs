//! Faults with an onset: what [`crate::conditions`] draws and the closed loop switches on at the
//! first control step at or after the onset. Without faults (the default) nothing here runs.

use super::TIME_SLACK;
use crate::channel::Channel;
use crate::error::{Error, Result};
use crate::schema::Valid;

/// The range of an effectiveness fault's remaining fraction: a total loss (0) would make the
/// channel uncontrollable, which is a failure to detect, not to control through.
pub const FAULT_FRACTION_RANGE: Valid = Valid::left_open(0.0, 1.0);
/// The range of a disturbance fault's scale on the scenario's own disturbance.
pub const FAULT_SCALE_RANGE: Valid = Valid::closed(0.0, 10.0);
/// The range of a disturbance fault's added constant torque per channel, N m: finite, no bound
/// of its own (the divergence limits bound what the vehicle can take).
pub const FAULT_TORQUE_RANGE: Valid = Valid::open(f64::NEG_INFINITY, f64::INFINITY);

/// From `onset` (s) on, the moment one channel's rudder deflection makes (or, under ideal
/// actuation, the torque itself) is multiplied by `fraction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectivenessFault {
    /// The channel that loses effectiveness.
    pub channel: Channel,
    /// What is left of its effectiveness, in [`FAULT_FRACTION_RANGE`].
    pub fraction: f64,
    /// When it happens, s, in `[0, duration]`.
    pub onset: f64,
}

/// From `onset` (s) on, the scenario's disturbance is multiplied by `scale` and `torque` is added
/// to it: a change of regime (a gust front, a shifted centre of pressure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceFault {
    /// When it happens, s, in `[0, duration]`.
    pub onset: f64,
    /// Constant torque added per channel (roll, yaw, pitch), N m.
    pub torque: [f64; 3],
    /// Factor on every disturbance term of the scenario, in [`FAULT_SCALE_RANGE`].
    pub scale: f64,
}

/// The faults of a scenario; none by default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    /// A loss of control effectiveness, if any.
    pub effectiveness: Option<EffectivenessFault>,
    /// A disturbance regime change, if any.
    pub disturbance: Option<DisturbanceFault>,
}

/// The first control step `k` whose time `k dt` is at or after `onset` (with the schedules'
/// [`TIME_SLACK`]), as a [`DisturbanceTerm::Step`](super::DisturbanceTerm::Step) starts.
pub fn onset_step(onset: f64, dt: f64) -> usize {
    let mut k = ((onset - TIME_SLACK) / dt).ceil().max(0.0) as usize;
    while (k as f64) * dt + TIME_SLACK < onset {
        k += 1;
    }
    while k > 0 && ((k - 1) as f64) * dt + TIME_SLACK >= onset {
        k -= 1;
    }
    k
}

impl Faults {
    /// No fault at all.
    pub fn is_none(&self) -> bool {
        self.effectiveness.is_none() && self.disturbance.is_none()
    }

    /// Refuses, by name and range, a fraction, scale or torque out of range or an onset past
    /// `duration` (s), the scenario's length.
    pub fn validate(&self, duration: f64) -> Result<()> {
        let onset_range = Valid::closed(0.0, duration);
        if let Some(f) = self.effectiveness {
            FAULT_FRACTION_RANGE.check("effectiveness_fault.fraction", f.fraction)?;
            check_onset("effectiveness_fault.onset", f.onset, onset_range)?;
        }
        if let Some(f) = self.disturbance {
            check_onset("disturbance_fault.onset", f.onset, onset_range)?;
            FAULT_SCALE_RANGE.check("disturbance_fault.scale", f.scale)?;
            for (c, t) in f.torque.iter().enumerate() {
                FAULT_TORQUE_RANGE.check(format_args!("disturbance_fault.torque.{}", Channel::ALL[c].name()), *t)?;
            }
        }
        Ok(())
    }
}

fn check_onset(name: &str, onset: f64, range: Valid) -> Result<()> {
    if range.contains(onset) {
        Ok(())
    } else {
        Err(Error::invalid(name, onset, format!("{range} s (within the episode)")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn onset_step_is_the_first_step_at_or_after_the_onset() {
        assert_eq!(onset_step(13.0, 0.01), 1300);
        assert_eq!(onset_step(0.0, 0.01), 0);
        assert_eq!(onset_step(0.015, 0.01), 2);
        assert_eq!(onset_step(0.01, 0.01), 1);
    }
}
