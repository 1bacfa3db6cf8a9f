//! [`EnvConfig`]: everything that defines an environment, as a documented schema, and the
//! scenario and controllers of its episodes.

use super::observation::{MAX_HISTORY, ObservationKind};
use super::{EnvKind, RewardWeights};
use crate::conditions::Dispersion;
use crate::error::{Error, Result};
use crate::gains::GainSet;
use crate::randomize::Randomization;
use crate::scenario::{MAX_STEPS, Scenario, SensorBias, SensorNoise};
use crate::schema::{Configurable, Named, Valid};
use crate::sim::{Actuation, AttitudeLaw, ControllerConfig};
use crate::vehicle::VehicleScale;

/// Where each episode's scenario comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioKind {
    /// A fresh random scenario per episode, drawn from [`EnvConfig::randomization`].
    Random,
    /// The paper's Case 1 or 2 every episode (only the sensor-noise seed changes).
    Paper,
}

impl Named for ScenarioKind {
    const NAMES: &'static [&'static str] = &["random", "paper"];

    fn by_name(name: &str) -> Result<Self> {
        match name {
            "random" => Ok(ScenarioKind::Random),
            "paper" => Ok(ScenarioKind::Paper),
            other => Err(Error::unknown("scenario", other, Self::NAMES)),
        }
    }

    fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

crate::config_struct! {
    /// Everything that defines an environment. `Default`: a Torque env on random scenarios of 36 s
    /// (3600 control steps), the rudder loop, the paper's gains, no sensor noise or delay, the
    /// default reward weights.
    #[derive(Debug, Clone, PartialEq)]
    pub struct EnvConfig: "env config" {
        /// What the action means: `torque`, `gain_tuning` or `residual` (see the module docs).
        kind: EnvKind = EnvKind::Torque; ""; Valid::Any,
        /// Where each episode's scenario comes from: `random` (a fresh one per episode, drawn
        /// from `randomization`) or `paper` (the paper's Section 4 scenario, case `case`).
        scenario: ScenarioKind = ScenarioKind::Random; ""; Valid::Any,
        /// The paper's case with `scenario="paper"`: 1 (no disturbance) or 2 (eq. 43's
        /// disturbance); None means 1. Refused with `scenario="random"`.
        case: Option<u32> = None; ""; Valid::closed(1.0, 2.0),
        /// The ranges random scenarios are drawn from; refused with `scenario="paper"` unless
        /// left at the defaults.
        randomization: Randomization = Randomization::default(); ""; Valid::Any,
        /// The episode's own length in env steps: its scenario's duration and the denominator
        /// of the `time_left` observation. A GainTuning env step is `decision_interval` control
        /// steps, every other env step one. None: 36 s, the paper's length (3600 control steps).
        episode_steps: Option<usize> = None; "env steps"; Valid::closed(1.0, MAX_STEPS as f64),
        /// Gymnasium's `max_episode_steps`: truncate after this many env steps without changing
        /// the episode's own length (what Gymnasium's `TimeLimit` wrapper does). None: no
        /// limit beyond the episode's length.
        max_episode_steps: Option<usize> = None; "env steps"; Valid::closed(1.0, MAX_STEPS as f64),
        /// Control steps per GainTuning action (ignored by the other kinds). The last action of
        /// an episode may run fewer.
        decision_interval: usize = 10; "control steps"; Valid::closed(1.0, MAX_STEPS as f64),
        /// What an observation frame holds: `blind` (the 18 values of the v2 envs) or `adaptive`
        /// (those, the controllers' online estimates and the env's last action; see the module docs).
        observation: ObservationKind = ObservationKind::Blind; ""; Valid::Any,
        /// Frames per observation: the last `history` env steps' frames, oldest first (at reset
        /// the first frame repeated).
        history: usize = 1; "frames"; Valid::closed(1.0, MAX_HISTORY as f64),
        /// How torque commands become moments: `mfac` (the paper's rudder MFAC loop) or
        /// `ideal` (the command acts directly as a moment; the rudders stay at 0).
        actuator: Actuation = Actuation::RudderMfac; ""; Valid::Any,
        /// Standard deviation of the Gaussian noise on each measured Euler angle.
        sensor_angle_std: f64 = 0.0; "rad"; Valid::at_least(0.0),
        /// Standard deviation of the Gaussian noise on each measured body rate.
        sensor_rate_std: f64 = 0.0; "rad/s"; Valid::at_least(0.0),
        /// Measurement delay: the controllers and the agent see the state of this many control
        /// steps ago.
        delay_steps: usize = 0; "control steps"; Valid::closed(0.0, crate::scenario::MAX_DELAY_STEPS as f64),
        /// Input delay: the torque command (the agent's, or MMFAC's) reaches the rudder loop this
        /// many control steps after it is issued; the observation shows it as issued.
        input_delay_steps: usize = 0; "control steps"; Valid::closed(0.0, crate::scenario::MAX_DELAY_STEPS as f64),
        /// A constant bias on each measured Euler angle.
        sensor_bias: SensorBias = SensorBias::default(); ""; Valid::Any,
        /// Multiplicative uncertainty on the vehicle, applied to the nominal vehicle at every
        /// episode (1: nominal; see `morphenv.vehicle.PARAMETERS`).
        vehicle_scale: VehicleScale = VehicleScale::default(); ""; Valid::Any,
        /// The reward's weights.
        reward_weights: RewardWeights = RewardWeights::default(); ""; Valid::Any,
        /// Residual's torque at action 1.
        residual_limit: f64 = 50.0; "N m"; Valid::positive(),
        /// The controllers' gains: MMFAC's are the base of GainTuning's action 0 and fly under
        /// Residual; the rudder loop's realise every torque command.
        gains: GainSet = GainSet::paper(); ""; Valid::Any,
        /// Hidden conditions (vehicle scales, delays, sensor noise and bias, faults) drawn at every
        /// reset from the episode's noise seed, as `simulate` draws them: a named dispersion, a
        /// spec table or, from Python, a JSON or TOML file (see `docs/conditions.md`); `none`
        /// draws nothing. In the reset's `info`, never in the observation.
        dispersion: Dispersion = Dispersion::none(); ""; Valid::Any,
    }
}

