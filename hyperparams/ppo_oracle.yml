# PPO that observes the true parameters for AUVAttitude-v0: the oracle (rl-baselines3-zoo
# format; scripts/train_rl.py reads the same file). With its 18 sensor entries it sees the true
# buoyancy fraction and each hydrodynamic coefficient's relative change (privileged_obs: 61 more
# entries, auv_env.task.observation.PRIVILEGED_NAMES), through an RMA-style encoder
# (auv_env.rl.PrivilegedEncoder, 61 -> 64 -> 8, tanh) whose latent is gated by a learned vector
# that starts at zero. No memory: it needs none.
# Training seed k starts from the shipped PPO's seed k (warm_start, auv_env.rl.warm_start: its
# actor and sensor statistics; it acts as that seed until training moves it), trains the new
# critic alone for 200k env steps, then trains on the adaptive agents' distribution (buoyancy
# within +-2 % with mid-episode changes, every hydrodynamic coefficient x U(0.7, 1.3) per
# episode) for 1.2M env steps in all. The statistics of the privileged entries are those of the
# oracle shipped before it (results/diagnostics/ppo_oracle_searched/policy.*, trained on this
# distribution; when the seeds trained it was agents/ppo_oracle, the same file).
# The setting is PPO's searched one (hyperparams/ppo.yml: its shaping and rate step, which the
# copied actor needs) with a third of its initial learning rate; the learning rate and the warm
# start were set by hand first, then searched: this file's own search (results/search/
# ppo_oracle.json: 33 trials that warm-start as training does, stopped by the plateau rule)
# kept this setting. It replaced the oracle that an earlier search of a from-scratch design
# selected (that search and the agent retired to results/diagnostics/ppo_oracle_searched/),
# whose seeds were never flat: on that search's re-scoring seeds 0-2 this setting's final
# tuning scores average 0.667 against 0.538.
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
    privileged_stats: results/diagnostics/ppo_oracle_searched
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
