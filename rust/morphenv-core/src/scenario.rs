//! Scenario building blocks: morphing schedule, attitude reference, disturbance torques, sensors,
//! rudder actuators and divergence limits, each a config struct with documented defaults, and the
//! paper's Case 1 and Case 2 as presets.

use std::f64::consts::TAU;

use crate::dynamics::{Plant, StageInputs, StageSource, State};
use crate::error::{Error, Result, check};
use crate::rng::StableRng;

/// Control step `T` of the paper, s.
pub const PAPER_DT: f64 = 0.01;
/// Steps of the paper scenario (36 s).
pub const PAPER_STEPS: usize = 3600;
/// RK4 substeps per control step by default: the fewest whose paper-scenario indices differ
/// from a 10-substep run by under 1e-4 relative (pinned by `tests/substeps.rs`).
pub const DEFAULT_SUBSTEPS: usize = 1;
/// Schedule onsets are compared with this slack, s, so a step set at `13.0` starts at step 1300
/// even though `1300 * 0.01` is not exactly 13 in binary.
pub const TIME_SLACK: f64 = 1e-9;

/// Shape of a morphing ramp from one span ratio to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RampShape {
    /// `3x^2 - 2x^3`: zero rate at both ends (the paper scenario).
    Smoothstep,
    /// Constant rate.
    Linear,
}

impl RampShape {
    pub const NAMES: [&'static str; 2] = ["smoothstep", "linear"];

    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "smoothstep" => Ok(RampShape::Smoothstep),
            "linear" => Ok(RampShape::Linear),
            other => Err(Error::unknown("shape", other, &Self::NAMES)),
        }
    }

    /// Value and slope at `x` in `[0, 1]`.
    #[inline]
    fn eval(self, x: f64) -> (f64, f64) {
        match self {
            RampShape::Smoothstep => (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x)),
            RampShape::Linear => (x, 1.0),
        }
    }
}

/// One morphing manoeuvre: from the span ratio in force at `onset` to `target` over `duration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorphSegment {
    /// Start time, s.
    pub onset: f64,
    /// Length of the ramp, s (> 0).
    pub duration: f64,
    /// Span ratio at the end of the ramp, in `[1, span_max]` of the vehicle.
    pub target: f64,
    pub shape: RampShape,
}

/// The span ratio `xi(t)` as a list of ramps from an initial value.
#[derive(Debug, Clone, PartialEq)]
pub struct MorphingSchedule {
    /// Span ratio before the first ramp. Default 1 (State I).
    pub initial: f64,
    /// Ramps in time order, not overlapping.
    pub segments: Vec<MorphSegment>,
}

impl Default for MorphingSchedule {
    fn default() -> Self {
        MorphingSchedule {
            initial: 1.0,
            segments: Vec::new(),
        }
    }
}

impl MorphingSchedule {
    /// The paper's phases: State I to II over 10-13 s, back over 23-26 s, smoothstep ramps.
    pub fn paper() -> Self {
        let ramp = |onset, target| MorphSegment {
            onset,
            duration: 3.0,
            target,
            shape: RampShape::Smoothstep,
        };
        MorphingSchedule {
            initial: 1.0,
            segments: vec![ramp(10.0, 1.5), ramp(23.0, 1.0)],
        }
    }

    pub fn validate(&self, span_max: f64) -> Result<()> {
        check::in_closed("morphing.initial", self.initial, 1.0, span_max)?;
        let mut end = f64::NEG_INFINITY;
        for (i, s) in self.segments.iter().enumerate() {
            let name = |field: &str| format!("morphing.segments[{i}].{field}");
            check::non_negative(format_args!("morphing.segments[{i}].onset"), s.onset)?;
            check::positive(format_args!("morphing.segments[{i}].duration"), s.duration)?;
            check::in_closed(format_args!("morphing.segments[{i}].target"), s.target, 1.0, span_max)?;
            if s.onset < end {
                return Err(Error::invalid(
                    name("onset"),
                    s.onset,
                    format!("[{end}, inf): segments must not overlap"),
                ));
            }
            end = s.onset + s.duration;
        }
        Ok(())
    }

