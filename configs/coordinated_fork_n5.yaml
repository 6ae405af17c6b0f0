# Issue 28: configs/coordinated_fork.yaml's causal test at Waterworld N = 5. Written 2026-12-25,
# before any run of it, while the N = 10 study ran (none of its results read yet but the first
# seeds' readings of the control, which reproduced the committed runs).
#
# Why. At N = 5 PS-FLE's decoder path also ends against the shared push (common_corr -0.69 to
# -0.89 at 200,000 steps, results/coordinated/decorrelation/drivers/), and the first-order reading
# found the usage term the larger of the two terms there in 4 seeds of 5. The same forks, from the
# committed N = 5 run's config, test whether the usage term turns it at this size too. Whether the
# bases are before the turn at 50,000 steps is read (descriptive), not assumed.
#
# Base, arms, stages, metrics, comparisons (K1, K2 primary, Holm over two; L1-L4 secondary, Holm
# over four) and rule: configs/coordinated_fork.yaml's, unchanged, at N = 5.
#
#   python scripts/fork_study.py run configs/coordinated_fork_n5.yaml --out runs/coordinated_fork_n5 --workers 2
#   python scripts/fork_study.py summary configs/coordinated_fork_n5.yaml --runs runs/coordinated_fork_n5 --out results/coordinated/fork_n5 --commit <the frozen commit>
base:
  config: "results/coordinated/ps_long_n5_200k/runs/env=waterworld,agents=5,mi_coef=1.0,latent_skip=0.5,latent_corr=0.85,out_init=0.003/ps_fle/s0/config.yaml"
  seeds: [0, 1, 2, 3, 4]
  steps: 50000
stages: [100000, 200000]
readout: {episodes: 8, seed: 0}
arms:
  as_trained: {}
  no_usage: {mi_coef: 0.0}
  team_usage: {mi_reads: team_mean}
