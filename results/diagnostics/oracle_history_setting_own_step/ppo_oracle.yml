# Diagnostic, not a search trial and not shipped: the oracle (privileged_obs) trained once with
# ppo_history's searched setting whole (hyperparams/ppo_history.yml without the frame stack,
# its own max_step 0.132, beyond the servo's 0.1), for 1.2M env steps (the searches' trial
# budget), beside ../oracle_history_setting (the same with max_step 0.1).
# Rerun: python scripts/train_rl.py --train --agent ppo_oracle \
#   --hyperparams results/diagnostics/oracle_history_setting_own_step --seeds 0 --run-dir runs/diag2
# Its record (record.json, whose command omits --hyperparams): tuning score -0.270 at 1.15M
# steps, still rising (+3.1 % over the last 20 %), against 0.334 for ppo_history's search trial
# with the same setting and its 50 frames of history.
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
