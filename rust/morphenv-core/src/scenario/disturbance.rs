//! Disturbance torques: sinusoids, steps and band-limited noise, evaluated at the RK4 stage
//! times (the tones lane by lane in SIMD registers).

use std::f64::consts::TAU;

use super::{DEFAULT_SUBSTEPS, PAPER_DT, TIME_SLACK};
use crate::dynamics::StageInputs;
use crate::error::{Error, Result, check};
use crate::rng::StableRng;

/// One additive term of the disturbance torque, channels `(x, y, z)` = (roll, yaw, pitch), N m.
#[derive(Debug, Clone, PartialEq)]
pub enum DisturbanceTerm {
    /// `bias + amplitude sin(2 pi frequency t + phase)`; the paper's eq. 43 is one of these.
    Sinusoid {
        /// Constant part per channel, N m, finite.
        bias: [f64; 3],
        /// Amplitude per channel, N m, finite.
        amplitude: [f64; 3],
        /// Hz, >= 0.
        frequency: f64,
        /// rad, finite.
        phase: f64,
    },
    /// `amplitude` from `onset` (s) on.
    Step {
        /// Time the step starts, s, >= 0.
        onset: f64,
        /// Torque per channel from then on, N m, finite.
        amplitude: [f64; 3],
    },
    /// Band-limited noise realised as a random-phase multisine: `tones` sinusoids per channel with
    /// frequencies uniform in `(0, cutoff]` Hz, scaled to standard deviation `std`. Smooth and a
    /// pure function of time, so RK4 stages see a consistent signal.
    Noise(BandLimitedNoise),
}

/// See [`DisturbanceTerm::Noise`].
#[derive(Debug, Clone, PartialEq)]
pub struct BandLimitedNoise {
    /// Standard deviation per channel (roll, yaw, pitch), N m, >= 0.
    pub std: [f64; 3],
    /// Highest tone frequency, Hz, > 0.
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
    /// Most tones per channel: 256. Each tone costs a few operations in every RK4 stage, and
    /// 256 already resolve the spectrum finely (the noise's character changes little past 16).
    pub const MAX_TONES: usize = 256;

    /// `tones` (in `[1, MAX_TONES]`) per channel.
    pub fn new(std: [f64; 3], cutoff: f64, tones: usize, rng: &mut StableRng) -> Result<Self> {
        for (c, s) in std.iter().enumerate() {
            check::non_negative(format_args!("noise.std[{c}]"), *s)?;
        }
        check::positive("noise.cutoff", cutoff)?;
        if !(1..=Self::MAX_TONES).contains(&tones) {
            return Err(Error::invalid("noise.tones", tones, format!("[1, {}]", Self::MAX_TONES)));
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

    /// Adds the term at `t0`, `t0 + h/2`, `t0 + h` (see
    /// [`Scenario::substep_inputs`](super::Scenario::substep_inputs)).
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
                        for (d, a) in out[i].disturbance.iter_mut().zip(amplitude) {
                            *d += a;
                        }
                    }
                }
            }
        }
    }

    /// Multiplies the term by `k` (a disturbance fault's regime change).
    pub fn scale(&mut self, k: f64) {
        match self {
            DisturbanceTerm::Sinusoid { bias, amplitude, .. } => {
                bias.iter_mut().chain(amplitude.iter_mut()).for_each(|x| *x *= k);
            }
            DisturbanceTerm::Step { amplitude, .. } => amplitude.iter_mut().for_each(|x| *x *= k),
            DisturbanceTerm::Noise(n) => {
                n.std.iter_mut().for_each(|x| *x *= k);
                for chunk in &mut n.chunks {
                    chunk.amplitude.iter_mut().for_each(|x| *x *= k);
                }
            }
        }
    }

    pub(super) fn validate(&self, i: usize) -> Result<()> {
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
