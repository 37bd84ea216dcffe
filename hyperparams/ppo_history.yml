# PPO with 5 s of history for AUVAttitude-v0: the history-based adaptive agent (an RMA-style
# student's input without the teacher: Kumar et al. 2021 infer the environment's parameters
# from a history of states and actions). The last 50 normalised observations (5 s at 0.1 s;
# each observation holds the previous applied fin commands, so the history has the actions
# too) are stacked (VecFrameStack, outside VecNormalize; the shipped policy's explicit state),
# on the adaptive distribution (buoyancy within +-2 % with mid-episode changes, every
# hydrodynamic coefficient x U(0.7, 1.3) per episode).
# The setting is the best trial of its search (results/search/ppo_history.json: 39 finished
# trials on the adaptive tuning episodes, stopped by the plateau rule; tuning score 0.334 at
# 1.2M steps, against -0.269 for the search's first, zoo-style trial), with two changes:
# - the rate step max_step is bounded at the servo's 0.1 (the search ranged to 0.2 before the
#   RL spaces were bounded; its best, 0.132, drove a fin faster than the benchmark's servo
#   passes);
# - the budget is 4.8M steps, four times the one it was scored at: at 2.4M, three of five
#   seeds still rose by more than 2 % over their last 20 %.
# rl-baselines3-zoo format; scripts/train_rl.py reads the same file.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 4.8e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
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
        max_step: 0.1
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
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(log_std_init=-2.137989362350054, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
