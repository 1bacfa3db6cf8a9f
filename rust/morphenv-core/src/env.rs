//! Reinforcement-learning environments over the closed loop of [`crate::sim`]: the Rust side of
//! `morphenv/Torque-v2`, `morphenv/GainTuning-v2` and `morphenv/Residual-v2`.
//!
//! An [`Env`] owns one [`Simulation`] and follows the Gymnasium protocol: [`Env::reset`] starts an
//! episode and returns its first observation, [`Env::step`] applies an action and reports the
//! reward and the end flags, [`Env::observe`] writes the current observation.
//!
//! # Kinds and actions
//! Every action value lives in `[-1, 1]`; finite values outside are clipped to it (not refused).
//! A NaN or infinite value, or an action of the wrong length, is refused with an error and changes
//! nothing.
//!
//! | kind | `act_dim` | action | one `step` |
//! |---|---|---|---|
//! | [`EnvKind::Torque`] | 3 | torque commands in body-axis order `(roll x, yaw y, pitch z)`, times the torque limit (MMFAC's `u_max`, 200 N m) | 1 control step |
//! | [`EnvKind::Residual`] | 3 | torque added to MMFAC's command, same order, times [`EnvConfig::residual_limit`]; the sum is clipped to the torque limit | 1 control step |
//! | [`EnvKind::GainTuning`] | 15 | per channel, in the order roll, yaw, pitch: `[rho1, rho2, lam, eta, mu]`, log-scaled around the base gains [`EnvConfig::gains`] ([`GAIN_TUNING_SPANS`]) | [`EnvConfig::decision_interval`] control steps of MMFAC with those gains |
//!
//! With [`Actuation::RudderMfac`] (the default) the torque command goes through the paper's rudder
//! MFAC loop; with [`Actuation::Ideal`] it acts directly as a moment and the rudders stay at 0.
//!
//! # Observation
//! `OBS_DIM = 18` values, `f32`, each clipped to `[-OBS_CLIP, OBS_CLIP] = [-10, 10]` (finite
//! bounds for a Box space). Triplets are in body-axis order roll, yaw, pitch (x, y, z). `k` is the index of the
//! next control step (the one the action will drive); measured values carry the sensor noise and
//! delay of the scenario, exactly what the controllers see.
//!
//! | index | name ([`OBS_NAMES`]) | value | scale |
//! |---|---|---|---|
//! | 0-2 | `error_*` | next reference minus measured angle: `ref(k+1) - x1(k)` | / 0.1 rad |
//! | 3-5 | `rate_*` | measured Euler-angle rates `x2(k)` | / 0.5 rad/s |
//! | 6-8 | `ref_rate_*` | reference rate `(ref(k+1) - ref(k)) / T`: 0 for the piecewise constant references, except for one step (usually clipped) when the reference steps | / 0.1 rad/s |
//! | 9 | `morph` | morphing fraction `(xi(t_k) - 1) / (span_max - 1)` (0 = State I, 1 = State II) | 1 |
//! | 10 | `morph_rate` | `d xi / dt` at `t_k` | / (0.5 / 3 s) |
//! | 11-13 | `torque_*` | torque command of the last control step (0 after reset) | / torque limit |
//! | 14-16 | `deflection_*` | rudder deflections of the last control step | / rudder limit |
//! | 17 | `time_left` | fraction of the episode's own control steps left ([`EnvConfig::episode_steps`]), 1 at reset, 0 at its end | 1 |
//!
//! The observation is never NaN: the simulation never commits a diverged state (after a
//! divergence the observation is that of the last valid state), and the conversion maps a NaN to 0
//! as a last line of defence.
//!
//! # Reward
//! The reward is for learning; the paper's indices stay exact, apart from it, in
//! [`Env::indices`] (and the `info` of the Python envs). Every control step `i` that does not
//! crash earns
//!
//! `r_i = 1 - w_t (1 - exp(-E_i / s_t)) - w_e (1 - exp(-D_i / s_e))`
//!
//! with `E_i` the summed absolute attitude error (rad, the term of the paper's ATAE before its
//! time weighting) and `D_i` the summed absolute deflection (rad, TEC's term); the weights
//! `w_t + w_e <= 1` and scales are [`RewardWeights`]. So `r_i` is in `[0, 1]`: 1 for perfect
//! tracking at no effort, linear in the errors while they are small against the scales, and
//! saturating (never below 0) however far the vehicle strays, so one bad step cannot dwarf the
//! rest of an episode. An env step's reward is the mean of its control steps' (a GainTuning
//! step runs `decision_interval` of them).
//!
//! A step in which the run diverges earns `-crash` (in `(0, 1]`) instead, whatever else happened
//! in it. As every step that does not crash earns at least 0, crashing from any state is worse
//! than every way of flying on from it: a crash never pays, and the per-step reward stays in
//! `[-1, 1]`.
//!
//! # Episodes
//! - terminated: the run diverged ([`Termination`], reason via [`Termination::as_str`]);
//! - truncated: the episode's [`EnvConfig::episode_steps`] are done, or [`EnvConfig::max_episode_steps`]
//!   env steps (and it did not diverge on the last one);
//! - after either, `step` is refused until `reset`.
//!
//! Seeding: each `Env` has its own episode stream ([`StableRng`]), seeded 0 at construction.
//! `reset(Some(s))` reseeds it with `s`, `reset(None)` continues it. Every episode takes one `u64`
//! from the stream (the episode seed, [`Env::episode_seed`]), which determines the episode's
//! random scenario and its sensor-noise seed, so a sequence of resets after one seeded reset is
//! reproducible bit for bit.

