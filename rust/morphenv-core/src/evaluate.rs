//! Many closed-loop episodes at once, indices only: every gain set of a list flown on every
//! scenario of a list, across threads. What tuners and scorers call ([`evaluate_gains`]).
//!
//! An episode here is exactly the run `simulate` makes of the same scenario, controller, gains
//! and options (the same [`Simulation`], stepped to its end), minus the trajectory: the indices
//! and the termination are bit for bit those of `simulate`. Each episode is independent of the
//! others and is written to its own slot, so the result does not depend on the thread count or
//! on the order in which threads pick episodes.

use std::sync::atomic::AtomicBool;

use crate::conditions::Conditions;
use crate::error::{Error, Result};
use crate::gains::GainSet;
use crate::indices::Indices;
use crate::pool::parallel_map;
use crate::randomize::{Randomization, random_episode};
use crate::scenario::{Scenario, Termination, attitude_error};
use crate::sim::{AttitudeLaw, ControllerConfig, RunOptions, Simulation, TorqueInput};

// The fingerprint was first declared here: the path stays.
pub use crate::fingerprint::{scenario_fingerprint, scenario_fingerprint_with};

/// Most episodes (gain sets x scenarios) one call runs: bounds the result's allocation.
pub const MAX_EPISODES: usize = 100_000_000;
/// Most threads one call may ask for.
pub const MAX_THREADS: usize = 1024;

/// Which scenario an episode flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioRef {
    /// The paper's Case `case` (1 or 2), sensor noise seeded `seed` (as `simulate(case, seed)`).
    Paper {
        /// 1 (no disturbance) or 2 (eq. 43's disturbance).
        case: u32,
        /// The sensor-noise seed.
        seed: u64,
    },
    /// The random scenario an env's `reset(seed)` draws (default [`Randomization`]).
    Random {
        /// The reset seed.
        seed: u64,
    },
}

impl ScenarioRef {
    /// The scenario kinds [`ScenarioRef::by_name`] accepts, as the Python API spells them.
    pub const KINDS: [&'static str; 2] = ["paper", "random"];

    /// The scenario the user's words name: `("paper", case, seed)` is the paper's Case `case`
    /// with sensor noise seeded `seed`, `("random", _, seed)` the random scenario of an env's
    /// `reset(seed)` (the case is not read). Any other kind is refused as `scenario`, listing
    /// [`ScenarioRef::KINDS`]; the case is checked when the scenario is built.
    pub fn by_name(kind: &str, case: u32, seed: u64) -> Result<Self> {
        match kind {
            "paper" => Ok(ScenarioRef::Paper { case, seed }),
            "random" => Ok(ScenarioRef::Random { seed }),
            other => Err(Error::unknown("scenario", other, &Self::KINDS)),
        }
    }

    /// The scenario with `options` applied (its dispersion's conditions drawn from the noise
    /// seed, see [`ScenarioRef::build_with_conditions`]), its controller config for `law` and the
    /// noise seed.
    pub fn build(&self, options: &RunOptions, law: AttitudeLaw) -> Result<(Scenario, ControllerConfig, u64)> {
        self.build_with_conditions(options, law).map(|(s, c, seed, _)| (s, c, seed))
    }

    /// [`ScenarioRef::build`] and the conditions drawn (None without a dispersion). The conditions
    /// of a scenario are `options.dispersion.draw(noise seed)`: the paper case's noise seed, the
    /// random scenario's (a pure function of its reset seed), the same rule as an env's episodes.
    pub fn build_with_conditions(
        &self,
        options: &RunOptions,
        law: AttitudeLaw,
    ) -> Result<(Scenario, ControllerConfig, u64, Option<Conditions>)> {
        let (mut scenario, config, noise_seed) = match *self {
            ScenarioRef::Paper { case, seed } => {
                let (scenario, config) = options.build(case, law)?;
                (scenario, config, seed)
            }
            ScenarioRef::Random { seed } => {
                let episode = random_episode(&Randomization::default(), options.steps, seed)?;
                let (scenario, config) = options.build_on(episode.scenario, law)?;
                (scenario, config, episode.noise_seed)
            }
        };
        if options.dispersion.is_none() {
            return Ok((scenario, config, noise_seed, None));
        }
        options
            .dispersion
            .check_duration(scenario.steps as f64 * scenario.dt)
            .map_err(|e| e.within("dispersion"))?;
        let conditions = options.dispersion.draw(noise_seed);
        conditions.apply(&mut scenario).map_err(|e| e.within("dispersion"))?;
        scenario.validate()?;
        Ok((scenario, config, noise_seed, Some(conditions)))
    }
}

/// How one episode went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeOutcome {
    /// ASE, ATAE, TEC over the steps flown (up to the divergence, if any).
    pub indices: Indices,
    /// Why it ended ([`Termination::None`]: it flew to the end).
    pub termination: Termination,
    /// Control steps flown.
    pub steps: usize,
}