impl EnvConfig {
    /// Checks the rules between fields (each field's own range is checked when it is set).
    pub fn validate(&self) -> Result<()> {
        // A config built in Rust, not through `set`, may hold anything: every field through its
        // schema check, on one probe.
        let mut probe = Self::default();
        for f in Self::FIELDS {
            probe.set(f.name, &self.get(f.name)?)?;
        }
        match self.scenario {
            ScenarioKind::Random => {
                if self.case.is_some() {
                    return Err(Error::invalid_value("case", "applies only to scenario=\"paper\""));
                }
                self.randomization.validate().map_err(|e| e.within("randomization"))?;
            }
            ScenarioKind::Paper => {
                if self.randomization != Randomization::default() {
                    return Err(Error::invalid_value("randomization", "applies only to scenario=\"random\""));
                }
            }
        }
        self.gains.validate().map_err(|e| e.within("gains"))?;
        self.reward_weights.validate()?;
        let steps = self.episode_control_steps()?;
        self.dispersion
            .check_duration(steps as f64 * crate::scenario::PAPER_DT)
            .map_err(|e| e.within("dispersion"))?;
        // Noise, delay and the length are checked again by the scenario they go into.
        self.apply(Scenario::default()).validate()
    }

    /// Control steps per episode, from [`EnvConfig::episode_steps`]; refused when above
    /// [`MAX_STEPS`] (an episode is one run).
    pub fn episode_control_steps(&self) -> Result<usize> {
        let per_env_step = self.control_steps_per_env_step();
        let steps = match self.episode_steps {
            None => crate::scenario::PAPER_STEPS,
            Some(n) => n.saturating_mul(per_env_step),
        };
        if steps > MAX_STEPS {
            return Err(Error::invalid(
                "episode_steps",
                self.episode_steps.unwrap_or(0),
                format!(
                    "[1, {}]: at most {MAX_STEPS} control steps of {per_env_step} per env step",
                    MAX_STEPS / per_env_step
                ),
            ));
        }
        Ok(steps)
    }

    /// Control steps one env step runs: `decision_interval` for GainTuning, 1 otherwise.
    pub fn control_steps_per_env_step(&self) -> usize {
        match self.kind {
            EnvKind::GainTuning => self.decision_interval,
            _ => 1,
        }
    }

    /// Env steps in an episode that runs to its end (the last GainTuning step may be short).
    pub fn env_steps_per_episode(&self) -> usize {
        let control = self.episode_control_steps().expect("validated");
        let limit = control.div_ceil(self.control_steps_per_env_step());
        self.max_episode_steps.map_or(limit, |m| m.min(limit))
    }

    /// `base` with this config's episode length, sensor noise and delay.
    pub(super) fn apply(&self, base: Scenario) -> Scenario {
        Scenario {
            steps: self.episode_control_steps().unwrap_or(crate::scenario::PAPER_STEPS),
            sensor_noise: SensorNoise {
                angle_std: self.sensor_angle_std,
                rate_std: self.sensor_rate_std,
                angle_bias: self.sensor_bias.to_array(),
            },
            delay_steps: self.delay_steps,
            input_delay_steps: self.input_delay_steps,
            plant: crate::dynamics::Plant {
                vehicle: self.vehicle_scale.apply(&base.plant.vehicle),
                ..base.plant.clone()
            },
            ..base
        }
    }

    /// The controllers of its episodes: MMFAC, with this config's actuation and gains.
    pub(super) fn controller(&self) -> ControllerConfig {
        ControllerConfig {
            actuation: self.actuator,
            gains: self.gains,
            ..ControllerConfig::paper(AttitudeLaw::Mmfac)
        }
    }
}
