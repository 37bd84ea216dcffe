# Diagnostic, not a search trial: the oracle (privileged_obs through the gated encoder) started
# from the shipped PPO (warm_start: training seed k from agents/ppo/seeds/seed<k>, its actor and
# sensor statistics; auv_env.rl.warm_start), then trained on the adaptive agents' distribution
# (buoyancy within +-2 % with mid-episode changes, every hydrodynamic coefficient x U(0.7, 1.3)).
# The first 200k env steps train the new critic alone. PPO's setting otherwise (its shaping and
# rate step, which the copied actor needs), with a third of its initial learning rate.
# Trained from scratch, 2 of 4 seeds of this setting never learned the heading axis
# (../oracle_ppo_setting/); started from PPO, every seed starts where PPO's seed ended.
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_oracle --hyperparams \
#     results/diagnostics/oracle_warm_start --seeds 0 --run-dir runs/owarm
# Shipped: its seeds 0-4 are agents/ppo_oracle's (hyperparams/ppo_oracle.yml is this setting,
# its privileged statistics named by the path of the same file kept with the retired oracle:
# agents/ppo_oracle is the new oracle now, so rerunning this file would read other statistics).
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: True
  warm_start:
    policy: agents/ppo
    critic_steps: 200000
    privileged_stats: agents/ppo_oracle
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
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
