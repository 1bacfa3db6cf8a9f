//! The closed loop: one control step at a time, or a whole recorded run; and the plant
//! integrated open loop.

use super::config::{Actuation, AttitudeLaw, ControllerConfig};
use super::trajectory::{Row, Trajectory};
use crate::atmosphere::{Air, LocalAtmosphere, us76};
use crate::control::{MmfacBank, PdMfac, RudderBank};
use crate::dynamics::{AngleTrig, StageSource, State, euler_rates, idx};
use crate::error::{Error, Result, check};
use crate::gains::GainSet;
use crate::indices::{IndexAccumulator, Indices};
use crate::rng::StableRng;
use crate::scenario::{DisturbanceTerm, Scenario, ScenarioStages, Termination, attitude_error, onset_step};
use crate::schedule::{Schedule, ScheduledStep};
use crate::vehicle::SpanTerms;

/// What the controllers see at one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// `[gamma, psi, phi]` (axis order), rad.
    pub attitude: [f64; 3],
    /// `[gamma_dot, psi_dot, phi_dot]`, rad/s, from the measured body rates.
    pub attitude_rate: [f64; 3],
    /// `[omega_x, omega_y, omega_z]`, rad/s.
    pub body_rates: [f64; 3],
}

/// Where the torque command of a step comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TorqueInput {
    /// The configured attitude controller.
    Controller,
    /// Given directly, N m (clipped to each channel's torque limit).
    Direct([f64; 3]),
    /// Added to the attitude controller's command, N m (the sum clipped to the torque limit).
    Residual([f64; 3]),
}

// Unboxed on purpose: every step reads it.
#[allow(clippy::large_enum_variant)]
enum AttitudeLoops {
    Mmfac(MmfacBank),
    PdMfac([PdMfac; 3]),
}

/// One closed-loop run, stepped one control step at a time.
///
/// # Gains
/// A run has two gain sets, both named ([`GainSet`]):
/// - the *base* gains, [`Simulation::base_gains`]: the config's at construction, changed only by
///   [`Simulation::set_base_gains`]; every [`Simulation::reset`] starts the loops from them;
/// - the gains *in force*, [`Simulation::gains`]: what the loops fly now. [`Simulation::set_gains`]
///   changes them mid-run, keeping every loop's estimate and history (gain scheduling, a tuning
///   agent); the next reset puts the base gains back in force.
///
/// With [`ControllerConfig::fault_gains`] set, the scenario's first fault onset puts those gains
/// in force as [`Simulation::set_gains`] would (whatever is in force then, estimates kept), at the
/// step the fault sets in; a scenario without faults never switches, and the next reset starts
/// from the base gains again.
///
/// So an agent that scales the base gains at each decision never compounds its own changes.
pub struct Simulation {
    scenario: Scenario,
    config: ControllerConfig,
    /// The gains every reset starts from.
    base_gains: GainSet,
    /// The gains the loops fly with now.
    gains: GainSet,
    loops: AttitudeLoops,
    rudders: RudderBank,
    state: State,
    /// Trigonometry of `state`'s angles, shared by sensing and the first RK4 stage.
    trig: AngleTrig,
    /// The atmosphere near `state`'s altitude; rebuilt when the vehicle leaves its reach, so a
    /// step costs a short series instead of a full US76 evaluation.
    air: LocalAtmosphere,
    /// The vehicle's span-dependent terms at the last span held over a whole step.
    held_span: SpanTerms,
    /// The time, stage inputs and reference of the coming steps.
    schedule: Schedule,
    /// The rudder actuators' [`Actuator::lag_fraction`](crate::scenario::Actuator::lag_fraction) per control step.
    rudder_lag: Option<f64>,
    step: usize,
    /// Deflections applied over the previous step (`delta(k-1)`).
    deflection: [f64; 3],
    /// The measurement in force and those not yet delivered (the delay), as a ring.
    pending: Vec<Measurement>,
    /// Index in `pending` of the measurement in force; the others follow it round the ring.
    pending_front: usize,
    /// Torque commands issued but not yet delivered (the input delay), as a ring; empty without one.
    commands: Vec<[f64; 3]>,
    /// Index in `commands` of the command delivered next.
    command_front: usize,
    rng: StableRng,
    termination: Termination,
    indices: IndexAccumulator,
    /// The step at which the next fault of the scenario sets in; `usize::MAX` when none is left,
    /// so a run without faults pays one comparison a step.
    fault_step: usize,
    /// The scenario as it was before a fault changed it, put back by the next reset.
    unfaulted: Option<Box<Scenario>>,
    /// Factor on each channel's torque under ideal actuation (an effectiveness fault's fraction).
    ideal_effectiveness: [f64; 3],
}

