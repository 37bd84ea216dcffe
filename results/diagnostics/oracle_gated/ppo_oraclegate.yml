# Diagnostic, not a search trial and not shipped: results/diagnostics/oracle_encoder/'s run
# (the oracle's own searched setting, its 61 privileged entries through the RMA-style encoder
# 61 -> 64 -> 8, tanh) with one change: the latent is gated by a learned vector that starts at
# zero (auv_env.rl.PrivilegedEncoder(gated=True)), so the untrained policy sees the sensor
# entries alone, as plain PPO does, and the true parameters enter as training opens the gate.
# It asks whether the heading axis, which no privileged run has learned, is lost to the
# privileged input at the start of training. One seed, 1.2M env steps (the searches' budget).
# Rerun: python scripts/train_rl.py --train --agent ppo_oraclegate \
#   --hyperparams results/diagnostics/oracle_gated --seeds 0 --run-dir runs/dgate
# Its record (record.json, whose command omits --hyperparams; 2081 s beside four SAC runs on
# 2 cores): best tuning score +0.024 (at 1.10M steps), the first privileged run above fixed
# gain on the adaptive tuning episodes, against -0.075 for the ungated encoder and -0.350 for
# the raw entries, and still rising (+3.6 % over the last 20 %: not flat at this budget). Held-out
# return 1170 (1096 ungated); mean |yaw error| 38.9 deg (68.8 ungated), pitch 1.6 deg: the
# heading axis is half learned. The gate opened to |g| 0.09-0.24 over its eight entries.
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
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-1.9280782476355847, squash_output=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
