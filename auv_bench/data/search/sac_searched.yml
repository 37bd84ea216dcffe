# SAC for AUVAttitude-v0: the best trial of `python scripts/search.py --target sac`, generated
# from sac.json (rewrite with scripts/search.py --redraw); do not edit.
# Tuning score 0.5128 after 900000 env steps; the file's own setting: 0.5128.
# n_timesteps is the budget the setting was scored at.
# Searched: learning_rate, batch_size, gradient_steps, tau, net_width, log_std_init, coarse_weight, extra_effort, rate_weight, max_step; the rest is hyperparams/sac.yml.
# Train it: python scripts/train_rl.py --train --agent sac_searched --hyperparams results/search --seeds 0 1 2 3 4
AUVAttitude-v0:
  n_envs: 16
  n_timesteps: 900000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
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
  learning_rate: 0.00073
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  use_sde: true
  policy_kwargs: dict(log_std_init=-3.0, net_arch=[128, 128])