impl Simulation {
    /// A run of `scenario` flown by `config`; `seed` drives sensor noise.
    pub fn new(scenario: Scenario, config: ControllerConfig, seed: u64) -> Result<Self> {
        scenario.validate()?;
        config.validate()?;
        let gains = config.gains;
        let loops = Self::build_loops(&config, &gains, scenario.dt);
        let rudders = Self::build_rudders(&gains, &scenario);
        let mut sim = Simulation {
            base_gains: gains,
            gains,
            state: scenario.initial_state,
            trig: AngleTrig::of(&scenario.initial_state),
            air: LocalAtmosphere::at_altitude(scenario.initial_state[idx::Y]),
            held_span: scenario.plant.vehicle.span_terms(scenario.stage_inputs(0.0).span),
            schedule: Schedule::default(),
            rudder_lag: scenario.actuator.lag_fraction(scenario.dt),
            scenario,
            config,
            loops,
            rudders,
            step: 0,
            deflection: [0.0; 3],
            pending: Vec::new(),
            pending_front: 0,
            commands: Vec::new(),
            command_front: 0,
            rng: StableRng::seed_from_u64(seed),
            termination: Termination::None,
            indices: IndexAccumulator::default(),
            fault_step: usize::MAX,
            unfaulted: None,
            ideal_effectiveness: [1.0; 3],
        };
        sim.reset(seed);
        Ok(sim)
    }

    /// Starts a run of `scenario` flown by this simulation's controller config, exactly what
    /// `Simulation::new(scenario, self.config().clone(), seed)` would start, without checking the
    /// config again (it was checked by [`Simulation::new`]): an env's reset with a new random
    /// scenario every episode, where those checks cost a third of the reset. Refused, with
    /// nothing changed, when `scenario` does not validate.
    pub fn reset_with_scenario(&mut self, scenario: Scenario, seed: u64) -> Result<()> {
        scenario.validate()?;
        self.base_gains = self.config.gains;
        self.held_span = scenario.plant.vehicle.span_terms(scenario.stage_inputs(0.0).span);
        self.rudder_lag = scenario.actuator.lag_fraction(scenario.dt);
        self.schedule = Schedule::default();
        self.scenario = scenario;
        self.unfaulted = None;
        self.reset(seed);
        Ok(())
    }

    /// The attitude loops under `gains` (validated).
    fn build_loops(config: &ControllerConfig, gains: &GainSet, dt: f64) -> AttitudeLoops {
        match config.law {
            AttitudeLaw::Mmfac => AttitudeLoops::Mmfac(MmfacBank::new(config.mmfac_params(gains, dt)).expect("validated")),
            AttitudeLaw::PdMfac => AttitudeLoops::PdMfac(config.pd_mfac_params(gains, dt).map(|p| PdMfac::new(p).expect("validated"))),
        }
    }

    /// The rudder loops under `gains` (validated), limited to the actuator's deflection limit.
    fn build_rudders(gains: &GainSet, scenario: &Scenario) -> RudderBank {
        RudderBank::new(ControllerConfig::rudder_params(gains, scenario.actuator.limit)).expect("validated")
    }

    /// Back to `t = 0` with fresh controllers flying the base gains; `seed` restarts the noise stream.
    pub fn reset(&mut self, seed: u64) {
        if let Some(scenario) = self.unfaulted.take() {
            self.scenario = *scenario;
            self.schedule = Schedule::default();
            self.held_span = self.scenario.plant.vehicle.span_terms(self.held_span.span);
        }
        self.ideal_effectiveness = [1.0; 3];
        self.fault_step = self.next_fault_step(0);
        self.gains = self.base_gains;
        self.loops = Self::build_loops(&self.config, &self.gains, self.scenario.dt);
        self.rudders = Self::build_rudders(&self.gains, &self.scenario);
        self.state = self.scenario.initial_state;
        self.trig = AngleTrig::of(&self.state);
        self.air = LocalAtmosphere::at_altitude(self.state[idx::Y]);
        self.step = 0;
        self.deflection = [0.0; 3];
        self.rng = StableRng::seed_from_u64(seed);
        self.termination = Termination::None;
        self.indices = IndexAccumulator::default();
        self.pending.clear();
        self.pending_front = 0;
        let first = self.sense();
        for _ in 0..=self.scenario.delay_steps {
            self.pending.push(first);
        }
        self.commands.clear();
        self.commands.resize(self.scenario.input_delay_steps, [0.0; 3]);
        self.command_front = 0;
    }

    /// The scenario being flown.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The controllers' configuration (law, limits, actuation) the run was built with.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The gains every reset starts from (see the type's docs).
    pub fn base_gains(&self) -> &GainSet {
        &self.base_gains
    }

