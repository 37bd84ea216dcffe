# Diagnostic, not a search trial: the oracle (privileged_obs, the gated encoder of
# hyperparams/ppo_oracle.yml) trained with the shipped PPO's searched setting and budget
# (hyperparams/ppo.yml: 3M env steps, its shaping, rate step, learning rate and exploration),
# on the adaptive agents' distribution (buoyancy within +-2 % with mid-episode changes, every
# hydrodynamic coefficient x U(0.7, 1.3)). Everything but the privileged entries and the
# randomised training is PPO's, whose five seeds all learned the heading axis and were flat
# both ways at this budget; the oracle's own searched setting (1.2M steps) left none of its
# seeds flat and did not use the entries (../oracle_ablation/).
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_oracle --hyperparams \
#     results/diagnostics/oracle_ppo_setting --seeds 0 --run-dir runs/oppo
# Its records (record_seed<k>.json, seeds 0-3, 1244-1264 s each, two at a time on 2 cores):
# final tuning scores 0.622, 0.544, 0.259, 0.004 (kept checkpoints 0.626, 0.549, 0.259, 0.004);
# held-out mean |yaw error| 5.5, 6.0, 19.5, 36.3 deg. Seeds 0, 1 and 3 are flat both ways
# (+0.4 %, +0.6 %, -0.3 %), seed 2 is not (+10.0 %, learning the heading axis late). Seeds 0-2
# average 0.475 against 0.538 for the oracle search's re-scored best, so it was not shipped;
# seed 4 was not trained. Told the nominal vehicle instead of the truth (ablation_seeds01.json,
# ../oracle_ablation/ablate.py on seeds 0 and 1), seed 0 scores 0.641 against 0.626 and seed 1
# 0.552 against 0.549: like the shipped oracle, it does not use the privileged entries.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: True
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
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=True), log_std_init=-2.0, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
