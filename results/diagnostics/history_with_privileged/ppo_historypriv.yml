# Diagnostic, not a search trial and not shipped: ppo_history's searched setting (50 frames of
# history; its rate step bounded at the servo's 0.1) with the privileged entries too
# (privileged_obs: the true buoyancy fraction and the 60 hydrodynamic factors in every frame),
# one seed for 1.2M env steps (the searches' trial budget).
# It asks whether telling the history agent the true parameters helps it.
# Rerun: python scripts/train_rl.py --train --agent ppo_historypriv \
#   --hyperparams results/diagnostics/history_with_privileged --seeds 0 --run-dir runs/diag
# Its record (record.json, whose command omits --hyperparams): best tuning score -0.607 (at
# 1.05M steps), held-out return 730, mean |yaw error| 63.6 deg on its held-out evaluation:
# it never learned the heading axis, like the shipped oracle's seeds (42-93 deg). Four of
# ppo_history's five shipped seeds, without the privileged entries, reach 8.2-15.2 deg there
# (seed 1: 68.4 deg).
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  frame_stack: 50
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: True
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
