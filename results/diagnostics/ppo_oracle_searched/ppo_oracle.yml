# Retired (results/diagnostics/ppo_oracle_searched/README.md): the oracle shipped until the
# warm-started one replaced it. Its header as it shipped:
# PPO that observes the true parameters for AUVAttitude-v0: the oracle, the upper reference of
# what adaptation can buy (rl-baselines3-zoo format; scripts/train_rl.py reads the same file).
# It trains on the adaptive agents' distribution (buoyancy within +-2 % with mid-episode changes,
# every hydrodynamic coefficient x U(0.7, 1.3) per episode) and sees, with its 18 sensor
# entries, the true buoyancy fraction and each coefficient's relative change
# (privileged_obs: 61 more entries, auv_env.task.observation.PRIVILEGED_NAMES): what an
# adaptive controller has to infer, it is told. No memory: it needs none. The privileged
# entries reach the policy through an RMA-style encoder (auv_env.rl.PrivilegedEncoder,
# 61 -> 64 -> 8, tanh) whose latent is gated by a learned vector that starts at zero, so that the
# untrained policy sees the sensor entries alone, as plain PPO does.
# The setting is its search's best trial (search/ppo_oracle.json beside this file: 73 finished trials
# on the adaptive tuning episodes, auv_bench.protocol.ADAPTIVE_TUNING_EPISODES, stopped by the
# plateau rule; 0.599 at 1.2M steps on seed 0), selected again by re-scoring the three best
# full-budget trials on seeds 1 and 2 (mean 0.538 over seeds 0-2, the best of the three). The
# budget is the one it was scored at: with the rate decaying over twice that, seed 0 reached
# only 0.143 (results/diagnostics/oracle_gated_2x_budget/).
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
