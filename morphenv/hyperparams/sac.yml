# SAC hyperparameters of `morphenv train`, in the RL Zoo's style: one entry per env id, each the
# keyword arguments of stable_baselines3.SAC plus morphenv's own keys (n_envs, n_timesteps,
# normalize, action_noise; morphenv/hyperparams/__init__.py documents them). `--algo-kwargs`
# overrides keys, `--hyperparams FILE` reads another file of this form.
#
# PLACEHOLDERS, not tuned: the documented Optuna study (issue 12) replaces them; each entry says
# where its values came from.

morphenv/Torque-v2:
  # placeholder: SB3's SAC defaults (buffer 1e6, batch 256, lr 3e-4, train_freq 1) with 4 envs
  # and a 10 000-step warm-up; not tuned here.
  n_envs: 4
  n_timesteps: 300000
  normalize: false
  learning_starts: 10000
  buffer_size: 1000000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256]}

morphenv/GainTuning-v2:
  # placeholder: SB3's SAC defaults with a 2 000-decision warm-up (GainTuning episodes are 360
  # decisions), centred on the tuned gains as PPO's entry is; not tuned here. The throughput
  # configuration of issue 19, measured by benchmarks/bench_train.py against 5ff5767's (4 envs,
  # gradient_steps 1, [256, 256], SB3): sbx (JAX, its updates JIT-compiled), 32 envs and 8
  # gradient steps a round, the same 0.25 gradient steps per env step, a [64, 64] net. The
  # entropy coefficient starts at 0.001 (SB3's default "auto" starts it at 1): chosen on val-v0
  # among six candidates, 2 seeds each at 50 000 steps (docs/rl.md, "SAC GainTuning-v2, chosen on
  # val-v0"): IQM ATAE 1.55 of MMFAC's on its first 30 scenarios against the default start's 2.20.
  # Layer normalisation in the critics (sbx's layer_norm): chosen on val-v0 among the entry and seven
  # candidates, 3 seeds each, for the lowest upper CI bound of the IQM ATAE ratio (the quantity
  # issue 19's learning-per-minute floor reads): 1.52 [1.40, 1.65] against this entry's 1.94
  # [1.29, 2.74] without it; 16 gradient steps a round had the lowest IQM, 1.46 [0.92, 2.19].
  library: sbx
  env_kwargs: {gains: tuned-mmfac-v0}
  n_envs: 32
  n_timesteps: 100000
  normalize: false
  learning_starts: 2000
  buffer_size: 1000000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 8
  ent_coef: auto_0.001
  policy_kwargs: {net_arch: [64, 64], layer_norm: true}

morphenv/Residual-v2:
  # placeholder: as Torque-v2 (the same control rate and observation); not tuned here.
  n_envs: 4
  n_timesteps: 300000
  normalize: false
  learning_starts: 10000
  buffer_size: 1000000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256]}
