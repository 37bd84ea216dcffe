# Diagnostic, not a search trial (yet) and not shipped: the history agent in an RMA student's
# layout, trained end to end by PPO. The last 50 normalised observations (5 s) pass through
# auv_env.rl.HistoryEncoder: [newest frame, g * phi(50 frames)], phi a per-step embedding of 16
# and dense layers of 128 and 64 to a latent of 8, tanh, the gate g starting at zero. Training
# seed k starts from the shipped PPO's seed k (warm_start), so it acts as that seed until the
# gradient opens the gate, trains the new critic alone for 200k env steps, then trains on the
# adaptive agents' distribution for 1.2M env steps in all: the shipped oracle's setting
# (hyperparams/ppo_oracle.yml) with the history in place of the true parameters.
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_history --hyperparams \
#     results/diagnostics/history_gated --seeds 0 --run-dir runs/hgated
# Its logs (train_seed0.log, train_seed1.log; both seeds beside each other, stopped by hand at
# 450k and 500k of 1.2M env steps): in the critic's phase each acts as its PPO seed (the
# scores move only as the statistics do, as the oracle's did), then falls once the actor
# trains, seed 0 from 0.607 to 0.512 at 450k, seed 1 from 0.597 to 0.527 at 500k, where the
# oracle's seed 0 had fallen to 0.581 and climbed back to 0.622 by 500k. The actor and the
# critic share this extractor (SB3's default for PPO), so the new critic's value loss moves
# the gate the actor reads; ../history_gated_own_critic gives the critic its own.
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
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.HistoryEncoder, features_extractor_kwargs=dict(latent_dim=8, embed=[16], hidden=[128, 64], gated=True), log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