use crate::channel::{Channel, PerChannel};
use crate::error::{Error, Result};
use crate::gains::{GainSet, MmfacGains};
use crate::indices::Indices;
use crate::randomize::{Randomization, draw_episode, random_scenario};
use crate::rng::StableRng;
use crate::scenario::{MAX_STEPS, Scenario, SensorBias, SensorNoise, Termination};
use crate::schema::{Configurable, Named, Valid};
use crate::sim::{Actuation, AttitudeLaw, ControllerConfig, Simulation, TorqueInput};
use crate::vehicle::VehicleScale;

/// Number of observation values.
pub const OBS_DIM: usize = 18;
/// Every observation value is clipped to `[-OBS_CLIP, OBS_CLIP]`.
pub const OBS_CLIP: f32 = 10.0;
/// Observation values by index; see the module docs.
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

/// Which environment: what the action means (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnvKind {
    /// The action is the torque command.
    Torque,
    /// The action sets MMFAC's gains every `decision_interval` control steps.
    GainTuning,
    /// The action is a torque added to MMFAC's command (residual RL).
    Residual,
}

impl EnvKind {
    /// The spellings [`EnvKind::by_name`] accepts (the `kind` of an env config).
    pub const NAMES: [&'static str; 3] = ["torque", "gain_tuning", "residual"];

    /// The kind named `torque`, `gain_tuning` or `residual`; any other name is refused, listing those.
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "torque" => Ok(EnvKind::Torque),
            "gain_tuning" => Ok(EnvKind::GainTuning),
            "residual" => Ok(EnvKind::Residual),
            other => Err(Error::unknown("kind", other, &Self::NAMES)),
        }
    }

    /// The kind's name, as [`EnvKind::by_name`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            EnvKind::Torque => "torque",
            EnvKind::GainTuning => "gain_tuning",
            EnvKind::Residual => "residual",
        }
    }

    /// Number of action values.
    pub fn act_dim(self) -> usize {
        self.action_names().len()
    }

    /// Action values by index.
    pub fn action_names(self) -> &'static [&'static str] {
        match self {
            EnvKind::Torque => &["torque_roll", "torque_yaw", "torque_pitch"],
            EnvKind::Residual => &["residual_roll", "residual_yaw", "residual_pitch"],
            EnvKind::GainTuning => &[
                "roll_rho1",
                "roll_rho2",
                "roll_lam",
                "roll_eta",
                "roll_mu",
                "yaw_rho1",
                "yaw_rho2",
                "yaw_lam",
                "yaw_eta",
                "yaw_mu",
                "pitch_rho1",
                "pitch_rho2",
                "pitch_lam",
                "pitch_eta",
                "pitch_mu",
            ],
        }
    }
}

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

