//! When a run counts as diverged, and how a run ended.

use crate::dynamics::State;

/// When a run counts as diverged. A diverged run ends with the reason; nothing non-finite is
/// ever integrated further.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    /// Largest `|alpha|`, rad. Default 0.7 (about 40 deg).
    pub alpha_max: f64,
    /// Largest `|beta|`, rad. Default 0.5 (about 29 deg).
    pub beta_max: f64,
    /// Largest `|psi|`, rad: the Euler kinematics are singular at 90 deg. Default 1.48 (about 85 deg).
    pub psi_max: f64,
    /// Altitude band, m: the atmosphere model covers 0 to 86 km. Defaults 0 and 86 000.
    pub altitude_min: f64,
    /// Upper end of the altitude band, m.
    pub altitude_max: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        DivergenceLimits {
            alpha_max: 0.7,
            beta_max: 0.5,
            psi_max: 1.48,
            altitude_min: 0.0,
            altitude_max: crate::atmosphere::MAX_ALTITUDE,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Termination {
    /// Still running (or ran the full scenario).
    #[default]
    None,
    /// Some state element became NaN or infinite, or the airspeed fell to 0 or below.
    NonFiniteState,
    /// `|alpha|` passed [`DivergenceLimits::alpha_max`].
    AngleOfAttack,
    /// `|beta|` passed [`DivergenceLimits::beta_max`].
    Sideslip,
    /// `|psi|` passed [`DivergenceLimits::psi_max`], near the Euler singularity.
    EulerSingularity,
    /// The altitude left `[altitude_min, altitude_max]`.
    Altitude,
}

impl Termination {
    /// The reason's name in trajectories, infos and `TERMINATION_NAMES`.
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::None => "none",
            Termination::NonFiniteState => "non_finite_state",
            Termination::AngleOfAttack => "alpha_limit",
            Termination::Sideslip => "beta_limit",
            Termination::EulerSingularity => "euler_singularity",
            Termination::Altitude => "altitude_limit",
        }
    }

    /// Whether the run was stopped by a divergence limit (anything but [`Termination::None`]).
    pub fn is_divergence(self) -> bool {
        self != Termination::None
    }
}

/// Every [`Termination`], indexed by its [`termination_code`].
pub const TERMINATIONS: [Termination; 6] = [
    Termination::None,
    Termination::NonFiniteState,
    Termination::AngleOfAttack,
    Termination::Sideslip,
    Termination::EulerSingularity,
    Termination::Altitude,
];

/// A small integer per [`Termination`] (0 for `None`), its index in [`TERMINATIONS`].
pub fn termination_code(t: Termination) -> u8 {
    match t {
        Termination::None => 0,
        Termination::NonFiniteState => 1,
        Termination::AngleOfAttack => 2,
        Termination::Sideslip => 3,
        Termination::EulerSingularity => 4,
        Termination::Altitude => 5,
    }
}

impl DivergenceLimits {
    /// The reason `s` counts as diverged, or `Termination::None`.
    #[inline]
    pub fn check(&self, s: &State) -> Termination {
        use crate::dynamics::idx;
        // Every step passes: test it all at once, without a branch per condition, and look for
        // the reason only when something fails.
        // `x * 0` is zero for a finite `x` and NaN otherwise: summed in four lanes, a few SIMD
        // operations instead of a test and branch per element.
        let mut zeros = [0.0; 4];
        for (i, x) in s.iter().enumerate() {
            zeros[i % 4] += x * 0.0;
        }
        let finite = (zeros[0] + zeros[1]) + (zeros[2] + zeros[3]) == 0.0;
        let within = finite
            & (s[idx::V] > 0.0)
            & (s[idx::ALPHA].abs() <= self.alpha_max)
            & (s[idx::BETA].abs() <= self.beta_max)
            & (s[idx::PSI].abs() <= self.psi_max)
            & (s[idx::Y] >= self.altitude_min)
            & (s[idx::Y] <= self.altitude_max);
        if within {
            return Termination::None;
        }
        if !finite || s[idx::V] <= 0.0 {
            Termination::NonFiniteState
        } else if s[idx::ALPHA].abs() > self.alpha_max {
            Termination::AngleOfAttack
        } else if s[idx::BETA].abs() > self.beta_max {
            Termination::Sideslip
        } else if s[idx::PSI].abs() > self.psi_max {
            Termination::EulerSingularity
        } else if s[idx::Y] < self.altitude_min || s[idx::Y] > self.altitude_max {
            Termination::Altitude
        } else {
            Termination::None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::paper_initial_state;

    #[test]
    fn a_non_finite_element_anywhere_in_the_state_is_a_divergence() {
        let limits = DivergenceLimits::default();
        let mut s = paper_initial_state();
        assert_eq!(limits.check(&s), Termination::None);
        // Signed zeros and the largest finite values are finite.
        s[crate::dynamics::idx::X] = -0.0;
        s[crate::dynamics::idx::Z] = f64::MAX;
        assert_eq!(limits.check(&s), Termination::None);
        for i in 0..12 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut t = s;
                t[i] = bad;
                assert_eq!(limits.check(&t), Termination::NonFiniteState, "element {i} = {bad}");
            }
        }
    }
}
