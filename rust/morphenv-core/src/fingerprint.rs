//! Fingerprints: version-stable digests that pin what a scenario is, so that a suite can check
//! that the scenarios it flies are still the ones its results were scored on.
//!
//! The hash is 64-bit FNV-1a over little-endian bytes and IEEE bits: simple, fixed by its
//! definition, and independent of the standard library's `Hasher`, whose output may change
//! between Rust releases.

use crate::scenario::Scenario;

/// A digest of what `scenario` makes the vehicle meet: its length and steps, initial state,
/// sensors, actuator, and at every control step the span, its rate, the disturbance and the
/// reference. Two scenarios with the same fingerprint fly the same episode for the same
/// controller; a change in the randomiser that changes any drawn scenario changes it. 64-bit
/// FNV-1a over the values' IEEE bits, so it does not change with the crate's version.
pub fn scenario_fingerprint(scenario: &Scenario) -> u64 {
    let mut hash = Fnv1a::default();
    hash.u64(scenario.steps as u64);
    hash.u64(scenario.substeps as u64);
    hash.u64(scenario.delay_steps as u64);
    hash.f64(scenario.dt);
    scenario.initial_state.iter().for_each(|&v| hash.f64(v));
    hash.f64(scenario.sensor_noise.angle_std);
    hash.f64(scenario.sensor_noise.rate_std);
    hash.f64(scenario.actuator.limit);
    hash.f64(scenario.actuator.time_constant);
    hash.f64(scenario.actuator.rate_limit);
    for k in 0..scenario.steps {
        let t = scenario.time(k);
        let inputs = scenario.stage_inputs(t);
        hash.f64(inputs.span);
        hash.f64(inputs.span_rate);
        inputs.disturbance.iter().for_each(|&v| hash.f64(v));
        scenario.reference.at(t).iter().for_each(|&v| hash.f64(v));
    }
    hash.0
}

/// [`scenario_fingerprint`] followed by the drawn `conditions` (vehicle scales, delays, sensors,
/// faults), which the schedules alone do not show; without conditions it is
/// [`scenario_fingerprint`] itself, so every fingerprint of an undispersed scenario stays.
pub fn scenario_fingerprint_with(scenario: &Scenario, conditions: Option<&crate::conditions::Conditions>) -> u64 {
    let base = scenario_fingerprint(scenario);
    match conditions {
        None => base,
        Some(c) => {
            let mut hash = Fnv1a(base);
            c.digest_words().into_iter().for_each(|w| hash.u64(w));
            hash.0
        }
    }
}

struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn u64(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::ScenarioRef;
    use crate::sim::{AttitudeLaw, RunOptions};

    #[test]
    fn fingerprints_tell_scenarios_apart() {
        let build = |r: ScenarioRef| r.build(&RunOptions::default(), AttitudeLaw::Mmfac).unwrap().0;
        let a = scenario_fingerprint(&build(ScenarioRef::Random { seed: 1 }));
        let b = scenario_fingerprint(&build(ScenarioRef::Random { seed: 2 }));
        let c = scenario_fingerprint(&build(ScenarioRef::Paper { case: 1, seed: 0 }));
        let d = scenario_fingerprint(&build(ScenarioRef::Paper { case: 2, seed: 0 }));
        assert_eq!(a, scenario_fingerprint(&build(ScenarioRef::Random { seed: 1 })));
        assert!(a != b && b != c && c != d && a != c);
    }
}
