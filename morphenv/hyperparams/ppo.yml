# PPO hyperparameters of `morphenv train`, in the RL Zoo's style: one entry per env id, each the
# keyword arguments of stable_baselines3.PPO plus morphenv's own keys (n_envs, n_timesteps,
# normalize; morphenv/hyperparams/__init__.py documents them). `--algo-kwargs` overrides keys,
# `--hyperparams FILE` reads another file of this form.
#
# Each entry says where its values came from. Issue 19 (training at the env's pace) changed the
# rollout shapes: `python benchmarks/bench_train.py` measures them against 5ff5767's.

morphenv/Torque-v2:
  # issue 19, training at the env's pace. Learning here needs many policy updates: at 300 000
  # steps the entries that beat 5ff5767's score do 6 000-12 000 minibatch updates (docs/rl.md,
  # "Torque-v2 at the row's 300 000 steps"), which in SB3's torch loop cost more than the old
  # entry's wall clock allows. With `library: sbx` this trains as morphenv.sbx_ppo.PPO (sbx's
  # PPO, each rollout's epochs one compiled scan), where those updates are cheap: 64 envs x 128
  # steps in minibatches of 256 for 10 epochs (11 840 updates at 300 000 steps), lr 5e-4,
  # SB3's orthogonal initialisation. Chosen on val-v0's first 30 scenarios among eight such
  # layouts, 3 seeds each, by the lowest upper CI bound of the IQM ATAE ratio (F5 in docs/rl.md).
  library: sbx
  n_envs: 64
  n_timesteps: 1000000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0005
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], ortho_init: true}

morphenv/GainTuning-v2:
  # centred on the tuned gains (a schedule learned around the best fixed gains). From the
  # Optuna study studies/ppo-gaintuning-v2.journal (`morphenv rl-study --trials 12 --timesteps
  # 100000 --val-scenarios 30`, 2026-12-16): trial 6, ATAE 0.642 and TEC 1.049 of MMFAC's on
  # val-v0's first 30 scenarios. It sampled learning_rate, log_std_init, gamma, n_steps,
  # n_epochs and clip_range around hand-picked values (six exploratory runs): the winners keep
  # exploration small and steps gentle, because the zero action (the tuned gains) is already good.
  # Issue 19: the same rollout of 4 096 decisions, now 128 envs x 32 steps stepped together,
  # in minibatches of 2 048 for 5 epochs (was 8 x 512 in 256s for 20): the study's exploration,
  # discount and step size kept; the policy moves less per rollout, which costs nothing here
  # (the zero action is the optimum the study found its way back to).
  env_kwargs: {gains: tuned-mmfac-v0}
  n_envs: 128
  n_timesteps: 600000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.962
  gae_lambda: 0.95
  learning_rate: 2.1e-05
  clip_range: 0.12
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.67}

morphenv/Residual-v2:
  # not tuned: the GainTuning study's lesson carried over by hand (a residual on MMFAC with the
  # tuned gains, small exploration and gentle updates; the zero action is already good). Issue
  # 19: 256 envs x 64 steps a rollout, minibatches of 4 096, 5 epochs (was 8 x 1024 in 256s for
  # 10): far fewer, larger updates, so the residual drifts less from the zero action, which on
  # this task is what scores best (SB3's ortho init starts the action head at gain 0.01).
  # Learning rate 3e-5 and log_std_init -3 (were 1e-4, -2) chosen on val-v0 among three
  # candidates, 5 seeds each at 300 000 steps (docs/rl.md, "Residual-v2, chosen on val-v0").
  env_kwargs: {gains: tuned-mmfac-v0}
  n_envs: 256
  n_timesteps: 1000000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-05
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.0}

morphenv/GainTuning-v3:
  # issue 20, learned agents under the default-v0 dispersion: GainTuning-v2's entry (its Optuna
  # study's exploration, discount and step size) centred on the robust preset, trained on the full
  # dispersion, with the adaptive observation, 4 frames of history and the action head zeroed
  # (zero_init_action: the first policy flies tuned-robust-mmfac-v0 exactly). Chosen on
  # val-dispersed-v0 (its first 60 scenarios, 3 seeds a candidate) among 8 candidates, docs/rl.md
  # "Under the default-v0 dispersion": the lowest IQM ATAE ratio to tuned-robust-mmfac-v0, 1.0024
  # [0.9991, 1.0045]; no candidate was below 1.
  env_kwargs: {gains: tuned-robust-mmfac-v0, dispersion: default-v0, history: 4}
  n_envs: 128
  n_timesteps: 600000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.962
  gae_lambda: 0.95
  learning_rate: 2.1e-05
  clip_range: 0.12
  ent_coef: 0.0
  zero_init_action: true
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.67}

morphenv/Residual-v3:
  # issue 20: a residual over MMFAC with tuned-robust-mmfac-v0, on the full default-v0
  # dispersion, adaptive observation with 4 frames, the literature's residual recipe: the head
  # zeroed (the first policy is the preset exactly), a small action scale (15 N m, not 50), and
  # the critic warmed up on the preset's returns for the first 1 000 000 steps at a learning rate
  # (3e-4) at which it fits them (at Residual-v2's 3e-5 its explained variance averaged 0.07-0.16
  # over the last ten updates), then a clip range of 0.05 to keep the actor's steps small. The best Residual candidate on
  # val-dispersed-v0 (its first 60 scenarios, 3 seeds), docs/rl.md "Under the default-v0
  # dispersion": IQM ATAE ratio to tuned-robust-mmfac-v0 1.0029 [1.0016, 1.0039], i.e. no gain.
  env_kwargs: {gains: tuned-robust-mmfac-v0, dispersion: default-v0, residual_limit: 15, history: 4}
  n_envs: 256
  n_timesteps: 2000000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.05
  ent_coef: 0.0
  zero_init_action: true
  critic_warmup_steps: 1000000
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.0}

morphenv/Torque-v3:
  # issue 20's from-scratch row (docs/results/ppo-torque-v3-dispersed: it diverges on 86-298 of
  # 300 scenarios a seed) was trained with the Torque-v2 entry of its day, which v3 took by
  # fallback; kept here so that row's command still reproduces it. Torque-v2's entry has since
  # moved to sbx (issue 19); Torque-v3 under it is not measured.
  n_envs: 256
  n_timesteps: 1000000
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 128
  batch_size: 2048
  n_epochs: 6
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.001
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}