/// Runs one episode to its end (or divergence) without recording it.
pub fn run_episode(scenario: Scenario, config: ControllerConfig, noise_seed: u64) -> Result<EpisodeOutcome> {
    let mut sim = Simulation::new(scenario, config, noise_seed)?;
    while !sim.is_done() {
        sim.step(TorqueInput::Controller)?;
    }
    Ok(EpisodeOutcome {
        indices: sim.indices(),
        termination: sim.termination(),
        steps: sim.step_index(),
    })
}

/// Flies every gain set of `gain_sets` on every scenario of `scenarios` with `law` and
/// `options` (whose own `gains` are replaced by each gain set; their `fault_gains` stay), on `threads` threads (0: one per
/// core), and returns the outcomes gain set by gain set: episode `(g, s)` at `g * scenarios.len()
/// + s`.
///
/// Everything is checked before the first episode runs: each gain set, each scenario with the
/// options, the sizes. `cancel` is read before every episode: once it is set, no new episode
/// starts, and the call returns a [`Error::State`] named `evaluate_gains` after the running ones
/// finish.
pub fn evaluate_gains(
    law: AttitudeLaw,
    options: &RunOptions,
    gain_sets: &[GainSet],
    scenarios: &[ScenarioRef],
    threads: usize,
    cancel: &AtomicBool,
) -> Result<Vec<EpisodeOutcome>> {
    let episodes = gain_sets.len().saturating_mul(scenarios.len());
    if episodes > MAX_EPISODES {
        return Err(Error::invalid(
            "episodes",
            episodes,
            format!("[0, {MAX_EPISODES}] (gain sets x scenarios)"),
        ));
    }
    check_threads(threads)?;
    for (g, gains) in gain_sets.iter().enumerate() {
        gains.validate().map_err(|e| e.within(&format!("gain_sets[{g}]")))?;
    }
    let built = scenarios
        .iter()
        .enumerate()
        .map(|(s, r)| r.build(options, law).map_err(|e| e.within(&format!("scenarios[{s}]"))))
        .collect::<Result<Vec<_>>>()?;
    parallel_map("evaluate_gains", episodes, threads, cancel, |i| {
        let (g, s) = (i / scenarios.len(), i % scenarios.len());
        let (scenario, config, noise_seed) = &built[s];
        let config = ControllerConfig {
            gains: gain_sets[g],
            ..*config
        };
        run_episode(scenario.clone(), config, *noise_seed)
    })
}

/// One run of [`evaluate_runs`]: a scenario and the options it is flown with (gains included).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// The scenario.
    pub scenario: ScenarioRef,
    /// Everything else: gains, sensors, delays, actuator, vehicle uncertainty.
    pub options: RunOptions,
}

/// How one run of [`evaluate_runs`] went.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Its indices, termination and length.
    pub episode: EpisodeOutcome,
    /// The largest `|attitude error|` per channel (roll, yaw, pitch) over the steps flown, rad.
    pub peak_error: [f64; 3],
    /// The signed attitude error of every `record_every`-th control step (steps 0, `record_every`,
    /// ...) up to the end or the divergence, rad; empty when not recorded.
    pub errors: Vec<[f32; 3]>,
}

