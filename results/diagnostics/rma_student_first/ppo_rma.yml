# Diagnostic, not shipped: the first RMA student (auv_env.rl.rma), distilled for 400k env steps
# (the file's budget is 2.4M) from the gated oracle's seed 0 before it shipped (the training
# run's best checkpoint, tuning score 0.560; the shipped oracle's seed 0 is that checkpoint).
# Rerun, after training that seed into runs/o_0:
#   python scripts/train_rl.py --train --agent ppo_rma --hyperparams \
#     results/diagnostics/rma_student_first --seeds 0 --timesteps 400000 --run-dir runs/rma
# Its record (record.json; 278 s at the lowest priority beside two training runs on 2 cores):
# the student scores 0.553 on the adaptive tuning episodes at its first evaluation (57k steps)
# and 0.570 at its best, against its teacher's 0.560; held-out return 1598 (teacher 1599). Its
# latent error did not fall (gated MSE 0.0045 at the first evaluation, 0.0043 at the last): the
# teacher's gate opened to |g| 0.04-0.13 only, so what the head reads of the true parameters is
# small, and a student that has not learned to infer them acts as well as the teacher. The
# oracle's score is the setting's and the randomised training's, not the privileged entries'.
AUVAttitude-v0:
  distill: rma
  # the shipped oracle (auv_env.rl.agents_dir() / "ppo_oracle"); a path names another, e.g. a
  # training run's seed folder runs/ppo_oracle/seed0
  teacher: runs/o_0/ppo_oracle/seed0
  teacher_seed: null  # null: the teacher's shipped seed
  history: 50  # observations, >= 50 (5 s)
  embed: [16]  # per-step embedding widths (shared by the 50 steps)
  hidden: [128, 64]  # dense layers on the 50 concatenated embeddings (800 inputs)
  activation: tanh
  latent_activation: tanh  # the teacher's latent is a tanh output
  learning_rate: lin_0.0005
  n_envs: 32
  n_steps: 256
  n_timesteps: !!float 2.4e6
  n_epochs: 4
  batch_size: 1024
  keep_rollouts: 1  # on-policy data, as RMA; more keeps DAgger's aggregate of recent rollouts
