//! The options of one paper run (what `morphenv.simulate` takes besides the case and the
//! controller), declared once with their meaning, unit, default and range.

use super::config::{Actuation, AttitudeLaw, ControllerConfig};
use crate::conditions::Dispersion;
use crate::error::Result;
use crate::gains::GainSet;
use crate::scenario::{
    DEFAULT_SUBSTEPS, MAX_DELAY_STEPS, MAX_STEPS, MAX_SUBSTEPS, PAPER_STEPS, RUDDER_LAG_RANGE, RUDDER_LIMIT_RANGE, RUDDER_RATE_LIMIT_RANGE,
    SENSOR_STD_RANGE, Scenario, SensorBias,
};
use crate::schema::Valid;
use crate::vehicle::VehicleScale;

crate::config_struct! {
    /// Overrides of the paper scenario and its controllers for one run.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RunOptions: "run option" {
        /// RK4 substeps per control step.
        substeps: usize = DEFAULT_SUBSTEPS; "1"; Valid::closed(1.0, MAX_SUBSTEPS as f64),
        /// Number of control steps of 0.01 s (3600: the paper's 36 s).
        steps: usize = PAPER_STEPS; "control steps"; Valid::closed(1.0, MAX_STEPS as f64),
        /// How torque commands become moments: `mfac` (the paper's rudder MFAC loop) or
        /// `ideal` (the command acts directly as a moment; the rudders stay at 0).
        actuator: Actuation = Actuation::RudderMfac; ""; Valid::Any,
        /// Standard deviation of the Gaussian noise on each measured Euler angle.
        sensor_angle_std: f64 = 0.0; "rad"; SENSOR_STD_RANGE,
        /// Standard deviation of the Gaussian noise on each measured body rate.
        sensor_rate_std: f64 = 0.0; "rad/s"; SENSOR_STD_RANGE,
        /// Measurement delay: the controllers see the state of this many control steps ago.
        delay_steps: usize = 0; "control steps"; Valid::closed(0.0, MAX_DELAY_STEPS as f64),
        /// Input delay: the torque command reaches the rudder loop this many control steps late
        /// (the paper's "input delay"; `delay_steps` is the measurement's).
        input_delay_steps: usize = 0; "control steps"; Valid::closed(0.0, MAX_DELAY_STEPS as f64),
        /// A constant bias on each measured Euler angle.
        sensor_bias: SensorBias = SensorBias::default(); ""; Valid::Any,
        /// Multiplicative uncertainty on the vehicle (1: the nominal `paper-surrogate`).
        vehicle_scale: VehicleScale = VehicleScale::default(); ""; Valid::Any,
        /// Rudder deflection limit; the rudder loop's own limit follows it.
        rudder_limit: f64 = 0.52; "rad"; RUDDER_LIMIT_RANGE,
        /// Time constant of a first-order rudder lag (0: none, the paper).
        rudder_lag: f64 = 0.0; "s"; RUDDER_LAG_RANGE,
        /// Rudder rate limit (inf: none, the paper).
        rudder_rate_limit: f64 = f64::INFINITY; "rad/s"; RUDDER_RATE_LIMIT_RANGE,
        /// Include the `-dJ/dt omega` term of a body whose inertia changes, which the paper omits.
        inertia_rate_term: bool = false; ""; Valid::Any,
        /// The controllers' gains (the paper's Tables 3-5 unless overridden).
        gains: GainSet = GainSet::paper(); ""; Valid::Any,
        /// The gains in force from the scenario's first fault onset on (effectiveness or
        /// disturbance, whichever sets in first), switched at the step the fault sets in with every
        /// loop's estimate kept: a two-piece gain set; from Python, anything `gains` takes. None: the
        /// gains never change. A run without a fault never uses it.
        fault_gains: Option<GainSet> = None; ""; Valid::Any,
        /// Hidden conditions (vehicle scales, delays, sensor noise and bias, faults) drawn per
        /// scenario from its noise seed: a named dispersion, a spec table or, from Python, a JSON
        /// or TOML file (see `docs/conditions.md`); `none` draws nothing.
        dispersion: Dispersion = Dispersion::none(); ""; Valid::Any,
    }
}

