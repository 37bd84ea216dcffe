# Diagnostic, not a search trial and not shipped: ../history_warm_start/ppo_history.yml (PPO with
# 50 stacked frames started from the shipped PPO's seed) with a slower start: a tenth of PPO's
# initial learning rate (lin_3e-5, against lin_1e-4 there) and 400k env steps of critic alone
# (against 200k). There the score fell from PPO's 0.605 to 0.498 once the actor trained.
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_history --hyperparams \
#     results/diagnostics/history_warm_start_slow --seeds 0 --run-dir runs/hwarm_slow
# Its record (record.json, seed 0, 610 s at the lowest priority beside the CI suite): worse, not
# better. The score falls while the actor is still frozen (0.605 at 50k env steps, 0.581 at
# 200k and 0.544 at 350k, the first run's values to the digit up to 200k): the copied sensor
# statistics weigh as stats_count = 1e6 samples in VecNormalize's running update, so the
# randomised distribution's own statistics take over as training goes on and the frozen
# actor's inputs move. After the critic phase it reaches 0.587 at 650k, then falls to 0.471 at
# 1.2M (-2.7 % over the last 20 %, not flat). Untried: sensor statistics held fixed
# (a stats_count far above the budget, or VecNormalize's obs statistics frozen).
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
    critic_steps: 400000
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
  learning_rate: lin_3e-5
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
