# PPO with 0.4 s of memory and domain randomisation for AUVAttitude-v0: the first adaptive RL
# row of the benchmark, no longer shipped; ppo_history.yml (5 s of history, searched) took its
# place. Kept as the short-memory ablation of ppo_history.yml
# (rl-baselines3-zoo format: python -m rl_zoo3.train --algo ppo --conf-file this file).
# The same policy class and shaping as ppo.yml, plus
# * memory: the last 4 normalised observations stacked (VecFrameStack, outside VecNormalize),
#   so the policy sees how the vehicle answered its recent fin moves;
# * domain randomisation: buoyancy within +-2 % with mid-episode changes (scenario random-2pct)
#   and every hydrodynamic coefficient x U(0.7, 1.3) per episode.
# Its shipped form had 3 seeds of 4M steps with these zoo-style settings, chosen by hand.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  frame_stack: 4
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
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
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
