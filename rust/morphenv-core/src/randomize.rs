//! Randomised scenarios for reinforcement learning: the initial flight condition, the morphing
//! schedule, the attitude reference and the disturbance of an episode, drawn from documented
//! ranges ([`Randomization`]) by [`random_scenario`].
//!
//! Every range is closed, `[min, max]`, drawn uniformly; `min == max` fixes the value. Angles are
//! given in degrees here (the field names say so) and converted to radians in the scenario.
//!
//! Reproducibility: the scenario is a pure function of the ranges, the episode length and the
//! state of the [`StableRng`] passed in (one `u64` is taken from it). Each part of the scenario
//! (initial state, morphing, reference, sinusoid, noise) draws from its own sub-stream forked from
//! that `u64`, so narrowing one part's ranges (or switching it off) leaves the other parts'
//! realisations unchanged for the same seed.

use crate::error::{Error, Result, check};
use crate::rng::StableRng;
use crate::scenario::{
    AttitudeReference, BandLimitedNoise, DisturbanceTerm, MorphSegment, MorphingSchedule, PAPER_DT, RampShape, Scenario,
};

/// Ranges a random episode is drawn from. `Default` gives the documented ranges below.
///
/// Field groups:
/// - initial state: airspeed, altitude, angle of attack and the three Euler angles (sideslip,
///   position `X = Z = 0` and body rates are 0, as in the paper);
/// - morphing: a number of manoeuvres in `[morph_count_min, morph_count_max]`, alternately an
///   extension from span ratio 1 to a target in `[morph_target_min, morph_target_max]` and a
///   retraction back to 1 (State I), each lasting `[morph_duration_min, morph_duration_max]` s,
///   placed uniformly at random over the episode without overlapping (if the episode is shorter
///   than the manoeuvres, they start back to back at 0 and run past its end);
/// - reference: piecewise constant `(phi, psi, gamma)`, a new step every
///   `[reference_interval_min, reference_interval_max]` s from `t = 0` on;
/// - disturbance: with probability `sinusoid_probability` a term shaped like the paper's eq. 43,
///   `s (1.5, 10, 10) (1 + sin(2 pi f t + phase))` N m with scale `s`, frequency `f` and phase
///   drawn; and, independently, with probability `noise_probability` band-limited noise
///   ([`BandLimitedNoise`]) with a standard deviation per channel (roll, yaw, pitch) drawn
///   independently in `[noise_std_min, noise_std_max]` N m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Randomization {
    /// Initial airspeed `V`, m/s. Default `[3000, 3500]` (the paper: 3320).
    pub speed_min: f64,
    pub speed_max: f64,
    /// Initial altitude `Y`, m. Default `[42 000, 48 000]` (the paper: 45 000).
    pub altitude_min: f64,
    pub altitude_max: f64,
    /// Initial angle of attack, deg. Default `[0, 4]` (the paper: 2).
    pub alpha_min_deg: f64,
    pub alpha_max_deg: f64,
    /// Initial pitch angle `phi`, deg. Default `[0, 10]` (the paper: 5).
    pub phi_min_deg: f64,
    pub phi_max_deg: f64,
    /// Initial yaw angle `psi`, deg. Default `[-5, 5]` (the paper: 5).
    pub psi_min_deg: f64,
    pub psi_max_deg: f64,
    /// Initial roll angle `gamma`, deg. Default `[-5, 5]` (the paper: 5).
    pub gamma_min_deg: f64,
    pub gamma_max_deg: f64,

    /// Number of morphing manoeuvres (ramps), drawn uniformly among the integers of the range.
    /// Default `[0, 2]` (the paper: 2, an extension and a retraction). At most 64.
    pub morph_count_min: usize,
    pub morph_count_max: usize,
    /// Duration of each ramp, s, > 0. Default `[1, 5]` (the paper: 3).
    pub morph_duration_min: f64,
    pub morph_duration_max: f64,
    /// Span ratio an extension reaches, in `[1, span_max]` of the vehicle (1.5). Default `[1, 1.5]`
    /// (the paper: 1.5). Retractions always go back to 1.
    pub morph_target_min: f64,
    pub morph_target_max: f64,
    /// Probability that a ramp is linear rather than smoothstep, in `[0, 1]`. Default 0.5.
    pub morph_linear_probability: f64,

    /// Time between reference steps, s, at least one control step (0.01 s: a shorter segment is
    /// never seen, and the segments of an episode, one per interval, would be unbounded). Default
    /// `[5, 12]` (the paper: 10 to 13).
    pub reference_interval_min: f64,
    pub reference_interval_max: f64,
    /// Desired pitch `phi` of each reference segment, deg. Default `[0, 20]` (the paper: 10 and 15).
    pub phi_ref_min_deg: f64,
    pub phi_ref_max_deg: f64,
    /// Desired yaw `psi`, deg. Default `[-5, 5]` (the paper: 0 and 2).
    pub psi_ref_min_deg: f64,
    pub psi_ref_max_deg: f64,
    /// Desired roll `gamma`, deg. Default `[-5, 5]` (the paper: 0 and 2).
    pub gamma_ref_min_deg: f64,
    pub gamma_ref_max_deg: f64,

    /// Probability of the eq.-43-shaped sinusoidal disturbance, in `[0, 1]`. Default 0.5.
    pub sinusoid_probability: f64,
    /// Its scale `s` on `(1.5, 10, 10)` N m (bias and amplitude alike), >= 0. Default `[0, 1.5]`
    /// (the paper's Case 2: 1).
    pub sinusoid_scale_min: f64,
    pub sinusoid_scale_max: f64,
    /// Its frequency, Hz, >= 0. Default `[0.05, 0.5]` (the paper: 0.25).
    pub sinusoid_frequency_min: f64,
    pub sinusoid_frequency_max: f64,
    /// Its phase, deg. Default `[0, 360]` (the paper: 0).
    pub sinusoid_phase_min_deg: f64,
    pub sinusoid_phase_max_deg: f64,

    /// Probability of band-limited noise torque, in `[0, 1]`. Default 0.5.
    pub noise_probability: f64,
    /// Its standard deviation per channel, N m, >= 0. Default `[0, 5]`.
    pub noise_std_min: f64,
    pub noise_std_max: f64,
    /// Its cutoff frequency, Hz, > 0. Default 2.
    pub noise_cutoff: f64,
    /// Sinusoids per channel realising it, in `[1, 256]`. Default 4: each tone costs a sine per
    /// channel and integrator stage (about 0.17 us per control step, a fifth of a noiseless step),
    /// and 4 random tones already give an irregular, broadband signal.
    pub noise_tones: usize,
}

