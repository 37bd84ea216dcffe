# PPO_RMA for AUVAttitude-v0: the best trial of `python scripts/search.py --target ppo_rma`, generated
# from ppo_rma.json (rewrite with scripts/search.py --redraw); do not edit.
# Tuning score 0.6766 after 606208 env steps; the file's own setting: 0.6766.
# n_timesteps is the budget the setting was scored at (the lin_ rate decays over it).
# Searched: learning_rate, n_epochs, batch_size, keep_rollouts, history, embed_width, hidden_width; the rest is hyperparams/ppo_rma.yml.
# Train it: python scripts/train_rl.py --train --agent ppo_rma_searched --hyperparams results/search --seeds 0 1 2 3 4
AUVAttitude-v0:
  distill: rma
  teacher: agents/ppo_oracle
  teacher_seed: own
  history: 50
  embed:
  - 16
  hidden:
  - 128
  - 64
  activation: tanh
  latent_activation: tanh
  learning_rate: lin_0.0005
  n_envs: 32
  n_steps: 256
  n_timesteps: 600000
  n_epochs: 4
  batch_size: 1024
  keep_rollouts: 1
