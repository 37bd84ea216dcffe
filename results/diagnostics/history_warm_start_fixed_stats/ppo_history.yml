# Diagnostic, not a search trial and not shipped: ../history_warm_start/ppo_history.yml (PPO with
# 50 stacked frames started from the shipped PPO's seed) with the copied sensor statistics held
# fixed: stats_count 1e12 makes VecNormalize's running update move them by at most 1e-6 over
# the budget, so the frozen actor's inputs do not drift during the critic phase (they did in
# ../history_warm_start_slow, at stats_count 1e6).
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_history --hyperparams \
#     results/diagnostics/history_warm_start_fixed_stats --seeds 0 --run-dir runs/hwarm_fixed
# Its log (train.log, seed 0, stopped by hand at 650k of 1.2M env steps, beside two other
# trainings): the critic phase now holds PPO's seed 0 exactly (tuning score 0.609 at every
# evaluation to 200k, where ../history_warm_start_slow drifted to 0.581), and the score still
# falls once the actor trains: 0.549 at 250k, 0.508 at 600k, 0.498 at 650k. The drift of the
# statistics is not what costs this agent its start; the first updates of the actor are.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  frame_stack: 50
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
  warm_start:
    policy: agents/ppo
    critic_steps: 200000
    stats_count: !!float 1e12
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
  learning_rate: lin_1e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
