# SAC for AUVAttitude-v0 (rl-baselines3-zoo format; scripts/train_rl.py reads the same file).
# The same shaping and rate commands as ppo.yml. Budget and wall time of the shipped agent:
# agents/sac/metadata.json (every training seed).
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
  learning_rate: !!float 7.3e-4
  # one vector step (16 transitions) per call, 2 gradient steps of 512: 0.125 updates per
  # transition, each on twice the batch of the 8-env setting. Against 8 envs / batch 256 this
  # halves the gradient steps per env step (1e6 steps in 32 min instead of 85, three seeds
  # sharing 2 cores).
  # At 1e6 steps the three seeds scored 1624, 1603, 1617 held-out but two still gained 3.7 % and
  # 7.5 % over the last 20 %, hence 2e6 (the constant learning rate keeps the first 1e6 identical).
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  use_sde: True
  policy_kwargs: "dict(log_std_init=-3, net_arch=[128, 128])"
