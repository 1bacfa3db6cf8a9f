//! The RL environments: determinism, batch/single equivalence across autoresets, thread-count
//! independence, refused actions, observation bounds, and the paper's indices through the envs.

use morphenv_core::Error;
use morphenv_core::batch::{AutoReset, EnvBatch};
use morphenv_core::control::Channel;
use morphenv_core::env::{
    Env, EnvConfig, EnvKind, GAIN_TUNING_SPANS, OBS_CLIP, OBS_DIM, OBS_NAMES, RewardWeights, ScenarioKind, gain_tuning_gains,
};
use morphenv_core::gains::{GainSet, MmfacGains, validate_gain_fields};
use morphenv_core::randomize::Randomization;
use morphenv_core::scenario::{Scenario, attitude_error};
use morphenv_core::sim::{Actuation, AttitudeLaw, ControllerConfig, Simulation, TorqueInput};

const KINDS: [EnvKind; 3] = [EnvKind::Torque, EnvKind::GainTuning, EnvKind::Residual];

/// An env of `kind` whose episodes run `control_steps` control steps.
fn config(kind: EnvKind, control_steps: usize) -> EnvConfig {
    let mut c = EnvConfig {
        kind,
        sensor_angle_std: 1e-4,
        sensor_rate_std: 1e-4,
        delay_steps: 1,
        ..EnvConfig::default()
    };
    c.episode_steps = Some(control_steps.div_ceil(c.control_steps_per_env_step()));
    c
}

/// A deterministic, varied action for env `i` at batch step `t`. Every third env pushes +1 on the
/// second value, which for Torque is full yaw torque: through the rudder loop that diverges
/// (sideslip limit) after about 230 control steps, so terminations happen as well as truncations.
fn action(kind: EnvKind, i: usize, t: usize) -> Vec<f64> {
    (0..kind.act_dim())
        .map(|j| {
            if i % 3 == 2 && j == 1 {
                1.0
            } else {
                0.3 * (0.05 * t as f64 + 1.7 * i as f64 + 0.9 * j as f64).sin()
            }
        })
        .collect()
}

fn assert_obs_ok(obs: &[f32]) {
    assert_eq!(obs.len() % OBS_DIM, 0);
    for (k, v) in obs.iter().enumerate() {
        assert!(v.is_finite() && v.abs() <= OBS_CLIP, "obs[{k}] ({}) = {v}", OBS_NAMES[k % OBS_DIM]);
    }
}

/// Bit patterns of one rollout of `episodes` episodes: observations, rewards, flags.
fn rollout(kind: EnvKind, seed: u64, episodes: usize, i: usize) -> Vec<u64> {
    let mut env = Env::new(config(kind, 200)).unwrap();
    let mut bits = Vec::new();
    for e in 0..episodes {
        let obs = env.reset(if e == 0 { Some(seed) } else { None });
        bits.extend(obs.iter().map(|v| v.to_bits() as u64));
        for t in 0.. {
            let r = env.step(&action(kind, i, t)).unwrap();
            bits.push(r.reward.to_bits());
            bits.push(r.terminated as u64 * 2 + r.truncated as u64);
            bits.extend(env.observation().iter().map(|v| v.to_bits() as u64));
            if r.terminated || r.truncated {
                break;
            }
        }
    }
    bits
}

#[test]
fn same_seed_same_rollout_different_seed_different() {
    for kind in KINDS {
        for i in [0, 2] {
            let a = rollout(kind, 5, 3, i);
            assert_eq!(a, rollout(kind, 5, 3, i), "{kind:?}");
            assert_ne!(a, rollout(kind, 6, 3, i), "{kind:?}");
        }
    }
}

/// Bit patterns of one episode of `env` from its current state: observations, rewards, flags.
fn episode_bits(env: &mut Env, kind: EnvKind, i: usize) -> Vec<u64> {
    let mut bits: Vec<u64> = env.observation().iter().map(|v| v.to_bits() as u64).collect();
    for t in 0.. {
        let r = env.step(&action(kind, i, t)).unwrap();
        bits.extend([r.reward.to_bits(), r.terminated as u64 * 2 + r.truncated as u64]);
        bits.extend(env.observation().iter().map(|v| v.to_bits() as u64));
        if r.terminated || r.truncated {
            return bits;
        }
    }
    unreachable!()
}

