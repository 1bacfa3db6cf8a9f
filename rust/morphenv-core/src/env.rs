//! Reinforcement-learning environments over the closed loop of [`crate::sim`]: the Rust side of
//! `morphenv/Torque-v0`, `morphenv/GainTuning-v0` and `morphenv/Residual-v0`.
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
//! | [`EnvKind::GainTuning`] | 12 | per channel, in the order pitch, yaw, roll: `[rho1, rho2, log10 lambda, eta]` around the paper's gains ([`gain_tuning_params`]) | [`EnvConfig::decision_interval`] control steps of MMFAC with those gains |
//!
//! With [`Actuation::RudderMfac`] (the default) the torque command goes through the paper's rudder
//! MFAC loop; with [`Actuation::Ideal`] it acts directly as a moment and the rudders stay at 0.
//!
//! # Observation
//! `OBS_DIM = 18` values, `f32`, each clipped to `[-OBS_CLIP, OBS_CLIP] = [-10, 10]` (finite
//! bounds for a Box space). Triplets are in channel order pitch, yaw, roll. `k` is the index of the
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
//! | 17 | `time_left` | fraction of the episode's control steps left, 1 at reset, 0 at the end | 1 |
//!
//! The observation is never NaN: the simulation never commits a diverged state (after a
//! divergence the observation is that of the last valid state), and the conversion maps a NaN to 0
//! as a last line of defence.
//!
//! # Reward
//! Per control step `i`: `r_i = -(w_ase e_i + w_tec d_i)` with `e_i` the squared attitude error
//! (rad^2) and `d_i` the summed absolute deflection (rad) of that step, exactly the terms of the
//! paper's indices ([`crate::indices`]). So, for an episode of `N` control steps that does not
//! diverge, the return is `-(w_ase N ASE + w_tec N TEC)`. GainTuning sums `r_i` over its inner steps.
//!
//! A divergence additionally costs `w_div` per control step left in the episode (reported in the
//! reward of the step that diverged), so that ending an episode early never pays better than
//! flying on at a per-step cost of `w_div`; without it, a negative per-step reward would teach
//! agents to crash. Set `w_div = 0` for the bare index mapping.
//!
//! # Episodes
//! - terminated: the run diverged ([`Termination`], reason via [`Termination::as_str`]);
//! - truncated: `episode_steps` control steps are done (and it did not diverge on the last one);
//! - after either, `step` is refused until `reset`.
//!
//! Seeding: each `Env` has its own episode stream ([`StableRng`]), seeded 0 at construction.
//! `reset(Some(s))` reseeds it with `s`, `reset(None)` continues it. Every episode takes one `u64`
//! from the stream (the episode seed, [`Env::episode_seed`]), which determines the episode's
//! random scenario and its sensor-noise seed, so a sequence of resets after one seeded reset is
//! reproducible bit for bit.

use crate::control::{Channel, MmfacParams};
use crate::error::{Error, Result};
use crate::indices::Indices;
use crate::randomize::{Randomization, random_scenario};
use crate::rng::StableRng;
use crate::scenario::{Scenario, SensorNoise, Termination};
use crate::sim::{Actuation, AttitudeLaw, ControllerConfig, Simulation, TorqueInput};

/// Number of observation values.
pub const OBS_DIM: usize = 18;
/// Every observation value is clipped to `[-OBS_CLIP, OBS_CLIP]`.
pub const OBS_CLIP: f32 = 10.0;
/// Observation values by index; see the module docs.
pub const OBS_NAMES: [&str; OBS_DIM] = [
    "error_pitch",
    "error_yaw",
    "error_roll",
    "rate_pitch",
    "rate_yaw",
    "rate_roll",
    "ref_rate_pitch",
    "ref_rate_yaw",
    "ref_rate_roll",
    "morph",
    "morph_rate",
    "torque_pitch",
    "torque_yaw",
    "torque_roll",
    "deflection_pitch",
    "deflection_yaw",
    "deflection_roll",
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

/// Channels in the order of the observation's triplets and of GainTuning's action.
const PITCH_YAW_ROLL: [Channel; 3] = [Channel::Pitch, Channel::Yaw, Channel::Roll];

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
    pub const NAMES: [&'static str; 3] = ["torque", "gain_tuning", "residual"];

    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "torque" => Ok(EnvKind::Torque),
            "gain_tuning" => Ok(EnvKind::GainTuning),
            "residual" => Ok(EnvKind::Residual),
            other => Err(Error::unknown("kind", other, &Self::NAMES)),
        }
    }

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
                "pitch_rho1",
                "pitch_rho2",
                "pitch_log10_lambda",
                "pitch_eta",
                "yaw_rho1",
                "yaw_rho2",
                "yaw_log10_lambda",
                "yaw_eta",
                "roll_rho1",
                "roll_rho2",
                "roll_log10_lambda",
                "roll_eta",
            ],
        }
    }
}