impl Default for Randomization {
    fn default() -> Self {
        Randomization {
            speed_min: 3000.0,
            speed_max: 3500.0,
            altitude_min: 42_000.0,
            altitude_max: 48_000.0,
            alpha_min_deg: 0.0,
            alpha_max_deg: 4.0,
            phi_min_deg: 0.0,
            phi_max_deg: 10.0,
            psi_min_deg: -5.0,
            psi_max_deg: 5.0,
            gamma_min_deg: -5.0,
            gamma_max_deg: 5.0,
            morph_count_min: 0,
            morph_count_max: 2,
            morph_duration_min: 1.0,
            morph_duration_max: 5.0,
            morph_target_min: 1.0,
            morph_target_max: 1.5,
            morph_linear_probability: 0.5,
            reference_interval_min: 5.0,
            reference_interval_max: 12.0,
            phi_ref_min_deg: 0.0,
            phi_ref_max_deg: 20.0,
            psi_ref_min_deg: -5.0,
            psi_ref_max_deg: 5.0,
            gamma_ref_min_deg: -5.0,
            gamma_ref_max_deg: 5.0,
            sinusoid_probability: 0.5,
            sinusoid_scale_min: 0.0,
            sinusoid_scale_max: 1.5,
            sinusoid_frequency_min: 0.05,
            sinusoid_frequency_max: 0.5,
            sinusoid_phase_min_deg: 0.0,
            sinusoid_phase_max_deg: 360.0,
            noise_probability: 0.5,
            noise_std_min: 0.0,
            noise_std_max: 5.0,
            noise_cutoff: 2.0,
            noise_tones: 4,
        }
    }
}

/// The eq.-43 disturbance shape, roll, yaw, pitch, N m.
const SINUSOID_SHAPE: [f64; 3] = [1.5, 10.0, 10.0];
/// Most morphing manoeuvres per episode.
const MAX_MORPH_COUNT: usize = 64;
/// Most noise tones per channel.
const MAX_NOISE_TONES: usize = BandLimitedNoise::MAX_TONES;