/// A reset reuses the env's simulation for the new scenario (see `Simulation::reset_with_scenario`):
/// nothing of the episodes before may leak into the next, which must fly as in a fresh env.
#[test]
fn a_reset_after_other_episodes_flies_as_a_fresh_env() {
    for kind in KINDS {
        for i in [0, 2] {
            let mut fresh = Env::new(config(kind, 200)).unwrap();
            fresh.reset(Some(41));
            let want = episode_bits(&mut fresh, kind, i);
            let mut used = Env::new(config(kind, 200)).unwrap();
            used.reset(Some(7));
            episode_bits(&mut used, kind, 2); // an episode that diverges, to its end
            used.reset(None);
            for t in 0..5 {
                used.step(&action(kind, 1, t)).unwrap(); // and one left in the middle
            }
            used.reset(Some(41));
            assert_eq!(episode_bits(&mut used, kind, i), want, "{kind:?} env {i}");
        }
    }
}

#[test]
fn episodes_of_one_stream_differ_and_replay() {
    let mut env = Env::new(config(EnvKind::Torque, 100)).unwrap();
    env.reset(Some(1));
    let first = (env.episode_seed(), env.simulation().scenario().clone());
    env.reset(None);
    let second = (env.episode_seed(), env.simulation().scenario().clone());
    assert_ne!(first, second);
    env.reset(Some(1));
    assert_eq!((env.episode_seed(), env.simulation().scenario().clone()), first);
    // A fresh env's first reset(None) is reset(Some(0)).
    let mut fresh = Env::new(config(EnvKind::Torque, 100)).unwrap();
    let obs = fresh.reset(None);
    assert_eq!(obs, env.reset(Some(0)));
    assert_eq!(fresh.episode_seed(), env.episode_seed());
}

/// Sub-env `i` of a batch reset with `s` against a single env reset with `s + i`, stepped with the
/// same actions, resetting it with `None` where the batch autoresets.
fn check_batch_matches_single(kind: EnvKind, mode: AutoReset, threads: usize) {
    let (n, seed, steps) = (6, 40, 300);
    let cfg = config(kind, steps);
    let mut batch = EnvBatch::new(cfg.clone(), n, mode).unwrap();
    batch.reset(Some(seed), threads);
    let mut singles: Vec<Env> = (0..n).map(|_| Env::new(cfg.clone()).unwrap()).collect();
    let mut pending = vec![false; n];
    for (i, env) in singles.iter_mut().enumerate() {
        let obs = env.reset(Some(seed + i as u64));
        assert_eq!(&batch.observations()[i * OBS_DIM..(i + 1) * OBS_DIM], &obs);
    }
    let batch_steps = if kind == EnvKind::GainTuning {
        3 * steps / cfg.decision_interval
    } else {
        3 * steps
    };
    let (mut ends, mut divergences) = (0, 0);
    for t in 0..batch_steps {
        let actions: Vec<f64> = (0..n).flat_map(|i| action(kind, i, t)).collect();
        batch.step(&actions, threads).unwrap();
        assert_obs_ok(batch.observations());
        for (i, env) in singles.iter_mut().enumerate() {
            let row = &batch.observations()[i * OBS_DIM..(i + 1) * OBS_DIM];
            if pending[i] {
                pending[i] = false;
                assert_eq!(row, &env.reset(None), "t {t} env {i}");
                assert_eq!(batch.rewards()[i], 0.0);
                assert!(!batch.terminated()[i] && !batch.truncated()[i]);
                continue;
            }
            let r = env.step(&action(kind, i, t)).unwrap();
            assert_eq!(batch.rewards()[i].to_bits(), r.reward.to_bits(), "t {t} env {i}");
            assert_eq!(
                (batch.terminated()[i], batch.truncated()[i]),
                (r.terminated, r.truncated),
                "t {t} env {i}"
            );
            assert_eq!(batch.terminations()[i], r.termination);
            let ended = r.terminated || r.truncated;
            assert_eq!(batch.has_final()[i], ended && mode == AutoReset::SameStep);
            if ended {
                ends += 1;
                divergences += r.terminated as usize;
                let idx = env.indices();
                assert_eq!(&batch.episode_indices()[3 * i..3 * i + 3], &[idx.ase, idx.atae, idx.tec]);
                assert_eq!(batch.last_indices(i), Some(idx));
                assert_eq!(batch.episode_returns()[i], env.episode_return());
                assert_eq!(batch.episode_lengths()[i], env.step_index() as u64);
                match mode {
                    AutoReset::NextStep => {
                        assert_eq!(row, &env.observation());
                        pending[i] = true;
                    }
                    AutoReset::SameStep => {
                        assert_eq!(&batch.final_observations()[i * OBS_DIM..(i + 1) * OBS_DIM], &env.observation());
                        assert_eq!(row, &env.reset(None), "t {t} env {i}");
                    }
                }
            } else {
                assert_eq!(row, &env.observation(), "t {t} env {i}");
            }
        }
    }
    assert!(ends >= 2 * n, "{kind:?}: {ends} ends");
    if kind == EnvKind::Torque {
        assert!(divergences >= 2, "{kind:?}: {divergences} divergences");
    }
}

