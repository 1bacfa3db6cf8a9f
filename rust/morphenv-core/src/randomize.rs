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
use crate::schema::{Configurable, Valid, Value};
use crate::vehicle::VehicleScale;

crate::config_struct! {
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
    /// - reference: piecewise constant `(gamma, psi, phi)`, a new step every
    ///   `[reference_interval_min, reference_interval_max]` s from `t = 0` on;
    /// - disturbance: with probability `sinusoid_probability` a term shaped like the paper's eq. 43,
    ///   `s (1.5, 10, 10) (1 + sin(2 pi f t + phase))` N m with scale `s`, frequency `f` and phase
    ///   drawn; and, independently, with probability `noise_probability` band-limited noise
    ///   ([`BandLimitedNoise`]) with a standard deviation per channel (roll, yaw, pitch) drawn
    ///   independently in `[noise_std_min, noise_std_max]` N m.
    ///
    /// Each pair `x_min, x_max` must have `x_min <= x_max`; ranges that depend on the vehicle or
    /// the divergence limits are checked by [`Randomization::validate`].
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Randomization: "randomization" {
        /// Lowest initial airspeed `V` (the paper: 3320).
        speed_min: f64 = 3000.0; "m/s"; Valid::left_open(0.0, 1e5),
        /// Highest initial airspeed `V`.
        speed_max: f64 = 3500.0; "m/s"; Valid::left_open(0.0, 1e5),
        /// Lowest initial altitude `Y` (the paper: 45 000), inside the divergence limits' band.
        altitude_min: f64 = 42_000.0; "m"; Valid::closed(ALTITUDE_BAND.0, ALTITUDE_BAND.1),
        /// Highest initial altitude `Y`.
        altitude_max: f64 = 48_000.0; "m"; Valid::closed(ALTITUDE_BAND.0, ALTITUDE_BAND.1),
        /// Lowest initial angle of attack (the paper: 2), inside the divergence limit on `|alpha|`.
        alpha_min_deg: f64 = 0.0; "deg"; Valid::closed(-90.0, 90.0),
        /// Highest initial angle of attack.
        alpha_max_deg: f64 = 4.0; "deg"; Valid::closed(-90.0, 90.0),
        /// Lowest initial roll angle `gamma` (the paper: 5).
        gamma_min_deg: f64 = -5.0; "deg"; Valid::closed(-180.0, 180.0),
        /// Highest initial roll angle `gamma`.
        gamma_max_deg: f64 = 5.0; "deg"; Valid::closed(-180.0, 180.0),
        /// Lowest initial yaw angle `psi` (the paper: 5), inside the divergence limit on `|psi|`.
        psi_min_deg: f64 = -5.0; "deg"; Valid::closed(-90.0, 90.0),
        /// Highest initial yaw angle `psi`.
        psi_max_deg: f64 = 5.0; "deg"; Valid::closed(-90.0, 90.0),
        /// Lowest initial pitch angle `phi` (the paper: 5).
        phi_min_deg: f64 = 0.0; "deg"; Valid::closed(-180.0, 180.0),
        /// Highest initial pitch angle `phi`.
        phi_max_deg: f64 = 10.0; "deg"; Valid::closed(-180.0, 180.0),

        /// Fewest morphing manoeuvres (ramps), drawn uniformly among the integers of the range
        /// (the paper: 2, an extension and a retraction).
        morph_count_min: usize = 0; "1"; Valid::closed(0.0, MAX_MORPH_COUNT as f64),
        /// Most morphing manoeuvres.
        morph_count_max: usize = 2; "1"; Valid::closed(0.0, MAX_MORPH_COUNT as f64),
        /// Shortest ramp (the paper: 3).
        morph_duration_min: f64 = 1.0; "s"; Valid::left_open(0.0, 1e4),
        /// Longest ramp.
        morph_duration_max: f64 = 5.0; "s"; Valid::left_open(0.0, 1e4),
        /// Lowest span ratio an extension reaches (the paper: 1.5), in `[1, span_max]` of the
        /// vehicle; retractions always go back to 1.
        morph_target_min: f64 = 1.0; "1"; Valid::at_least(1.0),
        /// Highest span ratio an extension reaches.
        morph_target_max: f64 = 1.5; "1"; Valid::at_least(1.0),
        /// Probability that a ramp is linear rather than smoothstep.
        morph_linear_probability: f64 = 0.5; "1"; Valid::closed(0.0, 1.0),

        /// Shortest time between reference steps (the paper: 10 to 13), at least one control step:
        /// a shorter segment is never seen, and an episode's segments, one per interval, would
        /// be unbounded.
        reference_interval_min: f64 = 5.0; "s"; Valid::closed(PAPER_DT, 1e6),
        /// Longest time between reference steps.
        reference_interval_max: f64 = 12.0; "s"; Valid::closed(PAPER_DT, 1e6),
        /// Lowest desired roll `gamma` of a reference segment (the paper: 0 and 2).
        gamma_ref_min_deg: f64 = -5.0; "deg"; REFERENCE_DEG,
        /// Highest desired roll `gamma`.
        gamma_ref_max_deg: f64 = 5.0; "deg"; REFERENCE_DEG,
        /// Lowest desired yaw `psi` (the paper: 0 and 2).
        psi_ref_min_deg: f64 = -5.0; "deg"; REFERENCE_DEG,
        /// Highest desired yaw `psi`.
        psi_ref_max_deg: f64 = 5.0; "deg"; REFERENCE_DEG,
        /// Lowest desired pitch `phi` (the paper: 10 and 15).
        phi_ref_min_deg: f64 = 0.0; "deg"; REFERENCE_DEG,
        /// Highest desired pitch `phi`.
        phi_ref_max_deg: f64 = 20.0; "deg"; REFERENCE_DEG,

        /// Probability of the eq.-43-shaped sinusoidal disturbance.
        sinusoid_probability: f64 = 0.5; "1"; Valid::closed(0.0, 1.0),
        /// Lowest scale `s` on `(1.5, 10, 10)` N m, bias and amplitude alike (the paper's Case 2: 1).
        sinusoid_scale_min: f64 = 0.0; "1"; Valid::closed(0.0, 1e6),
        /// Highest scale `s`.
        sinusoid_scale_max: f64 = 1.5; "1"; Valid::closed(0.0, 1e6),
        /// Lowest frequency (the paper: 0.25).
        sinusoid_frequency_min: f64 = 0.05; "Hz"; Valid::closed(0.0, 1e3),
        /// Highest frequency.
        sinusoid_frequency_max: f64 = 0.5; "Hz"; Valid::closed(0.0, 1e3),
        /// Lowest phase (the paper: 0).
        sinusoid_phase_min_deg: f64 = 0.0; "deg"; Valid::closed(-1e6, 1e6),
        /// Highest phase.
        sinusoid_phase_max_deg: f64 = 360.0; "deg"; Valid::closed(-1e6, 1e6),

        /// Probability of band-limited noise torque.
        noise_probability: f64 = 0.5; "1"; Valid::closed(0.0, 1.0),
        /// Lowest standard deviation of the noise torque, per channel.
        noise_std_min: f64 = 0.0; "N m"; Valid::closed(0.0, 1e6),
        /// Highest standard deviation of the noise torque, per channel.
        noise_std_max: f64 = 5.0; "N m"; Valid::closed(0.0, 1e6),
        /// Cutoff frequency of the noise.
        noise_cutoff: f64 = 2.0; "Hz"; Valid::left_open(0.0, 1e3),
        /// Sinusoids per channel realising the noise. Each tone costs a sine per channel and
        /// integrator stage (about 0.17 us per control step, a fifth of a noiseless step), and 4
        /// random tones already give an irregular, broadband signal.
        noise_tones: usize = 4; "1"; Valid::closed(1.0, MAX_NOISE_TONES as f64),

        /// Lowest factor of each vehicle quantity ([`VehicleScale`]): each drawn uniformly in
        /// `[vehicle_scale_min.x, vehicle_scale_max.x]` and applied to the nominal vehicle. At
        /// the default, 1 to 1, nothing is dispersed and no draw is taken.
        vehicle_scale_min: VehicleScale = VehicleScale::default(); ""; Valid::Any,
        /// Highest factor of each vehicle quantity.
        vehicle_scale_max: VehicleScale = VehicleScale::default(); ""; Valid::Any,
    }
}