    /// The gains the loops fly with now.
    pub fn gains(&self) -> &GainSet {
        &self.gains
    }

    /// Puts `gains` in force from the next step on, keeping every loop's estimate and history;
    /// the base gains are unchanged, so the next reset restores them. Refused (nothing changed)
    /// when a gain is out of its range.
    pub fn set_gains(&mut self, gains: GainSet) -> Result<()> {
        gains.validate()?;
        let dt = self.scenario.dt;
        match &mut self.loops {
            AttitudeLoops::Mmfac(bank) if gains.mmfac != self.gains.mmfac => {
                bank.set_params(self.config.mmfac_params(&gains, dt)).expect("validated")
            }
            AttitudeLoops::PdMfac(loops) if gains.pd_mfac != self.gains.pd_mfac => {
                for (l, p) in loops.iter_mut().zip(self.config.pd_mfac_params(&gains, dt)) {
                    l.set_params(p).expect("validated");
                }
            }
            _ => {}
        }
        if gains.rudder != self.gains.rudder {
            let params = ControllerConfig::rudder_params(&gains, self.scenario.actuator.limit);
            self.rudders.set_params(params).expect("validated");
        }
        self.gains = gains;
        Ok(())
    }

    /// Makes `gains` the base: in force from the next [`Simulation::reset`] on (the gains in
    /// force now are unchanged). Refused (nothing changed) when a gain is out of its range.
    pub fn set_base_gains(&mut self, gains: GainSet) -> Result<()> {
        gains.validate()?;
        self.base_gains = gains;
        Ok(())
    }

    /// The true state at [`Simulation::time`] (not the measured one the controllers see).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Index of the next step to run.
    pub fn step_index(&self) -> usize {
        self.step
    }

    /// The current time, s: the start of the next step.
    pub fn time(&self) -> f64 {
        self.scenario.time(self.step)
    }

    /// Why the run ended, or [`Termination::None`] while it runs (and once it ran all its steps).
    pub fn termination(&self) -> Termination {
        self.termination
    }

    /// The indices over the steps run so far.
    pub fn indices(&self) -> Indices {
        self.indices.indices()
    }

    /// Deflections applied over the last step, axis order, rad.
    pub fn deflection(&self) -> [f64; 3] {
        self.deflection
    }

    /// The measurement the controllers use at the next step.
    pub fn measurement(&self) -> &Measurement {
        &self.pending[self.pending_front]
    }

    /// Desired `[gamma, psi, phi]` at step `k`.
    pub fn reference_at(&self, k: usize) -> [f64; 3] {
        self.scenario.reference.at(self.scenario.time(k))
    }

    /// True once the run diverged or ran all its steps.
    pub fn is_done(&self) -> bool {
        self.termination.is_failure() || self.step >= self.scenario.steps
    }

    /// MMFAC's current estimates `phi_hat`, axis order (None under PD-MFAC).
    pub fn mmfac_estimates(&self) -> Option<[f64; 3]> {
        match &self.loops {
            AttitudeLoops::Mmfac(l) => Some(l.phi_hat()),
            AttitudeLoops::PdMfac(_) => None,
        }
    }

    /// The rudder loop's current estimates `phi_c`, axis order, N m/rad (their initial values
    /// while it does not fly: under ideal actuation).
    pub fn rudder_estimates(&self) -> [f64; 3] {
        self.rudders.phi_hat()
    }