impl Named for EnvKind {
    const NAMES: &'static [&'static str] = &EnvKind::NAMES;

    fn by_name(name: &str) -> Result<Self> {
        EnvKind::by_name(name)
    }

    fn name(self) -> &'static str {
        EnvKind::name(self)
    }
}

crate::config_struct! {
    /// The reward's weights and scales (see the module docs). The weights must sum to at most 1
    /// ([`RewardWeights::validate`]), so that a step that does not crash never earns less than 0.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RewardWeights: "reward_weights" {
        /// `w_t`: weight of the tracking cost. With `w_e` it sets the trade-off between error and
        /// effort: 0.35 and 0.65 is where the best fixed gains keep TEC within the paper's +5 %
        /// (a CMA-ES over GainTuning's constant action around `tuned-mmfac-v0`, scored on
        /// `val-v0`: `w_e` 0.5 gave TEC +8.6 %, 0.7 gave +2.5 %, ATAE -37 % and -31 %).
        tracking: f64 = 0.35; "1"; Valid::closed(0.0, 1.0),
        /// `s_t`: summed absolute attitude error at which the tracking cost reaches `1 - 1/e` of
        /// its weight; below ~0.03 rad the cost is within 15 % of linear (ATAE's shape).
        tracking_scale: f64 = 0.1; "rad"; Valid::positive(),
        /// `w_e`: weight of the effort (deflection) cost.
        effort: f64 = 0.65; "1"; Valid::closed(0.0, 1.0),
        /// `s_e`: summed absolute deflection at which the effort cost reaches `1 - 1/e` of its
        /// weight (the three rudders' limits sum to 1.57 rad).
        effort_scale: f64 = 1.0; "rad"; Valid::positive(),
        /// The reward of a step in which the run diverges is `-crash`: below the 0 that every
        /// other step earns at least, so crashing never pays.
        crash: f64 = 1.0; "1"; Valid::left_open(0.0, 1.0),
    }
}

impl RewardWeights {
    /// Checks the rule between fields: `tracking + effort <= 1`.
    pub fn validate(&self) -> Result<()> {
        let sum = self.tracking + self.effort;
        if sum > 1.0 {
            return Err(Error::invalid(
                "reward_weights",
                format!("tracking + effort = {} + {} = {sum}", self.tracking, self.effort),
                "tracking + effort <= 1, so that no step that does not crash earns less than 0",
            ));
        }
        Ok(())
    }

