//! A vehicle tumbling out of control ends its run at a divergence limit. Roll and pitch have no
//! limit of their own, and with the attitude-error and body-rate limits missing, a run spinning
//! round and round "completed" (an early SAC policy: 4 of 20 episodes did, ASE 696,245 rad^2).

use morphenv_core::dynamics::{State, idx};
use morphenv_core::env::{Env, EnvConfig, EnvKind, ScenarioKind};
use morphenv_core::randomize::Randomization;
use morphenv_core::rng::StableRng;
use morphenv_core::scenario::{DivergenceLimits, Scenario, Termination, attitude_error};
use morphenv_core::sim::{Actuation, AttitudeLaw, ControllerConfig, Simulation, TorqueInput};

fn held_torque(actuation: Actuation, torque: [f64; 3]) -> Simulation {
    let mut config = ControllerConfig::paper(AttitudeLaw::Mmfac);
    config.actuation = actuation;
    let mut sim = Simulation::new(Scenario::paper(1).unwrap(), config, 0).unwrap();
    while !sim.is_done() {
        sim.step(TorqueInput::Direct(torque)).unwrap();
    }
    sim
}

#[test]
fn full_roll_torque_held_ends_at_the_body_rate_limit_instead_of_spinning_to_the_end() {
    // Before the limit: 3600 steps, 85,638 deg of roll error, 4030 deg/s, termination "none".
    let sim = held_torque(Actuation::RudderMfac, [200.0, 0.0, 0.0]);
    assert_eq!(sim.termination(), Termination::BodyRate);
    assert!(sim.step_index() < 100, "ended at step {}", sim.step_index());
}

#[test]
fn a_small_roll_torque_held_without_rudders_ends_at_the_attitude_error_limit() {
    // The rate grows slowly enough that the roll passes half a turn of error first.
    let sim = held_torque(Actuation::Ideal, [20.0, 0.0, 0.0]);
    assert_eq!(sim.termination(), Termination::AttitudeError);
    assert!(sim.step_index() < 500, "ended at step {}", sim.step_index());
}

/// The largest attitude error and body rate of `s` against `reference`.
fn peaks(s: &State, reference: [f64; 3]) -> (f64, f64) {
    let error = attitude_error(s, reference).map(f64::abs);
    let rates = [s[idx::OMEGA_X], s[idx::OMEGA_Y], s[idx::OMEGA_Z]].map(f64::abs);
    (error.into_iter().fold(0.0, f64::max), rates.into_iter().fold(0.0, f64::max))
}

#[test]
fn no_torque_env_episode_under_random_torques_runs_to_the_end_tumbling() {
    // Before the limits, 14 of 100 such episodes reached the time limit, roll errors up to 2793 deg.
    let limits = DivergenceLimits::default();
    let mut env = Env::new(EnvConfig {
        kind: EnvKind::Torque,
        scenario: ScenarioKind::Random,
        ..EnvConfig::default()
    })
    .unwrap();
    let mut rng = StableRng::seed_from_u64(7);
    let mut new_reasons = 0;
    for seed in 0..40 {
        env.reset(Some(seed));
        loop {
            let action: Vec<f64> = (0..3).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let r = env.step(&action).unwrap();
            let sim = env.simulation();
            if !r.terminated {
                // What the run flies on with is inside both limits.
                let (error, rate) = peaks(sim.state(), sim.reference_at(sim.step_index()));
                assert!(error <= limits.attitude_error_max && rate <= limits.body_rate_max, "episode {seed}");
            }
            if r.terminated || r.truncated {
                new_reasons += usize::from(matches!(r.termination, Termination::AttitudeError | Termination::BodyRate));
                break;
            }
        }
    }
    assert!(new_reasons > 0, "random torques tumble some episodes past the new limits");
}

#[test]
fn full_torque_on_every_channel_in_a_torque_env_ends_at_the_body_rate_limit() {
    // Before: beta_limit at step 324, after spinning past 180 deg/s from step 81 on.
    let mut env = Env::new(EnvConfig {
        kind: EnvKind::Torque,
        scenario: ScenarioKind::Paper,
        case: Some(1),
        ..EnvConfig::default()
    })
    .unwrap();
    env.reset(Some(0));
    let r = loop {
        let r = env.step(&[1.0; 3]).unwrap();
        if r.terminated || r.truncated {
            break r;
        }
    };
    assert!(r.terminated && r.termination == Termination::BodyRate, "{r:?}");
    assert!(env.step_index() < 100, "ended at step {}", env.step_index());
}

#[test]
fn a_randomization_whose_start_can_be_past_the_attitude_error_limit_of_its_reference_is_refused() {
    assert!(Randomization::default().validate().is_ok());
    let far = Randomization {
        phi_min_deg: -170.0,
        ..Randomization::default()
    };
    let err = far.validate().unwrap_err().to_string();
    assert!(
        err.starts_with("phi_min_deg: ") && err.contains("attitude error limit, 180 deg"),
        "{err}"
    );
}
