# SAC for AUVAttitude-v0: the searched setting (results/search/sac.json, whose best is this
# file's first, zoo-style trial) with one change: the learning rate decays linearly from
# 7.3e-4 to 0 over the budget (lin_), as every PPO file's does. With the constant rate, three
# of five seeds moved by more than 2 % over their last 20 % (-3.4, -2.7, +6.5 %): the held-out
# return swung between about 1440 and 1620 from one evaluation to the next long after it had
# stopped rising, which is the optimiser's step, not an unfinished budget.
# The same shaping and rate commands as ppo.yml. rl-baselines3-zoo format; scripts/train_rl.py
# reads the same file. Budget and wall time of the shipped agent: agents/sac/metadata.json (every
# training seed).
AUVAttitude-v0:
  n_envs: 16
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - auv_env.rl.TrackingRewardShaping:
        coarse_weight: 1.0
        coarse_sigma_rad: 0.5
        extra_effort: 4.0
        rate_weight: 0.3
  vec_env_wrapper:
    - auv_env.sb3_wrappers.VecIncrementalAction:
        max_step: 0.1
  learning_starts: 10000
  buffer_size: 300000
  batch_size: 512
  gamma: 0.99
  tau: 0.01
  learning_rate: lin_7.3e-4
  # one vector step (16 transitions) per call, 2 gradient steps of 512: 0.125 updates per
  # transition, each on twice the batch of the 8-env setting. Against 8 envs / batch 256 this
  # halves the gradient steps per env step (1e6 steps in 32 min instead of 85, three seeds
  # sharing 2 cores).
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  use_sde: True
  policy_kwargs: "dict(log_std_init=-3, net_arch=[128, 128])"
