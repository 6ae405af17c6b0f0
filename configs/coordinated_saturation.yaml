# Issue 28, a test of a diagnosis: do saturated actors pull the N = 10 team apart (MADDPG)?
# Written 2026-12-24, before any run of it, after the poison test's runs (configs/coordinated_poison.yaml)
# had started and before they were read out.
#
# Why. `fle probe --run --explore none` gained `act_sat` (the share of the policy's own action
# components at the box's edge, |a| > 0.99). On the final checkpoints of configs/coordinated_team.yaml
# (60,000 steps, N = 10; scripts/team_spread.py, 16 episodes, probe seed 0), MADDPG with broadcast OU
# and the small output layer holds 45-80% of its components at the box in every seed (0.72, 0.45,
# 0.75, 0.80, 0.77; 0 at step 0), with an action std over the episode of 0.02-0.06: near-constant
# saturated courses that take each agent to a wall or a corner (spreads 0.32-0.69), except seed 4,
# whose ten agents saturate the same way (act_gap 0.19, spread 0.03) and keep catching. The FLE arms
# saturate far less (coordinated 0.3-20%, coordinated-3 with the pre-tanh penalty 0-1%) and are spread
# out all the same (0.15-0.59), so saturation is not what spreads FLE's teams; whether it is what
# spreads MADDPG's is this file's question. The recipe `text` (the paper's text) has no pre-tanh
# penalty; the first author's MADDPG code has one (preact_l2 1e-3, the `paper` recipe's value).
#
# The intervention: preact_l2 1e-3 on MADDPG with broadcast OU and out_init 0.003, everything else
# configs/coordinated_team.yaml's arm (Waterworld, paper env preset, n_coop = 10, 60,000 env steps,
# its base settings). The reference is that arm's committed runs (results/coordinated/team_n10/runs/,
# commit fe8c5f8), which the poison test's reference arm reproduced at 78ed18e in every column both
# log (scripts/same_runs.py --shared-columns): they are not run again.
#
#   fle sweep configs/coordinated_saturation.yaml --out runs/coordinated_saturation --workers 2
#
# Arm, 5 seeds: maddpg ou_corr=1 out_init=0.003 preact_l2=0.001   (S-broadcast)
#
# Metric, as the poison test's: joint captures per training episode over the last 20,000 steps
# (train/captures, the mean of the rows logged from 40,000 to 60,000 steps, both included).
# Comparison, one, Welch's t and Mann-Whitney U, two-sided: S1 S-broadcast vs the reference.
# Rule: "saturation pulls MADDPG's team apart" if S1 shows more joint captures with the penalty by
# both tests (p < 0.05); otherwise "not shown at this budget". Descriptive beside it: act_sat, spread
# and act_gap of the final checkpoints (scripts/team_spread.py), train/spread over the run, the final
# evaluation (the rewards are the same, so the returns compare). No default changes from this spec.
recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  - {env: [waterworld], agents: [10], steps: [60000], algo: [maddpg], ou_corr: [1.0], out_init: [0.003], preact_l2: [0.001]}
