# Figure 1 of the paper: Turnplate (1a) with N = 2, 5, 10 and 20 agents, and Two Cars (1b) with
# one pair and with four pairs (8 agents), each trained by the four algorithms with 5 seeds:
#
#   fle sweep configs/figure1.yaml --out runs/figure1 --workers 2
#   fle report runs/figure1 --out results/figure1
#
# One budget for every run, whatever the algorithm and the setting: the same steps, networks
# and update schedule. It is sized for about a minute per run on one CPU thread (120 runs in
# about half an hour on 2 cores); docs/experiments.md gives the timings and the results.

# FLE as the paper's text states it, without `fle`'s extensions (the `cpu` preset's own recipe,
# chosen by the latent study: docs/latent.md); an arm with them sets recipe: [fle].
recipe: text
steps: 30000
n_envs: 8
# One update round every 4 iterations of the 8 copies, one gradient step each: 1 update per
# 32 env steps, 906 per run. The N = 20 critics make an update ~6x dearer than at N = 2, and
# this is what keeps those runs near a minute.
update_every: 4
updates_per_round: 1
batch_size: 128
buffer_size: 30000  # = steps: no transition is ever overwritten
learning_starts: 1000
actor_hidden: [64, 64]
critic_hidden: [64, 64]
commander_hidden: [64, 64]
# 10x the paper's actor rate: with ~900 updates per run, 0.0001 barely moves MADDPG's actors
# (Turnplate N = 2, seed 0: eval return 8.3 at 0.0001, 19.9 at 0.001; FLE 8.3 at both).
actor_lr: 0.001
critic_lr: 0.001

eval_every: 5000
eval_episodes: 20
mode_samples: 200
log_every: 1000
checkpoint_every: 10000  # an interrupted sweep loses at most a third of a run

sweep:
  - env: [turnplate]
    agents: [2, 5, 10, 20]
    algo: [fle, fle_indep, maddpg, ps_ddpg]
    seed: [0, 1, 2, 3, 4]
  - env: [two_cars]
    agents: [2, 8]
    algo: [fle, fle_indep, maddpg, ps_ddpg]
    seed: [0, 1, 2, 3, 4]
