//! Scenario building blocks: morphing schedule, attitude reference, disturbance torques, sensors,
//! rudder actuators and divergence limits, each a config struct with documented defaults, and the
//! paper's Case 1 and Case 2 as presets.
//!
//! Files: `morphing`, `reference`, `disturbance` (with the noise tones' SIMD evaluation),
//! `actuator` (rudder actuators and sensor noise), `limits` (divergence limits and how a run
//! ended); this module puts them together as a [`Scenario`].

mod actuator;
mod disturbance;
mod faults;
mod limits;
mod morphing;
mod reference;

pub use actuator::{
    Actuator, RUDDER_LAG_RANGE, RUDDER_LIMIT_RANGE, RUDDER_RATE_LIMIT_RANGE, SENSOR_BIAS_RANGE, SENSOR_STD_RANGE, SensorBias, SensorNoise,
};
pub use disturbance::{BandLimitedNoise, DisturbanceTerm};
pub use faults::{DisturbanceFault, EffectivenessFault, FAULT_FRACTION_RANGE, FAULT_SCALE_RANGE, FAULT_TORQUE_RANGE, Faults, onset_step};
pub use limits::{DivergenceLimits, TERMINATIONS, Termination, attitude_error, termination_code};
pub use morphing::{MorphSegment, MorphingSchedule, RampShape};
pub use reference::AttitudeReference;

use crate::dynamics::{Plant, StageInputs, StageSource, State};
use crate::error::{Error, Result, check};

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

/// A scenario as the integrator's [`StageSource`], through [`Scenario::substep_inputs`], with
/// an extra torque held over the step (the `Ideal` actuator's command), N m.
#[derive(Clone, Copy)]
pub struct ScenarioStages<'a> {
    /// The scenario whose schedules give the stage inputs.
    pub scenario: &'a Scenario,
    /// Torque added to the disturbance over the whole step, axis order, N m.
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

/// Most control steps of a run: 10^6, that is 10^4 s at the paper's 0.01 s step (about 280 paper runs).
/// A recorded run keeps [`COLUMNS`](crate::sim::COLUMNS) values a row, 272 bytes, so its
/// trajectory stays under 272 MB, which leaves room on a workstation for the copies a user makes
/// of it (a DataFrame, a CSV); the bound is checked before anything is allocated.
pub const MAX_STEPS: usize = 1_000_000;
/// Most RK4 substeps per control step: 1000, far past the 10 whose indices agree with 1 to 1e-4
/// (`tests/substeps.rs`); each costs a whole RK4 step.
pub const MAX_SUBSTEPS: usize = 1000;
/// Longest measurement delay, control steps: 100, a second at the paper's step, far beyond any
/// delay the controllers survive; the delay line holds one measurement per step.
pub const MAX_DELAY_STEPS: usize = 100;

/// Everything that defines a run except the controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Control step `T`, s. Default 0.01.
    pub dt: f64,
    /// Number of control steps, in `[1, MAX_STEPS]`. Default 3600 (36 s).
    pub steps: usize,
    /// RK4 substeps per control step, in `[1, MAX_SUBSTEPS]`. Default [`DEFAULT_SUBSTEPS`].
    pub substeps: usize,
    /// State at `t = 0`. Default: Table 2 of the paper.
    pub initial_state: State,
    /// The span ratio over time. Default: the paper's (State I to II over 10-13 s and back over 23-26 s).
    pub morphing: MorphingSchedule,
    /// The attitude the controllers track. Default: the paper's phases A-E.
    pub reference: AttitudeReference,
    /// Terms summed into the disturbance torque. Default none (Case 1).
    pub disturbance: Vec<DisturbanceTerm>,
    /// Noise on the measured angles and rates. Default none (the paper).
    pub sensor_noise: SensorNoise,
    /// Measurement delay, control steps, in `[0, MAX_DELAY_STEPS]`. Default 0.
    pub delay_steps: usize,
    /// Input delay, control steps, in `[0, MAX_DELAY_STEPS]`: the attitude controller's torque
    /// command reaches the rudder loop (or, with ideal actuation, the plant) this many control
    /// steps after it is issued; zero torque is commanded before the first one arrives. Default 0.
    pub input_delay_steps: usize,
    /// The rudders between the controllers and the plant. Default: the paper's 0.52 rad limit, no lag.
    pub actuator: Actuator,
    /// The vehicle and its model's options. Default: the paper-surrogate vehicle.
    pub plant: Plant,
    /// When the run counts as diverged and stops.
    pub limits: DivergenceLimits,
    /// Faults switched on at their onset (drawn by [`crate::conditions`]). Default none.
    pub faults: Faults,
}

/// A count of control steps, `name`, in `[1, MAX_STEPS]`.
pub(crate) fn check_steps(name: &str, steps: usize) -> Result<()> {
    if (1..=MAX_STEPS).contains(&steps) {
        Ok(())
    } else {
        Err(Error::invalid(name, steps, format!("[1, {MAX_STEPS}]")))
    }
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
            input_delay_steps: 0,
            actuator: Actuator::default(),
            plant: Plant::default(),
            limits: DivergenceLimits::default(),
            faults: Faults::default(),
        }
    }
}

impl Scenario {
    /// The cases [`Scenario::paper`] accepts.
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

    /// Refuses (naming the field and its range) a scenario the simulation cannot run: every
    /// field in its range, schedules in time order, the initial state finite and within the limits.
    pub fn validate(&self) -> Result<()> {
        check::in_left_open("dt", self.dt, 0.0, 1.0)?;
        check_steps("steps", self.steps)?;
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::invalid("substeps", self.substeps, format!("[1, {MAX_SUBSTEPS}]")));
        }
        for (name, v) in crate::dynamics::STATE_NAMES.iter().zip(&self.initial_state) {
            check::finite(format_args!("initial_state.{name}"), *v)?;
        }
        // The reference first: the initial attitude is checked against its first segment.
        self.reference.validate()?;
        if self.limits.check(&self.initial_state, self.reference.at(0.0)).is_failure() {
            return Err(Error::invalid_value("initial_state", "is outside the divergence limits"));
        }
        self.morphing.validate(self.plant.vehicle.span_max)?;
        for (i, d) in self.disturbance.iter().enumerate() {
            d.validate(i)?;
        }
        actuator::SENSOR_STD_RANGE.check("sensor_angle_std", self.sensor_noise.angle_std)?;
        actuator::SENSOR_STD_RANGE.check("sensor_rate_std", self.sensor_noise.rate_std)?;
        if self.delay_steps > MAX_DELAY_STEPS {
            return Err(Error::invalid("delay_steps", self.delay_steps, format!("[0, {MAX_DELAY_STEPS}]")));
        }
        if self.input_delay_steps > MAX_DELAY_STEPS {
            return Err(Error::invalid(
                "input_delay_steps",
                self.input_delay_steps,
                format!("[0, {MAX_DELAY_STEPS}]"),
            ));
        }
        for (c, b) in self.sensor_noise.angle_bias.iter().enumerate() {
            // The name is only formatted on failure: every run built is validated.
            if !actuator::SENSOR_BIAS_RANGE.contains(*b) {
                let channel = crate::channel::Channel::ALL[c].name();
                actuator::SENSOR_BIAS_RANGE.check(format_args!("sensor_bias.{channel}"), *b)?;
            }
        }
        if !self.faults.is_none() {
            self.faults.validate(self.steps as f64 * self.dt)?;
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