    /// Span ratio and its rate at time `t`.
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64) {
        let mut from = self.initial;
        for s in &self.segments {
            if t < s.onset {
                break;
            }
            if t < s.onset + s.duration {
                let (value, slope) = s.shape.eval((t - s.onset) / s.duration);
                return (from + (s.target - from) * value, (s.target - from) * slope / s.duration);
            }
            from = s.target;
        }
        (from, 0.0)
    }

    /// [`MorphingSchedule::at`] at three ascending times, as the RK4 stages of one step need:
    /// the same values, bit for bit, with one search for the piece (hold or ramp) they share and
    /// no division at all while the span is held, which is most of the time.
    #[inline]
    pub fn at_ascending(&self, times: [f64; 3]) -> [(f64, f64); 3] {
        let [first, _, last] = times;
        let mut from = self.initial;
        for s in &self.segments {
            if first < s.onset {
                if last < s.onset {
                    return [(from, 0.0); 3];
                }
                return times.map(|t| self.at(t));
            }
            let end = s.onset + s.duration;
            if first < end {
                if last < end {
                    return times.map(|t| {
                        let (value, slope) = s.shape.eval((t - s.onset) / s.duration);
                        (from + (s.target - from) * value, (s.target - from) * slope / s.duration)
                    });
                }
                return times.map(|t| self.at(t));
            }
            from = s.target;
        }
        [(from, 0.0); 3]
    }

    /// The span ratio held over the whole of `[first, last]`, when no ramp touches it: then
    /// [`MorphingSchedule::at_ascending`] gives `(span, 0)` at every stage time of every step in
    /// it, by the same search.
    #[inline]
    pub fn held_over(&self, first: f64, last: f64) -> Option<f64> {
        let mut from = self.initial;
        for s in &self.segments {
            if first < s.onset {
                return (last < s.onset).then_some(from);
            }
            if first < s.onset + s.duration {
                return None;
            }
            from = s.target;
        }
        Some(from)
    }
}

/// The desired attitude: piecewise constant, a step at each segment's onset; `x2* = 0` between.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeReference {
    /// `(onset s, [phi, psi, gamma] rad)` in time order; the first onset is 0.
    pub segments: Vec<(f64, [f64; 3])>,
}

impl AttitudeReference {
    /// Phases A-E of the paper: (10, 0, 0) deg, (15, 2, 2) deg over 13-23 s, (10, 0, 0) deg after.
    pub fn paper() -> Self {
        let deg = |a: f64, b: f64, c: f64| [a.to_radians(), b.to_radians(), c.to_radians()];
        AttitudeReference {
            segments: vec![(0.0, deg(10.0, 0.0, 0.0)), (13.0, deg(15.0, 2.0, 2.0)), (23.0, deg(10.0, 0.0, 0.0))],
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
            for (name, v) in ["phi", "psi", "gamma"].iter().zip(att) {
                check::in_closed(format_args!("reference[{i}].{name}"), *v, -1.4, 1.4)?;
            }
        }
        Ok(())
    }

    /// Desired `(phi, psi, gamma)` at time `t`.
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

/// One additive term of the disturbance torque, channels `(x, y, z)` = (roll, yaw, pitch), N m.
#[derive(Debug, Clone, PartialEq)]
pub enum DisturbanceTerm {
    /// `bias + amplitude sin(2 pi frequency t + phase)`; the paper's eq. 43 is one of these.
    Sinusoid {
        bias: [f64; 3],
        amplitude: [f64; 3],
        frequency: f64,
        phase: f64,
    },
    /// `amplitude` from `onset` (s) on.
    Step { onset: f64, amplitude: [f64; 3] },
    /// Band-limited noise realised as a random-phase multisine: `tones` sinusoids per channel with
    /// frequencies uniform in `(0, cutoff]` Hz, scaled to standard deviation `std`. Smooth and a
    /// pure function of time, so RK4 stages see a consistent signal.
    Noise(BandLimitedNoise),
}

/// See [`DisturbanceTerm::Noise`].
#[derive(Debug, Clone, PartialEq)]
pub struct BandLimitedNoise {
    pub std: [f64; 3],
    pub cutoff: f64,
    /// The tones, channel by channel, four to a chunk.
    chunks: Vec<ToneChunk>,
}

/// Noise tones evaluated together, in SIMD registers.
const TONE_LANES: usize = 4;

/// The RK4 substep length the tones' angle-addition terms are precomputed for: the default
/// (any other length computes them each step, with the same result).
const PRECOMPUTED_SUBSTEP: f64 = PAPER_DT / DEFAULT_SUBSTEPS as f64;

/// Up to [`TONE_LANES`] tones `amplitude sin(w t + phase)`; unused lanes have amplitude 0.
#[derive(Debug, Clone, PartialEq)]
struct ToneChunk {
    len: usize,
    channel: [usize; TONE_LANES],
    amplitude: [f64; TONE_LANES],
    /// Angular frequency, rad/s.
    w: [f64; TONE_LANES],
    phase: [f64; TONE_LANES],
    /// The angle-addition terms to `t + h/2` and `t + h` for `h = PRECOMPUTED_SUBSTEP`, which
    /// depend on the tone alone.
    shifts: ToneShifts,
}

/// `(sin d, 1 - cos d)` of each lane for the offsets `d = w h / 2` and `d = w h`, or `None` where
/// some lane's offset is too large for the series (those tones then evaluate directly).
type ToneShifts = Option<[([f64; TONE_LANES], [f64; TONE_LANES]); 2]>;

impl ToneChunk {
    #[inline(always)]
    fn shifts_for(w: &[f64; TONE_LANES], h: f64) -> ToneShifts {
        let terms = |d: [f64; TONE_LANES]| crate::trig::shift_terms_lanes(&d);
        Some([
            terms(std::array::from_fn(|j| w[j] * 0.5 * h))?,
            terms(std::array::from_fn(|j| w[j] * h))?,
        ])
    }

