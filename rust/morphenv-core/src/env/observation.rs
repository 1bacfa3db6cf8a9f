//! The observation (see [`crate::env`]): each value scaled to order 1 and clipped. The `blind`
//! frame is 18 values: the measured attitude against the reference, the morphing, the last
//! commands and the time left. The `adaptive` frame adds what the controllers have learnt online
//! (their pseudo-partial-derivative estimates) and the env's own last action. With
//! [`EnvConfig::history`](super::EnvConfig::history) `K > 1` the observation is the last `K`
//! frames, oldest first.

use super::{Env, EnvKind};
use crate::error::{Error, Result};
use crate::schema::Named;

/// Number of observation values of the `blind` frame (v2's observation).
pub const OBS_DIM: usize = 18;
/// Every observation value is clipped to `[-OBS_CLIP, OBS_CLIP]`.
pub const OBS_CLIP: f32 = 10.0;
/// The `blind` frame's values by index; see the docs of [`crate::env`].
pub const OBS_NAMES: [&str; OBS_DIM] = [
    "error_roll",
    "error_yaw",
    "error_pitch",
    "rate_roll",
    "rate_yaw",
    "rate_pitch",
    "ref_rate_roll",
    "ref_rate_yaw",
    "ref_rate_pitch",
    "morph",
    "morph_rate",
    "torque_roll",
    "torque_yaw",
    "torque_pitch",
    "deflection_roll",
    "deflection_yaw",
    "deflection_pitch",
    "time_left",
];
/// Attitude errors are divided by this, rad.
pub const ERROR_SCALE: f64 = 0.1;
/// Euler-angle rates are divided by this, rad/s.
pub const RATE_SCALE: f64 = 0.5;
/// Reference rates are divided by this, rad/s.
pub const REFERENCE_RATE_SCALE: f64 = 0.1;
/// The span rate is divided by this, 1/s: the mean rate of the paper's 3 s, 50 % extension.
pub const MORPH_RATE_SCALE: f64 = 0.5 / 3.0;

/// Most frames [`EnvConfig::history`](super::EnvConfig::history) stacks: beyond a second (100
/// control steps, 10 GainTuning decisions) a policy wants a recurrent state, not a wider input.
pub const MAX_HISTORY: usize = 32;

/// The rudder loop's estimates `phi_c / phi_c(1)`, added by the `adaptive` frame of every kind.
const RUDDER_ESTIMATE_NAMES: [&str; 3] = ["rudder_estimate_roll", "rudder_estimate_yaw", "rudder_estimate_pitch"];
/// MMFAC's estimates `phi_hat / phi_hat(1)`: only where MMFAC flies (GainTuning, Residual).
const MMFAC_ESTIMATE_NAMES: [&str; 3] = ["mmfac_estimate_roll", "mmfac_estimate_yaw", "mmfac_estimate_pitch"];
/// Residual's last action (clipped to `[-1, 1]`, 0 after reset).
const LAST_RESIDUAL_NAMES: [&str; 3] = ["last_residual_roll", "last_residual_yaw", "last_residual_pitch"];
/// GainTuning's last action (clipped to `[-1, 1]`, 0 after reset).
const LAST_GAINS_NAMES: [&str; 15] = [
    "last_roll_rho1",
    "last_roll_rho2",
    "last_roll_lam",
    "last_roll_eta",
    "last_roll_mu",
    "last_yaw_rho1",
    "last_yaw_rho2",
    "last_yaw_lam",
    "last_yaw_eta",
    "last_yaw_mu",
    "last_pitch_rho1",
    "last_pitch_rho2",
    "last_pitch_lam",
    "last_pitch_eta",
    "last_pitch_mu",
];
/// The longest action (GainTuning's), which the `adaptive` frame's last action holds.
pub(super) const MAX_ACT_DIM: usize = LAST_GAINS_NAMES.len();
/// The widest frame: GainTuning's `adaptive` one.
pub const MAX_FRAME_DIM: usize = OBS_DIM + 3 + 3 + MAX_ACT_DIM;
/// Torque's `adaptive` frame: the rudder loop's estimates only.
const TORQUE_FRAME_DIM: usize = OBS_DIM + 3;
/// Residual's `adaptive` frame: both loops' estimates and the 3 residuals.
const RESIDUAL_FRAME_DIM: usize = OBS_DIM + 3 + 3 + 3;

