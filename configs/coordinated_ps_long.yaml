# Issue 28: the shared-learner designs at N = 10 past 60,000 steps. Written 2026-12-25, before any
# run of it.
#
# Why. At 60,000 steps (configs/coordinated_ps_fle.yaml, P1) FLE on PS-DDPG's learner (ps_fle)
# made more joint captures per training episode over the last 20,000 steps than PS-DDPG with
# broadcast OU + out_init (2.26 ± 0.29 against 0.90 ± 0.09, Holm p 0.0072 / 0.019), the only
# N = 10 test so far where a commander added to anything. But its captures fell along the run
# (11.6 per episode over the first 10,000 steps, 2.0 over the last 10,000; the windows' size
# corrected after the runs) and so did its evaluations, to 42 ± 33 at 60,000, not above
# PS-DDPG's 54. Whether the lead holds, and whether either learns, past the budget where it was
# seen is what this spec asks, at the first stage of issue 28's 500,000-step budget.
#
# Arms, 5 seeds each (seeds 0-4), in the order they run; configs/coordinated_ps_fle.yaml's and
# configs/coordinated_shared_actor.yaml's arms, unchanged but for the budget:
#   ps_fle mi_coef 1 + latent_skip 0.5 + latent_corr 0.85 + out_init 0.003   ("PS-FLE coordinated")
#   ps_ddpg ou_corr 1 + out_init 0.003   ("PS-DDPG, broadcast OU + out_init": shared noise, no commander)
# Waterworld, paper env preset, n_coop = 10, the base settings of configs/coordinated.yaml.
#
# Stages, as configs/coordinated_long.yaml: `steps` is a base setting, trained first to 200,000
# (`--set steps=200000`) and later extended to 500,000 by the same command without --set, which
# resumes each run from its final checkpoint with its replay buffer. Each stage is read out with the
# same tests and reported as what it is.
#
#   fle sweep configs/coordinated_ps_long.yaml --out runs/coordinated_ps_long --workers 2 --only agents=10 --set steps=200000
#   python scripts/coordinated_summary.py runs/coordinated_ps_long --out results/coordinated/ps_long_n10_200k --agents 10 --spec configs/coordinated_ps_long.yaml --window 100000 --evaluate
#   (then --only agents=5 and --agents 5, and agents=2, below)
#
# Metrics, fixed in advance: joint captures per training episode over the first 100,000 steps and
# over the last 100,000 (issue 28's windows); the final evaluation return (10 episodes; PS-FLE with
# sampled z_g, and z_g = mu from `fle eval --latent mean`; PS-DDPG without noise); explore/action_std,
# explore/corr and train/spread over training.
# Comparisons, Welch's t and Mann-Whitney U, two-sided, Holm over these two:
#   Q1 PS-FLE vs PS-DDPG on joint captures per training episode over the last 100,000 steps
#   Q2 PS-FLE vs PS-DDPG on the final evaluation return
# Rule: "the commander adds to a shared policy at 200,000 steps" if Q1 and Q2 both favour PS-FLE by
# both tests after Holm; "on captures only" if Q1 does and Q2 does not; "a shared policy suffices" if
# either favours PS-DDPG by both tests; otherwise "not shown at this budget". Whether each arm learns:
# its final evaluation above its first (Welch, one-sided, p < 0.05), read out per arm, outside the
# family. No default changes from this spec.
#
# Added 2026-12-25, before any run of it, while N = 10's first stage ran: the same two arms, metrics,
# comparisons (Q1, Q2, their own Holm family) and rule at N = 5, where PS-DDPG with independent OU
# made joint captures early at 500,000 steps (results/coordinated/long_n5_500k/) and the shared
# designs were not run.
# Added 2026-12-25, before any run of it, while N = 10's first stage ran: the same at N = 2.
recipe: text
steps: 500000
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 50000
replay_max_mb: 1024   # N = 10's full buffer stays in the checkpoint a stage resumes from

sweep:
  - {env: [waterworld], agents: [10], algo: [ps_fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [10], algo: [ps_ddpg], ou_corr: [1.0], out_init: [0.003]}
  # N = 5 (added as above)
  - {env: [waterworld], agents: [5], algo: [ps_fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [5], algo: [ps_ddpg], ou_corr: [1.0], out_init: [0.003]}
  # N = 2 (added as above)
  - {env: [waterworld], agents: [2], algo: [ps_fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [2], algo: [ps_ddpg], ou_corr: [1.0], out_init: [0.003]}
