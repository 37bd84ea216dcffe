# Retired, not shipped (README.md beside it): the file the first oracle, with the raw privileged
# entries, trained with while it was agents/ppo_oracle. Its text below is as it was then.
# PPO that observes the true parameters for AUVAttitude-v0: the oracle, the upper reference of
# what adaptation can buy (rl-baselines3-zoo format; scripts/train_rl.py reads the same file).
# It trains on the adaptive agents' distribution (buoyancy within +-2 % with mid-episode changes,
# every hydrodynamic coefficient x U(0.7, 1.3) per episode) and sees, with its 18 sensor
# entries, the true buoyancy fraction and each coefficient's relative change
# (privileged_obs: 61 more entries, auv_env.task.observation.PRIVILEGED_NAMES): what an
# adaptive controller has to infer, it is told. No memory: it needs none. Searched and selected
# on the same distribution (auv_bench.protocol.ADAPTIVE_TUNING_EPISODES).
# The setting is the best trial of its search (search/ppo_oracle.json beside this file: 21 finished
# trials on the adaptive tuning episodes, stopped by the plateau rule; tuning score -0.350 at
# 1.2M steps, level with this file's earlier zoo-style setting, the search's first trial, at
# -0.351). The budget is twice the one it was scored at, as for ppo_history.yml.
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
  policy_kwargs: "dict(log_std_init=-1.9280782476355847, squash_output=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
