# PPO_ORACLE for AUVAttitude-v0: the best trial of `python scripts/search.py --target ppo_oracle`, generated
# from ppo_oracle.json (rewrite with scripts/search.py --redraw); do not edit.
# Tuning score -0.3496 after 1204224 env steps; the file's own setting: -0.3507.
# n_timesteps is the budget the setting was scored at (the lin_ rate decays over it).
# Searched: learning_rate, n_steps, n_minibatches, net_width, log_std_init, coarse_weight, extra_effort, rate_weight, max_step; the rest is hyperparams/ppo_oracle.yml.
# Train it: python scripts/train_rl.py --train --agent ppo_oracle_searched --hyperparams results/diagnostics/ppo_oracle_raw/search --seeds 0 1 2 3 4
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: 1200000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: true
  env_wrapper:
  - auv_env.rl.TrackingRewardShaping:
      coarse_weight: 0.27094812844490046
      coarse_sigma_rad: 0.5
      extra_effort: 2.386258607648246
      rate_weight: 0.5699649107012649
  vec_env_wrapper:
  - auv_env.sb3_wrappers.VecIncrementalAction:
      max_step: 0.07954363806240866
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_0.0006433497811065511
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: dict(log_std_init=-1.9280782476355847, squash_output=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))