/// Flies every run of `runs` with `law` across `threads` threads (0: one per core), each with
/// its own options, recording the indices, the peak attitude error per channel and, when
/// `record_every > 0`, the attitude error every `record_every` control steps. Run `r` is
/// exactly the run `simulate` makes of the same scenario and options; the result does not depend
/// on the thread count. Checks every run before the first starts; `cancel` as in
/// [`evaluate_gains`].
pub fn evaluate_runs(
    law: AttitudeLaw,
    runs: &[RunSpec],
    threads: usize,
    record_every: usize,
    cancel: &AtomicBool,
) -> Result<Vec<RunOutcome>> {
    if runs.len() > MAX_EPISODES {
        return Err(Error::invalid("runs", runs.len(), format!("[0, {MAX_EPISODES}]")));
    }
    check_threads(threads)?;
    if record_every > crate::scenario::MAX_STEPS {
        return Err(Error::invalid(
            "record_every",
            record_every,
            format!("[0, {}]", crate::scenario::MAX_STEPS),
        ));
    }
    let built = runs
        .iter()
        .enumerate()
        .map(|(r, run)| run.scenario.build(&run.options, law).map_err(|e| e.within(&format!("runs[{r}]"))))
        .collect::<Result<Vec<_>>>()?;
    // Sizes before allocation: every recorded run holds at most ceil(steps / record_every) samples.
    if record_every > 0 {
        let samples: usize = built.iter().map(|(s, _, _)| s.steps.div_ceil(record_every)).sum();
        if samples > MAX_RECORDED_SAMPLES {
            return Err(Error::invalid(
                "record_every",
                record_every,
                format!("large enough that the runs record at most {MAX_RECORDED_SAMPLES} samples (these would record {samples})"),
            ));
        }
    }
    parallel_map("evaluate_runs", runs.len(), threads, cancel, |r| {
        let (scenario, config, noise_seed) = &built[r];
        let mut sim = Simulation::new(scenario.clone(), config.clone(), *noise_seed)?;
        let mut peak = [0.0f64; 3];
        let mut errors = Vec::with_capacity(if record_every > 0 {
            scenario.steps.div_ceil(record_every)
        } else {
            0
        });
        while !sim.is_done() {
            let k = sim.step_index();
            // The error the step's row would record (state and reference at t_k), read before the
            // step, so that the row itself is never built.
            let error = attitude_error(sim.state(), sim.reference_at(k));
            sim.step(TorqueInput::Controller)?;
            for c in 0..3 {
                peak[c] = peak[c].max(error[c].abs());
            }
            if record_every > 0 && k % record_every == 0 {
                errors.push(error.map(|e| e as f32));
            }
        }
        Ok(RunOutcome {
            episode: EpisodeOutcome {
                indices: sim.indices(),
                termination: sim.termination(),
                steps: sim.step_index(),
            },
            peak_error: peak,
            errors,
        })
    })
}

/// Most attitude-error samples (3 values each) one [`evaluate_runs`] call records: 1.2 GB of f32.
pub const MAX_RECORDED_SAMPLES: usize = 100_000_000;

