# SAC for AUVAttitude-v0 (rl-baselines3-zoo format; scripts/train_rl.py reads the same file).
# Shipped agent (agents/sac, seed 0): 2e5 env steps (1e5 gradient steps), 1193 s wall on
# 2 shared x86-64 CPU cores, 1 torch thread; the final evaluation was the best one, shipped.
# Still improving at 2e5 steps: a longer run would likely track better.
AUVAttitude-v0:
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  # training-only shaping (see ppo.yml); evaluations use the unshaped env reward
  env_wrapper:
    - auv_env.rl.TrackingRewardShaping:
        coarse_weight: 1.0
        coarse_sigma_rad: 0.5
        extra_smoothness: 3.0
  learning_starts: 10000
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  learning_rate: !!float 7.3e-4
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  use_sde: True
  policy_kwargs: "dict(log_std_init=-3, net_arch=[128, 128])"