    /// The reward of a control step that does not crash: summed absolute attitude error
    /// `abs_error` and summed absolute deflection `abs_deflection`, rad.
    #[inline]
    pub fn step_reward(&self, abs_error: f64, abs_deflection: f64) -> f64 {
        let tracking = -(-abs_error / self.tracking_scale).exp_m1();
        let effort = -(-abs_deflection / self.effort_scale).exp_m1();
        1.0 - self.tracking * tracking - self.effort * effort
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
        self.episode_control_steps()?;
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
    fn apply(&self, base: Scenario) -> Scenario {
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

    fn controller(&self) -> ControllerConfig {
        ControllerConfig {
            actuation: self.actuator,
            gains: self.gains,
            ..ControllerConfig::paper(AttitudeLaw::Mmfac)
        }
    }
}

/// What one [`Env::step`] reports (the observation is read with [`Env::observe`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// This step's reward (see the module docs), including the divergence penalty on the step that diverged.
    pub reward: f64,
    /// The run diverged: `termination` says why.
    pub terminated: bool,
    /// The episode reached `episode_steps` control steps.
    pub truncated: bool,
    /// [`Termination::None`] unless `terminated`.
    pub termination: Termination,
}

/// GainTuning's action, per channel: which MMFAC gain each value moves and over what factor.
/// Value `a` in `[-1, 1]` sets the gain to `base * span^a`, log-scaled around the base gains
/// [`EnvConfig::gains`] (the paper's, or a gains file's, so that an agent can learn a schedule
/// around the best fixed gains), and then into the gain's valid range (`rho1`, `rho2` and `eta`
/// at most 1). The spans cover what the tuners find from the paper's gains (`tuned-mmfac-v0`:
/// `rho2` 0.11 from 0.9, `mu` 16 and 0.02 from 1, roll `lam` 2e-11 from 1e-8):
///
/// | value | gain | span | range at the paper's gains (roll, yaw, pitch) |
/// |---|---|---|---|
/// | 0 | `rho1` | 10 | 8e-4-0.08, 1e-3-0.1, 1e-3-0.1 |
/// | 1 | `rho2` | 10 | 0.09-1, 0.09-1, 0.08-1 |
/// | 2 | `lam` | 1000 | 1e-11-1e-5, 1.2e-13-1.2e-7, 8e-14-8e-8 |
/// | 3 | `eta` | 10 | 0.005-0.5, 0.005-0.5, 0.001-0.1 |
/// | 4 | `mu` | 100 | 0.01-100 on every channel |
pub const GAIN_TUNING_SPANS: [(&str, f64); 5] = [("rho1", 10.0), ("rho2", 10.0), ("lam", 1000.0), ("eta", 10.0), ("mu", 100.0)];

/// MMFAC gains for one GainTuning action (one channel's values, in the order of
/// [`GAIN_TUNING_SPANS`], each clipped to `[-1, 1]`) around `base`. `a = 0` gives exactly
/// `base`; the other gains are kept.
pub fn gain_tuning_gains(base: &MmfacGains, a: [f64; 5]) -> MmfacGains {
    let [rho1, rho2, lam, eta, mu] = std::array::from_fn(|i| {
        let (_, span) = GAIN_TUNING_SPANS[i];
        span.powf(a[i].clamp(-1.0, 1.0))
    });
    MmfacGains {
        rho1: (base.rho1 * rho1).min(1.0),
        rho2: (base.rho2 * rho2).min(1.0),
        lam: base.lam * lam,
        eta: (base.eta * eta).min(1.0),
        mu: base.mu * mu,
        ..*base
    }
}

/// One environment; see the module docs.
pub struct Env {
    config: EnvConfig,
    sim: Simulation,
    /// The episode stream.
    stream: StableRng,
    /// The episode stream as it was just before the current episode was drawn from it.
    episode_stream: StableRng,
    episode_seed: u64,
    /// The attitude controller's torque limit per channel, N m.
    torque_limit: PerChannel<f64>,
    /// Env steps done in the current episode (for [`EnvConfig::max_episode_steps`]).
    env_steps: usize,
    /// Torque command of the last control step, axis order, N m.
    last_torque: [f64; 3],
    episode_return: f64,
    /// No step is allowed: before the first reset, or the episode ended.
    needs_reset: bool,
    /// What each raw observation is multiplied by (see [`Env::observe`]): constant over an
    /// episode, so the observation costs no division.
    obs_scale: [f64; OBS_DIM],
}

impl Env {
    /// A new environment, its episode stream seeded 0. Call [`Env::reset`] before stepping.
    pub fn new(config: EnvConfig) -> Result<Self> {
        Self::with_stream_seed(config, 0)
    }

    /// A new environment whose episode stream is seeded `seed`: its first `reset(None)` is then
    /// `reset(Some(seed))`. Call [`Env::reset`] before stepping.
    pub fn with_stream_seed(config: EnvConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let controller = config.controller();
        let torque_limit = controller.torque_limit;
        let stream = StableRng::seed_from_u64(seed);
        // The episode the first `reset(None)` will draw, built from a copy of the stream.
        let (episode_seed, noise_seed, scenario) = Self::draw_episode(&config, &mut stream.clone());
        let sim = Simulation::new(scenario, controller, noise_seed)?;
        let mut env = Env {
            config,
            sim,
            episode_stream: stream.clone(),
            stream,
            episode_seed,
            torque_limit,
            env_steps: 0,
            last_torque: [0.0; 3],
            episode_return: 0.0,
            needs_reset: true,
            obs_scale: [0.0; OBS_DIM],
        };
        env.obs_scale = env.observation_scale();
        Ok(env)
    }

