# RecurrentPPO (sb3-contrib, LSTM actor and critic) for AUVAttitude-v0: the recurrent adaptive
# agent (rl-baselines3-zoo format; scripts/train_rl.py reads the same file). Recurrent
# model-free RL is the field's general adaptive baseline (Ni et al., ICML 2022); the LSTM's
# state carries what the last steps showed of the buoyancy and the hydrodynamics, with no fixed
# window (training unrolls it over each rollout of n_steps = 25.6 s, five times the 5 s the
# vehicle needs to show a trim change).
AUVAttitude-v0:
  n_envs: 32
  n_timesteps: !!float 4e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  # domain randomisation: buoyancy within +-2 % with mid-episode changes (random-2pct) and
  # every hydrodynamic coefficient x U(0.7, 1.3) per episode; searched and selected on the
  # same distribution (auv_bench.protocol.ADAPTIVE_TUNING_EPISODES)
  env_kwargs:
    scenario: random-2pct
    hydro_perturbation: 0.3
  # the shaping and rate commands of ppo.yml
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
  policy_kwargs: "dict(log_std_init=-2.0, squash_output=True, lstm_hidden_size=64, n_lstm_layers=1, net_arch=dict(pi=[128], vf=[128]))"
