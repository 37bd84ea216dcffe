# PPO for AUVAttitude-v0 (rl-baselines3-zoo format; scripts/train_rl.py reads the same file).
# Budget and wall time of the shipped agent: agents/ppo/metadata.json (every training seed).
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  # training-only shaping (auv_env.rl.TrackingRewardShaping): a wide tracking kernel so that
  # large heading errors have a gradient, a heavier effort term, and an unsquared fin-rate
  # term that makes the policy hold its fins still unless a move pays; Monitor and every
  # evaluation see the unshaped env reward
  env_wrapper:
    - auv_env.rl.TrackingRewardShaping:
        coarse_weight: 1.0
        coarse_sigma_rad: 0.5
        extra_effort: 4.0
        rate_weight: 0.3
  # rate commands: the agent's action moves each virtual command by at most 0.1 of the fin
  # limit per 0.1 s step (20 deg/s), from the previous applied command in the observation
  vec_env_wrapper:
    - auv_env.sb3_wrappers.VecIncrementalAction:
        max_step: 0.1
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  # state-dependent exploration: temporally correlated noise, needed for the slow heading axis
  use_sde: True
  sde_sample_freq: 4
  # tanh-squashed Gaussian (needs use_sde): the mean cannot run past the action bound
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
