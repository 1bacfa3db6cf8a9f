//! When a run counts as diverged, and how a run ended.

use crate::dynamics::{State, idx};
use crate::schema::Valid;

crate::config_struct! {
    /// When a run counts as diverged. A diverged run ends with the reason; nothing non-finite is
    /// ever integrated further.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct DivergenceLimits: "divergence_limits" {
        /// Largest `|alpha|`. Default 0.7 (about 40 deg).
        alpha_max: f64 = 0.7; "rad"; Valid::positive(),
        /// Largest `|beta|`. Default 0.5 (about 29 deg).
        beta_max: f64 = 0.5; "rad"; Valid::positive(),
        /// Largest `|psi|`: the Euler kinematics are singular at 90 deg. Default 1.48 (about 85 deg).
        psi_max: f64 = 1.48; "rad"; Valid::open(0.0, std::f64::consts::FRAC_PI_2),
        /// Altitude band: the atmosphere model covers 0 to 86 km. Defaults 0 and 86 000.
        altitude_min: f64 = 0.0; "m"; Valid::closed(crate::atmosphere::MIN_ALTITUDE, crate::atmosphere::MAX_ALTITUDE),
        /// Upper end of the altitude band.
        altitude_max: f64 = crate::atmosphere::MAX_ALTITUDE; "m"; Valid::closed(crate::atmosphere::MIN_ALTITUDE, crate::atmosphere::MAX_ALTITUDE),
        /// Largest `|reference - attitude|` of any channel ([`attitude_error`]). Default `pi`
        /// (half a turn): roll and pitch have no limit of their own, so without this a vehicle
        /// tumbling round and round flew its episode to the end. The paper's runs stay within
        /// 11 deg, random scenarios of the default ranges under MMFAC or PD-MFAC within 31 deg,
        /// and completed runs whose references step across the whole valid range (160 deg) within
        /// 128 deg: an error past half a turn is no transient.
        attitude_error_max: f64 = std::f64::consts::PI; "rad"; Valid::positive(),
        /// Largest `|omega|` about any body axis. Default `pi` (half a turn a second). The
        /// paper's runs stay within 13 deg/s, random scenarios under MMFAC, PD-MFAC or random
        /// GainTuning actions within 25 deg/s, completed runs with the widest references within
        /// 135 deg/s; a full torque held on the roll channel passes 180 deg/s within a second.
        body_rate_max: f64 = std::f64::consts::PI; "rad/s"; Valid::positive(),
    }
}

/// `reference - attitude` per channel in axis order (roll `gamma`, yaw `psi`, pitch `phi`) for a
/// reference in that order (as [`AttitudeReference::at`](super::AttitudeReference::at) gives
/// it): the error the indices accumulate and the divergence check bounds.
#[inline(always)]
pub fn attitude_error(s: &State, reference: [f64; 3]) -> [f64; 3] {
    [reference[0] - s[idx::GAMMA], reference[1] - s[idx::PSI], reference[2] - s[idx::PHI]]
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
    /// Some channel's [`attitude_error`] passed [`DivergenceLimits::attitude_error_max`].
    AttitudeError,
    /// Some body rate passed [`DivergenceLimits::body_rate_max`].
    BodyRate,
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
            Termination::AttitudeError => "attitude_error_limit",
            Termination::BodyRate => "body_rate_limit",
        }
    }

    /// Whether the run failed. This is morphenv's one definition of a failure, which the closed
    /// loop's end, the env's `terminated` and every count of failures use: a run fails when a
    /// divergence limit ([`DivergenceLimits`]) ends it, whatever the reason; a run that reaches
    /// the end of its scenario or episode ([`Termination::None`]) has not failed.
    pub fn is_failure(self) -> bool {
        self != Termination::None
    }

    /// [`Termination::is_failure`] by its older name: a failure is a divergence.
    pub fn is_divergence(self) -> bool {
        self.is_failure()
    }
}

/// Every [`Termination`], indexed by its [`termination_code`].
pub const TERMINATIONS: [Termination; 8] = [
    Termination::None,
    Termination::NonFiniteState,
    Termination::AngleOfAttack,
    Termination::Sideslip,
    Termination::EulerSingularity,
    Termination::Altitude,
    Termination::AttitudeError,
    Termination::BodyRate,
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
        Termination::AttitudeError => 6,
        Termination::BodyRate => 7,
    }
}

/// The largest `|v|`, by comparisons that compile to one `max` instruction each (`f64::max`'s
/// NaN rule costs more, and a NaN state fails the finiteness test anyway).
#[inline(always)]
fn largest_magnitude([a, b, c]: [f64; 3]) -> f64 {
    let larger = |x: f64, y: f64| if x > y { x } else { y };
    larger(larger(a.abs(), b.abs()), c.abs())
}