    /// `sin` of each tone's argument at `t0`, `t0 + h/2` and `t0 + h`, `[stage][lane]`.
    #[inline(always)]
    fn sines_over_substep(&self, t0: f64, h: f64) -> [[f64; TONE_LANES]; 3] {
        let at = |t: f64| std::array::from_fn(|j| self.w[j] * t + self.phase[j]);
        let (sin, cos) = crate::trig::sin_cos_reduced_lanes(&at(t0));
        let shifts = if h == PRECOMPUTED_SUBSTEP {
            self.shifts
        } else {
            Self::shifts_for(&self.w, h)
        };
        match shifts {
            Some([mid, end]) => [
                sin,
                crate::trig::apply_shift_lanes(&sin, &cos, &mid),
                crate::trig::apply_shift_lanes(&sin, &cos, &end),
            ],
            None => [
                sin,
                crate::trig::sin_cos_reduced_lanes(&at(t0 + 0.5 * h)).0,
                crate::trig::sin_cos_reduced_lanes(&at(t0 + h)).0,
            ],
        }
    }
}

impl BandLimitedNoise {
    pub fn new(std: [f64; 3], cutoff: f64, tones: usize, rng: &mut StableRng) -> Result<Self> {
        for (c, s) in std.iter().enumerate() {
            check::non_negative(format_args!("noise.std[{c}]"), *s)?;
        }
        check::positive("noise.cutoff", cutoff)?;
        if tones == 0 {
            return Err(Error::invalid("noise.tones", 0, "[1, inf)"));
        }
        let mut list = Vec::with_capacity(3 * tones);
        for (channel, &sd) in std.iter().enumerate() {
            let amplitude = sd * (2.0 / tones as f64).sqrt();
            for _ in 0..tones {
                let f = cutoff * (1.0 - rng.uniform());
                let phase = TAU * rng.uniform();
                list.push((channel, amplitude, TAU * f, phase));
            }
        }
        let chunks = list
            .chunks(TONE_LANES)
            .map(|tones| {
                let lane = |j: usize| tones.get(j).copied().unwrap_or((0, 0.0, 0.0, 0.0));
                let w = std::array::from_fn(|j| lane(j).2);
                ToneChunk {
                    len: tones.len(),
                    channel: std::array::from_fn(|j| lane(j).0),
                    amplitude: std::array::from_fn(|j| lane(j).1),
                    w,
                    phase: std::array::from_fn(|j| lane(j).3),
                    shifts: ToneChunk::shifts_for(&w, PRECOMPUTED_SUBSTEP),
                }
            })
            .collect();
        Ok(BandLimitedNoise { std, cutoff, chunks })
    }
}

impl DisturbanceTerm {
    /// The paper's eq. 43: `(1.5, 10, 10) (1 + sin(pi t / 2))` N m.
    pub fn paper_case2() -> Self {
        let a = [1.5, 10.0, 10.0];
        DisturbanceTerm::Sinusoid {
            bias: a,
            amplitude: a,
            frequency: 0.25,
            phase: 0.0,
        }
    }