    #[inline(always)]
    fn sense(&mut self) -> Measurement {
        let s = &self.state;
        let mut attitude = [s[idx::GAMMA], s[idx::PSI], s[idx::PHI]];
        let mut body_rates = [s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]];
        let noise = self.scenario.sensor_noise;
        if noise.angle_std > 0.0 {
            attitude.iter_mut().for_each(|a| *a += noise.angle_std * self.rng.standard_normal());
        }
        let biased = noise.angle_bias != [0.0; 3];
        if biased {
            (0..3).for_each(|c| attitude[c] += noise.angle_bias[c]);
        }
        if noise.rate_std > 0.0 {
            body_rates
                .iter_mut()
                .for_each(|w| *w += noise.rate_std * self.rng.standard_normal());
        }
        // The kinematics convert the rates with the angles as measured.
        let [phi_dot, psi_dot, gamma_dot] = if noise.angle_std > 0.0 || biased {
            euler_rates(attitude[0], attitude[1], body_rates)
        } else {
            self.trig.euler_rates(body_rates)
        };
        Measurement {
            attitude,
            attitude_rate: [gamma_dot, psi_dot, phi_dot],
            body_rates,
        }
    }

    /// The attitude controller's torque commands for the current measurement and the next
    /// step's reference, both in body-axis order.
    #[inline(always)]
    fn attitude_command(&mut self, target: [f64; 3]) -> [f64; 3] {
        let m = *self.measurement();
        match &mut self.loops {
            // The bank checks its inputs and refuses channel by channel (torque 0) itself.
            AttitudeLoops::Mmfac(l) => l.step(m.attitude, m.attitude_rate, target, [0.0; 3]),
            AttitudeLoops::PdMfac(l) => {
                // Divergence ends the run before a non-finite state is sensed and the references
                // are validated, so this one check stands in for the controllers' own; a
                // non-finite input still gets the checked steps' refusal (torque 0).
                let finite = m.attitude.iter().chain(&target).all(|v| v.is_finite());
                let mut u = [0.0; 3];
                for c in 0..3 {
                    u[c] = if finite {
                        l[c].step_finite(m.attitude[c], target[c])
                    } else {
                        l[c].step(m.attitude[c], target[c]).unwrap_or(0.0)
                    };
                }
                u
            }
        }
    }

    /// The attitude law's torque limits in force (a gain change mid-run may have set MMFAC's).
    fn torque_limits(&self) -> [f64; 3] {
        self.config.torque_limit.to_array()
    }

    with_x86_64_v3! {
        /// Runs one control step. Refused (state unchanged) when the run is over or the torque is not finite.
        ///
        /// Runs compiled for x86-64-v3 where the CPU has it, so that `mul_add` is one instruction
        /// (see [`crate::cpu`]). Everything the step calls on its hot path is inlined into it, so
        /// that none of it runs the baseline copy's libm `fma` calls.
        #[inline]
        pub fn step(&mut self, input: TorqueInput) -> Result<Row> => Simulation::step_body;
    }

    /// The portable copy of [`Simulation::step`], whatever the CPU (tests compare the two).
    #[cfg(test)]
    pub(crate) fn step_portable(&mut self, input: TorqueInput) -> Result<Row> {
        self.step_body(input)
    }

    #[inline(always)]
    fn step_body(&mut self, input: TorqueInput) -> Result<Row> {
        if self.is_done() {
            return Err(Error::invalid_value("step", "the run has ended: reset it first"));
        }
        if let TorqueInput::Direct(u) | TorqueInput::Residual(u) = input {
            // The name is only formatted on failure: this runs every step.
            if let Some(c) = u.iter().position(|v| !v.is_finite()) {
                check::finite(format_args!("torque[{c}]"), u[c])?;
            }
        }
        let k = self.step;
        if k == self.fault_step {
            self.set_in_faults(k);
        }
        let ScheduledStep {
            t,
            inputs: plain,
            reference,
            next_reference,
        } = self.schedule.at(&self.scenario, k);
        let limits = self.torque_limits();
        let torque_command = match input {
            TorqueInput::Controller => self.attitude_command(next_reference),
            TorqueInput::Direct(u) => [0, 1, 2].map(|c| u[c].clamp(-limits[c], limits[c])),
            TorqueInput::Residual(r) => {
                let u = self.attitude_command(next_reference);
                [0, 1, 2].map(|c| (u[c] + r[c]).clamp(-limits[c], limits[c]))
            }
        };
        // What reaches the actuation this step: the command issued `input_delay_steps` ago.
        let delivered = if self.commands.is_empty() {
            torque_command
        } else {
            let oldest = std::mem::replace(&mut self.commands[self.command_front], torque_command);
            self.command_front = (self.command_front + 1) % self.commands.len();
            oldest
        };

        let h = self.scenario.dt / self.scenario.substeps as f64;
        let stage = plain[0];
        let [s0, s1, s2] = plain.map(|stage| stage.span);
        let moving_span;
        let spans = if s0 == s1 && s1 == s2 {
            if self.held_span.span != s0 {
                self.held_span = self.scenario.plant.vehicle.span_terms(s0);
            }
            [&self.held_span; 3]
        } else {
            moving_span = [s0, s1, s2].map(|s| self.scenario.plant.vehicle.span_terms(s));
            [&moving_span[0], &moving_span[1], &moving_span[2]]
        };
        let altitude = self.state[idx::Y];
        let start_air = self.air.at(altitude).unwrap_or_else(|| {
            let base = us76(altitude);
            self.air = LocalAtmosphere::new(&base);
            Air::from_us76(&base, altitude)
        });
        let (deflection, applied) = match self.config.actuation {
            Actuation::RudderMfac => {
                let measured = self
                    .scenario
                    .plant
                    .moment_with(&self.state, spans[0], &stage, self.deflection, start_air.density);
                let dt = self.scenario.dt;
                let actuator = self.scenario.actuator;
                // A channel whose inputs are not finite holds its deflection.
                let commands = self.rudders.step(measured, delivered, self.deflection);
                let mut delta = [0.0; 3];
                for c in 0..3 {
                    delta[c] = actuator.respond_with(self.deflection[c], commands[c], dt, self.rudder_lag);
                }
                (delta, [0.0; 3])
            }
            Actuation::Ideal => ([0.0; 3], [0, 1, 2].map(|c| delivered[c] * self.ideal_effectiveness[c])),
        };

        let scenario = &self.scenario;
        let stages = ScenarioStages { scenario, applied };
        let first_inputs = if applied == [0.0; 3] { plain } else { stages.substep(t, h) };
        let (next, first) = scenario.plant.rk4_step_with_trig(
            &self.state,
            t,
            scenario.dt,
            scenario.substeps,
            deflection,
            &first_inputs,
            spans,
            &self.air,
            start_air,
            &self.trig,
            stages,
        );

        let error = attitude_error(&self.state, reference);
        let contributions = self.indices.push(error, deflection);
        let row = Row {
            t,
            state: self.state,
            reference,
            deflection,
            torque_command,
            moment: first.moment,
            disturbance: stage.disturbance,
            span: stage.span,
            inertia: first.inertia,
            dynamic_pressure: first.dynamic_pressure,
            mach: first.mach,
            contributions,
        };

        self.deflection = deflection;
        self.step += 1;
        self.termination = scenario.limits.check(&next, next_reference);
        if !self.termination.is_failure() {
            self.state = next;
            self.trig = AngleTrig::of(&self.state);
            let m = self.sense();
            // The newest replaces the one just used, which was the oldest; the next in line takes over.
            self.pending[self.pending_front] = m;
            self.pending_front = if self.pending_front + 1 == self.pending.len() {
                0
            } else {
                self.pending_front + 1
            };
        }
        Ok(row)
    }

    /// The first step from `from` on at which a fault of the scenario sets in (`usize::MAX`: none).
    fn next_fault_step(&self, from: usize) -> usize {
        let dt = self.scenario.dt;
        let f = &self.scenario.faults;
        [f.effectiveness.map(|e| e.onset), f.disturbance.map(|d| d.onset)]
            .into_iter()
            .flatten()
            .map(|onset| onset_step(onset, dt))
            .filter(|&k| k >= from)
            .min()
            .unwrap_or(usize::MAX)
    }

    /// Switches on the faults whose onset step is `k`: the run's scenario changes from here on
    /// (kept as it was for the next reset).
    #[cold]
    #[inline(never)]
    fn set_in_faults(&mut self, k: usize) {
        if self.unfaulted.is_none() {
            self.unfaulted = Some(Box::new(self.scenario.clone()));
            // The run's first fault: the second piece of a two-piece gain set starts here.
            if let Some(gains) = self.config.fault_gains {
                self.set_gains(gains).expect("validated with the config");
            }
        }
        let dt = self.scenario.dt;
        let faults = self.scenario.faults;
        if let Some(e) = faults.effectiveness
            && onset_step(e.onset, dt) == k
        {
            let c = e.channel as usize;
            // The deflection moment is `C_delta delta q S L` (docs/model.md), so scaling the
            // coefficient scales exactly the moment the rudder makes; the rudder loop measures it.
            let v = &mut self.scenario.plant.vehicle;
            match e.channel {
                crate::channel::Channel::Roll => v.cl_delta *= e.fraction,
                crate::channel::Channel::Yaw => v.cn_delta *= e.fraction,
                crate::channel::Channel::Pitch => v.cm_delta *= e.fraction,
            }
            self.ideal_effectiveness[c] = e.fraction;
            self.held_span = self.scenario.plant.vehicle.span_terms(self.held_span.span);
        }
        if let Some(d) = faults.disturbance
            && onset_step(d.onset, dt) == k
        {
            for term in &mut self.scenario.disturbance {
                term.scale(d.scale);
            }
            self.scenario.disturbance.push(DisturbanceTerm::Step {
                onset: self.scenario.time(k),
                amplitude: d.torque,
            });
            // The schedule holds the coming steps' disturbance: refilled from here on.
            self.schedule = Schedule::default();
        }
        self.fault_step = self.next_fault_step(k + 1);
    }

    /// Runs to the end (or divergence), recording every row.
    pub fn run(&mut self) -> Trajectory {
        let mut traj = Trajectory::with_capacity(self.scenario.steps - self.step.min(self.scenario.steps));
        while !self.is_done() {
            // Recorded from inside the result: moving the row out of it cost a copy a step.
            let row = self.step(TorqueInput::Controller);
            traj.push(row.as_ref().expect("not done"));
        }
        traj.indices = self.indices();
        traj.termination = self.termination;
        traj
    }
}

