# Issue 28, a test of a diagnosis: does one actor shared by the team keep the N = 10 team together?
# Written 2026-12-24, before any run of it, after the saturation test was read out.
#
# Why. The team parts within the first few hundred updates (results/coordinated/README.md, "When
# the team parts"; scripts/team_over_training.py, single seeds, descriptive): under broadcast OU
# the joint captures of MADDPG (+ out_init) fall from 20 per episode when updates start to 1.5 at
# 3,000 env steps as the agents' mean actions drift apart (act_gap 0.001 -> 0.086), and a shared push
# loses half its captures at an act_gap of 0.01 (`fle probe --offset`). Neither the poison penalty
# nor saturation is the cause (configs/coordinated_poison.yaml, configs/coordinated_saturation.yaml:
# "not shown"); a global reward drifts the same (act_gap 0.093 at 3,000). The same config with one
# actor shared by the agents (algo ps_ddpg, the rest unchanged; seed 0) drifted far less: act_gap
# 0.008 at 3,000 and 0.017 at 8,000, 12.1 joint captures per episode at 3,000 and 6.0 at 4,000, its
# team within a spread of 0.004-0.06 to 8,000 steps. The committed PS-DDPG runs at N = 10
# (results/coordinated/n10/) explored with independent OU and never made a joint capture; PS-DDPG
# with broadcast OU and the small output layer has not been run.
#
# The arm: ps_ddpg ou_corr=1 out_init=0.003 (shared noise, no commander; as PS-DDPG is built here,
# one actor AND one local critic Q(o_i, a_i) shared by all agents, so A1 does not tell the two
# sharings apart: A2 below does), everything
# else configs/coordinated_team.yaml's N = 10 setting (Waterworld, paper env preset, n_coop = 10,
# 60,000 env steps, its base settings). The reference: MADDPG ou_corr=1 out_init=0.003, the
# committed runs of results/coordinated/team_n10/ (reproduced bit for bit by the poison test's
# reference arm), not run again.
#
#   fle sweep configs/coordinated_shared_actor.yaml --out runs/coordinated_shared_actor --workers 2
#
# Metric, as the poison and saturation tests': joint captures per training episode over the last
# 20,000 steps (train/captures, rows 40,000 to 60,000 included). Comparison, one, Welch's t and
# Mann-Whitney U, two-sided: A1 PS-DDPG broadcast + out_init vs MADDPG broadcast + out_init.
# Rule: "a shared actor keeps the team together" if A1 shows more joint captures by both tests
# (p < 0.05); otherwise "not shown at this budget". Descriptive beside it: the final evaluation (the
# same rewards), train/spread over the run, and scripts/team_spread.py on the final checkpoints
# (spread, act_gap, act_sat). No default changes from this spec.
#
# Added 2026-12-24, before any run of it, while A1's runs were in progress (none read out): the
# algorithm ps_maddpg (MADDPG with one actor for all agents and its centralised critic per agent,
# fle.algos.maddpg.PSMADDPG) isolates the shared actor. Its arm: ps_maddpg ou_corr=1 out_init=0.003,
# 5 seeds, the same setting. Comparison A2, ps_maddpg broadcast + out_init vs MADDPG broadcast +
# out_init, same metric and tests. Rule: "sharing the actor keeps the team together" if A2 shows
# more joint captures by both tests (p < 0.05). A1 and A2 are each read by their own rule; Holm over
# the two is reported beside them.
recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  # one grid point, two algorithms (ps_maddpg added as above; the runs of ps_ddpg are those already made)
  - {env: [waterworld], agents: [10], steps: [60000], algo: [ps_ddpg, ps_maddpg], ou_corr: [1.0], out_init: [0.003]}