/// Where each episode's scenario comes from.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // a config value, built once: boxing would only cost ergonomics
pub enum ScenarioSource {
    /// A fresh random scenario per episode, drawn from these ranges ([`random_scenario`]).
    Random(Randomization),
    /// The paper's Case 1 or 2 every episode (only the sensor-noise seed changes).
    Paper { case: u32 },
}

impl ScenarioSource {
    pub const NAMES: [&'static str; 2] = ["random", "paper"];
}

/// Reward weights (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// `w_ase`, per rad^2 of squared attitude error per control step, >= 0. Default 1000, so the
    /// paper's MMFAC (ASE ~1e-3) costs about 1 per control step.
    pub ase: f64,
    /// `w_tec`, per rad of summed absolute deflection per control step, >= 0. Default 0.1 (the
    /// paper's TEC ~0.17 then costs ~0.017 per step: tracking dominates).
    pub tec: f64,
    /// `w_div`, per control step left in the episode when it diverges, >= 0. Default 1000 (the cost
    /// of a 1 rad^2 squared error on every remaining step).
    pub divergence: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            ase: 1000.0,
            tec: 0.1,
            divergence: 1000.0,
        }
    }
}

/// Everything that defines an environment. `Default`: a Torque env on random scenarios of 3600
/// control steps (36 s), the rudder loop, no sensor noise or delay, the default reward weights.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// What the action means. Default [`EnvKind::Torque`].
    pub kind: EnvKind,
    /// Default `Random(Randomization::default())`.
    pub scenario: ScenarioSource,
    /// Control steps (of 0.01 s) per episode before truncation, in `[1, MAX_STEPS]`
    /// ([`crate::scenario::MAX_STEPS`]: an episode is one run). Default 3600.
    pub episode_steps: usize,
    /// Control steps per GainTuning action, in `[1, MAX_STEPS]` (ignored by the other kinds).
    /// Default 10. The last action of an episode may run fewer when it is not a multiple of
    /// `episode_steps`.
    pub decision_interval: usize,
    /// Default [`Actuation::RudderMfac`].
    pub actuation: Actuation,
    /// Gaussian noise on the measured angles and rates. Default none.
    pub sensor_noise: SensorNoise,
    /// Measurement delay, control steps, in `[0, MAX_DELAY_STEPS]`
    /// ([`crate::scenario::MAX_DELAY_STEPS`]). Default 0.
    pub delay_steps: usize,
    pub reward: RewardWeights,
    /// Residual's torque at action 1, N m, in `(0, inf)`. Default 50 (a quarter of the limit).
    pub residual_limit: f64,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            kind: EnvKind::Torque,
            scenario: ScenarioSource::Random(Randomization::default()),
            episode_steps: crate::scenario::PAPER_STEPS,
            decision_interval: 10,
            actuation: Actuation::RudderMfac,
            sensor_noise: SensorNoise::default(),
            delay_steps: 0,
            reward: RewardWeights::default(),
            residual_limit: 50.0,
        }
    }
}

impl EnvConfig {
    pub fn validate(&self) -> Result<()> {
        use crate::error::check;
        crate::scenario::check_steps("episode_steps", self.episode_steps)?;
        // Bounded too so that a batch's work count (envs times this) cannot overflow.
        crate::scenario::check_steps("decision_interval", self.decision_interval)?;
        check::non_negative("reward_ase", self.reward.ase)?;
        check::non_negative("reward_tec", self.reward.tec)?;
        check::non_negative("reward_divergence", self.reward.divergence)?;
        check::positive("residual_limit", self.residual_limit)?;
        match &self.scenario {
            ScenarioSource::Random(r) => r.validate().map_err(|e| e.within("randomization"))?,
            ScenarioSource::Paper { case } => {
                Scenario::paper(*case)?;
            }
        }
        // Noise and delay are checked by the scenario they go into.
        self.apply(Scenario::default()).validate()
    }