    /// [`DisturbanceTerm::add_over_substep`] for `N` steps at once, `totals[stage][channel][step]`,
    /// bit for bit: a sinusoid's sines are evaluated lane by lane (in SIMD registers). `false`,
    /// adding nothing, for the other terms and for a sinusoid too fast for the angle-addition
    /// series: those go step by step.
    #[inline(always)]
    pub(crate) fn add_over_substeps<const N: usize>(&self, t0: &[f64; N], h: f64, totals: &mut [[[f64; N]; 3]; 3]) -> bool {
        let DisturbanceTerm::Sinusoid {
            bias,
            amplitude,
            frequency,
            phase,
        } = self
        else {
            return false;
        };
        // The operations of `sines_over_substep`, in its order.
        let w = TAU * frequency;
        let arguments: [f64; N] = std::array::from_fn(|j| w * t0[j] + phase);
        let (first, first_cos) = crate::trig::sin_cos_reduced_lanes(&arguments);
        let Some(mid) = crate::trig::shifted_sines_by(&first, &first_cos, w * 0.5 * h) else {
            return false;
        };
        let Some(end) = crate::trig::shifted_sines_by(&first, &first_cos, w * h) else {
            return false;
        };
        let sines = [first, mid, end];
        for stage in 0..3 {
            for c in 0..3 {
                for j in 0..N {
                    totals[stage][c][j] += bias[c] + amplitude[c] * sines[stage][j];
                }
            }
        }
        true
    }

    /// Adds the term at `t0`, `t0 + h/2`, `t0 + h` (see [`Scenario::substep_inputs`]).
    #[inline(always)]
    pub(crate) fn add_over_substep(&self, t0: f64, h: f64, out: &mut [StageInputs; 3]) {
        match self {
            DisturbanceTerm::Sinusoid {
                bias,
                amplitude,
                frequency,
                phase,
            } => {
                for (i, s) in sines_over_substep(t0, h, TAU * frequency, *phase).into_iter().enumerate() {
                    for c in 0..3 {
                        out[i].disturbance[c] += bias[c] + amplitude[c] * s;
                    }
                }
            }
            DisturbanceTerm::Noise(n) => {
                // Each channel still sums its tones in order.
                for chunk in &n.chunks {
                    let sines = chunk.sines_over_substep(t0, h);
                    for j in 0..chunk.len {
                        for (stage, sine) in out.iter_mut().zip(&sines) {
                            stage.disturbance[chunk.channel[j]] += chunk.amplitude[j] * sine[j];
                        }
                    }
                }
            }
            DisturbanceTerm::Step { onset, amplitude } => {
                for (i, t) in [t0, t0 + 0.5 * h, t0 + h].into_iter().enumerate() {
                    if t + TIME_SLACK >= *onset {
                        for c in 0..3 {
                            out[i].disturbance[c] += amplitude[c];
                        }
                    }
                }
            }
        }
    }

    fn validate(&self, i: usize) -> Result<()> {
        let all_finite = |name: &str, v: &[f64; 3]| {
            v.iter()
                .try_for_each(|x| check::finite(format_args!("disturbance[{i}].{name}"), *x).map(|_| ()))
        };
        match self {
            DisturbanceTerm::Sinusoid {
                bias,
                amplitude,
                frequency,
                phase,
            } => {
                all_finite("bias", bias)?;
                all_finite("amplitude", amplitude)?;
                check::non_negative(format_args!("disturbance[{i}].frequency"), *frequency)?;
                check::finite(format_args!("disturbance[{i}].phase"), *phase)?;
            }
            DisturbanceTerm::Step { onset, amplitude } => {
                check::non_negative(format_args!("disturbance[{i}].onset"), *onset)?;
                all_finite("amplitude", amplitude)?;
            }
            DisturbanceTerm::Noise(_) => {}
        }
        Ok(())
    }
}

/// `sin(w t + phase)` at `t0`, `t0 + h/2` and `t0 + h`: one `sin_cos` and two angle additions.
#[inline(always)]
fn sines_over_substep(t0: f64, h: f64, w: f64, phase: f64) -> [f64; 3] {
    let first = crate::trig::sin_cos(w * t0 + phase);
    let mid = crate::trig::shifted(first, w * (t0 + 0.5 * h) + phase, w * 0.5 * h);
    let end = crate::trig::shifted(first, w * (t0 + h) + phase, w * h);
    [first.0, mid.0, end.0]
}

/// Gaussian noise on the measured angles and body rates (zero by default: the paper has none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// Standard deviation on each Euler angle, rad. Default 0.
    pub angle_std: f64,
    /// Standard deviation on each body rate, rad/s. Default 0.
    pub rate_std: f64,
}

/// The rudder actuators, one per channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Deflection limit, rad. Default 0.52 (30 deg).
    pub limit: f64,
    /// First-order lag time constant, s; 0 means none (the paper). Default 0.
    pub time_constant: f64,
    /// Rate limit, rad/s; infinite means none (the paper). Default infinite.
    pub rate_limit: f64,
}