/// The state after each of `deflections.len()` steps of `scenario` with those deflections held,
/// no controllers: `states[0]` is the initial state. For checking the plant against other
/// implementations.
pub fn integrate_open_loop(scenario: &Scenario, deflections: &[[f64; 3]]) -> Result<Vec<State>> {
    scenario.validate()?;
    if deflections.len() > crate::scenario::MAX_STEPS {
        let valid = format!("[0, {}] rows", crate::scenario::MAX_STEPS);
        return Err(Error::invalid("deflections", format!("{} rows", deflections.len()), valid));
    }
    let mut states = Vec::with_capacity(deflections.len() + 1);
    let mut s = scenario.initial_state;
    states.push(s);
    for (k, d) in deflections.iter().enumerate() {
        if let Some(c) = d.iter().position(|v| !v.is_finite()) {
            check::finite(format_args!("deflections[{k}][{c}]"), d[c])?;
        }
        s = scenario.advance(&s, scenario.time(k), *d);
        states.push(s);
    }
    Ok(states)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::Channel;

    use crate::scenario::{BandLimitedNoise, DisturbanceTerm, SensorNoise};

    /// A fault changes nothing before its onset step, changes the run after it, and the next
    /// reset flies the unfaulted scenario again (then the fault once more, bit for bit).
    #[test]
    fn faults_set_in_at_their_onset_and_reset_restores_the_scenario() {
        use crate::scenario::{DisturbanceFault, EffectivenessFault, Faults};
        let config = ControllerConfig::paper(AttitudeLaw::Mmfac);
        let plain = Scenario::paper(2).unwrap();
        let faulted = Scenario {
            faults: Faults {
                effectiveness: Some(EffectivenessFault {
                    channel: Channel::Pitch,
                    fraction: 0.3,
                    onset: 5.0,
                }),
                disturbance: Some(DisturbanceFault {
                    onset: 8.0,
                    torque: [1.0, 2.0, 3.0],
                    scale: 2.0,
                }),
            },
            ..plain.clone()
        };
        let a = Simulation::new(plain, config.clone(), 0).unwrap().run();
        let mut sim = Simulation::new(faulted, config, 0).unwrap();
        let b = sim.run();
        let (pa, pb) = (a.column("phi").unwrap(), b.column("phi").unwrap());
        assert_eq!(
            pa[..500].iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            pb[..500].iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert_ne!(pa[600..], pb[600..]);
        let (da, db) = (a.column("d_z").unwrap(), b.column("d_z").unwrap());
        assert_eq!(da[799], db[799]);
        assert!((db[900] - (2.0 * da[900] + 3.0)).abs() < 1e-9);
        sim.reset(0);
        assert_eq!(sim.scenario().disturbance.len(), 1);
        let again = sim.run();
        assert_eq!(again.indices, b.indices);
    }

    /// Fault gains fly from the first fault's onset step on: the run equals the single-piece one
    /// bit for bit before it and differs after; the fault gains equal to the base gains change
    /// nothing, nor do any fault gains on a scenario without a fault; a reset starts from the base.
    #[test]
    fn fault_gains_switch_in_at_the_first_fault_onset_and_only_there() {
        use crate::scenario::{DisturbanceFault, EffectivenessFault, Faults};
        use crate::sim::COLUMNS;
        let bits = |t: &Trajectory, rows: std::ops::Range<usize>| -> Vec<u64> {
            COLUMNS
                .iter()
                .flat_map(|c| t.column(c).unwrap()[rows.clone()].iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect()
        };
        let plain = Scenario::paper(2).unwrap();
        let faulted = Scenario {
            faults: Faults {
                effectiveness: Some(EffectivenessFault {
                    channel: Channel::Pitch,
                    fraction: 0.5,
                    onset: 9.0,
                }),
                // The first onset is this one, not the effectiveness fault's.
                disturbance: Some(DisturbanceFault {
                    onset: 5.0,
                    torque: [0.0, 0.0, 2.0],
                    scale: 1.0,
                }),
            },
            ..plain.clone()
        };
        let single = ControllerConfig::paper(AttitudeLaw::Mmfac);
        let mut second = single.gains;
        second.mmfac.pitch.rho1 *= 1.5;
        second.rudder.pitch.rho *= 0.5;
        let two_piece = ControllerConfig {
            fault_gains: Some(second),
            ..single.clone()
        };
        let n = plain.steps;
        let a = Simulation::new(faulted.clone(), single.clone(), 0).unwrap().run();
        let mut sim = Simulation::new(faulted.clone(), two_piece.clone(), 0).unwrap();
        let b = sim.run();
        assert_eq!(bits(&a, 0..500), bits(&b, 0..500));
        assert_ne!(bits(&a, 500..501), bits(&b, 500..501));
        assert_ne!(a.indices, b.indices);
        assert_eq!(*sim.gains(), second);
        sim.reset(0);
        assert_eq!(*sim.gains(), single.gains);
        assert_eq!(sim.run().indices, b.indices);

        let same = ControllerConfig {
            fault_gains: Some(single.gains),
            ..single.clone()
        };
        let c = Simulation::new(faulted, same, 0).unwrap().run();
        assert_eq!(bits(&a, 0..n), bits(&c, 0..n));
        let d = Simulation::new(plain.clone(), single, 0).unwrap().run();
        let e = Simulation::new(plain, two_piece, 0).unwrap().run();
        assert_eq!(bits(&d, 0..n), bits(&e, 0..n));
    }

    /// The input delay delivers the command issued `d` steps earlier, zero before: a run with
    /// delay `d` fed `u(k)` is the run without delay fed `u(k - d)`, for either actuation.
    #[test]
    fn an_input_delay_delivers_the_command_issued_that_many_steps_earlier() {
        let u = |k: usize| {
            [
                ((k % 7) as f64 - 3.0) * 5.0,
                ((k % 5) as f64 - 2.0) * 4.0,
                ((k % 3) as f64 - 1.0) * 6.0,
            ]
        };
        for actuation in [Actuation::Ideal, Actuation::RudderMfac] {
            let make = |delay: usize| {
                let mut scenario = Scenario::paper(2).unwrap();
                scenario.steps = 300;
                scenario.input_delay_steps = delay;
                let config = ControllerConfig {
                    actuation,
                    ..ControllerConfig::paper(AttitudeLaw::Mmfac)
                };
                Simulation::new(scenario, config, 0).unwrap()
            };
            let (mut delayed, mut shifted) = (make(3), make(0));
            for k in 0..300 {
                let a = delayed.step(TorqueInput::Direct(u(k))).unwrap();
                let b = shifted.step(TorqueInput::Direct(if k < 3 { [0.0; 3] } else { u(k - 3) })).unwrap();
                assert_eq!(a.state, b.state, "{actuation:?} step {k}");
                assert_eq!(a.deflection, b.deflection);
                assert_eq!(a.torque_command, u(k), "the row records the command as issued");
            }
        }
    }

    /// A sensor bias shifts the measured angles by exactly the bias, and nothing else.
    #[test]
    fn a_sensor_bias_shifts_the_measured_angles() {
        let mut scenario = Scenario::paper(1).unwrap();
        scenario.sensor_noise.angle_bias = [0.01, -0.02, 0.03];
        let biased = Simulation::new(scenario, ControllerConfig::paper(AttitudeLaw::Mmfac), 0).unwrap();
        let plain = Simulation::new(Scenario::paper(1).unwrap(), ControllerConfig::paper(AttitudeLaw::Mmfac), 0).unwrap();
        for c in 0..3 {
            let shift = biased.measurement().attitude[c] - plain.measurement().attitude[c];
            assert!((shift - [0.01, -0.02, 0.03][c]).abs() < 1e-15, "channel {c}: {shift}");
        }
        assert_eq!(biased.state(), plain.state());
    }

    /// Runs the simulation `make` builds to its end with `input(k)` twice, once through the
    /// dispatching `step` and once through the portable copy; every row must agree bit for bit.
    fn assert_copies_agree(make: impl Fn() -> Simulation, input: impl Fn(usize) -> TorqueInput) {
        let mut dispatched = make();
        let mut portable = make();
        while !dispatched.is_done() {
            let k = dispatched.step_index();
            let a = dispatched.step(input(k)).unwrap();
            let b = portable.step_portable(input(k)).unwrap();
            let bits = |r: &Row| r.values().map(f64::to_bits);
            assert_eq!(bits(&a), bits(&b), "step {k}");
        }
        assert!(portable.is_done());
    }

    #[test]
    fn a_measurement_delay_of_d_steps_hands_the_controllers_the_state_of_d_steps_ago() {
        let mut scenario = Scenario::paper(1).unwrap();
        scenario.delay_steps = 3;
        let mut sim = Simulation::new(scenario, ControllerConfig::paper(AttitudeLaw::Mmfac), 0).unwrap();
        let attitude = |s: &State| [s[idx::GAMMA], s[idx::PSI], s[idx::PHI]];
        let mut states = vec![*sim.state()];
        for k in 0..50 {
            assert_eq!(sim.measurement().attitude, attitude(&states[k.max(3) - 3]), "step {k}");
            sim.step(TorqueInput::Controller).unwrap();
            states.push(*sim.state());
        }
    }

    #[test]
    fn the_cpu_specific_step_matches_the_portable_one_bit_for_bit() {
        for law in [AttitudeLaw::Mmfac, AttitudeLaw::PdMfac] {
            let make = || Simulation::new(Scenario::paper(2).unwrap(), ControllerConfig::paper(law), 0).unwrap();
            assert_copies_agree(make, |_| TorqueInput::Controller);
        }
        // The slower paths too: two substeps, sensor noise, band-limited disturbance tones and a
        // roll past 45 deg (the range-reduced sines), under direct torques.
        let mut rng = crate::rng::StableRng::seed_from_u64(5);
        let mut scenario = Scenario::paper(2).unwrap();
        scenario.steps = 400;
        scenario.substeps = 2;
        scenario.sensor_noise = SensorNoise {
            angle_std: 1e-4,
            rate_std: 1e-4,
            angle_bias: [0.0; 3],
        };
        scenario.initial_state[idx::GAMMA] = 50f64.to_radians();
        scenario
            .disturbance
            .push(DisturbanceTerm::Noise(BandLimitedNoise::new([5.0; 3], 2.0, 6, &mut rng).unwrap()));
        let make = || Simulation::new(scenario.clone(), ControllerConfig::paper(AttitudeLaw::Mmfac), 3).unwrap();
        assert_copies_agree(make, |k| TorqueInput::Direct([40.0 * (k as f64 * 0.05).sin(), -20.0, 10.0]));
    }

    #[test]
    fn direct_and_residual_torques_are_clamped_to_the_configured_torque_limit_after_a_gain_change() {
        let mut config = ControllerConfig::paper(AttitudeLaw::Mmfac);
        config.torque_limit.pitch = 50.0;
        let mut sim = Simulation::new(Scenario::paper(1).unwrap(), config, 0).unwrap();
        sim.step(TorqueInput::Controller).unwrap();
        let mut gains = *sim.gains();
        gains.mmfac.pitch.rho1 *= 2.0;
        sim.set_gains(gains).unwrap();
        let (pitch, roll) = (Channel::Pitch as usize, Channel::Roll as usize);
        for input in [TorqueInput::Direct([1e3; 3]), TorqueInput::Residual([1e3; 3])] {
            let row = sim.step(input).unwrap();
            assert_eq!(row.torque_command[pitch], 50.0);
            assert_eq!(row.torque_command[roll], crate::control::PAPER_TORQUE_LIMIT);
        }
    }

    #[test]
    fn gains_set_mid_run_keep_the_estimates_and_a_reset_restores_the_base_gains() {
        for law in [AttitudeLaw::Mmfac, AttitudeLaw::PdMfac] {
            let make = || Simulation::new(Scenario::paper(1).unwrap(), ControllerConfig::paper(law), 0).unwrap();
            let (mut changed, mut plain) = (make(), make());
            for _ in 0..100 {
                changed.step(TorqueInput::Controller).unwrap();
                plain.step(TorqueInput::Controller).unwrap();
            }
            // The same gains again change nothing: the loops keep their state.
            changed.set_gains(*changed.gains()).unwrap();
            let mut tuned = *changed.gains();
            tuned.mmfac.roll.rho1 = 0.02;
            tuned.pd_mfac.roll.rho = 0.5;
            tuned.rudder.yaw.rho = 0.4;
            let before = changed.mmfac_estimates();
            changed.set_gains(tuned).unwrap();
            assert_eq!(changed.mmfac_estimates(), before);
            assert_eq!(changed.gains(), &tuned);
            assert_eq!(changed.base_gains(), &GainSet::paper());
            let a = changed.step(TorqueInput::Controller).unwrap();
            let b = plain.step(TorqueInput::Controller).unwrap();
            assert_ne!(a.deflection, b.deflection, "{law:?}: the new gains act");

            changed.reset(0);
            plain.reset(0);
            assert_eq!(changed.gains(), &GainSet::paper());
            let (ta, tb) = (changed.run(), plain.run());
            assert_eq!(ta, tb, "{law:?}: after a reset the run is the base gains' run");

            let mut bad = tuned;
            bad.mmfac.pitch.eta = 2.0;
            let err = changed.set_gains(bad).unwrap_err().to_string();
            assert!(err.contains("mmfac.pitch.eta"), "{err}");
            assert_eq!(changed.gains(), &GainSet::paper(), "a refused change changes nothing");
        }
    }

    #[test]
    fn the_rudder_loop_deflection_limit_follows_the_actuator() {
        let mut scenario = Scenario::paper(1).unwrap();
        scenario.actuator.limit = 0.01;
        let traj = Simulation::new(scenario, ControllerConfig::paper(AttitudeLaw::Mmfac), 0)
            .unwrap()
            .run();
        for c in ["delta_x", "delta_y", "delta_z"] {
            let peak = traj.column(c).unwrap().iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(peak <= 0.01, "{c}: {peak}");
        }
    }
}
