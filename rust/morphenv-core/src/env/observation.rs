//! The observation (see [`crate::env`]): 18 values, each scaled to order 1 and clipped: the
//! measured attitude against the reference, the morphing, the last commands and the time left.

use super::Env;

/// Number of observation values.
pub const OBS_DIM: usize = 18;
/// Every observation value is clipped to `[-OBS_CLIP, OBS_CLIP]`.
pub const OBS_CLIP: f32 = 10.0;
/// Observation values by index; see the docs of [`crate::env`].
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

impl Env {
    /// The factors of [`Env::observe`], from this episode's scenario and the config.
    pub(super) fn observation_scale(&self) -> [f64; OBS_DIM] {
        let scenario = self.sim.scenario();
        let torque_limit = self.torque_limit.to_array();
        let mut scale = [0.0; OBS_DIM];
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
        scale
    }

    /// Writes the current observation (see the docs of [`crate::env`]) into `out`, which must hold
    /// [`OBS_DIM`] values.
    pub fn observe(&self, out: &mut [f32]) {
        assert_eq!(out.len(), OBS_DIM, "observation buffer must hold OBS_DIM values");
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
        for (x, scale) in v.iter_mut().zip(&self.obs_scale) {
            *x *= scale;
        }
        let clip = OBS_CLIP as f64;
        for (o, x) in out.iter_mut().zip(v) {
            *o = if x.is_nan() { 0.0 } else { x.clamp(-clip, clip) as f32 };
        }
    }

    /// The current observation.
    pub fn observation(&self) -> [f32; OBS_DIM] {
        let mut obs = [0.0; OBS_DIM];
        self.observe(&mut obs);
        obs
    }
}
