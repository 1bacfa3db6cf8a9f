//! The attitude reference the controllers track.

use super::TIME_SLACK;
use crate::error::{Error, Result, check};

/// The desired attitude: piecewise constant, a step at each segment's onset; `x2* = 0` between.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeReference {
    /// `(onset s, [gamma, psi, phi] rad)` in time order (body-axis order: roll, yaw, pitch); the
    /// first onset is 0.
    pub segments: Vec<(f64, [f64; 3])>,
}

impl AttitudeReference {
    /// Phases A-E of the paper: pitch 10 deg, roll and yaw 0; (roll, yaw, pitch) = (2, 2, 15) deg
    /// over 13-23 s; then back.
    pub fn paper() -> Self {
        let deg = |gamma: f64, psi: f64, phi: f64| [gamma.to_radians(), psi.to_radians(), phi.to_radians()];
        AttitudeReference {
            segments: vec![(0.0, deg(0.0, 0.0, 10.0)), (13.0, deg(2.0, 2.0, 15.0)), (23.0, deg(0.0, 0.0, 10.0))],
        }
    }

    pub fn validate(&self) -> Result<()> {
        if self.segments.is_empty() {
            return Err(Error::invalid_value("reference", "needs at least one segment"));
        }
        let mut last = f64::NEG_INFINITY;
        for (i, (onset, att)) in self.segments.iter().enumerate() {
            let onset_name = || format!("reference[{i}].onset");
            check::non_negative(format_args!("reference[{i}].onset"), *onset)?;
            if i == 0 && *onset != 0.0 {
                return Err(Error::invalid(onset_name(), onset, "[0, 0]: the first segment starts at 0"));
            }
            if *onset <= last {
                return Err(Error::invalid(onset_name(), onset, format!("({last}, inf): onsets must increase")));
            }
            last = *onset;
            for (name, v) in ["gamma", "psi", "phi"].iter().zip(att) {
                check::in_closed(format_args!("reference[{i}].{name}"), *v, -1.4, 1.4)?;
            }
        }
        Ok(())
    }

    /// Desired `[gamma, psi, phi]` at time `t`.
    #[inline]
    pub fn at(&self, t: f64) -> [f64; 3] {
        self.segments[self.segment_at(t)].1
    }

    /// Index of the segment in force at time `t`: the last whose onset is reached.
    #[inline]
    pub fn segment_at(&self, t: f64) -> usize {
        let mut current = 0;
        for (i, &(onset, _)) in self.segments.iter().enumerate().skip(1) {
            if t + TIME_SLACK >= onset {
                current = i;
            } else {
                break;
            }
        }
        current
    }
}
