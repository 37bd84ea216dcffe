# Diagnostic, not shipped: the gated oracle's setting of results/diagnostics/oracle_gated_seeds/
# (the best trial of the first three runs of its search, 0.560 at 1.2M steps) with twice the
# budget it was scored at, 2.4M env steps, as the earlier oracle and ppo_history.yml had. The
# learning rate decays linearly to 0 over the budget, so doubling it is another schedule: it
# stays above half its start for the first 1.2M steps. One seed (0, the search's training seed).
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_oracle --hyperparams \
#     results/diagnostics/oracle_gated_2x_budget --seeds 0 --run-dir runs/o2x
# Its record (record.json, whose command omits --hyperparams; 1885 s beside one search trial
# on 2 cores): best tuning score 0.143 (at 2.4M steps), against 0.560 for the same seed at the
# scored 1.2M; held-out return 1236 (1599), mean |yaw error| 26.1 deg (6.4), pitch 1.5 deg;
# flat both ways (-0.6 % over the last 20 %).
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 2.4e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: True
  env_wrapper:
    - auv_env.rl.TrackingRewardShaping:
        coarse_weight: 1.1564989484201345
        coarse_sigma_rad: 0.5
        extra_effort: 7.641284234630595
        rate_weight: 0.5062841836167539
  vec_env_wrapper:
    - auv_env.sb3_wrappers.VecIncrementalAction:
        max_step: 0.07466122341159012
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_0.00022379503552172377
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-1.55594668335083, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
