//! The observation's `adaptive` frame and `history`: the stacked frames are the single frames of
//! the same run, the batch stacks them bit for bit like single envs across autoresets, and the
//! history's bound is refused by name before any env exists.

use morphenv_core::batch::{AutoReset, EnvBatch};
use morphenv_core::env::{Env, EnvConfig, EnvKind, MAX_HISTORY, OBS_CLIP, OBS_DIM, ObservationKind, frame_dim, frame_names};

const KINDS: [EnvKind; 3] = [EnvKind::Torque, EnvKind::GainTuning, EnvKind::Residual];

fn config(kind: EnvKind, history: usize) -> EnvConfig {
    EnvConfig {
        kind,
        observation: ObservationKind::Adaptive,
        history,
        episode_steps: Some(40),
        sensor_angle_std: 1e-4,
        ..EnvConfig::default()
    }
}

/// Varied, sometimes out of range (clipped), and for env 2 a full push that ends episodes early.
fn action(kind: EnvKind, i: usize, t: usize) -> Vec<f64> {
    (0..kind.act_dim())
        .map(|j| {
            if i == 2 {
                1.0
            } else {
                1.3 * (0.07 * t as f64 + 1.1 * i as f64 + 0.5 * j as f64).sin()
            }
        })
        .collect()
}

#[test]
fn frame_dims_and_names_per_kind() {
    for (kind, dim) in KINDS.into_iter().zip([OBS_DIM + 3, OBS_DIM + 21, OBS_DIM + 9]) {
        assert_eq!(frame_dim(kind, ObservationKind::Adaptive), dim);
        assert_eq!(frame_names(kind, ObservationKind::Adaptive).len(), dim);
        assert_eq!(frame_dim(kind, ObservationKind::Blind), OBS_DIM);
    }
}

#[test]
fn the_history_is_the_last_frames_of_the_same_run_oldest_first() {
    let k = 3;
    for kind in KINDS {
        let mut one = Env::new(config(kind, 1)).unwrap();
        let mut stacked = Env::new(config(kind, k)).unwrap();
        let d = one.obs_dim();
        assert_eq!(stacked.obs_dim(), k * d);
        let mut frames = vec![one.reset(Some(9))];
        let mut obs = vec![stacked.reset(Some(9))];
        for t in 0..30 {
            let a = action(kind, 0, t);
            if one.step(&a).unwrap().truncated {
                break;
            }
            stacked.step(&a).unwrap();
            frames.push(one.observation());
            obs.push(stacked.observation());
        }
        for (t, o) in obs.iter().enumerate() {
            assert!(o.iter().all(|v| v.is_finite() && v.abs() <= OBS_CLIP));
            for j in 0..k {
                let want = &frames[(t + j + 1).saturating_sub(k)];
                assert_eq!(&o[j * d..(j + 1) * d], &want[..], "{kind:?} t {t} frame {j}");
            }
        }
    }
}

#[test]
fn the_batch_stacks_frames_like_single_envs_across_autoresets() {
    let (n, seed, k) = (4, 70, 3);
    for kind in KINDS {
        for mode in [AutoReset::NextStep, AutoReset::SameStep] {
            for threads in [1, 2] {
                let cfg = config(kind, k);
                let mut batch = EnvBatch::new(cfg.clone(), n, mode).unwrap();
                let d = batch.obs_dim();
                batch.reset(Some(seed), threads);
                let mut singles: Vec<Env> = (0..n).map(|_| Env::new(cfg.clone()).unwrap()).collect();
                for (i, env) in singles.iter_mut().enumerate() {
                    assert_eq!(&batch.observations()[i * d..(i + 1) * d], &env.reset(Some(seed + i as u64))[..]);
                }
                let mut pending = vec![false; n];
                for t in 0..100 {
                    let actions: Vec<f64> = (0..n).flat_map(|i| action(kind, i, t)).collect();
                    batch.step(&actions, threads).unwrap();
                    for (i, env) in singles.iter_mut().enumerate() {
                        let row = &batch.observations()[i * d..(i + 1) * d];
                        if std::mem::take(&mut pending[i]) {
                            assert_eq!(row, &env.reset(None)[..], "{kind:?} t {t} env {i}");
                            continue;
                        }
                        let r = env.step(&action(kind, i, t)).unwrap();
                        if (r.terminated || r.truncated) && mode == AutoReset::SameStep {
                            assert_eq!(&batch.final_observations()[i * d..(i + 1) * d], &env.observation()[..]);
                            assert_eq!(row, &env.reset(None)[..], "{kind:?} t {t} env {i}");
                        } else {
                            pending[i] = r.terminated || r.truncated;
                            assert_eq!(row, &env.observation()[..], "{kind:?} t {t} env {i}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_history_outside_its_range_is_refused_by_name_before_any_env_exists() {
    for history in [0, MAX_HISTORY + 1, usize::MAX] {
        let cfg = EnvConfig {
            history,
            ..EnvConfig::default()
        };
        for err in [
            Env::new(cfg.clone()).err().unwrap(),
            EnvBatch::new(cfg.clone(), morphenv_core::batch::MAX_NUM_ENVS, AutoReset::NextStep)
                .err()
                .unwrap(),
        ] {
            let text = err.to_string();
            assert!(text.contains("history") && text.contains(&format!("[1, {MAX_HISTORY}]")), "{text}");
        }
    }
}