    /// The factors of [`Env::observe`], from this episode's scenario and the config.
    fn observation_scale(&self) -> [f64; OBS_DIM] {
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

    /// Takes the next episode seed from `stream`: `(episode seed, noise seed, scenario)`.
    fn draw_episode(config: &EnvConfig, stream: &mut StableRng) -> (u64, u64, Scenario) {
        let episode = draw_episode(stream, |g| match config.scenario {
            ScenarioKind::Random => random_scenario(&config.randomization, config.episode_control_steps()?, g),
            ScenarioKind::Paper => Scenario::paper(config.case.unwrap_or(1)),
        })
        .expect("validated in Env::new");
        (episode.episode_seed, episode.noise_seed, config.apply(episode.scenario))
    }

    /// Starts an episode and returns its first observation. `Some(seed)` reseeds the episode
    /// stream first; `None` continues it.
    pub fn reset(&mut self, seed: Option<u64>) -> [f32; OBS_DIM] {
        if let Some(s) = seed {
            self.stream = StableRng::seed_from_u64(s);
        }
        self.episode_stream = self.stream.clone();
        let (episode_seed, noise_seed, scenario) = Self::draw_episode(&self.config, &mut self.stream);
        self.episode_seed = episode_seed;
        match self.config.scenario {
            // Same scenario every episode: only the controllers, the state and the noise restart.
            ScenarioKind::Paper => self.sim.reset(noise_seed),
            ScenarioKind::Random => {
                self.sim = Simulation::new(scenario, self.config.controller(), noise_seed).expect("scenario and config validated");
                self.obs_scale = self.observation_scale();
            }
        }
        self.last_torque = [0.0; 3];
        self.env_steps = 0;
        self.episode_return = 0.0;
        self.needs_reset = false;
        let mut obs = [0.0; OBS_DIM];
        self.observe(&mut obs);
        obs
    }

    /// The episode stream's state just before the current episode was drawn: with
    /// [`Env::reset_from_stream_state`] it restarts this very episode, and the stream continues
    /// from there exactly as it did (how a pickled env is rebuilt).
    pub fn episode_stream_state(&self) -> [u64; 4] {
        self.episode_stream.state()
    }

    /// Sets the episode stream to `state` (from [`Env::episode_stream_state`]) and resets.
    pub fn reset_from_stream_state(&mut self, state: [u64; 4]) -> [f32; OBS_DIM] {
        self.stream = StableRng::from_state(state);
        self.reset(None)
    }

    /// Checks an action: length and finiteness. Out-of-range finite values are accepted (clipped later).
    pub fn check_action(&self, action: &[f64]) -> Result<()> {
        check_action(self.config.kind, action, "action")
    }

    /// Applies `action` (see the module docs) and advances the episode. Refused, with nothing
    /// changed, when the action has the wrong length or a non-finite value, or when the episode
    /// has not started or has ended (call [`Env::reset`]).
    pub fn step(&mut self, action: &[f64]) -> Result<StepResult> {
        if self.needs_reset {
            return Err(Error::state("step", "the episode has ended or not started: call reset first"));
        }
        self.check_action(action)?;
        let a = |i: usize| action[i].clamp(-1.0, 1.0);
        let reward = match self.config.kind {
            EnvKind::Torque => {
                let limit = self.torque_limit.to_array();
                let u = [0, 1, 2].map(|c| a(c) * limit[c]);
                self.control_step(TorqueInput::Direct(u))
            }
            EnvKind::Residual => {
                let r = [0, 1, 2].map(|c| a(c) * self.config.residual_limit);
                self.control_step(TorqueInput::Residual(r))
            }
            EnvKind::GainTuning => {
                // Always scaled from the base gains, so actions never compound.
                let mut gains = *self.sim.base_gains();
                let per_channel = GAIN_TUNING_SPANS.len();
                for (i, c) in Channel::ALL.into_iter().enumerate() {
                    gains.mmfac[c] = gain_tuning_gains(&gains.mmfac[c], std::array::from_fn(|j| a(per_channel * i + j)));
                }
                self.sim.set_gains(gains)?;
                let mut sum = 0.0;
                let mut steps = 0;
                for _ in 0..self.config.decision_interval {
                    sum += self.control_step(TorqueInput::Controller);
                    steps += 1;
                    if self.sim.is_done() {
                        break;
                    }
                }
                sum / steps as f64
            }
        };
        self.env_steps += 1;
        let termination = self.sim.termination();
        let terminated = termination.is_failure();
        let truncated = !terminated && self.steps_left() == 0;
        // A crash earns -crash whatever else happened in the step (module docs: never pays).
        let reward = if terminated { -self.config.reward_weights.crash } else { reward };
        self.needs_reset = terminated || truncated;
        self.episode_return += reward;
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            termination,
        })
    }