impl RunOptions {
    /// The paper's Case `case` flown by `law` with these options. Refused when the case is
    /// unknown or an option is out of range.
    pub fn build(&self, case: u32, law: AttitudeLaw) -> Result<(Scenario, ControllerConfig)> {
        self.build_on(Scenario::paper(case)?, law)
    }

    /// `scenario` (the paper's case or a random one) with these options, flown by `law`. Every
    /// option replaces the scenario's own value (its length too), so a random scenario must have
    /// been drawn for [`RunOptions::steps`]. Refused when an option is out of range.
    pub fn build_on(&self, mut scenario: Scenario, law: AttitudeLaw) -> Result<(Scenario, ControllerConfig)> {
        scenario.substeps = self.substeps;
        scenario.steps = self.steps;
        scenario.sensor_noise.angle_std = self.sensor_angle_std;
        scenario.sensor_noise.rate_std = self.sensor_rate_std;
        scenario.delay_steps = self.delay_steps;
        scenario.input_delay_steps = self.input_delay_steps;
        scenario.sensor_noise.angle_bias = self.sensor_bias.to_array();
        scenario.plant.vehicle = self.vehicle_scale.apply(&scenario.plant.vehicle);
        scenario.actuator.limit = self.rudder_limit;
        scenario.actuator.time_constant = self.rudder_lag;
        scenario.actuator.rate_limit = self.rudder_rate_limit;
        scenario.plant.options.inertia_rate_term = self.inertia_rate_term;
        let config = ControllerConfig {
            actuation: self.actuator,
            gains: self.gains,
            fault_gains: self.fault_gains,
            ..ControllerConfig::paper(law)
        };
        scenario.validate()?;
        config.validate()?;
        Ok((scenario, config))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Actuator;
    use crate::schema::{Configurable, Value};

    #[test]
    fn the_defaults_are_the_paper_scenario() {
        let (scenario, config) = RunOptions::default().build(2, AttitudeLaw::Mmfac).unwrap();
        assert_eq!(scenario, Scenario::paper(2).unwrap());
        assert_eq!(config, ControllerConfig::paper(AttitudeLaw::Mmfac));
        assert_eq!(RunOptions::default().rudder_limit, Actuator::default().limit);
    }

    #[test]
    fn ranges_are_the_scenarios() {
        let mut o = RunOptions::default();
        for (name, bad) in [
            ("substeps", Value::Int(0)),
            ("substeps", Value::Int(MAX_SUBSTEPS as i128 + 1)),
            ("delay_steps", Value::Int(MAX_DELAY_STEPS as i128 + 1)),
            ("rudder_limit", Value::Float(1.5)),
            ("rudder_lag", Value::Float(-1.0)),
            ("rudder_rate_limit", Value::Float(0.0)),
            ("steps", Value::Int(0)),
            ("steps", Value::Int(i128::from(u64::MAX))),
        ] {
            let err = o.set(name, &bad).unwrap_err();
            assert!(err.to_string().starts_with(name), "{err}");
        }
        assert_eq!(o, RunOptions::default());
        o.set("gains.mmfac.pitch.rho1", &Value::Float(0.02)).unwrap();
        let (_, config) = o.build(1, AttitudeLaw::Mmfac).unwrap();
        assert_eq!(config.gains.mmfac.pitch.rho1, 0.02);
        assert_eq!(config.fault_gains, None);
    }

    #[test]
    fn fault_gains_reach_the_config_and_a_bad_one_is_refused_by_name() {
        let mut o = RunOptions::default();
        let table = Value::Table(vec![("mmfac.pitch.rho1".into(), Value::Float(0.02))]);
        o.set("fault_gains", &table).unwrap();
        let (_, config) = o.build(1, AttitudeLaw::Mmfac).unwrap();
        assert_eq!(config.fault_gains.unwrap().mmfac.pitch.rho1, 0.02);
        assert_eq!(config.gains, GainSet::paper());
        let bad = Value::Table(vec![("mmfac.pitch.rho1".into(), Value::Float(-1.0))]);
        let err = o.set("fault_gains", &bad).unwrap_err();
        assert!(err.to_string().starts_with("fault_gains.mmfac.pitch.rho1"), "{err}");
        o.set("fault_gains", &Value::None).unwrap();
        assert_eq!(o, RunOptions::default());
    }
}
