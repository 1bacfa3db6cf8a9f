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
  # centred on the tuned gains (a schedule learned around the best fixed gains). Starting
  # values hand-picked from six exploratory 100k-600k-step runs scored on val-v0's first 50
  # scenarios (small log_std_init and learning rate: the zero action is already good, and
  # wider exploration drifted away from it); the study studies/ppo-gaintuning-v2.journal
  # (morphenv rl-study) then chose the sampled keys.
  env_kwargs: {gains: tuned-mmfac-v0}
  n_envs: 8
  n_timesteps: 600000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0001
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.0}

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