/// `threads` in `[0, MAX_THREADS]`.
fn check_threads(threads: usize) -> Result<()> {
    if threads > MAX_THREADS {
        return Err(Error::invalid("threads", threads, format!("[0, {MAX_THREADS}] (0: one per core)")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short() -> RunOptions {
        RunOptions {
            steps: 200,
            ..RunOptions::default()
        }
    }

    #[test]
    fn an_episode_is_simulate_bit_for_bit_whatever_the_threads() {
        let options = short();
        let mut tuned = GainSet::paper();
        tuned.mmfac.roll.rho1 *= 2.0;
        let gains = [GainSet::paper(), tuned];
        let scenarios = [
            ScenarioRef::Paper { case: 2, seed: 0 },
            ScenarioRef::Random { seed: 7 },
            ScenarioRef::Random { seed: 2_000_000_000 },
        ];
        let never = AtomicBool::new(false);
        let one = evaluate_gains(AttitudeLaw::Mmfac, &options, &gains, &scenarios, 1, &never).unwrap();
        let three = evaluate_gains(AttitudeLaw::Mmfac, &options, &gains, &scenarios, 3, &never).unwrap();
        assert_eq!(one, three);
        for (g, gains) in gains.iter().enumerate() {
            for (s, r) in scenarios.iter().enumerate() {
                let o = RunOptions {
                    gains: *gains,
                    ..options.clone()
                };
                let (scenario, config, seed) = r.build(&o, AttitudeLaw::Mmfac).unwrap();
                let traj = Simulation::new(scenario, config, seed).unwrap().run();
                let got = one[g * scenarios.len() + s];
                assert_eq!(got.indices, traj.indices);
                assert_eq!(got.termination, traj.termination);
                assert_eq!(got.steps, traj.rows());
            }
        }
        assert_ne!(one[0].indices, one[3].indices, "the gain sets differ");
    }

    #[test]
    fn a_random_reference_is_the_episode_an_env_reset_draws() {
        use crate::env::{Env, EnvConfig, ScenarioKind};
        let config = EnvConfig {
            scenario: ScenarioKind::Random,
            ..EnvConfig::default()
        };
        let mut env = Env::new(config).unwrap();
        env.reset(Some(123));
        let (scenario, _, _) = ScenarioRef::Random { seed: 123 }
            .build(&RunOptions::default(), AttitudeLaw::Mmfac)
            .unwrap();
        assert_eq!(scenario_fingerprint(&scenario), scenario_fingerprint(env.simulation().scenario()));
        assert_eq!(&scenario, env.simulation().scenario());
    }

    #[test]
    fn refusals_name_the_culprit_and_run_nothing() {
        let never = AtomicBool::new(false);
        let mut bad = GainSet::paper();
        bad.mmfac.yaw.rho1 = -1.0;
        let err = evaluate_gains(
            AttitudeLaw::Mmfac,
            &short(),
            &[GainSet::paper(), bad],
            &[ScenarioRef::Random { seed: 1 }],
            1,
            &never,
        )
        .unwrap_err();
        assert!(err.name().starts_with("gain_sets[1]"), "{err}");
        let err = evaluate_gains(
            AttitudeLaw::Mmfac,
            &short(),
            &[GainSet::paper()],
            &[ScenarioRef::Paper { case: 3, seed: 0 }],
            1,
            &never,
        )
        .unwrap_err();
        assert!(err.name().starts_with("scenarios[0]"), "{err}");
        let err = evaluate_gains(AttitudeLaw::Mmfac, &short(), &[], &[], MAX_THREADS + 1, &never).unwrap_err();
        assert_eq!(err.name(), "threads");
    }

    #[test]
    fn a_cancelled_call_starts_no_episode() {
        let cancelled = AtomicBool::new(true);
        let err = evaluate_gains(
            AttitudeLaw::Mmfac,
            &short(),
            &[GainSet::paper()],
            &[ScenarioRef::Random { seed: 1 }],
            2,
            &cancelled,
        )
        .unwrap_err();
        assert!(matches!(err, Error::State { .. }), "{err}");
    }

    #[test]
    fn a_run_is_simulate_bit_for_bit_with_its_own_options() {
        let mut noisy = short();
        noisy.sensor_angle_std = 1e-4;
        noisy.input_delay_steps = 2;
        noisy.vehicle_scale.inertia_y = 1.1;
        noisy.sensor_bias.pitch = 0.01;
        let runs = [
            RunSpec {
                scenario: ScenarioRef::Paper { case: 2, seed: 3 },
                options: noisy.clone(),
            },
            RunSpec {
                scenario: ScenarioRef::Random { seed: 11 },
                options: short(),
            },
        ];
        let never = AtomicBool::new(false);
        let got = evaluate_runs(AttitudeLaw::PdMfac, &runs, 2, 7, &never).unwrap();
        assert_eq!(got, evaluate_runs(AttitudeLaw::PdMfac, &runs, 1, 7, &never).unwrap());
        for (run, out) in runs.iter().zip(&got) {
            let (scenario, config, seed) = run.scenario.build(&run.options, AttitudeLaw::PdMfac).unwrap();
            let traj = Simulation::new(scenario, config, seed).unwrap().run();
            assert_eq!(out.episode.indices, traj.indices);
            assert_eq!(out.episode.steps, traj.rows());
            assert_eq!(out.errors.len(), traj.rows().div_ceil(7));
            let column = |name: &str| traj.column(name).unwrap().to_vec();
            let angles = [column("gamma"), column("psi"), column("phi")];
            let references = [column("gamma_ref"), column("psi_ref"), column("phi_ref")];
            let mut peak = [0.0f64; 3];
            for k in 0..traj.rows() {
                let e: [f64; 3] = std::array::from_fn(|c| references[c][k] - angles[c][k]);
                (0..3).for_each(|c| peak[c] = peak[c].max(e[c].abs()));
                if k % 7 == 0 {
                    assert_eq!(out.errors[k / 7], e.map(|v| v as f32));
                }
            }
            assert_eq!(out.peak_error, peak);
        }
        assert_ne!(got[0].episode.indices, {
            let (s, c, seed) = runs[0].scenario.build(&short(), AttitudeLaw::PdMfac).unwrap();
            run_episode(s, c, seed).unwrap().indices
        });
    }

    #[test]
    fn a_scenario_is_named_by_its_kind_and_an_unknown_kind_lists_the_valid_ones() {
        assert_eq!(
            ScenarioRef::by_name("paper", 2, 5).unwrap(),
            ScenarioRef::Paper { case: 2, seed: 5 }
        );
        assert_eq!(ScenarioRef::by_name("random", 9, 5).unwrap(), ScenarioRef::Random { seed: 5 });
        let err = ScenarioRef::by_name("moon", 1, 0).unwrap_err();
        assert_eq!(err.name(), "scenario");
        assert_eq!(err, Error::unknown("scenario", "moon", &["paper", "random"]));
    }
}
