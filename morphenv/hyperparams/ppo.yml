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
  # placeholder: the README's run (PPO defaults, 8 envs, 200 000 steps) with observations
  # normalised and shorter rollouts (GainTuning episodes are 360 decisions); not tuned here.
  n_envs: 8
  n_timesteps: 200000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}

morphenv/Residual-v2:
  # placeholder: as Torque-v2 (the same control rate and observation); not tuned here.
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
