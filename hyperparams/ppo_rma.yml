# The RMA student of the PPO oracle for AUVAttitude-v0 (Kumar et al. 2021, "RMA: Rapid Motor
# Adaptation for Legged Robots", phase 2): an adaptation module infers the teacher's privileged
# latent from the last 50 normalised sensor observations (5 s at 0.1 s; each holds the previous
# applied fin commands, so the history has the actions too) and the student acts with the
# teacher's frozen policy head on [newest observation, inferred latent].
# Not an rl-baselines3-zoo file: `distill: rma` makes scripts/train_rl.py run
# auv_env.rl.rma.Distillation instead of an SB3 algorithm (the zoo cannot train it). The run
# writes the run folder, record.json and, with --ship-to, the metadata.json the other agents do.
# Its distribution, observation statistics and action transform are the teacher's (its
# metadata.json): the student rolls out on random-2pct with hydro_perturbation 0.3, the
# privileged entries giving the targets through the teacher's frozen encoder and gate.
# The settings were chosen by hand, then searched (scripts/search.py --target ppo_rma,
# results/search/ppo_rma.json: 21 trials, none above this setting): RMA's learning rate
# (5e-4, here decaying linearly to 0 as every PPO file's rate), one rollout of PPO's shape per iteration
# (32 envs x 256 steps) as on-policy data, and 600k env steps, half the teacher's fine-tuning:
# in a first run of this file with 1.2M (seeds 0 and 1, stopped at 172k, both from the
# teacher's shipped seed 3), the students' tuning score was within 0.002 of that teacher seed's
# from the first evaluation (57k env steps) on.
# The teacher is the shipped oracle, which ignores its privileged entries (told the nominal
# vehicle it scores the same: results/diagnostics/oracle_ablation/): its head is then nearly
# a function of the sensor entries alone, and so is the student, whatever latent it infers.
AUVAttitude-v0:
  distill: rma
  # the shipped oracle (auv_env.rl.agents_dir() / "ppo_oracle"); a path names another, e.g. a
  # training run's seed folder runs/ppo_oracle/seed0
  teacher: agents/ppo_oracle
  # own: student seed k learns from the teacher's seed k, so that the five student seeds are
  # as independent as the teacher's five (students of one teacher seed would be near-copies of
  # that seed); null: every student from the teacher's shipped seed
  teacher_seed: own
  history: 50  # observations, >= 50 (5 s)
  embed: [16]  # per-step embedding widths (shared by the 50 steps)
  hidden: [128, 64]  # dense layers on the 50 concatenated embeddings (800 inputs)
  activation: tanh
  latent_activation: tanh  # the teacher's latent is a tanh output
  learning_rate: lin_0.0005
  n_envs: 32
  n_steps: 256
  n_timesteps: !!float 6.0e5
  n_epochs: 4
  batch_size: 1024
  keep_rollouts: 1  # on-policy data, as RMA; more keeps DAgger's aggregate of recent rollouts