// Sub-stream tags: one per scenario part (see the module docs).
const TAG_INITIAL: u64 = 1;
const TAG_MORPHING: u64 = 2;
const TAG_REFERENCE: u64 = 3;
const TAG_SINUSOID: u64 = 4;
const TAG_NOISE: u64 = 5;

macro_rules! randomization_fields {
    (floats { $($f:ident),* $(,)? } counts { $($c:ident),* $(,)? }) => {
        impl Randomization {
            /// Field names accepted by [`Randomization::set`], in declaration order.
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($f),)* $(stringify!($c)),*];

            /// Sets one field by name. Count fields (`morph_count_min`, `morph_count_max`,
            /// `noise_tones`) take a non-negative whole number. The result is not validated here:
            /// call [`Randomization::validate`].
            pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
                match name {
                    $(stringify!($f) => self.$f = value,)*
                    $(stringify!($c) => {
                        if !(value >= 0.0 && value.fract() == 0.0 && value <= u32::MAX as f64) {
                            return Err(Error::invalid(name, value, "a whole number in [0, 4294967295]"));
                        }
                        self.$c = value as usize;
                    })*
                    other => return Err(Error::unknown("randomization field", other, Self::FIELDS)),
                }
                Ok(())
            }

            /// `(name, value)` of every field, counts as floats.
            pub fn fields(&self) -> Vec<(&'static str, f64)> {
                vec![$((stringify!($f), self.$f),)* $((stringify!($c), self.$c as f64)),*]
            }
        }
    };
}

randomization_fields!(
    floats {
        speed_min, speed_max, altitude_min, altitude_max, alpha_min_deg, alpha_max_deg, phi_min_deg, phi_max_deg, psi_min_deg,
        psi_max_deg, gamma_min_deg, gamma_max_deg, morph_duration_min, morph_duration_max, morph_target_min, morph_target_max,
        morph_linear_probability, reference_interval_min, reference_interval_max, phi_ref_min_deg, phi_ref_max_deg, psi_ref_min_deg,
        psi_ref_max_deg, gamma_ref_min_deg, gamma_ref_max_deg, sinusoid_probability, sinusoid_scale_min, sinusoid_scale_max,
        sinusoid_frequency_min, sinusoid_frequency_max, sinusoid_phase_min_deg, sinusoid_phase_max_deg, noise_probability,
        noise_std_min, noise_std_max, noise_cutoff,
    }
    counts { morph_count_min, morph_count_max, noise_tones }
);

/// `[min, max]` with both finite, `min <= max` and inside `[lo, hi]`.
fn check_range(name: &str, min: f64, max: f64, lo: f64, hi: f64) -> Result<()> {
    check::in_closed(format_args!("{name}_min"), min, lo, hi)?;
    check::in_closed(format_args!("{name}_max"), max, lo, hi)?;
    if min > max {
        return Err(Error::invalid(
            format!("{name}_min"),
            min,
            format!("[{lo}, {name}_max = {max}]: min must not exceed max"),
        ));
    }
    Ok(())
}

fn check_probability(name: &str, p: f64) -> Result<()> {
    check::in_closed(name, p, 0.0, 1.0).map(|_| ())
}