impl Default for Actuator {
    fn default() -> Self {
        Actuator {
            limit: 0.52,
            time_constant: 0.0,
            rate_limit: f64::INFINITY,
        }
    }
}

impl Actuator {
    pub fn validate(&self) -> Result<()> {
        check::in_left_open("rudder_limit", self.limit, 0.0, 1.0)?;
        check::non_negative("rudder_lag", self.time_constant)?;
        if !(self.rate_limit > 0.0) {
            return Err(Error::invalid("rudder_rate_limit", self.rate_limit, "(0, inf]"));
        }
        Ok(())
    }

    /// The deflection reached over one step of `dt` from `current` towards `command`: the limit,
    /// then the discrete first-order lag, then the rate limit.
    #[inline]
    pub fn respond(&self, current: f64, command: f64, dt: f64) -> f64 {
        self.respond_with(current, command, dt, self.lag_fraction(dt))
    }

    /// The share of the gap to the command that the lag closes in a step of `dt`,
    /// `1 - exp(-dt / time_constant)`; `None` without a lag.
    pub fn lag_fraction(&self, dt: f64) -> Option<f64> {
        (self.time_constant > 0.0).then(|| 1.0 - (-dt / self.time_constant).exp())
    }

    /// [`Actuator::respond`] given its [`Actuator::lag_fraction`] for `dt`.
    // The closed loop computes the fraction once: inline here, the `exp` was hoisted out of the
    // lag's branch and called every step, lag or not.
    #[inline]
    pub fn respond_with(&self, current: f64, command: f64, dt: f64, lag_fraction: Option<f64>) -> f64 {
        let command = command.clamp(-self.limit, self.limit);
        let lagged = match lag_fraction {
            Some(fraction) => current + fraction * (command - current),
            None => command,
        };
        let max_move = self.rate_limit * dt;
        current + (lagged - current).clamp(-max_move, max_move)
    }
}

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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Still running (or ran the full scenario).
    None,
    NonFiniteState,
    AngleOfAttack,
    Sideslip,
    EulerSingularity,
    Altitude,
}

impl Termination {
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

    pub fn is_divergence(self) -> bool {
        self != Termination::None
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

/// A scenario as the integrator's [`StageSource`], through [`Scenario::substep_inputs`], with
/// an extra torque held over the step (the `Ideal` actuator's command), N m.
#[derive(Clone, Copy)]
pub struct ScenarioStages<'a> {
    pub scenario: &'a Scenario,
    pub applied: [f64; 3],
}

impl StageSource for ScenarioStages<'_> {
    #[inline(always)]
    fn substep(&self, t0: f64, h: f64) -> [StageInputs; 3] {
        let mut out = self.scenario.substep_inputs(t0, h);
        if self.applied != [0.0; 3] {
            for s in out.iter_mut() {
                for c in 0..3 {
                    s.disturbance[c] += self.applied[c];
                }
            }
        }
        out
    }
}

/// Everything that defines a run except the controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Control step `T`, s. Default 0.01.
    pub dt: f64,
    /// Number of control steps. Default 3600 (36 s).
    pub steps: usize,
    /// RK4 substeps per control step. Default [`DEFAULT_SUBSTEPS`].
    pub substeps: usize,
    /// State at `t = 0`. Default: Table 2 of the paper.
    pub initial_state: State,
    pub morphing: MorphingSchedule,
    pub reference: AttitudeReference,
    /// Terms summed into the disturbance torque. Default none (Case 1).
    pub disturbance: Vec<DisturbanceTerm>,
    pub sensor_noise: SensorNoise,
    /// Measurement delay, control steps. Default 0.
    pub delay_steps: usize,
    pub actuator: Actuator,
    pub plant: Plant,
    pub limits: DivergenceLimits,
}

/// The paper's initial state (Table 2): `V = 3320 m/s`, `Y = 45 km`, `alpha = 2 deg`,
/// `phi = psi = gamma = 5 deg`, everything else 0.
pub fn paper_initial_state() -> State {
    let d5 = 5f64.to_radians();
    [3320.0, 2f64.to_radians(), 0.0, 0.0, 45_000.0, 0.0, 0.0, 0.0, 0.0, d5, d5, d5]
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            dt: PAPER_DT,
            steps: PAPER_STEPS,
            substeps: DEFAULT_SUBSTEPS,
            initial_state: paper_initial_state(),
            morphing: MorphingSchedule::paper(),
            reference: AttitudeReference::paper(),
            disturbance: Vec::new(),
            sensor_noise: SensorNoise::default(),
            delay_steps: 0,
            actuator: Actuator::default(),
            plant: Plant::default(),
            limits: DivergenceLimits::default(),
        }
    }
}