/// What one observation frame holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationKind {
    /// The 18 values of v2 (see the docs of [`crate::env`]).
    Blind,
    /// Those, then the controllers' estimates and the env's last action (see the docs of
    /// [`crate::env`]): what an agent needs to infer a hidden loss of control effectiveness.
    Adaptive,
}

impl Named for ObservationKind {
    const NAMES: &'static [&'static str] = &["blind", "adaptive"];

    fn by_name(name: &str) -> Result<Self> {
        match name {
            "blind" => Ok(ObservationKind::Blind),
            "adaptive" => Ok(ObservationKind::Adaptive),
            other => Err(Error::unknown("observation", other, Self::NAMES)),
        }
    }

    fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// The groups of values one frame of `kind` holds after the blind 18, in order.
fn additions(kind: EnvKind, observation: ObservationKind) -> &'static [&'static [&'static str]] {
    match (observation, kind) {
        (ObservationKind::Blind, _) => &[],
        // MMFAC does not fly under Torque: its estimates would stay at their initial value.
        (ObservationKind::Adaptive, EnvKind::Torque) => &[&RUDDER_ESTIMATE_NAMES],
        (ObservationKind::Adaptive, EnvKind::Residual) => &[&RUDDER_ESTIMATE_NAMES, &MMFAC_ESTIMATE_NAMES, &LAST_RESIDUAL_NAMES],
        (ObservationKind::Adaptive, EnvKind::GainTuning) => &[&RUDDER_ESTIMATE_NAMES, &MMFAC_ESTIMATE_NAMES, &LAST_GAINS_NAMES],
    }
}

/// The names of one frame's values, in order.
pub fn frame_names(kind: EnvKind, observation: ObservationKind) -> Vec<&'static str> {
    let mut names = OBS_NAMES.to_vec();
    additions(kind, observation).iter().for_each(|g| names.extend_from_slice(g));
    names
}

/// Values per frame.
pub fn frame_dim(kind: EnvKind, observation: ObservationKind) -> usize {
    OBS_DIM + additions(kind, observation).iter().map(|g| g.len()).sum::<usize>()
}

/// The names of a stacked observation of `history` frames, oldest first: the newest frame's
/// names as [`frame_names`], an older one's suffixed `@t-j` (`j` env steps ago).
pub fn observation_names(kind: EnvKind, observation: ObservationKind, history: usize) -> Vec<String> {
    let frame = frame_names(kind, observation);
    (0..history)
        .rev()
        .flat_map(|lag| {
            frame
                .iter()
                .map(move |n| if lag == 0 { n.to_string() } else { format!("{n}@t-{lag}") })
        })
        .collect()
}

/// `out[i] = v[i] * scale[i]` clipped to `[-OBS_CLIP, OBS_CLIP]`, NaN as 0, for as many values
/// as `out` holds.
#[inline(always)]
fn scale_and_clip<const N: usize>(mut v: [f64; N], scale: &[f64; N], out: &mut [f32]) {
    // Two loops, the first over a fixed length: the compiler vectorises it.
    for (x, scale) in v.iter_mut().zip(scale) {
        *x *= scale;
    }
    let clip = OBS_CLIP as f64;
    for (o, x) in out.iter_mut().zip(v) {
        *o = if x.is_nan() { 0.0 } else { x.clamp(-clip, clip) as f32 };
    }
}

