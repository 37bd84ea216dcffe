# Diagnostic, not shipped: the gated oracle's best setting after the first three runs of its
# search (now results/diagnostics/ppo_oracle_searched/search/ppo_oracle.json, 0.560 at 1.2M steps; the fourth run found
# 0.580), at the budget it was scored at, on five training seeds. Every search trial trains
# with seed 0; seed 0 here reproduces that trial's score (0.55967 both). Rerun:
#   python scripts/train_rl.py --train --agent ppo_oracle --hyperparams \
#     results/diagnostics/oracle_gated_seeds --seeds 0 1 2 3 4 --run-dir runs/o
# Its record (record.json: every seed's kept checkpoint, plateau, held-out evaluation and
# learning curve; 796-966 s a seed, two runs sharing 2 cores with a search beside them).
# Best tuning scores 0.560, -0.006, 0.392, 0.443, -0.020 for seeds 0-4: seeds 0, 2 and 3
# learned the heading axis (mean |yaw error| 6.4, 12.9, 7.8 deg on their held-out evaluation)
# and were still rising (+3.7, +6.1, +8.5 % over the last 20 %), seeds 1 and 4 did not (43 deg)
# and were flat (+1.5, -1.1 %); pitch 1.5-1.9 deg for all. No episode terminated.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 1.2e6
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