impl Scenario {
    pub const CASES: [&'static str; 2] = ["1", "2"];

    /// The paper scenario: Case 1 without disturbance, Case 2 with eq. 43.
    pub fn paper(case: u32) -> Result<Self> {
        let disturbance = match case {
            1 => Vec::new(),
            2 => vec![DisturbanceTerm::paper_case2()],
            other => return Err(Error::unknown("case", other.to_string(), &Self::CASES)),
        };
        Ok(Scenario {
            disturbance,
            ..Scenario::default()
        })
    }

    pub fn validate(&self) -> Result<()> {
        check::in_left_open("dt", self.dt, 0.0, 1.0)?;
        if self.steps == 0 {
            return Err(Error::invalid("steps", 0, "[1, inf)"));
        }
        if !(1..=1000).contains(&self.substeps) {
            return Err(Error::invalid("substeps", self.substeps, "[1, 1000]"));
        }
        for (name, v) in crate::dynamics::STATE_NAMES.iter().zip(&self.initial_state) {
            check::finite(format_args!("initial_state.{name}"), *v)?;
        }
        if self.limits.check(&self.initial_state).is_divergence() {
            return Err(Error::invalid_value("initial_state", "is outside the divergence limits"));
        }
        self.morphing.validate(self.plant.vehicle.span_max)?;
        self.reference.validate()?;
        for (i, d) in self.disturbance.iter().enumerate() {
            d.validate(i)?;
        }
        check::non_negative("sensor_noise.angle_std", self.sensor_noise.angle_std)?;
        check::non_negative("sensor_noise.rate_std", self.sensor_noise.rate_std)?;
        if self.delay_steps > 100 {
            return Err(Error::invalid("delay_steps", self.delay_steps, "[0, 100]"));
        }
        self.actuator.validate()
    }

    /// Time of control step `k`: `k dt`, computed by multiplication so that no rounding accumulates.
    #[inline]
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }

    /// The time-varying inputs at `t`.
    #[inline]
    pub fn stage_inputs(&self, t: f64) -> StageInputs {
        self.substep_inputs(t, 0.0)[0]
    }

    /// The inputs at `t0`, `t0 + h/2` and `t0 + h` of one RK4 step. Same values as three calls of
    /// [`Scenario::stage_inputs`] to rounding, but each sinusoid costs one `sin_cos` and two
    /// angle additions instead of three `sin`s.
    #[inline(always)]
    pub fn substep_inputs(&self, t0: f64, h: f64) -> [StageInputs; 3] {
        let mut out = self
            .morphing
            .at_ascending([t0, t0 + 0.5 * h, t0 + h])
            .map(|(span, span_rate)| StageInputs {
                span,
                span_rate,
                disturbance: [0.0; 3],
            });
        for d in &self.disturbance {
            d.add_over_substep(t0, h, &mut out);
        }
        out
    }

    /// Advances the plant one control step from `(s, t)` with deflections `delta` held.
    #[inline]
    pub fn advance(&self, s: &State, t: f64, delta: [f64; 3]) -> State {
        self.plant.rk4_step(
            s,
            t,
            self.dt,
            self.substeps,
            delta,
            ScenarioStages {
                scenario: self,
                applied: [0.0; 3],
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn morphing_at_ascending_times_is_at_each_time_bit_for_bit() {
        let mut schedule = MorphingSchedule::paper();
        schedule.segments.push(MorphSegment {
            onset: 30.0,
            duration: 0.004,
            target: 1.2,
            shape: RampShape::Linear,
        });
        let h = 0.01;
        // Every step of 40 s, so the stage times fall before, inside, across and after ramps
        // (the last ramp is shorter than a step).
        for k in 0..4000 {
            let t0 = k as f64 * h;
            let times = [t0, t0 + 0.5 * h, t0 + h];
            let got = schedule.at_ascending(times);
            for (t, (span, rate)) in times.into_iter().zip(got) {
                let (span_ref, rate_ref) = schedule.at(t);
                assert_eq!(
                    (span.to_bits(), rate.to_bits()),
                    (span_ref.to_bits(), rate_ref.to_bits()),
                    "t = {t}"
                );
            }
        }
    }
}
