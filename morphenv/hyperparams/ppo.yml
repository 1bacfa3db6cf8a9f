# PPO hyperparameters of `morphenv train`, in the RL Zoo's style: one entry per env id, each the
# keyword arguments of stable_baselines3.PPO plus morphenv's own keys (n_envs, n_timesteps,
# normalize; morphenv/hyperparams/__init__.py documents them). `--algo-kwargs` overrides keys,
# `--hyperparams FILE` reads another file of this form.
#
# PLACEHOLDERS, not tuned: the documented Optuna study (issue 12) replaces them; each entry says
# where its values came from.

morphenv/Torque-v2:
  # placeholder: SB3's PPO defaults but n_steps (1024 x 8 envs per rollout), observations
  # normalised (VecNormalize, as the RL Zoo does for continuous control); not tuned here.
  n_envs: 8
  n_timesteps: 1000000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}

morphenv/GainTuning-v2:
  # centred on the tuned gains (a schedule learned around the best fixed gains). From the
  # Optuna study studies/ppo-gaintuning-v2.journal (`morphenv rl-study --trials 12 --timesteps
  # 100000 --val-scenarios 30`, 2026-12-16): trial 6, ATAE 0.642 and TEC 1.049 of MMFAC's on
  # val-v0's first 30 scenarios. It sampled learning_rate, log_std_init, gamma, n_steps,
  # n_epochs and clip_range around hand-picked values (six exploratory runs): the winners keep
  # exploration small and steps gentle, because the zero action (the tuned gains) is already good.
  env_kwargs: {gains: tuned-mmfac-v0}
  n_envs: 8
  n_timesteps: 600000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 512
  batch_size: 256
  n_epochs: 20
  gamma: 0.962
  gae_lambda: 0.95
  learning_rate: 2.1e-05
  clip_range: 0.12
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.67}

morphenv/Residual-v2:
  # not tuned: the GainTuning study's lesson carried over by hand (a residual on MMFAC with the
  # tuned gains, small exploration and gentle updates; the zero action is already good), with
  # Torque-v2's rollout length (the same control rate).
  env_kwargs: {gains: tuned-mmfac-v0}
  n_envs: 8
  n_timesteps: 1000000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0001
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0}
