# Table 1 of the paper ("Scalability Test") at a CPU budget: Waterworld with N = 2, 5 and 10
# agents and Multi-Walker with N = 2, 3 and 4 (both with their `paper` env preset, this
# project's default), the four algorithms, 5 seeds, and FLE and FLE without a shared latent once
# more with `fle`'s own defaults (the latent study's choice, docs/latent.md):
# 6 settings x (4 + 2) arms x 5 seeds = 180 runs.
#
#   fle sweep configs/sweeps/table1.yaml --out runs/table1 --workers 2
#   fle report runs/table1 --out results/table1 --baseline maddpg --paper-table
#
# The `cpu` preset's learner (the project's defaults: actor [64, 64], critic and commander
# [128, 128], batch 256, one update per 16 env steps) with the same budget at every N, so that
# the scaling plot compares like with like:
#
#   env steps     30,000 per run (30 Waterworld episodes of 1,000 steps; Multi-Walker episodes
#                 end at a fall or after 300 steps); the paper trains "until convergence"
#   updates       ~1,800 per run (4 every 8 iterations of the 8 env copies, after 1,000 steps)
#   evaluation    every 5,000 steps, 10 episodes (the final one is the table's; the ones before
#                 it are the pilot's and Figure 4's points)
#   wall time     measured for the first 120 runs (the paper's algorithms as its text states
#                 them): 105 min on 2 workers on 2026-12-14 (the pilot's 18 MADDPG runs in
#                 15 min, then the other 102 in 90 min, beside other work;
#                 results/table1/provenance.json and runs/sweep.json); ~97 min estimated before
#   machine       the runs: a 2-core x86_64 VM (AMD EPYC), one torch thread per run
#
# How the wall time was estimated: CPU time of `fle train` runs of 400 and 1,200 steps (cpu
# preset, learning_starts 256, one torch thread), MADDPG and FLE at each setting; the difference
# gives the CPU cost of a training step with its updates, the rest a fixed ~5 CPU-s per run
# (start-up, final evaluation, checkpoint). Env steps per CPU-second, the mean of MADDPG and FLE
# (PS-DDPG is cheaper, FLE w/o sharing costs as FLE):
#   Waterworld   N = 2: 1,140   N = 5: 440   N = 10: 175
#   Multi-Walker N = 2:   570   N = 3: 455   N = 4:  395
# 20 runs per setting x 30,000 steps at these rates = 9,200 CPU-s, plus 120 x (5 + 6 evaluations
# x ~3 s) = 2,760 CPU-s: 11,960 CPU-s, 100 min on 2 cores. The timing ran beside a background
# sweep (load average 6-8 on 2 cores), where wall time was about twice the CPU time: on a
# machine shared like that, expect up to twice as long. The settings run from the cheapest to
# the dearest, so an interrupted sweep (the same command continues it) has whole settings done.

# FLE as the paper's text states it, without `fle`'s extensions (the `cpu` preset's own recipe,
# chosen by the latent study: docs/latent.md); the arms with them set recipe: [fle] (the last
# six grid lines; Figure 4's two settings first). That recipe is the latent-usage term alone
# (mi_coef = 1: results/latent/defaults.md); agents are updated jointly, as in FLE as the paper
# states it.
recipe: text
steps: 30000
eval_every: 5000
eval_episodes: 10
log_every: 1000
checkpoint_every: 10000

sweep:
  - {env: [waterworld], agents: [2], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [2], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [3], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [4], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [waterworld], agents: [5], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [waterworld], agents: [10], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  # FLE and FLE without a shared latent with `fle`'s extensions, beside the paper's FLE above
  - {env: [waterworld], agents: [5], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [2], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
  - {env: [waterworld], agents: [2], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [3], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [4], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
  - {env: [waterworld], agents: [10], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