impl Randomization {
    /// Checks every range against the default vehicle and divergence limits, so that every
    /// scenario drawn from it is valid (the initial state inside the limits, the reference inside
    /// `[-1.4, 1.4]` rad, the targets inside the span range).
    pub fn validate(&self) -> Result<()> {
        let limits = crate::scenario::DivergenceLimits::default();
        let span_max = crate::vehicle::Vehicle::default().span_max;
        check_range("speed", self.speed_min, self.speed_max, f64::MIN_POSITIVE, 1e5)?;
        check_range(
            "altitude",
            self.altitude_min,
            self.altitude_max,
            limits.altitude_min,
            limits.altitude_max,
        )?;
        let alpha = limits.alpha_max.to_degrees();
        check_range("alpha", self.alpha_min_deg, self.alpha_max_deg, -alpha, alpha)?;
        check_range("phi", self.phi_min_deg, self.phi_max_deg, -180.0, 180.0)?;
        let psi = limits.psi_max.to_degrees();
        check_range("psi", self.psi_min_deg, self.psi_max_deg, -psi, psi)?;
        check_range("gamma", self.gamma_min_deg, self.gamma_max_deg, -180.0, 180.0)?;

        if self.morph_count_max > MAX_MORPH_COUNT {
            return Err(Error::invalid(
                "morph_count_max",
                self.morph_count_max,
                format!("[0, {MAX_MORPH_COUNT}]"),
            ));
        }
        if self.morph_count_min > self.morph_count_max {
            return Err(Error::invalid(
                "morph_count_min",
                self.morph_count_min,
                format!("[0, morph_count_max = {}]", self.morph_count_max),
            ));
        }
        check_range("morph_duration", self.morph_duration_min, self.morph_duration_max, 0.0, 1e4)?;
        check::positive("morph_duration_min", self.morph_duration_min)?;
        check_range("morph_target", self.morph_target_min, self.morph_target_max, 1.0, span_max)?;
        check_probability("morph_linear_probability", self.morph_linear_probability)?;

        check_range(
            "reference_interval",
            self.reference_interval_min,
            self.reference_interval_max,
            PAPER_DT,
            1e6,
        )?;
        let reference = 1.4f64.to_degrees();
        check_range("phi_ref", self.phi_ref_min_deg, self.phi_ref_max_deg, -reference, reference)?;
        check_range("psi_ref", self.psi_ref_min_deg, self.psi_ref_max_deg, -reference, reference)?;
        check_range("gamma_ref", self.gamma_ref_min_deg, self.gamma_ref_max_deg, -reference, reference)?;
        // The first reference segment is drawn from these ranges too: every start must lie within
        // the attitude-error limit of it, or a drawn scenario would start diverged.
        let error_max = limits.attitude_error_max.to_degrees();
        for (name, start, desired) in [
            (
                "phi",
                [self.phi_min_deg, self.phi_max_deg],
                [self.phi_ref_min_deg, self.phi_ref_max_deg],
            ),
            (
                "psi",
                [self.psi_min_deg, self.psi_max_deg],
                [self.psi_ref_min_deg, self.psi_ref_max_deg],
            ),
            (
                "gamma",
                [self.gamma_min_deg, self.gamma_max_deg],
                [self.gamma_ref_min_deg, self.gamma_ref_max_deg],
            ),
        ] {
            let widest = (desired[1] - start[0]).max(start[1] - desired[0]);
            if widest > error_max {
                return Err(Error::invalid_value(
                    format!("{name}_min_deg"),
                    format!(
                        "the initial range [{}, {}] deg and the reference range [{}, {}] deg are up to {widest} deg apart: \
                         at most the attitude error limit, {error_max} deg",
                        start[0], start[1], desired[0], desired[1]
                    ),
                ));
            }
        }

        check_probability("sinusoid_probability", self.sinusoid_probability)?;
        check_range("sinusoid_scale", self.sinusoid_scale_min, self.sinusoid_scale_max, 0.0, 1e6)?;
        check_range(
            "sinusoid_frequency",
            self.sinusoid_frequency_min,
            self.sinusoid_frequency_max,
            0.0,
            1e3,
        )?;
        check_range(
            "sinusoid_phase",
            self.sinusoid_phase_min_deg,
            self.sinusoid_phase_max_deg,
            -1e6,
            1e6,
        )?;

        check_probability("noise_probability", self.noise_probability)?;
        check_range("noise_std", self.noise_std_min, self.noise_std_max, 0.0, 1e6)?;
        check::in_left_open("noise_cutoff", self.noise_cutoff, 0.0, 1e3)?;
        if !(1..=MAX_NOISE_TONES).contains(&self.noise_tones) {
            return Err(Error::invalid("noise_tones", self.noise_tones, format!("[1, {MAX_NOISE_TONES}]")));
        }
        Ok(())
    }
}

/// Uniform on `[lo, hi)` (exactly `lo` when `lo == hi`).
#[inline]
fn draw(rng: &mut StableRng, lo: f64, hi: f64) -> f64 {
    rng.uniform_in(lo, hi)
}

fn draw_deg(rng: &mut StableRng, lo: f64, hi: f64) -> f64 {
    draw(rng, lo, hi).to_radians()
}

