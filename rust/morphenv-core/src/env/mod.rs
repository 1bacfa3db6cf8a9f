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
//! With [`Actuation::RudderMfac`](crate::sim::Actuation::RudderMfac) (the default) the torque
//! command goes through the paper's rudder MFAC loop; with
//! [`Actuation::Ideal`](crate::sim::Actuation::Ideal) it acts directly as a moment and the rudders
//! stay at 0.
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
//! That is the `blind` frame ([`ObservationKind::Blind`], the default: the v2 envs'). The
//! `adaptive` frame ([`EnvConfig::observation`]) appends, scaled the same way: the rudder loop's
//! estimates `phi_c` per channel over their initial values (`rudder_estimate_*`); where MMFAC
//! flies (GainTuning, Residual) its estimates `phi_hat` over theirs (`mmfac_estimate_*`) and the
//! last action, clipped to `[-1, 1]`, 0 after reset (`last_*`). [`frame_names`] lists a kind's.
//! With [`EnvConfig::history`] `K > 1` the observation is the last `K` frames, oldest first, the
//! first frame standing in for the steps before the episode ([`observation_names`]).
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
//!
//! Files: `config` (the [`EnvConfig`] schema and where episodes come from), `action` (what an
//! action of each kind does: torque, residual torque, gains), `observation` (the observation and
//! its scales), `reward` (the [`RewardWeights`] and the bounded reward of a control step); the
//! [`Env`] itself here.

mod action;
mod config;
mod observation;
mod reward;

pub use action::{GAIN_TUNING_SPANS, gain_tuning_gains};
pub use config::{EnvConfig, ScenarioKind};
pub use observation::{
    ERROR_SCALE, MAX_FRAME_DIM, MAX_HISTORY, MORPH_RATE_SCALE, OBS_CLIP, OBS_DIM, OBS_NAMES, ObservationKind, RATE_SCALE,
    REFERENCE_RATE_SCALE, frame_dim, frame_names, observation_names,
};
pub use reward::RewardWeights;

use crate::channel::PerChannel;
use crate::conditions::Conditions;
use crate::error::{Error, Result};
use crate::indices::Indices;
use crate::randomize::{draw_episode, draw_scenario};
use crate::rng::StableRng;
use crate::scenario::{Scenario, Termination};
use crate::schema::Named;
use crate::sim::{Simulation, TorqueInput};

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

impl Named for EnvKind {
    const NAMES: &'static [&'static str] = &EnvKind::NAMES;

    fn by_name(name: &str) -> Result<Self> {
        EnvKind::by_name(name)
    }

    fn name(self) -> &'static str {
        EnvKind::name(self)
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

