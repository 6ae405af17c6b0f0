# Issue 28: does PS-FLE with the latent-usage term switched off after a warm-up learn Waterworld
# N = 10 by 500,000 steps? The N = 10 forks (configs/coordinated_fork.yaml) continued to issue 28's
# budget. Written 2026-12-25, before any of its steps past 200,000 were run.
#
# Why. In configs/coordinated_fork.yaml, PS-FLE coordinated forked at 50,000 steps with mi_coef 0
# (`no_usage`) made more joint captures per training episode over 100,000-200,000 steps than the
# unchanged control (1.21 ± 0.09 against 0.43 ± 0.10, L1, Holm 0.0016 / 0.032), though its final
# evaluation was not told apart (L3). The control, continued to 500,000 steps, is the committed
# PS-FLE run of results/coordinated/ps_long_n10_500k (0.43 ± 0.24 captures over the last 100,000,
# final evaluation 16.0 ± 24.7: it does not learn by the rule). Whether the usage term switched off
# after a warm-up is a design that learns is what this spec asks, at the issue's budget.
#
# Runs: the same folders as configs/coordinated_fork.yaml (runs/coordinated_fork), its bases and its
# two arms `no_usage` and `as_trained`, each resumed from its 200,000-step checkpoint (`fle train
# --resume`: networks, optimisers, replay buffer, generators) and trained to 350,000 and 500,000,
# read at each. `no_usage` runs first: the control's first 200,000 steps reproduce the committed
# runs bit for bit, so its continuation should equal results/coordinated/ps_long_n10_500k's PS-FLE
# runs, which is checked (metrics.csv, bit for bit) rather than assumed; if the session ends before
# the control does, that is reported and the committed runs stand in for it.
#
#   python scripts/fork_study.py run configs/coordinated_fork_500k.yaml --out runs/coordinated_fork --workers 2
#   python scripts/fork_study.py summary configs/coordinated_fork_500k.yaml --runs runs/coordinated_fork --out results/coordinated/fork_n10_500k --commit <the frozen commit>
#
# Metrics, fixed in advance. From metrics.csv: joint captures per training episode over the last
# 100,000 steps (400,000-500,000; issue 28's window) and over the first 100,000; the final
# evaluation return at 500,000 (10 episodes; FLE with sampled z_g, and z_g = mu as descriptive;
# PS-DDPG without noise); explore/action_std and explore/corr over the last 100,000. From
# scripts/latent_decorrelation.py on each stage's checkpoint (8 episodes, seed 0), descriptive:
# common_corr, full_corr, saturation.
# Reference (not run here): PS-DDPG with broadcast OU + out_init at 500,000 steps, the committed runs
# of results/coordinated/ps_long_n10_500k (same env, seeds 0-4), the issue's shared-noise baseline.
# Comparisons, Welch's t and Mann-Whitney U, two-sided.
#   Primary family, Holm over the two:
#     P1 no_usage - as_trained on joint captures per training episode, 400,000-500,000
#     P2 no_usage - as_trained on the final evaluation return
#   Secondary family, Holm over the two:
#     S1 no_usage - PS-DDPG broadcast on joint captures per training episode, 400,000-500,000
#     S2 no_usage - PS-DDPG broadcast on the final evaluation return
# Rule. "The usage term off after 50,000 steps learns by 500,000" if no_usage's final evaluation is
# above its first (10,000 steps; Welch, one-sided, over seeds, p < 0.05, as
# configs/coordinated_ps_long.yaml reads it) and its final evaluation makes at least 2 joint captures
# per episode in 5 of 5 seeds (issue 28's target, "several"); otherwise "does not learn by the rule",
# with the count of seeds. "It helps over the control" where P1 or P2 favours no_usage by both tests
# after Holm; "it is worse" where one favours the control by both; otherwise "not told apart". S1 and
# S2 read the same way against broadcast noise. No default changes from this spec: a fork is not a
# design a user can run from step 0.
base:
  config: "results/coordinated/ps_long_n10_200k/runs/env=waterworld,agents=10,mi_coef=1.0,latent_skip=0.5,latent_corr=0.85,out_init=0.003/ps_fle/s0/config.yaml"
  seeds: [0, 1, 2, 3, 4]
  steps: 50000
stages: [100000, 200000, 350000, 500000]
readout: {episodes: 8, seed: 0}
arms:
  no_usage: {mi_coef: 0.0}
  as_trained: {}
window: 100000
first_window: 100000
references:
  ps_ddpg_broadcast: "results/coordinated/ps_long_n10_500k/runs/env=waterworld,agents=10,ou_corr=1.0,out_init=0.003/ps_ddpg/s{seed}"
families:
  primary:
    P1: [no_usage, as_trained, captures_last]
    P2: [no_usage, as_trained, final]
  secondary:
    S1: [no_usage, ps_ddpg_broadcast, captures_last]
    S2: [no_usage, ps_ddpg_broadcast, final]
learns: {arm: no_usage, min_captures: 2, seeds: 5, p: 0.05}
