# Issue 28, a design from a diagnosis: the latent-usage term read on the team's mean action.
# Written 2026-12-24, before any run of its new arm.
#
# Why. scripts/latent_decorrelation.py's new columns (results/coordinated/decorrelation/paths.md)
# measure how the decoder networks' perturbation combines with the shared linear path's.
# `common_corr`, the correlation of the two paths' team-mean perturbations, goes from +0.16 at
# 5,000 steps to -0.64 at 20,000 (coordinated FLE, Waterworld N = 10, one seed), and is -0.65 to
# -0.91 in every seed of the coordinated FLE and of coordinated-2 at 500,000 steps (N = 5), where
# the decoder path's team-mean part is of a size with the skip path's (std 0.05-0.14 against
# 0.09-0.15) and the team's mean perturbation with both is smaller than with either (0.035-0.09):
# the decoders learn to undo the push the team shares. The latent-usage term (mi_coef) does not
# stop it, since it rewards any reading of z_g the regressor can recover from the joint action,
# agent-specific ones included. With the term read on the team's mean action (mi_reads:
# team_mean), only a reading the agents share counts; the mean divides each agent's action by N,
# so mi_coef 1 is a different strength there than with the joint reading (not matched here).
# In single-seed N = 10 runs to 20,000 steps (the diagnosis above, not a comparison): with it
# common_corr stayed positive (0.23, 0.70, 0.53 at 5,000, 10,000, 20,000) and the perturbations'
# correlation was 0.37 at 20,000 (0.10 with the joint reading), with 45% of pre-activations
# saturated; with the pre-tanh penalty added (preact_l2 1e-3) 9% saturated, std 0.30-0.38 and
# correlation 0.82, 0.82, 0.61. At 20,000 steps the penalised run evaluated worse than the
# coordinated FLE's run (`fle eval RUN --latent mean --episodes 10`, measured, not committed:
# -46.0 against 4.6, one seed each), so whether the design learns is the open question this spec
# asks.
#
# Budget and setting: configs/coordinated.yaml's N = 10 part (Waterworld, paper env preset,
# n_coop = 10, 60,000 env steps, its base settings), where every arm failed and the coordinated
# FLE ended below broadcast OU with the small output layer in every seed (results/coordinated/,
# "Waterworld N = 10"). Its two reference arms run again here, by the same settings, so that the
# comparison is within one commit (they should reproduce the committed runs bit for bit on an
# AMD EPYC machine; whether they do is reported).
#
#   fle sweep configs/coordinated_team.yaml --out runs/coordinated_team --workers 2
#   python scripts/coordinated_summary.py runs/coordinated_team --out results/coordinated/team_n10 --spec configs/coordinated_team.yaml --evaluate
#
# Arms, 5 seeds each, in the order they run:
#   fle coordinated-3        mi_coef 1 + mi_reads team_mean + preact_l2 1e-3 + latent_skip 0.5
#                            + latent_corr 0.85 + out_init 0.003 (the coordinated FLE plus two settings)
#   fle coordinated          configs/coordinated.yaml's arm
#   maddpg ou_corr=1 out_init=0.003   shared noise without a commander, matched at initialisation
#
# Metrics: configs/coordinated.yaml's (final evaluation, 10 episodes, FLE with sampled z_g, the
# baseline without noise; `fle eval --latent mean` beside it; joint captures per training episode;
# explore/action_std and explore/corr over training).
# Comparisons of the final evaluation, Welch's t and Mann-Whitney U, two-sided, Holm over these two:
#   D1 coordinated-3 vs the coordinated FLE      D2 coordinated-3 vs MADDPG broadcast + out_init
# Rule: coordinated-3 is the better design at this budget if D1 favours it by both tests after
# Holm; "the commander adds to shared noise" with it, at N = 10 and this budget, if D2 does. A
# design chosen here is only a candidate for configs/coordinated_long.yaml's budget: no default
# changes from this spec.
recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  - {env: [waterworld], agents: [10], steps: [60000], algo: [fle], mi_coef: [1.0], mi_reads: [team_mean], preact_l2: [0.001], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
