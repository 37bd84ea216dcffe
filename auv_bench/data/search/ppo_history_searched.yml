# PPO_HISTORY for AUVAttitude-v0: the best trial of `python scripts/search.py --target ppo_history`, generated
# from ppo_history.json (rewrite with scripts/search.py --redraw); do not edit.
# Tuning score 0.3342 after 1204224 env steps; the file's own setting: -0.2693.
# n_timesteps is the budget the setting was scored at (the lin_ rate decays over it).
# Searched: learning_rate, n_steps, n_minibatches, net_width, log_std_init, coarse_weight, extra_effort, rate_weight, max_step; the rest is hyperparams/ppo_history.yml.
# Train it: python scripts/train_rl.py --train --agent ppo_history_searched --hyperparams results/search --seeds 0 1 2 3 4
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: 1200000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  frame_stack: 50
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
  env_wrapper:
  - auv_env.rl.TrackingRewardShaping:
      coarse_weight: 0.8145554092532151
      coarse_sigma_rad: 0.5
      extra_effort: 3.8778434862447773
      rate_weight: 0.712933916225504
  vec_env_wrapper:
  - auv_env.sb3_wrappers.VecIncrementalAction:
      max_step: 0.13202497892084936
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_9.751213992550139e-05
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: dict(log_std_init=-2.137989362350054, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))
