# Diagnostic, not shipped: the shipped oracle's setting (hyperparams/ppo_oracle.yml) with its
# encoder's gate removed (gated=False: the latent enters the policy at full strength from the
# start), to see whether an oracle that cannot keep its gate nearly closed uses the true
# parameters (the shipped one does not: results/diagnostics/oracle_ablation/). One seed (0),
# the scored 1.2M steps.
# Rerun:
#   python scripts/train_rl.py --train --agent ppo_oracle --hyperparams \
#     results/diagnostics/oracle_selected_ungated --seeds 0 --run-dir runs/oungated
# Its record (record.json; 490 s beside the test suite): best tuning score 0.477 (at 1.2M
# steps), against 0.606 for the gated seed 0; held-out return 1547, mean |yaw error| 6.8 deg,
# pitch 1.7 deg; still rising (+7.4 % over the last 20 %). Ablated as the shipped oracle
# (ablation.json: results/diagnostics/oracle_ablation/ablate.py on the run shipped to a
# scratch folder with train_rl.py --ship-to), it scores 0.486 told the nominal vehicle, 0.469
# with the buoyancy fraction alone nominal and 0.489 with the hydrodynamics alone nominal,
# against 0.477 told the truth: without the gate it does not use the parameters either.
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: 1200000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
    privileged_obs: true
  env_wrapper:
  - auv_env.rl.TrackingRewardShaping:
      coarse_weight: 1.4241190948930438
      coarse_sigma_rad: 0.5
      extra_effort: 6.992831845682591
      rate_weight: 0.575013643754293
  vec_env_wrapper:
  - auv_env.sb3_wrappers.VecIncrementalAction:
      max_step: 0.07819788128118975
  n_steps: 256
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_0.00043524198047395154
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: dict(features_extractor_class=auv_env.rl.PrivilegedEncoder, features_extractor_kwargs=dict(latent_dim=8, hidden=[64], gated=False), log_std_init=-1.5199541426301193, squash_output=True, net_arch=dict(pi=[128, 128], vf=[128, 128]))
