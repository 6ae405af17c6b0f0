# Issue 28: FLE on PS-DDPG's learner at N = 10 (algo ps_fle). Written 2026-12-25, before any run of it,
# after the shared-actor and shared-decoder tests were read out.
#
# Why. At N = 10 the team parts as N separately trained policies drift apart (results/coordinated/
# README.md, "When the team parts"). PS-DDPG with broadcast OU + out_init (one actor and one local
# critic Q(o_i, a_i) for the team) kept making joint captures over the last 20,000 steps in every
# seed (0.90 ± 0.09 per training episode; configs/coordinated_shared_actor.yaml, A1), where one actor
# moved by N centralised critics (ps_maddpg, A2) and FLE with one decoder and its N centralised
# critics (share_decoder, configs/coordinated_shared_decoder.yaml, B1) did not. ps_fle is FLE with
# PS-DDPG's learner: the commander and z_g as in fle (Eq. 4-6, 9), one decoder for the team, one
# shared local critic. At initialisation with the coordinated settings (fle probe waterworld
# --agents 10 --explore algo --algo ps_fle --set mi_coef=1 --set latent_skip=0.5 --set
# latent_corr=0.85 --set out_init=0.003, 16 episodes): 25.1 joint captures per episode, action std
# 0.42, correlation 1.00.
#
# The arm, 5 seeds: ps_fle mi_coef=1 latent_skip=0.5 latent_corr=0.85 out_init=0.003,
# configs/coordinated_team.yaml's N = 10 setting (Waterworld, paper env preset, n_coop = 10,
# 60,000 env steps, its base settings). References, not run again: PS-DDPG broadcast + out_init
# (results/coordinated/shared_actor_n10/) and the coordinated FLE (results/coordinated/team_n10/).
#
#   fle sweep configs/coordinated_ps_fle.yaml --out runs/coordinated_ps_fle --workers 2
#
# Metric, as the four tests before: joint captures per training episode over the last 20,000 steps.
# Comparisons, Welch's t and Mann-Whitney U, two-sided, Holm over these two:
#   P1 ps_fle vs PS-DDPG broadcast + out_init      P2 ps_fle vs the coordinated FLE
# Rule: "the commander adds to a shared policy" if P1 favours ps_fle by both tests after Holm;
# "a shared policy suffices" if P1 favours PS-DDPG by both and P2 favours ps_fle by both; "PS-DDPG's
# learner helps FLE" if P2 favours ps_fle by both (whatever P1 says); otherwise "not shown at this
# budget". Descriptive: the final evaluation (sampled z_g and z_g = mu), train/spread, and
# scripts/team_spread.py on the final checkpoints. No default changes from this spec.
recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  - {env: [waterworld], agents: [10], steps: [60000], algo: [ps_fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
