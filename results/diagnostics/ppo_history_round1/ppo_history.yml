# PPO with 5 s of history for AUVAttitude-v0: the history-based adaptive agent (an RMA-style
# student's input without the teacher: Kumar et al. 2021 infer the environment's parameters
# from a history of states and actions). The last 50 normalised observations (5 s at 0.1 s;
# each observation holds the previous applied fin commands, so the history has the actions
# too) are stacked (VecFrameStack, outside VecNormalize; the shipped policy's explicit state),
# against the 4 frames (0.4 s) of ppo_adaptive.yml, on the same randomised distribution.
# The setting is the best trial of its search (results/search/ppo_history.json: 39 finished
# trials on the adaptive tuning episodes, stopped by the plateau rule; tuning score 0.334 at
# 1.2M steps, against -0.269 for this file's earlier zoo-style setting, the search's first
# trial). The budget is twice the one it was scored at, as its curve still rose at 1.2M steps.
# rl-baselines3-zoo format; scripts/train_rl.py reads the same file.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 2.4e6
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
        max_step: 0.13202497892084936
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
