# Diagnostic, not a search trial and not shipped: the oracle (privileged_obs) with its own
# searched setting (hyperparams/ppo_oracle.yml), its 61 privileged entries passed through an
# RMA-style encoder (auv_env.rl.PrivilegedEncoder: 61 -> 64 -> 8, tanh; the 18 sensor entries
# as they are), one seed for 1.2M env steps (the searches' trial budget).
# It asks whether the raw privileged entries are what holds the oracle back.
# Rerun: python scripts/train_rl.py --train --agent ppo_oracleenc \
#   --hyperparams results/diagnostics/oracle_encoder --seeds 0 --run-dir runs/diag
# Its record (record.json, whose command omits --hyperparams): best tuning score -0.075 (at
# 0.95M steps; flat, +0.9 % over the last 20 %), against -0.350 for the same setting with the
# raw entries (results/diagnostics/ppo_oracle_raw/search/ppo_oracle.json, its best trial), and a held-out return of 1096
# against 779-967 for the then shipped (raw-entries) oracle's seeds. The heading axis is still not learned: mean
# |yaw error| 68.8 deg on its held-out evaluation (pitch 1.6 deg).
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
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64]), log_std_init=-1.9280782476355847, squash_output=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
