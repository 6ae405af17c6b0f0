# Issue 28, a test of a diagnosis: does the poison term pull the N = 10 team apart?
# Written 2026-12-24, before any run of it.
#
# Why. scripts/team_spread.py on the final checkpoints of configs/coordinated_team.yaml
# (results/coordinated/team_spread/, results/coordinated/README.md, "What keeps the team apart";
# descriptive, 5 seeds per arm): at step 0 every shared scheme keeps the ten pursuers within a
# spread of 0.015-0.021 and makes 21-24 joint captures per episode; after 60,000 steps the
# trained policies alone leave the team at mean spreads of 0.37-0.47, each agent on a course of its
# own (act_gap up to 1.29), though broadcast noise's actions still correlate 0.80; the one run with
# a tight team (spread 0.03) is the one that learned. The spread-out teams are hit by poison 6.7-24
# times per episode against 55 for agents standing still: they dodge it as individuals, a reward
# each agent earns alone (a hit is of a lone pursuer), while the joint capture needs all ten. If
# that is what pulls the team apart, the same runs without the poison penalty should keep the team
# together and keep making joint captures after the first 20,000 steps.
#
# The intervention: env.poison_reward 0 (poison is still there, still respawns when touched by
# one pursuer, still seen by the sensors; it costs nothing). Everything else is
# configs/coordinated_team.yaml's N = 10 setting (Waterworld, paper env preset, n_coop = 10,
# 60,000 env steps, its base settings). Its two reference arms run again at this commit, which
# logs the new team statistics (train/spread) they lack; their other columns should reproduce the
# committed runs of results/coordinated/team_n10/ (whether they do is reported).
#
#   fle sweep configs/coordinated_poison.yaml --out runs/coordinated_poison --workers 2
#   python scripts/coordinated_summary.py runs/coordinated_poison --out results/coordinated/poison_n10 --spec configs/coordinated_poison.yaml --evaluate
#
# Arms, 5 seeds each, in the order they run:
#   maddpg ou_corr=1 out_init=0.003, env.poison_reward 0     (P-broadcast)
#   fle coordinated (configs/coordinated.yaml's arm), env.poison_reward 0   (P-coordinated)
#   maddpg ou_corr=1 out_init=0.003                          (reference)
#   fle coordinated                                          (reference)
#
# Metric (the returns differ in what they count, so they are not compared): joint captures per
# training episode over the last 20,000 steps (train/captures, the mean of the rows logged from
# 40,000 to 60,000 steps, both included: coordinated_summary's "captures (last)").
# Comparisons, Welch's t and Mann-Whitney U, two-sided, Holm over these two:
#   E1 P-broadcast vs its reference      E2 P-coordinated vs its reference
# Rule: "the poison term pulls the team apart" if E1 and E2 both show more joint captures without
# it, by both tests after Holm; "in part" if one does; otherwise "not shown at this budget".
# Descriptive beside them: train/spread over the last 20,000 steps, the final evaluation's joint
# captures, and team_spread.py on the final checkpoints. No default changes from this spec.
recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  - {env: [waterworld], agents: [10], steps: [60000], env.poison_reward: [0.0], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], env.poison_reward: [0.0], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
