# PPO_ORACLE for AUVAttitude-v0: the best trial of `python scripts/search.py --target ppo_oracle`, generated
# from ppo_oracle.json (rewrite with scripts/search.py --redraw); do not edit.
# Tuning score 0.6694 after 1204224 env steps; the file's own setting: 0.6694.
# n_timesteps is the budget the setting was scored at (the lin_ rate decays over it).
# Searched: learning_rate, n_steps, n_minibatches, log_std_init, coarse_weight, extra_effort, rate_weight, critic_steps; the rest is hyperparams/ppo_oracle.yml.
# Train it: python scripts/train_rl.py --train --agent ppo_oracle_searched --hyperparams results/search --seeds 0 1 2 3 4
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: 1200000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: true
  warm_start:
    policy: agents/ppo
    critic_steps: 200000
    privileged_stats: results/diagnostics/ppo_oracle_searched
  env_wrapper:
  - auv_env.rl.TrackingRewardShaping:
      coarse_weight: 1.0
      coarse_sigma_rad: 0.5
      extra_effort: 4.0
      rate_weight: 0.3
  vec_env_wrapper:
  - auv_env.sb3_wrappers.VecIncrementalAction:
      max_step: 0.1
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_0.0001
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))
