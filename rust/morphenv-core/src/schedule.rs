//! What the coming control steps need of a scenario's schedules, computed a chunk of steps at a
//! time: the time, the first substep's stage inputs (morphing and disturbance) and the attitude
//! reference depend on the step alone, not on the state, so a chunk evaluates them together, its
//! sinusoids lane by lane in SIMD registers. Bit for bit the values of the per-step calls
//! ([`Scenario::time`], [`Scenario::substep_inputs`], [`AttitudeReference::at`]).
//!
//! [`AttitudeReference::at`]: crate::scenario::AttitudeReference::at

use crate::dynamics::StageInputs;
use crate::scenario::Scenario;

/// Steps a chunk holds.
pub(crate) const CHUNK: usize = 16;

/// The schedules at one control step `k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ScheduledStep {
    /// `scenario.time(k)`, s.
    pub t: f64,
    /// `scenario.substep_inputs(t, dt / substeps)`: the first RK4 substep's stage inputs.
    pub inputs: [StageInputs; 3],
    /// `[gamma, psi, phi]` (body-axis order) desired at `t`, rad.
    pub reference: [f64; 3],
    /// `[gamma, psi, phi]` desired at step `k + 1`, the controllers' target, rad.
    pub next_reference: [f64; 3],
}

/// The schedules of [`CHUNK`] consecutive steps of one scenario, lane by lane (`[..][step]`):
/// a fill computes them in SIMD registers and writes them as they come.
#[derive(Debug, Clone)]
pub(crate) struct Schedule {
    /// Step of lane 0; [`Schedule::EMPTY`] before the first fill.
    first: usize,
    t: [f64; CHUNK],
    /// `[stage][step]`.
    span: [[f64; CHUNK]; 3],
    span_rate: [[f64; CHUNK]; 3],
    /// `[stage][channel][step]`.
    disturbance: [[[f64; CHUNK]; 3]; 3],
    /// `[gamma, psi, phi][step]`, one step more than the chunk: the last one's `next_reference`.
    reference: [[f64; CHUNK + 1]; 3],
}

impl Default for Schedule {
    fn default() -> Self {
        Schedule {
            first: Schedule::EMPTY,
            t: [0.0; CHUNK],
            span: [[0.0; CHUNK]; 3],
            span_rate: [[0.0; CHUNK]; 3],
            disturbance: [[[0.0; CHUNK]; 3]; 3],
            reference: [[0.0; CHUNK + 1]; 3],
        }
    }
}

impl Schedule {
    /// A `first` from which every step `k` below it is further than a chunk: `k - EMPTY` wraps
    /// round to `k + CHUNK + 1`.
    const EMPTY: usize = usize::MAX - CHUNK;

    /// Step `k` of `scenario`, which must be the scenario of every earlier call; filled from `k`
    /// on when `k` is not in the chunk held.
    #[inline(always)]
    pub(crate) fn at(&mut self, scenario: &Scenario, k: usize) -> ScheduledStep {
        let mut lane = k.wrapping_sub(self.first);
        if lane >= CHUNK {
            fill(self, scenario, k);
            lane = 0;
        }
        ScheduledStep {
            t: self.t[lane],
            inputs: [0, 1, 2].map(|stage| StageInputs {
                span: self.span[stage][lane],
                span_rate: self.span_rate[stage][lane],
                disturbance: [0, 1, 2].map(|c| self.disturbance[stage][c][lane]),
            }),
            reference: [0, 1, 2].map(|a| self.reference[a][lane]),
            next_reference: [0, 1, 2].map(|a| self.reference[a][lane + 1]),
        }
    }
}

