# Diagnostic, not shipped: the shipped oracle's setting (hyperparams/ppo_oracle.yml, the gated
# encoder's re-scored search best, scored at 1.2M env steps) with twice the budget, 2.4M steps,
# to see whether a longer budget makes its seeds flat both ways (at 1.2M the shipped seeds were
# still rising). The learning rate decays linearly to 0 over the budget, so this is another
# schedule. One seed (1, whose 1.2M run rose 11.6 % over its last 20 %).
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_oracle --hyperparams \
#     results/diagnostics/oracle_selected_2x_budget --seeds 1 --run-dir runs/osel2x
# Its record (record.json; 995 s, mostly beside the benchmark
# or another training run on 2 cores): best tuning score 0.296 (at 2.15M steps), against 0.504
# for the same seed at the scored 1.2M; held-out return 1405 (1527), mean |yaw error| 13.5 deg
# (8.4), pitch 1.7 deg; still rising (+3.9 % over the last 20 %): not flat either. As for the
# earlier best setting (results/diagnostics/oracle_gated_2x_budget/), the longer schedule
# scores lower.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: 2400000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: true
  env_wrapper:
  - auv_env.rl.TrackingRewardShaping:
      coarse_weight: 1.4241190948930438
      coarse_sigma_rad: 0.5
      extra_effort: 6.992831845682591
      rate_weight: 0.575013643754293
  vec_env_wrapper:
  - auv_env.sb3_wrappers.VecIncrementalAction:
      max_step: 0.07819788128118975
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_0.00043524198047395154
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-1.5199541426301193, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))