/// The altitude band of the default divergence limits, m: an initial altitude must lie inside.
const ALTITUDE_BAND: (f64, f64) = (0.0, crate::atmosphere::MAX_ALTITUDE);
/// Desired angles, deg: `[-1.4, 1.4]` rad, clear of the Euler singularity at 90 deg.
const REFERENCE_DEG: Valid = Valid::closed(-REFERENCE_LIMIT_DEG, REFERENCE_LIMIT_DEG);
// As `1.4f64.to_degrees()` computes it.
const REFERENCE_LIMIT_DEG: f64 = 1.4 * (180.0 / std::f64::consts::PI);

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
const TAG_VEHICLE: u64 = 6;

/// `min <= max` for the pair of fields `(min, max)`, each inside its field's range and, when
/// given, inside `[lo, hi]` (a range set by the vehicle or the divergence limits).
fn check_pair(r: &Randomization, (min_name, max_name): (&str, &str), bounds: Option<(f64, f64)>) -> Result<()> {
    let value = |n: &str| match r.get(n).expect("a declared field") {
        Value::Float(x) => x,
        Value::Int(i) => i as f64,
        _ => unreachable!("pairs are numeric"),
    };
    let (min, max) = (value(min_name), value(max_name));
    for (n, x) in [(min_name, min), (max_name, max)] {
        let field = Randomization::field(n).expect("a declared field");
        if !field.valid.contains(x) {
            return Err(match x.is_nan() {
                true => Error::NonFinite { name: n.into(), value: x },
                false => Error::invalid(n, x, field.valid_text()),
            });
        }
        if let Some((lo, hi)) = bounds {
            check::in_closed(n, x, lo, hi)?;
        }
    }
    if min > max {
        return Err(Error::invalid(min_name, min, format!("at most {max_name} = {max}")));
    }
    Ok(())
}

