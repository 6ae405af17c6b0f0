# Figure 4 of the paper at a CPU budget: learning curves on Waterworld with 5 agents and on
# Multi-Walker with 2 (both with their `paper` env preset, this project's default), the four
# algorithms, 5 seeds, and FLE and FLE without a shared latent once more with `fle`'s own
# defaults (the latent study's choice, docs/latent.md): 2 settings x (4 + 2) arms x 5 seeds = 60 runs.
#
#   fle sweep configs/sweeps/figure4.yaml --out runs/figure4 --workers 2
#   fle report runs/figure4 --out results/figure4 --baseline maddpg
#
# These 60 runs are exactly Table 1's runs of the same two settings (configs/sweeps/table1.yaml:
# the same settings, budget and schedule, so the same resolved configs), and a test keeps them
# so. After Table 1's sweep, copy its two settings' point folders into runs/figure4 and the
# command above finds the 60 runs complete and only checks and records them; run on its own it
# trains them (about a third of Table 1's time). A longer curve extends the same runs:
# `--set steps=100000` resumes each finished run from its checkpoint up to the new budget.
#
# The `cpu` preset's learner (the project's defaults: actor [64, 64], critic and commander
# [128, 128], batch 256, one update per 16 env steps):
#
#   env steps     30,000 per run (Waterworld N = 5: 30 episodes of 1,000 steps; Multi-Walker
#                 N = 2: episodes end at a fall or after 300 steps); the budget is Table 1's,
#                 checked against the pilot (docs/experiments.md)
#   updates       ~1,800 per run (4 every 8 iterations of the 8 env copies, after 1,000 steps)
#   evaluation    every 5,000 steps, 10 episodes: the curves' points (the paper's Figure 4
#                 plots the average reward during training, over 50 runs)
#   wall time     ~35 min on 2 workers alone (estimated as in table1.yaml: Waterworld N = 5 at
#                 440 env steps per CPU-second, Multi-Walker N = 2 at 570, plus ~5 CPU-s per run
#                 and ~3 s per evaluation); measured: the first 40 runs ran inside Table 1's sweep
#                 (results/figure4 copies them), 3,137 s of run time together, 26 min on 2 workers
#   machine       the runs: a 2-core x86_64 VM (AMD EPYC), one torch thread per run

# FLE as the paper's text states it, without `fle`'s extensions (the `cpu` preset's own recipe,
# chosen by the latent study: docs/latent.md); the arms with them set recipe: [fle].
recipe: text
steps: 30000
eval_every: 5000
eval_episodes: 10
log_every: 1000
checkpoint_every: 10000

sweep:
  - {env: [waterworld], agents: [5], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [2], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  # FLE and FLE without a shared latent with `fle`'s extensions, beside the paper's FLE above
  - {env: [waterworld], agents: [5], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [2], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