#[test]
fn batch_env_i_is_single_env_seed_plus_i() {
    for kind in KINDS {
        for mode in [AutoReset::NextStep, AutoReset::SameStep] {
            check_batch_matches_single(kind, mode, 1);
            check_batch_matches_single(kind, mode, 4);
        }
    }
}

/// Every buffer of a batch after `steps` steps, as bits.
fn batch_bits(kind: EnvKind, mode: AutoReset, threads: usize) -> Vec<u64> {
    let n = 37;
    let mut batch = EnvBatch::new(config(kind, 120), n, mode).unwrap();
    batch.reset(Some(1000), threads);
    let mut bits = Vec::new();
    for t in 0..150 {
        let actions: Vec<f64> = (0..n).flat_map(|i| action(kind, i, t)).collect();
        batch.step(&actions, threads).unwrap();
        bits.extend(batch.observations().iter().map(|v| v.to_bits() as u64));
        bits.extend(batch.final_observations().iter().map(|v| v.to_bits() as u64));
        bits.extend(batch.rewards().iter().map(|v| v.to_bits()));
        bits.extend(batch.episode_indices().iter().map(|v| v.to_bits()));
        bits.extend(
            batch
                .terminated()
                .iter()
                .zip(batch.truncated())
                .zip(batch.has_final())
                .map(|((a, b), c)| (*a as u64) | (*b as u64) << 1 | (*c as u64) << 2),
        );
        bits.extend(batch.terminations().iter().map(|t| t.as_str().len() as u64));
    }
    bits
}

#[test]
fn batch_result_does_not_depend_on_thread_count() {
    for kind in [EnvKind::Torque, EnvKind::GainTuning] {
        for mode in [AutoReset::NextStep, AutoReset::SameStep] {
            let one = batch_bits(kind, mode, 1);
            for threads in [0, 2, 3, 4, 64] {
                assert!(one == batch_bits(kind, mode, threads), "{kind:?} {mode:?} threads {threads}");
            }
        }
    }
}

#[test]
fn bad_actions_are_refused_and_change_nothing() {
    for kind in KINDS {
        let d = kind.act_dim();
        let mut a = Env::new(config(kind, 300)).unwrap();
        let mut b = Env::new(config(kind, 300)).unwrap();
        assert!(a.step(&vec![0.0; d]).is_err(), "step before reset");
        a.reset(Some(3));
        b.reset(Some(3));
        for t in 0..5 {
            a.step(&action(kind, 0, t)).unwrap();
            b.step(&action(kind, 0, t)).unwrap();
        }
        let before = a.observation();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut act = vec![0.0; d];
            act[d - 1] = bad;
            assert!(matches!(a.step(&act), Err(Error::NonFinite { .. })), "{kind:?} {bad}");
        }
        assert!(matches!(a.step(&vec![0.0; d + 1]), Err(Error::Invalid { .. })));
        assert!(a.step(&[]).is_err());
        assert_eq!(a.observation(), before);
        assert_eq!(a.step_index(), b.step_index());
        for t in 5..25 {
            let (ra, rb) = (a.step(&action(kind, 0, t)).unwrap(), b.step(&action(kind, 0, t)).unwrap());
            assert_eq!(ra, rb);
            assert_eq!(a.observation(), b.observation());
        }
    }
}

