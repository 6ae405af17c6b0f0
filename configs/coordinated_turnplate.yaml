# Issue 28's complement: Turnplate N = 10, where broadcast noise cancels (every agent pushes the rim
# tangentially at its own position; one push in a shared world frame sums to no torque), so a
# fixed scheme cannot turn the plate and a learned shared latent read through agent-specific
# decoders is what could. Same arms and planned comparisons as configs/coordinated.yaml (its
# header is this file's too), 5 seeds, at the latent study's budget and learner
# (configs/latent_study.yaml: 30,000 env steps, 5 updates every 32 env steps):
#
#   fle sweep configs/coordinated_turnplate.yaml --out runs/coordinated_turnplate --workers 2 --algos maddpg,fle
#   fle sweep configs/coordinated_turnplate.yaml --out runs/coordinated_turnplate --workers 2
#   python scripts/coordinated_summary.py runs/coordinated_turnplate --out results/coordinated/turnplate --stat turned --evaluate
#
# The wall before it: `python scripts/exploration_wall.py` (results/coordinated/wall.md). The
# success statistic is `turned` (share of episodes that turn the plate): metrics and tests as in
# configs/coordinated.yaml, with `turned` for joint captures (`--stat turned`).
algo_defaults: false
steps: 30000
n_envs: 8
update_every: 4
updates_per_round: 5
batch_size: 128
buffer_size: 30000  # = steps: no transition is ever overwritten
learning_starts: 1000
actor_hidden: [64, 64]
critic_hidden: [64, 64]
commander_hidden: [64, 64]
actor_lr: 0.001
critic_lr: 0.001

eval_every: 5000
eval_episodes: 20
mode_samples: 200
log_every: 1000
checkpoint_every: 10000

sweep:
  # the arms of the planned comparisons first (`--algos maddpg,fle` leaves PS-DDPG, which shares
  # the first point's folder, for last)
  - {env: [turnplate], agents: [10], algo: [maddpg, fle, ps_ddpg]}
  - {env: [turnplate], agents: [10], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [turnplate], agents: [10], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [turnplate], agents: [10], algo: [maddpg], ou_corr: [1.0]}
  # descriptive arms, outside the Holm family
  - {env: [turnplate], agents: [10], algo: [fle], mi_coef: [1.0]}
