# Diagnostic, not a search trial and not shipped: PPO with 5 s of history (50 stacked frames,
# as hyperparams/ppo_history.yml) started from the shipped PPO (warm_start: training seed k from
# agents/ppo/seeds/seed<k>, the newest frame's columns its first layer, the older frames' zero;
# auv_env.rl.warm_start), then trained on the adaptive agents' distribution (buoyancy within
# +-2 % with mid-episode changes, every hydrodynamic coefficient x U(0.7, 1.3)). The first 200k
# env steps train the new critic alone. PPO's setting otherwise (its shaping and rate step,
# which the copied actor needs), with a third of its initial learning rate: the setting of the
# shipped oracle (hyperparams/ppo_oracle.yml) with history in place of the true parameters.
# Trained from scratch, two of ppo_history's five shipped seeds never turn.
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_history --hyperparams \
#     results/diagnostics/history_warm_start --seeds 0 --run-dir runs/hwarm
# Its record (record.json, seed 0, 693 s at the lowest priority beside the full benchmark): the
# first evaluation, inside the critic's phase, is PPO's seed 0 (tuning score 0.605); once the
# actor trains, the score falls to 0.498 at 350k steps and climbs back to only 0.576 at 1.2M
# (flat, +0.7 % over the last 20 %). The kept checkpoint is therefore the first, PPO's own
# policy: this start and setting do not make the history agent better than the PPO seed it
# starts from, where the oracle's gained (../oracle_ablation/ablation_warm_start.json). The
# 50-frame input's older columns start at zero and their first updates cost the actor more
# than they give; a smaller learning rate, or a longer critic phase, are untried.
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
