# Issue 28: what turns PS-FLE's decoder path against the shared push? A causal test by forks.
# Written 2026-12-25, before any fork of it was run.
#
# Why. In PS-FLE coordinated at N = 10 (configs/coordinated_ps_long.yaml's arm) the decoder-network
# path first grows along the shared linear push W z_g (team means' correlation `common_corr` +0.40
# to +0.75 at 20,000 and 50,000 steps) and by 200,000 steps points against it (-0.68 in the
# committed seed 0), so the team's shared exploration is undone. Two terms of the actor update
# reach the decoder networks in these runs (preact_l2 is 0): Eq. 8's -Q, and the latent-usage term
# (mi_coef 1, a regressor q_psi(z_g | s, a_1..a_N) reading the joint action). Readings at single
# checkpoints (results/coordinated/decorrelation/drivers/) did not tell which. A hypothesis the
# readings allow: reading the joint action, the usage term earns most by each agent carrying other
# components of z_g (10 agents x 2 action components for a 15-dimensional z_g), which removes what
# they share. Here each seed's run is trained to 50,000 steps (before the turn) and forked there
# (`fle train --fork`: the same networks, optimisers, replay buffer and generators) into three
# arms that differ only from 50,000 steps on.
#
# Base: the committed run's config (results/coordinated/ps_long_n10_200k/runs/...ps_fle/s0/config.yaml),
# seeds 0-4, trained to 50,000 steps (its first 50,000 steps are those of the committed runs).
# Arms, forked at 50,000 and trained to 200,000 (read at 100,000 on the way):
#   as_trained   no change                    (the control: should reproduce the committed runs)
#   no_usage     mi_coef 0                    (the usage term off: only Eq. 8 reaches the decoders)
#   team_usage   mi_reads team_mean           (the term kept, its regressor, fresh, reads the team's mean action)
#
#   python scripts/fork_study.py run configs/coordinated_fork.yaml --out runs/coordinated_fork --workers 2
#   python scripts/fork_study.py summary configs/coordinated_fork.yaml --runs runs/coordinated_fork --out results/coordinated/fork_n10 --commit <the frozen commit>
#
# Metrics, fixed in advance. At 200,000 steps, from scripts/latent_decorrelation.py on the final
# checkpoint (8 episodes, seed 0): `common_corr`, the correlation of the two paths' team-mean
# perturbations. From metrics.csv: joint captures per training episode over 100,000-200,000 steps
# (`train/captures`, as coordinated_summary.py's window), the final evaluation return (10 episodes,
# sampled z_g). Descriptive: the same readings at 50,000 (the bases) and 100,000, explore/corr.
# Comparisons, Welch's t and Mann-Whitney U, two-sided.
#   Primary family, Holm over the two:
#     K1 no_usage - as_trained on common_corr at 200,000
#     K2 team_usage - as_trained on common_corr at 200,000
#   Secondary family, Holm over the four:
#     L1 no_usage - as_trained on joint captures, 100,000-200,000
#     L2 team_usage - as_trained on joint captures, 100,000-200,000
#     L3 no_usage - as_trained on the final evaluation
#     L4 team_usage - as_trained on the final evaluation
# Rule. The question is moot at this budget unless the control turns (as_trained's mean
# common_corr at 200,000 below 0). Then: "the usage term turns the decoder path" if K1 is positive
# by both tests after Holm; "the turn does not need the usage term" if K1 is not and no_usage's
# common_corr at 200,000 is below 0 in at least 4 of 5 seeds (Eq. 8's term, the only other one
# reaching the decoders, suffices); otherwise "not told apart". "Reading the team mean keeps the
# push" if K2 is positive by both tests after Holm. A change helps the team only where its L
# comparison favours it by both tests after Holm. No default changes from this spec.
base:
  config: "results/coordinated/ps_long_n10_200k/runs/env=waterworld,agents=10,mi_coef=1.0,latent_skip=0.5,latent_corr=0.85,out_init=0.003/ps_fle/s0/config.yaml"
  seeds: [0, 1, 2, 3, 4]
  steps: 50000
stages: [100000, 200000]
readout: {episodes: 8, seed: 0}
arms:
  as_trained: {}
  no_usage: {mi_coef: 0.0}
  team_usage: {mi_reads: team_mean}