impl Randomization {
    /// Checks every field against its range, each pair's order, and the ranges set by the default
    /// vehicle and divergence limits, so that every scenario drawn from it is valid (the initial
    /// state inside the limits, the targets inside the span range).
    pub fn validate(&self) -> Result<()> {
        let limits = crate::scenario::DivergenceLimits::default();
        let span_max = crate::vehicle::Vehicle::default().span_max;
        let alpha = limits.alpha_max.to_degrees();
        let psi = limits.psi_max.to_degrees();
        let pairs = [
            (("speed_min", "speed_max"), None),
            (("altitude_min", "altitude_max"), Some((limits.altitude_min, limits.altitude_max))),
            (("alpha_min_deg", "alpha_max_deg"), Some((-alpha, alpha))),
            (("gamma_min_deg", "gamma_max_deg"), None),
            (("psi_min_deg", "psi_max_deg"), Some((-psi, psi))),
            (("phi_min_deg", "phi_max_deg"), None),
            (("morph_count_min", "morph_count_max"), None),
            (("morph_duration_min", "morph_duration_max"), None),
            (("morph_target_min", "morph_target_max"), Some((1.0, span_max))),
            (("reference_interval_min", "reference_interval_max"), None),
            (("gamma_ref_min_deg", "gamma_ref_max_deg"), None),
            (("psi_ref_min_deg", "psi_ref_max_deg"), None),
            (("phi_ref_min_deg", "phi_ref_max_deg"), None),
            (("sinusoid_scale_min", "sinusoid_scale_max"), None),
            (("sinusoid_frequency_min", "sinusoid_frequency_max"), None),
            (("sinusoid_phase_min_deg", "sinusoid_phase_max_deg"), None),
            (("noise_std_min", "noise_std_max"), None),
        ];
        for (pair, bounds) in pairs {
            check_pair(self, pair, bounds)?;
        }
        // The first reference segment is drawn from these ranges too: every start must lie within
        // the attitude-error limit of it, or a drawn scenario would start diverged.
        let error_max = limits.attitude_error_max.to_degrees();
        for (name, start, desired) in [
            (
                "gamma",
                [self.gamma_min_deg, self.gamma_max_deg],
                [self.gamma_ref_min_deg, self.gamma_ref_max_deg],
            ),
            (
                "psi",
                [self.psi_min_deg, self.psi_max_deg],
                [self.psi_ref_min_deg, self.psi_ref_max_deg],
            ),
            (
                "phi",
                [self.phi_min_deg, self.phi_max_deg],
                [self.phi_ref_min_deg, self.phi_ref_max_deg],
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
        for p in [
            "morph_linear_probability",
            "sinusoid_probability",
            "noise_probability",
            "noise_cutoff",
        ] {
            let x = match self.get(p)? {
                Value::Float(x) => x,
                _ => unreachable!("probabilities and the cutoff are floats"),
            };
            Randomization::field(p).expect("a declared field").valid.check(p, x)?;
        }
        let tones = Randomization::field("noise_tones").expect("a declared field");
        if !tones.valid.contains(self.noise_tones as f64) {
            return Err(Error::invalid("noise_tones", self.noise_tones, tones.valid_text()));
        }
        for f in VehicleScale::FIELDS {
            let factor = |s: &VehicleScale| match s.get(f.name) {
                Ok(Value::Float(x)) => x,
                _ => unreachable!("vehicle scales are floats"),
            };
            let (lo, hi) = (factor(&self.vehicle_scale_min), factor(&self.vehicle_scale_max));
            for (which, x) in [("vehicle_scale_min", lo), ("vehicle_scale_max", hi)] {
                if !f.valid.contains(x) {
                    return Err(Error::invalid(format!("{which}.{}", f.name), x, f.valid_text()));
                }
            }
            if lo > hi {
                return Err(Error::invalid(
                    format!("vehicle_scale_min.{}", f.name),
                    lo,
                    format!("at most vehicle_scale_max.{} = {hi}", f.name),
                ));
            }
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

/// The episode an env's reset with seed `reset_seed` draws: what `Env::reset(Some(reset_seed))`
/// flies and `simulate(scenario="random", seed=reset_seed)` runs. See [`draw_episode`].
pub fn random_episode(r: &Randomization, steps: usize, reset_seed: u64) -> Result<RandomEpisode> {
    draw_episode(&mut StableRng::seed_from_u64(reset_seed), |g| random_scenario(r, steps, g))
}

/// One episode drawn from an episode stream: its seed, the seed of its sensor noise and its
/// scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomEpisode {
    /// The `u64` the episode took from the stream; everything below is a function of it.
    pub episode_seed: u64,
    /// Seed of the sensor-noise stream of the run.
    pub noise_seed: u64,
    /// The scenario (the random one, or whatever `scenario` built).
    pub scenario: Scenario,
}

/// Takes the next episode from `stream`: the episode seed is the stream's next `u64`; from a
/// stream seeded with it come first the noise seed and then whatever `scenario` draws. The one
/// rule by which envs and `simulate` turn a seed into an episode.
pub fn draw_episode(stream: &mut StableRng, scenario: impl FnOnce(&mut StableRng) -> Result<Scenario>) -> Result<RandomEpisode> {
    let episode_seed = stream.next_u64();
    let mut g = StableRng::seed_from_u64(episode_seed);
    let noise_seed = g.next_u64();
    Ok(RandomEpisode {
        episode_seed,
        noise_seed,
        scenario: scenario(&mut g)?,
    })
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
    let scenario = draw_scenario(r, steps, rng)?;
    scenario.validate()?;
    Ok(scenario)
}

/// [`random_scenario`]'s draw, for ranges `r` already validated, returning the scenario
/// unvalidated: for an env's reset, whose ranges were checked when the env was built and whose
/// scenario [`Simulation::reset_with_scenario`](crate::sim::Simulation::reset_with_scenario)
/// checks. Those checks cost more than the draw itself (measured: two thirds of a reset); the
/// scenario is the same, bit for bit.
pub(crate) fn draw_scenario(r: &Randomization, steps: usize, rng: &mut StableRng) -> Result<Scenario> {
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

    let mut scenario = Scenario {
        steps,
        initial_state,
        morphing,
        reference,
        disturbance,
        ..Scenario::default()
    };
    if r.vehicle_scale_min != r.vehicle_scale_max {
        let scale = random_vehicle_scale(r, &mut base.fork(TAG_VEHICLE));
        scenario.plant.vehicle = scale.apply(&scenario.plant.vehicle);
    }
    Ok(scenario)
}

/// One factor per [`VehicleScale`] quantity, in its declared order, each uniform in its range.
fn random_vehicle_scale(r: &Randomization, g: &mut StableRng) -> VehicleScale {
    let mut scale = VehicleScale::default();
    for f in VehicleScale::FIELDS {
        let bound = |s: &VehicleScale| match s.get(f.name) {
            Ok(Value::Float(x)) => x,
            _ => unreachable!("vehicle scales are floats"),
        };
        let x = draw(g, bound(&r.vehicle_scale_min), bound(&r.vehicle_scale_max));
        scale.set(f.name, &Value::Float(x)).expect("inside the validated range");
    }
    scale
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
        // Drawn pitch first (the stream's order since v0), stored in body-axis order.
        segments.push((onset, [gamma, psi, phi]));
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
    fn vehicle_ranges_disperse_the_vehicle_and_nothing_else() {
        let nominal = Randomization::default();
        let mut wide = Randomization::default();
        wide.vehicle_scale_min.mass = 0.9;
        wide.vehicle_scale_max.mass = 1.1;
        wide.vehicle_scale_min.C_m_delta = 0.8;
        wide.vehicle_scale_max.C_m_delta = 1.2;
        let plain = random_scenario(&nominal, 600, &mut StableRng::seed_from_u64(4)).unwrap();
        let dispersed = random_scenario(&wide, 600, &mut StableRng::seed_from_u64(4)).unwrap();
        assert_eq!(plain.plant.vehicle, crate::vehicle::Vehicle::default(), "no dispersion by default");
        let (v, n) = (&dispersed.plant.vehicle, &plain.plant.vehicle);
        assert!(v.mass != n.mass && (0.9..=1.1).contains(&(v.mass / n.mass)));
        assert!(v.cm_delta != n.cm_delta && (0.8..=1.2).contains(&(v.cm_delta / n.cm_delta)));
        assert_eq!(v.jx0, n.jx0);
        let vehicle_aside = Scenario {
            plant: plain.plant.clone(),
            ..dispersed.clone()
        };
        assert_eq!(vehicle_aside, plain, "the other parts draw the same");
        let mut inverted = wide;
        inverted.vehicle_scale_min.mass = 1.2;
        let err = inverted.validate().unwrap_err();
        assert_eq!(err.name(), "vehicle_scale_min.mass");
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
        r.set("speed_max", &Value::Float(3400.0)).unwrap();
        r.set("morph_count_max", &Value::Int(3)).unwrap();
        assert_eq!((r.speed_max, r.morph_count_max), (3400.0, 3));
        assert!(r.set("morph_count_max", &Value::Float(1.5)).is_err());
        assert!(r.set("morph_count_max", &Value::Int(65)).is_err());
        assert!(r.set("nope", &Value::Float(1.0)).is_err());
        r.set("speed_min", &Value::Float(3500.0)).unwrap();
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
        assert_eq!(Randomization::FIELDS.len(), Randomization::default().values().len());
    }
}