impl Env {
    /// The factors of [`Env::write_frame`], from this episode's scenario and the config.
    pub(super) fn observation_scale(&self) -> [f64; MAX_FRAME_DIM] {
        let scenario = self.sim.scenario();
        let torque_limit = self.torque_limit.to_array();
        let mut scale = [0.0; MAX_FRAME_DIM];
        for c in 0..3 {
            scale[c] = 1.0 / ERROR_SCALE;
            scale[3 + c] = 1.0 / RATE_SCALE;
            scale[6 + c] = 1.0 / (scenario.dt * REFERENCE_RATE_SCALE);
            scale[11 + c] = 1.0 / torque_limit[c];
            scale[14 + c] = 1.0 / scenario.actuator.limit;
        }
        scale[9] = 1.0 / (scenario.plant.vehicle.span_max - 1.0);
        scale[10] = 1.0 / MORPH_RATE_SCALE;
        scale[17] = 1.0 / scenario.steps as f64;
        if self.config.observation == ObservationKind::Adaptive {
            // Each estimate relative to its start value: 1 after reset, below 1 where the
            // channel's effectiveness (rudder loop) or its rate response (MMFAC) has dropped.
            let gains = &self.config.gains;
            let rudder = gains.rudder.to_array();
            let mmfac = gains.mmfac.to_array();
            for c in 0..3 {
                scale[OBS_DIM + c] = 1.0 / rudder[c].phi_init;
                scale[OBS_DIM + 3 + c] = 1.0 / mmfac[c].phi_init;
            }
            // The last action is in [-1, 1] already.
            scale[OBS_DIM + 6..].fill(1.0);
        }
        scale
    }

    /// The blind frame's 18 values before scaling.
    #[inline(always)]
    fn blind_values(&self) -> [f64; OBS_DIM] {
        let sim = &self.sim;
        let scenario = sim.scenario();
        let k = sim.step_index();
        let m = sim.measurement();
        // Every triple, here and in the core, is in body-axis order (roll, yaw, pitch).
        let next = sim.reference_at(k + 1);
        let now = sim.reference_at(k);
        let (span, span_rate) = scenario.morphing.at(sim.time());
        let deflection = sim.deflection();
        let mut v = [0.0f64; OBS_DIM];
        for c in 0..3 {
            v[c] = next[c] - m.attitude[c];
            v[3 + c] = m.attitude_rate[c];
            v[6 + c] = next[c] - now[c];
            v[11 + c] = self.last_torque[c];
            v[14 + c] = deflection[c];
        }
        v[9] = span - 1.0;
        v[10] = span_rate;
        // The episode's own length, whatever time limit truncates it earlier.
        v[17] = scenario.steps.saturating_sub(k) as f64;
        v
    }

    /// Writes the current frame (see the docs of [`crate::env`]) into `out`, which must hold
    /// [`Env::frame_dim`] values.
    #[inline(always)]
    fn write_frame(&self, out: &mut [f32]) {
        if self.frame_dim == OBS_DIM {
            return self.write_blind_frame(out);
        }
        // One copy per frame length, so that each one's loops are unrolled.
        match out.len() {
            TORQUE_FRAME_DIM => self.write_adaptive_frame::<TORQUE_FRAME_DIM>(out),
            RESIDUAL_FRAME_DIM => self.write_adaptive_frame::<RESIDUAL_FRAME_DIM>(out),
            MAX_FRAME_DIM => self.write_adaptive_frame::<MAX_FRAME_DIM>(out),
            n => unreachable!("no frame holds {n} values"),
        }
    }