with_x86_64_v3! {
    /// Steps `k0..k0 + CHUNK` of `scenario` into `schedule`.
    #[inline(never)]
    fn fill(schedule: &mut Schedule, scenario: &Scenario, k0: usize) -> () {
        let h = scenario.dt / scenario.substeps as f64;
        let t: [f64; CHUNK] = std::array::from_fn(|j| scenario.time(k0 + j));
        schedule.t = t;

        // As `substep_inputs` computes them.
        schedule.span_rate = [[0.0; CHUNK]; 3];
        if let Some(held) = scenario.morphing.held_over(t[0], t[CHUNK - 1] + h) {
            schedule.span = [[held; CHUNK]; 3];
        } else {
            for (j, &t0) in t.iter().enumerate() {
                for (stage, value) in scenario.morphing.at_ascending([t0, t0 + 0.5 * h, t0 + h]).into_iter().enumerate() {
                    (schedule.span[stage][j], schedule.span_rate[stage][j]) = value;
                }
            }
        }

        // The terms summed in order, as `substep_inputs` sums them.
        let disturbance = &mut schedule.disturbance;
        *disturbance = [[[0.0; CHUNK]; 3]; 3];
        for term in &scenario.disturbance {
            if term.add_over_substeps(&t, h, disturbance) {
                continue;
            }
            for (j, &t0) in t.iter().enumerate() {
                let mut stages = [StageInputs {
                    span: 0.0,
                    span_rate: 0.0,
                    disturbance: [0.0; 3],
                }; 3];
                for (stage, inputs) in stages.iter_mut().enumerate() {
                    inputs.disturbance = [0, 1, 2].map(|c| disturbance[stage][c][j]);
                }
                term.add_over_substep(t0, h, &mut stages);
                for (stage, inputs) in stages.iter().enumerate() {
                    for (c, &d) in inputs.disturbance.iter().enumerate() {
                        disturbance[stage][c][j] = d;
                    }
                }
            }
        }

        // Piecewise constant: within one segment over the whole chunk, one search does.
        let reference = &scenario.reference;
        let first = reference.segment_at(t[0]);
        if first == reference.segment_at(scenario.time(k0 + CHUNK)) {
            let attitude = reference.segments[first].1;
            for (r, &x) in schedule.reference.iter_mut().zip(&attitude) {
                *r = [x; CHUNK + 1];
            }
        } else {
            for j in 0..=CHUNK {
                let attitude = reference.at(scenario.time(k0 + j));
                for (r, &x) in schedule.reference.iter_mut().zip(&attitude) {
                    r[j] = x;
                }
            }
        }
        schedule.first = k0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::StableRng;
    use crate::scenario::{BandLimitedNoise, DisturbanceTerm, MorphSegment, RampShape};

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn assert_matches_per_step_calls(scenario: &Scenario, steps: impl Iterator<Item = usize>) {
        let h = scenario.dt / scenario.substeps as f64;
        let mut schedule = Schedule::default();
        for k in steps {
            let got = schedule.at(scenario, k);
            let t = scenario.time(k);
            let inputs = scenario.substep_inputs(t, h);
            assert_eq!(got.t.to_bits(), t.to_bits(), "step {k}");
            for (g, w) in got.inputs.iter().zip(&inputs) {
                let flat = |s: &StageInputs| [s.span, s.span_rate, s.disturbance[0], s.disturbance[1], s.disturbance[2]];
                assert_eq!(bits(&flat(g)), bits(&flat(w)), "step {k}");
            }
            assert_eq!(bits(&got.reference), bits(&scenario.reference.at(t)), "step {k}");
            assert_eq!(
                bits(&got.next_reference),
                bits(&scenario.reference.at(scenario.time(k + 1))),
                "step {k}"
            );
        }
    }

    #[test]
    fn the_paper_schedules_match_the_per_step_calls_bit_for_bit() {
        for case in [1, 2] {
            let scenario = Scenario::paper(case).unwrap();
            assert_matches_per_step_calls(&scenario, 0..scenario.steps + 40);
        }
    }

    #[test]
    fn every_kind_of_term_matches_the_per_step_calls_bit_for_bit() {
        let mut scenario = Scenario::paper(2).unwrap();
        scenario.substeps = 3;
        scenario.morphing.segments.push(MorphSegment {
            onset: 30.0,
            duration: 0.004,
            target: 1.2,
            shape: RampShape::Linear,
        });
        let mut rng = StableRng::seed_from_u64(7);
        scenario.disturbance.extend([
            DisturbanceTerm::Step {
                onset: 13.0,
                amplitude: [1.0, -2.0, 3.0],
            },
            DisturbanceTerm::Noise(BandLimitedNoise::new([0.5, 1.0, 2.0], 3.0, 9, &mut rng).unwrap()),
            // Too fast for the angle-addition series: evaluated step by step.
            DisturbanceTerm::Sinusoid {
                bias: [0.1, 0.0, -0.1],
                amplitude: [4.0, 5.0, 6.0],
                frequency: 10.0,
                phase: 0.3,
            },
            // Arguments beyond the reduction `sin_cos` does itself.
            DisturbanceTerm::Sinusoid {
                bias: [0.0; 3],
                amplitude: [1.0; 3],
                frequency: 0.5,
                phase: 1.0e6,
            },
        ]);
        scenario.validate().unwrap();
        assert_matches_per_step_calls(&scenario, 0..scenario.steps);
        // Out of order, as a reset and a jump back would ask.
        assert_matches_per_step_calls(&scenario, [5, 4, 3000, 17, 16, 15, 0].into_iter());
    }
}