    /// `base` with this config's episode length, sensor noise and delay.
    fn apply(&self, base: Scenario) -> Scenario {
        Scenario {
            steps: self.episode_steps,
            sensor_noise: self.sensor_noise,
            delay_steps: self.delay_steps,
            ..base
        }
    }

    fn controller(&self) -> ControllerConfig {
        ControllerConfig {
            actuation: self.actuation,
            ..ControllerConfig::paper(AttitudeLaw::Mmfac)
        }
    }
}

/// What one [`Env::step`] reports (the observation is read with [`Env::observe`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    /// The run diverged: `termination` says why.
    pub terminated: bool,
    /// The episode reached `episode_steps` control steps.
    pub truncated: bool,
    /// [`Termination::None`] unless `terminated`.
    pub termination: Termination,
}

/// MMFAC gains for one GainTuning action `a = [rho1, rho2, log10 lambda, eta]` (each in
/// `[-1, 1]`, clipped) around `base`:
///
/// | gain | value | range at the paper's gains |
/// |---|---|---|
/// | `rho1` | `base * 4^a0` | pitch 0.0025-0.04, yaw 0.0025-0.04, roll 0.002-0.032 |
/// | `rho2` | `min(base * 1.1^a1, 1)` | pitch 0.73-0.88, yaw and roll 0.82-0.99 |
/// | `lambda` | `base * 10^a2` | one decade either side |
/// | `eta` | `min(base * 4^a3, 1)` | pitch 0.0025-0.04, yaw and roll 0.0125-0.2 |
///
/// `a = 0` gives exactly `base`; the other fields are kept.
pub fn gain_tuning_params(base: &MmfacParams, a: [f64; 4]) -> MmfacParams {
    let a = a.map(|v| v.clamp(-1.0, 1.0));
    MmfacParams {
        rho1: base.rho1 * 4f64.powf(a[0]),
        rho2: (base.rho2 * 1.1f64.powf(a[1])).min(1.0),
        lam: base.lam * 10f64.powf(a[2]),
        eta: (base.eta * 4f64.powf(a[3])).min(1.0),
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
    /// MMFAC's `u_max` per channel, axis order, N m.
    torque_limit: [f64; 3],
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
        let torque_limit = controller.mmfac.map(|p| p.u_max);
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
        let axis = |v: [f64; 3], i: usize| v[2 - i];
        let mut scale = [0.0; OBS_DIM];
        for i in 0..3 {
            scale[i] = 1.0 / ERROR_SCALE;
            scale[3 + i] = 1.0 / RATE_SCALE;
            scale[6 + i] = 1.0 / (scenario.dt * REFERENCE_RATE_SCALE);
            scale[11 + i] = 1.0 / axis(self.torque_limit, i);
            scale[14 + i] = 1.0 / scenario.actuator.limit;
        }
        scale[9] = 1.0 / (scenario.plant.vehicle.span_max - 1.0);
        scale[10] = 1.0 / MORPH_RATE_SCALE;
        scale[17] = 1.0 / self.config.episode_steps as f64;
        scale
    }

    /// Takes the next episode seed from `stream`: `(episode seed, noise seed, scenario)`.
    fn draw_episode(config: &EnvConfig, stream: &mut StableRng) -> (u64, u64, Scenario) {
        let episode_seed = stream.next_u64();
        let mut g = StableRng::seed_from_u64(episode_seed);
        let noise_seed = g.next_u64();
        let base = match &config.scenario {
            ScenarioSource::Random(r) => random_scenario(r, config.episode_steps, &mut g).expect("validated in Env::new"),
            ScenarioSource::Paper { case } => Scenario::paper(*case).expect("validated in Env::new"),
        };
        (episode_seed, noise_seed, config.apply(base))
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
            ScenarioSource::Paper { .. } => self.sim.reset(noise_seed),
            ScenarioSource::Random(_) => {
                self.sim = Simulation::new(scenario, self.config.controller(), noise_seed).expect("scenario and config validated");
                self.obs_scale = self.observation_scale();
            }
        }
        self.last_torque = [0.0; 3];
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
            return Err(Error::invalid_value(
                "step",
                "the episode has ended or not started: call reset first",
            ));
        }
        self.check_action(action)?;
        let a = |i: usize| action[i].clamp(-1.0, 1.0);
        let mut reward = match self.config.kind {
            EnvKind::Torque => {
                let u = [0, 1, 2].map(|c| a(c) * self.torque_limit[c]);
                self.control_step(TorqueInput::Direct(u))
            }
            EnvKind::Residual => {
                let r = [0, 1, 2].map(|c| a(c) * self.config.residual_limit);
                self.control_step(TorqueInput::Residual(r))
            }
            EnvKind::GainTuning => {
                let base = self.sim.config().mmfac;
                let params: [(Channel, MmfacParams); 3] = std::array::from_fn(|i| {
                    let c = PITCH_YAW_ROLL[i];
                    (c, gain_tuning_params(&base[c as usize], std::array::from_fn(|j| a(4 * i + j))))
                });
                // Validate all three before setting any, so a refusal changes nothing.
                for (c, p) in &params {
                    p.validate().map_err(|e| e.within(&format!("mmfac.{}", c.name())))?;
                }
                for (c, p) in params {
                    self.sim.set_mmfac_params(c, p)?;
                }
                let mut reward = 0.0;
                for _ in 0..self.config.decision_interval {
                    reward += self.control_step(TorqueInput::Controller);
                    if self.sim.is_done() {
                        break;
                    }
                }
                reward
            }
        };
        let termination = self.sim.termination();
        let terminated = termination.is_failure();
        let truncated = !terminated && self.sim.step_index() >= self.config.episode_steps;
        if terminated {
            reward -= self.config.reward.divergence * self.steps_left() as f64;
        }
        self.needs_reset = terminated || truncated;
        self.episode_return += reward;
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            termination,
        })
    }

    /// One control step; returns its reward.
    fn control_step(&mut self, input: TorqueInput) -> f64 {
        let row = self.sim.step(input).expect("running and the input is finite");
        self.last_torque = row.torque_command;
        let (squared_error, _, deflection) = row.contributions;
        -(self.config.reward.ase * squared_error + self.config.reward.tec * deflection)
    }

    /// Control steps left in the episode.
    pub fn steps_left(&self) -> usize {
        self.config.episode_steps.saturating_sub(self.sim.step_index())
    }

    /// Writes the current observation (see the module docs) into `out`, which must hold
    /// [`OBS_DIM`] values.
    pub fn observe(&self, out: &mut [f32]) {
        assert_eq!(out.len(), OBS_DIM, "observation buffer must hold OBS_DIM values");
        let sim = &self.sim;
        let scenario = sim.scenario();
        let k = sim.step_index();
        let m = sim.measurement();
        // Reference arrays are (phi, psi, gamma) = pitch, yaw, roll; measurements are axis order
        // (roll, yaw, pitch).
        let next = sim.reference_at(k + 1);
        let now = sim.reference_at(k);
        let axis = |v: [f64; 3], i: usize| v[2 - i];
        let (span, span_rate) = scenario.morphing.at(sim.time());
        let deflection = sim.deflection();
        let mut v = [0.0f64; OBS_DIM];
        for i in 0..3 {
            v[i] = next[i] - axis(m.attitude, i);
            v[3 + i] = axis(m.attitude_rate, i);
            v[6 + i] = next[i] - now[i];
            v[11 + i] = axis(self.last_torque, i);
            v[14 + i] = axis(deflection, i);
        }
        v[9] = span - 1.0;
        v[10] = span_rate;
        v[17] = self.steps_left() as f64;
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

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    pub fn kind(&self) -> EnvKind {
        self.config.kind
    }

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

    /// Torque limit per channel, axis order, N m.
    pub fn torque_limit(&self) -> [f64; 3] {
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