#[test]
fn batch_refuses_a_nan_anywhere_and_changes_nothing() {
    let (n, kind) = (5, EnvKind::Residual);
    let mut a = EnvBatch::new(config(kind, 100), n, AutoReset::NextStep).unwrap();
    let mut b = EnvBatch::new(config(kind, 100), n, AutoReset::NextStep).unwrap();
    assert!(a.step(&vec![0.0; n * 3], 1).is_err(), "step before reset");
    a.reset(Some(9), 1);
    b.reset(Some(9), 1);
    let actions = |t| (0..n).flat_map(|i| action(kind, i, t)).collect::<Vec<f64>>();
    for t in 0..3 {
        a.step(&actions(t), 2).unwrap();
        b.step(&actions(t), 2).unwrap();
    }
    let mut bad = actions(3);
    *bad.last_mut().unwrap() = f64::NAN;
    let err = a.step(&bad, 2).unwrap_err();
    assert!(err.to_string().contains(&format!("actions[{}][2]", n - 1)), "{err}");
    assert!(a.step(&actions(3)[1..], 2).is_err());
    assert_eq!(a.observations(), b.observations());
    assert_eq!(a.rewards(), b.rewards());
    for t in 3..150 {
        a.step(&actions(t), 2).unwrap();
        b.step(&actions(t), 1).unwrap();
        assert_eq!(a.observations(), b.observations());
        assert_eq!(a.rewards(), b.rewards());
    }
}

#[test]
fn observation_stays_finite_and_bounded_through_divergence() {
    // Full yaw torque, either sign, diverges through the rudder loop (~230 steps) and directly (~700).
    for actuation in [Actuation::RudderMfac, Actuation::Ideal] {
        for sign in [1.0, -1.0] {
            let cfg = EnvConfig {
                actuator: actuation,
                ..config(EnvKind::Torque, 3600)
            };
            let mut env = Env::new(cfg).unwrap();
            for episode in 0..3 {
                let obs = env.reset(if episode == 0 { Some(17) } else { None });
                assert_obs_ok(&obs);
                assert_eq!(obs[17], 1.0);
                loop {
                    let r = env.step(&[0.0, sign * 3.0, 0.0]).unwrap();
                    let obs = env.observation();
                    assert_obs_ok(&obs);
                    assert!(r.reward.is_finite());
                    if r.terminated || r.truncated {
                        assert!(r.terminated, "{actuation:?} {sign}: a full-torque push should diverge");
                        assert_ne!(r.termination.as_str(), "none");
                        assert!(env.needs_reset());
                        assert!(env.step(&[0.0; 3]).is_err(), "step after the end");
                        assert_eq!(env.observation(), obs, "refused step changed the observation");
                        break;
                    }
                }
            }
        }
    }
}

#[test]
fn out_of_range_actions_are_clipped() {
    for kind in KINDS {
        let d = kind.act_dim();
        let mut a = Env::new(config(kind, 100)).unwrap();
        let mut b = Env::new(config(kind, 100)).unwrap();
        a.reset(Some(2));
        b.reset(Some(2));
        for t in 0.. {
            let sign = if t % 2 == 0 { 1.0 } else { -1.0 };
            let r = a.step(&vec![sign * 7.5; d]).unwrap();
            assert_eq!(r, b.step(&vec![sign; d]).unwrap());
            assert_eq!(a.observation(), b.observation());
            if r.terminated || r.truncated {
                break;
            }
        }
    }
}