/// One environment; see the module docs.
pub struct Env {
    config: EnvConfig,
    sim: Simulation,
    /// The episode stream.
    stream: StableRng,
    /// The episode stream as it was just before the current episode was drawn from it.
    episode_stream: StableRng,
    episode_seed: u64,
    /// The hidden conditions of the current episode (None without a dispersion).
    conditions: Option<Conditions>,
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
    obs_scale: [f64; MAX_FRAME_DIM],
    /// Values per frame ([`frame_dim`] of the config).
    frame_dim: usize,
    /// With a history: the last `history` frames, oldest first, the current one last (empty
    /// with one frame: [`Env::observe`] then makes it when asked).
    frames: Vec<f32>,
    /// The last action, clipped to `[-1, 1]` (0 after reset): the `adaptive` frame's `last_*`.
    last_action: [f64; observation::MAX_ACT_DIM],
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
        let frame = frame_dim(config.kind, config.observation);
        let frames = vec![0.0; if config.history > 1 { frame * config.history } else { 0 }];
        // The episode the first `reset(None)` will draw, built from a copy of the stream.
        let (episode_seed, noise_seed, scenario, conditions) = Self::draw_episode(&config, &mut stream.clone());
        let sim = Simulation::new(scenario, controller, noise_seed)?;
        let mut env = Env {
            config,
            sim,
            episode_stream: stream.clone(),
            stream,
            episode_seed,
            conditions,
            torque_limit,
            env_steps: 0,
            last_torque: [0.0; 3],
            episode_return: 0.0,
            needs_reset: true,
            obs_scale: [0.0; MAX_FRAME_DIM],
            frame_dim: frame,
            frames,
            last_action: [0.0; observation::MAX_ACT_DIM],
        };
        env.obs_scale = env.observation_scale();
        Ok(env)
    }

    /// Takes the next episode seed from `stream`: `(episode seed, noise seed, scenario, its
    /// conditions)`, the conditions drawn from the noise seed as `ScenarioRef::build` draws them.
    fn draw_episode(config: &EnvConfig, stream: &mut StableRng) -> (u64, u64, Scenario, Option<Conditions>) {
        let episode = draw_episode(stream, |g| match config.scenario {
            // The ranges were checked by `EnvConfig::validate` when the env was built, the
            // scenario is checked by the simulation that flies it.
            ScenarioKind::Random => draw_scenario(&config.randomization, config.episode_control_steps()?, g),
            ScenarioKind::Paper => Scenario::paper(config.case.unwrap_or(1)),
        })
        .expect("validated in Env::new");
        let mut scenario = config.apply(episode.scenario);
        let conditions = (!config.dispersion.is_none()).then(|| {
            let c = config.dispersion.draw(episode.noise_seed);
            // The onsets were checked against the episode's length by `EnvConfig::validate`.
            c.apply(&mut scenario).expect("validated in Env::new");
            c
        });
        (episode.episode_seed, episode.noise_seed, scenario, conditions)
    }

    /// The hidden conditions of the current episode (None without a dispersion): for `info`,
    /// never for the observation.
    pub fn conditions(&self) -> Option<&Conditions> {
        self.conditions.as_ref()
    }

    /// Starts an episode and returns its first observation. `Some(seed)` reseeds the episode
    /// stream first; `None` continues it.
    pub fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        self.start(seed);
        self.observation()
    }

    /// [`Env::reset`] without making the observation (read it with [`Env::observe`]).
    pub fn start(&mut self, seed: Option<u64>) {
        if let Some(s) = seed {
            self.stream = StableRng::seed_from_u64(s);
        }
        self.episode_stream = self.stream.clone();
        let (episode_seed, noise_seed, scenario, conditions) = Self::draw_episode(&self.config, &mut self.stream);
        self.episode_seed = episode_seed;
        self.conditions = conditions;
        match self.config.scenario {
            // Same scenario every episode: only the controllers, the state and the noise restart.
            ScenarioKind::Paper if self.conditions.is_none() => self.sim.reset(noise_seed),
            ScenarioKind::Paper | ScenarioKind::Random => {
                // The controller config is the env's every episode, checked once at construction.
                self.sim
                    .reset_with_scenario(scenario, noise_seed)
                    .expect("scenario and config validated");
                self.obs_scale = self.observation_scale();
            }
        }
        self.last_torque = [0.0; 3];
        self.last_action = [0.0; observation::MAX_ACT_DIM];
        self.env_steps = 0;
        self.episode_return = 0.0;
        self.needs_reset = false;
        self.push_frame(true);
    }

    /// The episode stream's state just before the current episode was drawn: with
    /// [`Env::reset_from_stream_state`] it restarts this very episode, and the stream continues
    /// from there exactly as it did (how a pickled env is rebuilt).
    pub fn episode_stream_state(&self) -> [u64; 4] {
        self.episode_stream.state()
    }

    /// Sets the episode stream to `state` (from [`Env::episode_stream_state`]) and resets.
    pub fn reset_from_stream_state(&mut self, state: [u64; 4]) -> Vec<f32> {
        self.stream = StableRng::from_state(state);
        self.reset(None)
    }

    /// Checks an action: length and finiteness. Out-of-range finite values are accepted (clipped later).
    pub fn check_action(&self, action: &[f64]) -> Result<()> {
        action::check_action(self.config.kind, action, "action")
    }

    /// Applies `action` (see the module docs) and advances the episode. Refused, with nothing
    /// changed, when the action has the wrong length or a non-finite value, or when the episode
    /// has not started or has ended (call [`Env::reset`]).
    pub fn step(&mut self, action: &[f64]) -> Result<StepResult> {
        if self.needs_reset {
            return Err(Error::state("step", "the episode has ended or not started: call reset first"));
        }
        self.check_action(action)?;
        if self.frame_dim > OBS_DIM {
            action
                .iter()
                .zip(&mut self.last_action)
                .for_each(|(a, last)| *last = a.clamp(-1.0, 1.0));
        }
        let reward = match self.config.kind {
            EnvKind::Torque => {
                let u = action::torque_command(action, self.torque_limit.to_array());
                self.control_step(TorqueInput::Direct(u))
            }
            EnvKind::Residual => {
                let r = action::residual_torque(action, self.config.residual_limit);
                self.control_step(TorqueInput::Residual(r))
            }
            EnvKind::GainTuning => {
                // Always scaled from the base gains, so actions never compound.
                let gains = action::gain_tuning_set(self.sim.base_gains(), action);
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
        self.push_frame(false);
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
