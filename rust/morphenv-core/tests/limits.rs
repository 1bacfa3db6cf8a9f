//! Every size and count a user sets is bounded, and refused with the bound in the message before
//! anything is allocated (a wrapped capacity once made `simulate(steps=2**63)` write past its
//! buffer, and `steps=10**9` aborted on a failed allocation).

use morphenv_core::batch::{AutoReset, EnvBatch, MAX_NUM_ENVS};
use morphenv_core::env::{Env, EnvConfig};
use morphenv_core::randomize::{Randomization, random_scenario};
use morphenv_core::rng::StableRng;
use morphenv_core::scenario::{BandLimitedNoise, MAX_DELAY_STEPS, MAX_STEPS, MAX_SUBSTEPS, Scenario};
use morphenv_core::sim::{AttitudeLaw, ControllerConfig, Row, Simulation, Trajectory, integrate_open_loop};

fn refusal_of(scenario: Scenario) -> String {
    match Simulation::new(scenario, ControllerConfig::paper(AttitudeLaw::Mmfac), 0) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_scenario_with_more_steps_than_the_bound_is_refused_naming_it() {
    for steps in [1usize << 63, 1_000_000_000, MAX_STEPS + 1, usize::MAX, 0] {
        let err = refusal_of(Scenario {
            steps,
            ..Scenario::default()
        });
        assert!(err.starts_with(&format!("steps = {steps} ")), "{err}");
        assert!(err.contains(&format!("[1, {MAX_STEPS}]")), "{err}");
    }
    let longest = Scenario {
        steps: MAX_STEPS,
        ..Scenario::default()
    };
    assert!(longest.validate().is_ok());
}

#[test]
fn substeps_and_delay_beyond_their_bounds_are_refused_naming_them() {
    let err = refusal_of(Scenario {
        substeps: MAX_SUBSTEPS + 1,
        ..Scenario::default()
    });
    assert!(
        err.contains(&format!("substeps = {} ", MAX_SUBSTEPS + 1)) && err.contains(&format!("[1, {MAX_SUBSTEPS}]")),
        "{err}"
    );
    let err = refusal_of(Scenario {
        delay_steps: usize::MAX,
        ..Scenario::default()
    });
    assert!(err.contains(&format!("[0, {MAX_DELAY_STEPS}]")), "{err}");
}

#[test]
fn episode_length_and_decision_interval_beyond_the_bound_are_refused_naming_it() {
    for (name, config) in [
        (
            "episode_steps",
            EnvConfig {
                episode_steps: Some(1 << 63),
                ..EnvConfig::default()
            },
        ),
        (
            "decision_interval",
            EnvConfig {
                decision_interval: MAX_STEPS + 1,
                ..EnvConfig::default()
            },
        ),
    ] {
        let err = Env::new(config.clone()).err().expect("refused").to_string();
        assert!(err.starts_with(name) && err.contains(&format!("[1, {MAX_STEPS}]")), "{err}");
        let err = EnvBatch::new(config, 2, AutoReset::NextStep).err().expect("refused").to_string();
        assert!(err.starts_with(name), "{err}");
    }
    let err = random_scenario(&Randomization::default(), 1 << 63, &mut StableRng::seed_from_u64(0))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&format!("[1, {MAX_STEPS}]")), "{err}");
}

#[test]
fn a_batch_of_more_envs_than_the_bound_is_refused_before_any_env_is_built() {
    for num_envs in [MAX_NUM_ENVS + 1, 1 << 40, usize::MAX, 0] {
        let err = EnvBatch::new(EnvConfig::default(), num_envs, AutoReset::NextStep)
            .err()
            .expect("refused")
            .to_string();
        assert!(err.starts_with(&format!("num_envs = {num_envs} ")), "{err}");
        assert!(err.contains(&format!("[1, {MAX_NUM_ENVS}]")), "{err}");
    }
}

#[test]
fn open_loop_rows_and_noise_tones_beyond_their_bounds_are_refused() {
    let err = integrate_open_loop(&Scenario::default(), &vec![[0.0; 3]; MAX_STEPS + 1])
        .unwrap_err()
        .to_string();
    assert!(err.contains(&format!("[0, {MAX_STEPS}] rows")), "{err}");
    let max = BandLimitedNoise::MAX_TONES;
    let err = BandLimitedNoise::new([1.0; 3], 2.0, max + 1, &mut StableRng::seed_from_u64(0))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&format!("[1, {max}]")), "{err}");
    assert!(BandLimitedNoise::new([1.0; 3], 2.0, max, &mut StableRng::seed_from_u64(0)).is_ok());
}

#[test]
fn a_trajectory_asked_for_any_capacity_reserves_at_most_a_runs_rows_and_still_records() {
    // `usize::MAX * 34` once wrapped round to a small buffer that `push` then wrote past.
    for rows in [usize::MAX, 1 << 63, usize::MAX / 34 + 1] {
        let mut traj = Trajectory::with_capacity(rows);
        for k in 0..3 {
            traj.push(&Row {
                t: k as f64,
                ..Row::default()
            });
        }
        assert_eq!(traj.column("t").unwrap(), &[0.0, 1.0, 2.0]);
        assert_eq!(traj.into_column_major().len(), 3 * morphenv_core::sim::COLUMNS.len());
    }
}

#[test]
fn a_reference_interval_under_one_control_step_is_refused_so_an_episode_has_at_most_a_segment_a_step() {
    // 1e-12 s between steps once meant 3.6e13 segments for a 36 s episode: an allocation abort.
    let tiny = Randomization {
        reference_interval_min: 1e-12,
        ..Randomization::default()
    };
    let err = tiny.validate().unwrap_err().to_string();
    assert!(err.starts_with("reference_interval_min = ") && err.contains("[0.01, "), "{err}");
    let shortest = Randomization {
        reference_interval_min: 0.01,
        reference_interval_max: 0.01,
        ..Randomization::default()
    };
    let scenario = random_scenario(&shortest, 3600, &mut StableRng::seed_from_u64(0)).unwrap();
    assert!(scenario.reference.segments.len() <= 3601, "{}", scenario.reference.segments.len());
}