    /// [`Env::write_frame`] of an adaptive frame of `N` values.
    #[inline(never)]
    fn write_adaptive_frame<const N: usize>(&self, out: &mut [f32]) {
        let out: &mut [f32; N] = out.try_into().expect("a frame of N values");
        let sim = &self.sim;
        let mut v = [0.0f64; N];
        v[..OBS_DIM].copy_from_slice(&self.blind_values());
        v[OBS_DIM..OBS_DIM + 3].copy_from_slice(&sim.rudder_estimates());
        if N > TORQUE_FRAME_DIM {
            // The env's controller is MMFAC (`EnvConfig::controller`): its estimates exist.
            if let Some(phi) = sim.mmfac_estimates() {
                v[OBS_DIM + 3..OBS_DIM + 6].copy_from_slice(&phi);
            }
            v[OBS_DIM + 6..].copy_from_slice(&self.last_action[..N - OBS_DIM - 6]);
        }
        let scale: &[f64; N] = self.obs_scale[..N].try_into().expect("N scales");
        scale_and_clip(v, scale, out);
    }

    /// [`Env::write_frame`] of the blind frame on its own (v2's observation): fixed sizes, a
    /// function of its own, so that it costs what it did before the adaptive frame.
    #[inline(never)]
    fn write_blind_frame(&self, out: &mut [f32]) {
        // A fixed length lets the compiler unroll the loops (a loop over `out` cost 70 instructions).
        let out: &mut [f32; OBS_DIM] = out.try_into().expect("a blind frame holds OBS_DIM values");
        let mut v = self.blind_values();
        for (x, scale) in v.iter_mut().zip(&self.obs_scale) {
            *x *= scale;
        }
        let clip = OBS_CLIP as f64;
        for (o, x) in out.iter_mut().zip(v) {
            *o = if x.is_nan() { 0.0 } else { x.clamp(-clip, clip) as f32 };
        }
    }

    /// Values per frame: 18 (`blind`), more for `adaptive` (see the docs of [`crate::env`]).
    pub fn frame_dim(&self) -> usize {
        self.frame_dim
    }

    /// Values per observation: [`Env::frame_dim`] times [`EnvConfig::history`](super::EnvConfig::history).
    pub fn obs_dim(&self) -> usize {
        self.frame_dim * self.config.history
    }

    /// Writes the current observation (see the docs of [`crate::env`]) into `out`, which must hold
    /// [`Env::obs_dim`] values: the earlier frames, oldest first, then the current one.
    #[inline(always)]
    pub fn observe(&self, out: &mut [f32]) {
        assert_eq!(out.len(), self.obs_dim(), "observation buffer must hold obs_dim values");
        if self.frames.is_empty() && self.frame_dim == OBS_DIM {
            return self.write_blind_frame(out);
        }
        self.observe_more(out);
    }

    /// [`Env::observe`] of an adaptive frame or a history: apart, so that the blind path stays small.
    #[inline(never)]
    fn observe_more(&self, out: &mut [f32]) {
        if self.frames.is_empty() {
            return self.write_frame(out);
        }
        out.copy_from_slice(&self.frames);
    }

    /// The current observation.
    pub fn observation(&self) -> Vec<f32> {
        let mut obs = vec![0.0; self.obs_dim()];
        self.observe(&mut obs);
        obs
    }

    /// With a history: the current frame (after a step, or at reset) becomes the newest of the
    /// kept frames, the oldest dropping out; at reset it fills them all. Made once here, so that
    /// [`Env::observe`] only copies.
    #[inline(always)]
    pub(super) fn push_frame(&mut self, reset: bool) {
        if !self.frames.is_empty() {
            self.push_frame_into_history(reset);
        }
    }

    #[inline(never)]
    fn push_frame_into_history(&mut self, reset: bool) {
        let (n, d) = (self.frames.len(), self.frame_dim);
        let mut frame = [0.0f32; MAX_FRAME_DIM];
        self.write_frame(&mut frame[..d]);
        if reset {
            self.frames.chunks_exact_mut(d).for_each(|f| f.copy_from_slice(&frame[..d]));
        } else {
            self.frames.copy_within(d.., 0);
            self.frames[n - d..].copy_from_slice(&frame[..d]);
        }
    }
}