fn paper_config(kind: EnvKind, case: u32) -> EnvConfig {
    EnvConfig {
        kind,
        scenario: ScenarioKind::Paper,
        case: Some(case),
        ..EnvConfig::default()
    }
}

/// The reward of each control step of the paper's MMFAC run, from its rows and the documented formula.
fn paper_step_rewards(case: u32) -> Vec<f64> {
    let mut sim = Simulation::new(Scenario::paper(case).unwrap(), ControllerConfig::paper(AttitudeLaw::Mmfac), 0).unwrap();
    let w = RewardWeights::default();
    let mut rewards = Vec::new();
    while !sim.is_done() {
        let row = sim.step(TorqueInput::Controller).unwrap();
        let abs_error: f64 = attitude_error(&row.state, row.reference).iter().map(|e| e.abs()).sum();
        let abs_deflection: f64 = row.deflection.iter().map(|d| d.abs()).sum();
        let r =
            1.0 - w.tracking * (1.0 - (-abs_error / w.tracking_scale).exp()) - w.effort * (1.0 - (-abs_deflection / w.effort_scale).exp());
        rewards.push(r);
    }
    rewards
}

#[test]
fn zero_gain_tuning_and_zero_residual_reproduce_paper_mmfac() {
    for case in [1, 2] {
        let reference = Simulation::new(Scenario::paper(case).unwrap(), ControllerConfig::paper(AttitudeLaw::Mmfac), 0)
            .unwrap()
            .run();
        assert!(!reference.termination.is_divergence());
        for kind in [EnvKind::GainTuning, EnvKind::Residual] {
            let mut env = Env::new(paper_config(kind, case)).unwrap();
            // An episode with other gains / a residual first: reset must restore the paper's loop.
            env.reset(Some(0));
            for _ in 0..50 {
                env.step(&vec![0.7; kind.act_dim()]).unwrap();
            }
            for seed in [Some(0), None] {
                env.reset(seed);
                let (mut ret, mut steps) = (0.0, 0);
                loop {
                    let r = env.step(&vec![0.0; kind.act_dim()]).unwrap();
                    ret += r.reward;
                    steps += 1;
                    if r.terminated || r.truncated {
                        assert!(r.truncated && !r.terminated);
                        break;
                    }
                }
                assert_eq!(env.indices(), reference.indices, "case {case} {kind:?}");
                assert_eq!(env.step_index(), 3600);
                assert_eq!(steps, if kind == EnvKind::GainTuning { 360 } else { 3600 });
                let per_env_step = if kind == EnvKind::GainTuning { 10 } else { 1 };
                let expected: f64 = paper_step_rewards(case)
                    .chunks(per_env_step)
                    .map(|c| c.iter().sum::<f64>() / c.len() as f64)
                    .sum();
                assert!((ret - expected).abs() <= 1e-12 * expected.abs(), "return {ret} vs {expected}");
                assert_eq!(ret, env.episode_return());
            }
        }
    }
}

#[test]
fn gain_tuning_mapping() {
    for c in Channel::ALL {
        let p = MmfacGains::paper(c);
        assert_eq!(gain_tuning_gains(&p, [0.0; 5]), p);
        for a in [[1.0; 5], [-1.0; 5], [5.0; 5]] {
            let q = gain_tuning_gains(&p, a);
            validate_gain_fields(&q).unwrap();
            assert!(q.rho1 <= 1.0 && q.rho2 <= 1.0 && q.eta <= 1.0);
        }
        let q = gain_tuning_gains(&p, [1.0, -1.0, -1.0, 0.0, 1.0]);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs();
        assert!(
            close(q.rho1, p.rho1 * 10.0) && close(q.rho2, p.rho2 / 10.0) && close(q.lam, p.lam / 1000.0),
            "{q:?}"
        );
        assert_eq!((q.eta, q.mu), (p.eta, p.mu * 100.0));
    }
}