/// A random scenario of `steps` control steps of `T = 0.01 s`, otherwise the defaults of
/// [`Scenario`] (vehicle, actuator, limits, no sensor noise, no delay). Takes one `u64` from `rng`.
///
/// Refused when `r` does not validate or `steps` is 0. Draw order, per sub-stream: initial state
/// (V, altitude, alpha, phi, psi, gamma); morphing (count, then per ramp duration and shape, then
/// the placements, then the extension targets); reference (per segment interval, then phi, psi,
/// gamma); sinusoid (gate, scale, frequency, phase); noise (gate, three stds, then the tones).
pub fn random_scenario(r: &Randomization, steps: usize, rng: &mut StableRng) -> Result<Scenario> {
    r.validate()?;
    // Before the reference's segments, whose number grows with the episode, are allocated.
    crate::scenario::check_steps("steps", steps)?;
    let base = StableRng::seed_from_u64(rng.next_u64());
    let duration = steps as f64 * PAPER_DT;

    let mut g = base.fork(TAG_INITIAL);
    let mut initial_state = crate::scenario::paper_initial_state();
    {
        use crate::dynamics::idx;
        initial_state[idx::V] = draw(&mut g, r.speed_min, r.speed_max);
        initial_state[idx::Y] = draw(&mut g, r.altitude_min, r.altitude_max);
        initial_state[idx::ALPHA] = draw_deg(&mut g, r.alpha_min_deg, r.alpha_max_deg);
        initial_state[idx::PHI] = draw_deg(&mut g, r.phi_min_deg, r.phi_max_deg);
        initial_state[idx::PSI] = draw_deg(&mut g, r.psi_min_deg, r.psi_max_deg);
        initial_state[idx::GAMMA] = draw_deg(&mut g, r.gamma_min_deg, r.gamma_max_deg);
    }

    let morphing = random_morphing(r, duration, &mut base.fork(TAG_MORPHING));
    let reference = random_reference(r, duration, &mut base.fork(TAG_REFERENCE));

    let mut disturbance = Vec::new();
    let mut g = base.fork(TAG_SINUSOID);
    if g.uniform() < r.sinusoid_probability {
        let scale = draw(&mut g, r.sinusoid_scale_min, r.sinusoid_scale_max);
        let frequency = draw(&mut g, r.sinusoid_frequency_min, r.sinusoid_frequency_max);
        let phase = draw_deg(&mut g, r.sinusoid_phase_min_deg, r.sinusoid_phase_max_deg);
        let a = SINUSOID_SHAPE.map(|v| scale * v);
        disturbance.push(DisturbanceTerm::Sinusoid {
            bias: a,
            amplitude: a,
            frequency,
            phase,
        });
    }
    let mut g = base.fork(TAG_NOISE);
    if g.uniform() < r.noise_probability {
        let std = [0; 3].map(|_| draw(&mut g, r.noise_std_min, r.noise_std_max));
        disturbance.push(DisturbanceTerm::Noise(BandLimitedNoise::new(
            std,
            r.noise_cutoff,
            r.noise_tones,
            &mut g,
        )?));
    }

    let scenario = Scenario {
        steps,
        initial_state,
        morphing,
        reference,
        disturbance,
        ..Scenario::default()
    };
    scenario.validate()?;
    Ok(scenario)
}

fn random_morphing(r: &Randomization, duration: f64, g: &mut StableRng) -> MorphingSchedule {
    let count = r.morph_count_min + g.index(r.morph_count_max - r.morph_count_min + 1);
    let ramps: Vec<(f64, RampShape)> = (0..count)
        .map(|_| {
            let d = draw(g, r.morph_duration_min, r.morph_duration_max);
            let shape = if g.uniform() < r.morph_linear_probability {
                RampShape::Linear
            } else {
                RampShape::Smoothstep
            };
            (d, shape)
        })
        .collect();
    // Uniform placement without overlap: sorted uniform points in the slack, each ramp shifted by
    // the durations before it. Onsets are built by adding non-negative gaps to the previous end,
    // so rounding can never make two ramps overlap.
    let slack = (duration - ramps.iter().map(|r| r.0).sum::<f64>()).max(0.0);
    let mut points: Vec<f64> = (0..count).map(|_| slack * g.uniform()).collect();
    points.sort_by(f64::total_cmp);
    let mut segments = Vec::with_capacity(count);
    let (mut end, mut last_point) = (0.0, 0.0);
    for (i, (&(d, shape), &p)) in ramps.iter().zip(&points).enumerate() {
        let onset = end + (p - last_point);
        let target = if i % 2 == 0 {
            draw(g, r.morph_target_min, r.morph_target_max)
        } else {
            1.0
        };
        segments.push(MorphSegment {
            onset,
            duration: d,
            target,
            shape,
        });
        end = onset + d;
        last_point = p;
    }
    MorphingSchedule { initial: 1.0, segments }
}