impl DivergenceLimits {
    /// The reason `s` counts as diverged, or `Termination::None`, with `reference` (`[gamma, psi,
    /// phi]`) the attitude desired at its time.
    // Always inlined: every step calls it, and once the limits on attitude error and rates
    // made it too long for `#[inline]`, it ran out of line in the baseline copy, not in the
    // step's x86-64-v3 one: 88 instructions a call, where inlined it costs the step 22 more
    // than without those two limits.
    #[inline(always)]
    pub fn check(&self, s: &State, reference: [f64; 3]) -> Termination {
        // Every step passes: test it all at once, without a branch per condition, and look for
        // the reason only when something fails.
        // `x * 0` is zero for a finite `x` and NaN otherwise: summed in four lanes, a few SIMD
        // operations instead of a test and branch per element.
        let mut zeros = [0.0; 4];
        for (i, x) in s.iter().enumerate() {
            zeros[i % 4] += x * 0.0;
        }
        let finite = (zeros[0] + zeros[1]) + (zeros[2] + zeros[3]) == 0.0;
        let error = attitude_error(s, reference);
        let rates = [s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]];
        let within = finite
            & (largest_magnitude(error) <= self.attitude_error_max)
            & (largest_magnitude(rates) <= self.body_rate_max)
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
        } else if error.iter().any(|e| e.abs() > self.attitude_error_max) {
            Termination::AttitudeError
        } else if rates.iter().any(|w| w.abs() > self.body_rate_max) {
            Termination::BodyRate
        } else {
            Termination::None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::paper_initial_state;

    /// The paper's first reference, `[gamma, psi, phi]` = (0, 0, 10) deg.
    const REFERENCE: [f64; 3] = [0.0, 0.0, 0.17453292519943295];

    #[test]
    fn a_non_finite_element_anywhere_in_the_state_is_a_divergence() {
        let limits = DivergenceLimits::default();
        let mut s = paper_initial_state();
        assert_eq!(limits.check(&s, REFERENCE), Termination::None);
        // Signed zeros and the largest finite values are finite.
        s[crate::dynamics::idx::X] = -0.0;
        s[crate::dynamics::idx::Z] = f64::MAX;
        assert_eq!(limits.check(&s, REFERENCE), Termination::None);
        for i in 0..12 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut t = s;
                t[i] = bad;
                assert_eq!(limits.check(&t, REFERENCE), Termination::NonFiniteState, "element {i} = {bad}");
            }
        }
    }

    #[test]
    fn an_attitude_error_or_body_rate_past_its_limit_is_a_divergence_with_its_own_reason() {
        let limits = DivergenceLimits::default();
        let s = paper_initial_state();
        for (i, reference_index) in [(idx::GAMMA, 0), (idx::PSI, 1), (idx::PHI, 2)] {
            // psi's own limit is tighter: move the reference instead of the attitude.
            let mut reference = [s[idx::GAMMA], s[idx::PSI], s[idx::PHI]];
            reference[reference_index] = s[i] + limits.attitude_error_max;
            assert_eq!(limits.check(&s, reference), Termination::None, "state {i} at the limit");
            reference[reference_index] = s[i] - limits.attitude_error_max * (1.0 + 1e-12);
            assert_eq!(limits.check(&s, reference), Termination::AttitudeError, "state {i}");
        }
        for i in [idx::OMEGA_X, idx::OMEGA_Y, idx::OMEGA_Z] {
            let mut t = s;
            t[i] = -limits.body_rate_max;
            assert_eq!(limits.check(&t, REFERENCE), Termination::None, "state {i} at the limit");
            t[i] = limits.body_rate_max * (1.0 + 1e-12);
            assert_eq!(limits.check(&t, REFERENCE), Termination::BodyRate, "state {i}");
        }
    }

    #[test]
    fn termination_codes_are_stable_and_new_reasons_come_after_the_old_ones() {
        let names = TERMINATIONS.map(Termination::as_str);
        assert_eq!(
            names,
            [
                "none",
                "non_finite_state",
                "alpha_limit",
                "beta_limit",
                "euler_singularity",
                "altitude_limit",
                "attitude_error_limit",
                "body_rate_limit",
            ]
        );
        for (code, t) in TERMINATIONS.into_iter().enumerate() {
            assert_eq!(termination_code(t) as usize, code, "{}", t.as_str());
            // Every reason a divergence limit gives is a failure; only reaching the end is not.
            assert_eq!(t.is_failure(), t != Termination::None, "{}", t.as_str());
        }
    }
}
