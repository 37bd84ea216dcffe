# PPO for AUVAttitude-v0 (rl-baselines3-zoo format; scripts/train_rl.py reads the same file).
# Shipped agent (agents/ppo, seed 0): 8e5 env steps (802,816 with whole rollouts), 382 s wall
# on 2 shared x86-64 CPU cores, 1 torch thread; best periodic evaluation at 575k steps, shipped.
# Without gSDE the heading axis was never learned (500k steps); without squash_output the
# policy mean ran past the fin limit (fins saturated 40-70 % of the time) at the same return.
AUVAttitude-v0:
  n_envs: 8
  n_timesteps: !!float 8e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  # training-only shaping (auv_env.rl.TrackingRewardShaping): a wide tracking kernel so that
  # large heading errors have a gradient, and 4x the env's fin-rate penalty against chatter;
  # Monitor (and every evaluation) sees the unshaped env reward
  env_wrapper:
    - auv_env.rl.TrackingRewardShaping:
        coarse_weight: 1.0
        coarse_sigma_rad: 0.5
        extra_smoothness: 10.0
        extra_effort: 4.0
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  # state-dependent exploration: temporally correlated noise, needed for the slow heading axis
  use_sde: True
  sde_sample_freq: 4
  # tanh-squashed Gaussian (needs use_sde): the mean cannot run past the fin limit
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