fn random_reference(r: &Randomization, duration: f64, g: &mut StableRng) -> AttitudeReference {
    let mut segments = Vec::new();
    let mut onset = 0.0;
    loop {
        let next = onset + draw(g, r.reference_interval_min, r.reference_interval_max);
        let phi = draw_deg(g, r.phi_ref_min_deg, r.phi_ref_max_deg);
        let psi = draw_deg(g, r.psi_ref_min_deg, r.psi_ref_max_deg);
        let gamma = draw_deg(g, r.gamma_ref_min_deg, r.gamma_ref_max_deg);
        segments.push((onset, [phi, psi, gamma]));
        // A segment starting at or after the end could never be seen (the observation looks one
        // step ahead, so one starting within the last step still is).
        if next >= duration + PAPER_DT {
            break;
        }
        onset = next;
    }
    AttitudeReference { segments }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_draws_valid_scenarios() {
        let r = Randomization::default();
        r.validate().unwrap();
        let mut rng = StableRng::seed_from_u64(3);
        for steps in [1, 50, 200, 3600, 10_000] {
            for _ in 0..200 {
                random_scenario(&r, steps, &mut rng).unwrap().validate().unwrap();
            }
        }
    }

    #[test]
    fn same_seed_same_scenario() {
        let r = Randomization::default();
        let a = random_scenario(&r, 3600, &mut StableRng::seed_from_u64(9)).unwrap();
        let b = random_scenario(&r, 3600, &mut StableRng::seed_from_u64(9)).unwrap();
        let c = random_scenario(&r, 3600, &mut StableRng::seed_from_u64(10)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn parts_are_independent_streams() {
        let r = Randomization::default();
        let fixed = Randomization {
            morph_count_min: 2,
            morph_count_max: 2,
            noise_probability: 0.0,
            ..r
        };
        let a = random_scenario(&r, 3600, &mut StableRng::seed_from_u64(5)).unwrap();
        let b = random_scenario(&fixed, 3600, &mut StableRng::seed_from_u64(5)).unwrap();
        assert_eq!(a.reference, b.reference);
        assert_eq!(a.initial_state, b.initial_state);
        assert_eq!(b.morphing.segments.len(), 2);
    }

    #[test]
    fn fixed_ranges_give_fixed_values_and_paper_like_morphing() {
        let r = Randomization {
            morph_count_min: 2,
            morph_count_max: 2,
            morph_target_min: 1.5,
            morph_target_max: 1.5,
            morph_duration_min: 3.0,
            morph_duration_max: 3.0,
            speed_min: 3320.0,
            speed_max: 3320.0,
            ..Randomization::default()
        };
        let mut rng = StableRng::seed_from_u64(1);
        for _ in 0..100 {
            let s = random_scenario(&r, 3600, &mut rng).unwrap();
            assert_eq!(s.initial_state[0], 3320.0);
            let m = &s.morphing.segments;
            assert_eq!((m[0].target, m[1].target), (1.5, 1.0));
            assert!(m[0].onset >= 0.0 && m[1].onset >= m[0].onset + 3.0 && m[1].onset + 3.0 <= 36.0 + 1e-9);
        }
    }

    #[test]
    fn set_by_name_and_bad_ranges() {
        let mut r = Randomization::default();
        r.set("speed_max", 3400.0).unwrap();
        r.set("morph_count_max", 3.0).unwrap();
        assert_eq!((r.speed_max, r.morph_count_max), (3400.0, 3));
        assert!(r.set("morph_count_max", 1.5).is_err());
        assert!(r.set("nope", 1.0).is_err());
        r.set("speed_min", 3500.0).unwrap();
        assert!(r.validate().is_err());
        let bad = Randomization {
            alpha_max_deg: 60.0,
            ..Randomization::default()
        };
        assert!(bad.validate().is_err());
        let bad = Randomization {
            noise_std_max: f64::NAN,
            ..Randomization::default()
        };
        assert!(matches!(bad.validate(), Err(Error::NonFinite { .. })));
        assert_eq!(Randomization::FIELDS.len(), Randomization::default().fields().len());
    }
}
