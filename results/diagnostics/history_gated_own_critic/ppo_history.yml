# Diagnostic, not a search trial (yet) and not shipped: ../history_gated/ppo_history.yml (the
# gated history encoder, warm-started from PPO's seed) with an extractor of the critic's own
# (share_features_extractor=False): there the actor and the critic shared one history encoder
# and its gate, so the new critic's value loss could open the gate the actor reads.
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_history --hyperparams \
#     results/diagnostics/history_gated_own_critic --seeds 0 --run-dir runs/hgoc
# Its logs (train_seed0.log, train_seed1.log; both seeds beside each other, stopped by hand at
# 450k of 1.2M env steps): no better. In the critic's phase each acts as its PPO seed; once the
# actor trains, seed 0 falls from 0.606 to 0.514 at 400k (0.543 at 450k) and seed 1 from 0.597
# to 0.552 at 400k (0.555 at 450k), where the oracle's seed 0, started the same way, was at 0.612. Three starts
# of the history agent from PPO's seeds (frame stack, frame stack with fixed statistics, the
# gated encoder shared or not) all lose what the seed had once the actor trains, and the
# oracle's, whose extra entries are constant over an episode, does not. Not pursued further.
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
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.HistoryEncoder, features_extractor_kwargs=dict(latent_dim=8, embed=[16], hidden=[128, 64], gated=True), share_features_extractor=False, log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