#[test]
fn first_observation_of_the_paper_scenario() {
    let mut env = Env::new(paper_config(EnvKind::Torque, 1)).unwrap();
    let obs = env.reset(Some(0));
    let d5 = 5f64.to_radians();
    // The paper starts at (5, 5, 5) deg with the reference (roll, yaw, pitch) = (0, 0, 10) deg.
    let expected_error = [-d5 / 0.1, -d5 / 0.1, (2.0 * d5 - d5) / 0.1];
    for i in 0..3 {
        assert!((obs[i] as f64 - expected_error[i]).abs() < 1e-6, "{obs:?}");
    }
    assert_eq!(&obs[3..17], &[0.0; 14]);
    assert_eq!(obs[17], 1.0);
    assert_eq!(env.act_dim(), 3);
    assert_eq!(EnvKind::GainTuning.act_dim(), 15);
    let names = EnvKind::GainTuning.action_names();
    for (i, (gain, _)) in GAIN_TUNING_SPANS.iter().enumerate() {
        assert_eq!(names[i], format!("roll_{gain}"));
        assert_eq!(names[10 + i], format!("pitch_{gain}"));
    }
}

#[test]
fn bad_configs_are_refused() {
    let bad = [
        EnvConfig {
            episode_steps: Some(0),
            ..EnvConfig::default()
        },
        EnvConfig {
            episode_steps: Some(morphenv_core::scenario::MAX_STEPS + 1),
            ..EnvConfig::default()
        },
        EnvConfig {
            kind: EnvKind::GainTuning,
            episode_steps: Some(morphenv_core::scenario::MAX_STEPS / 10 + 1),
            ..EnvConfig::default()
        },
        EnvConfig {
            max_episode_steps: Some(0),
            ..EnvConfig::default()
        },
        EnvConfig {
            scenario: ScenarioKind::Paper,
            randomization: Randomization {
                speed_min: 3100.0,
                ..Randomization::default()
            },
            ..EnvConfig::default()
        },
        EnvConfig {
            case: Some(1),
            ..EnvConfig::default()
        },
        EnvConfig {
            gains: {
                let mut g = GainSet::paper();
                g.mmfac.yaw.rho2 = 1.5;
                g
            },
            ..EnvConfig::default()
        },
        EnvConfig {
            decision_interval: 0,
            ..EnvConfig::default()
        },
        EnvConfig {
            residual_limit: 0.0,
            ..EnvConfig::default()
        },
        EnvConfig {
            delay_steps: 1000,
            ..EnvConfig::default()
        },
        EnvConfig {
            scenario: ScenarioKind::Paper,
            case: Some(3),
            ..EnvConfig::default()
        },
        EnvConfig {
            randomization: Randomization {
                speed_min: -1.0,
                ..Randomization::default()
            },
            ..EnvConfig::default()
        },
        EnvConfig {
            sensor_angle_std: f64::NAN,
            ..EnvConfig::default()
        },
    ];
    for cfg in bad {
        assert!(Env::new(cfg.clone()).is_err(), "{cfg:?}");
    }
    assert!(EnvBatch::new(EnvConfig::default(), 0, AutoReset::NextStep).is_err());
    assert_eq!(AutoReset::by_name("same_step").unwrap(), AutoReset::SameStep);
    assert!(AutoReset::by_name("sometimes").is_err());
}

#[test]
fn reset_from_episode_stream_state_restarts_the_episode_and_the_stream() {
    let config = EnvConfig {
        episode_steps: Some(120),
        ..EnvConfig::default()
    };
    let mut a = Env::new(config.clone()).unwrap();
    a.reset(Some(11));
    a.step(&[0.1, -0.2, 0.3]).unwrap();
    a.reset(None); // a continued stream, not a seed, defines this episode
    let saved = a.episode_stream_state();
    let mut b = Env::new(config).unwrap();
    assert_eq!(b.reset_from_stream_state(saved), a.reset_from_stream_state(saved));
    for k in 0..200 {
        let action = [0.3 * (k as f64 * 0.1).sin(), 0.1, -0.2];
        if a.needs_reset() {
            assert_eq!(a.reset(None), b.reset(None));
        }
        let (ra, rb) = (a.step(&action).unwrap(), b.step(&action).unwrap());
        assert_eq!(ra.reward.to_bits(), rb.reward.to_bits());
        assert_eq!(a.observation(), b.observation());
    }
}