    /// One control step; returns its reward as a step that does not crash (the caller
    /// replaces it when the run diverged).
    fn control_step(&mut self, input: TorqueInput) -> f64 {
        let row = self.sim.step(input).expect("running and the input is finite");
        self.last_torque = row.torque_command;
        let (_, weighted_abs_error, abs_deflection) = row.contributions;
        // The index's time weight is the step's number, which `step` has just counted.
        let abs_error = weighted_abs_error / self.sim.step_index() as f64;
        self.config.reward_weights.step_reward(abs_error, abs_deflection)
    }

    /// Control steps left before the episode is truncated: at the end of its scenario, or
    /// earlier at [`EnvConfig::max_episode_steps`].
    pub fn steps_left(&self) -> usize {
        let own_end = self.sim.scenario().steps;
        let end = match self.config.max_episode_steps {
            None => own_end,
            Some(m) => {
                // The time limit counts env steps; a GainTuning step runs up to its interval.
                let per_step = self.config.control_steps_per_env_step();
                let limit_left = m.saturating_sub(self.env_steps);
                own_end.min(self.sim.step_index().saturating_add(limit_left.saturating_mul(per_step)))
            }
        };
        end.saturating_sub(self.sim.step_index())
    }

    /// Writes the current observation (see the module docs) into `out`, which must hold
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

    /// The config the env was built from.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// What the action means.
    pub fn kind(&self) -> EnvKind {
        self.config.kind
    }

    /// Action values per step: 3, or 15 for [`EnvKind::GainTuning`].
    pub fn act_dim(&self) -> usize {
        self.config.kind.act_dim()
    }

    /// The simulation of the current episode (scenario, state, controllers).
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The seed of the current episode, taken from the episode stream at its reset.
    pub fn episode_seed(&self) -> u64 {
        self.episode_seed
    }

    /// The paper's indices over the control steps of the current episode so far.
    pub fn indices(&self) -> Indices {
        self.sim.indices()
    }

    /// Time of the next control step, s.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Control steps done in the current episode.
    pub fn step_index(&self) -> usize {
        self.sim.step_index()
    }

    /// Sum of the rewards of the current episode so far.
    pub fn episode_return(&self) -> f64 {
        self.episode_return
    }

    /// The torque command of the last control step, axis order, N m (zeros right after reset):
    /// for rendering. (The env keeps no more of the step's row: copying it cost a tenth of a step.)
    pub fn last_torque(&self) -> [f64; 3] {
        self.last_torque
    }

    /// Torque limit per channel, N m.
    pub fn torque_limit(&self) -> PerChannel<f64> {
        self.torque_limit
    }

    /// True when `step` is refused until `reset`: before the first reset, or the episode ended.
    pub fn needs_reset(&self) -> bool {
        self.needs_reset
    }
}

/// Length and finiteness of one action of `kind`; `name` prefixes the errors.
pub(crate) fn check_action(kind: EnvKind, action: &[f64], name: &str) -> Result<()> {
    let n = kind.act_dim();
    if action.len() != n {
        return Err(Error::invalid_value(
            name,
            format!("must hold {n} values for the {} env, got {}", kind.name(), action.len()),
        ));
    }
    for (i, v) in action.iter().enumerate() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                name: format!("{name}[{i}]"),
                value: *v,
            });
        }
    }
    Ok(())
}
