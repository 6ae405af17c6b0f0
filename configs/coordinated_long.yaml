# Issue 28's experiment at the budget the issue aims for: 500,000 env steps per run, Waterworld
# (paper env preset, n_coop = N, exact joint capture), N = 5, then N = 10 and N = 2. The arms,
# metrics, planned comparisons and verdict rule are configs/coordinated.yaml's (its 60,000-step
# parts are committed in results/coordinated/), written there before any run and repeated here
# before any run of this file; only the budget and the capture windows differ.
#
# Stages. 500,000 steps do not fit one session of a 2-core machine (measured: ~12 min per MADDPG
# run and ~18 min per FLE run at N = 5, twice that at N = 10), so each run is trained in stages
# by the sweep's own resume: a first sweep with `--set steps=200000`, then the same command
# without --set, which resumes every run from its final checkpoint (replay buffer included) and
# extends it to 500,000. `steps` is a base setting, not a grid axis, so that the folders stay
# the same across stages. Nothing here anneals with `steps` (ou_sigma_end is unset), so a run
# extended in stages is the run trained in one go (`fle train --resume` continues bitwise) as
# long as each stage ends on an evaluation (a multiple of eval_every): measured, 10,000 steps
# then 10,000 more gives every metrics.csv row of a 20,000-step run but the wall-clock columns.
# Each stage is read out with the same tests and reported as what it is ("at 200,000 steps").
#
#   fle sweep configs/coordinated_long.yaml --out runs/coordinated_long --workers 2 --only agents=5 --set steps=200000
#   fle sweep configs/coordinated_long.yaml --out runs/coordinated_long --workers 2 --only agents=5
#   (then --only agents=10 and --only agents=2)
#   python scripts/coordinated_summary.py runs/coordinated_long --out results/coordinated/long_n5 --agents 5 --window 100000 --evaluate
#
# Arms (every arm recipe: text), in the order they run; the five of the planned family first:
#   fle coordinated          mi_coef 1 + latent_skip 0.5 + latent_corr 0.85 + out_init 0.003
#   maddpg ou_corr=1 out_init=0.003   shared noise without a commander, matched at initialisation
#   maddpg                   independent OU per agent (the paper's baseline)
#   fle                      FLE as the paper's text states it
#   maddpg ou_corr=1         one OU process broadcast to the team
#   descriptive, outside the Holm family: ps_ddpg; fle mi_coef=1 (`fle`'s defaults)
#   (fle coordinated-2, added below, runs before the descriptive arms)
#
# Metrics, fixed in advance: the final evaluation return (10 episodes; baselines without noise,
# FLE with sampled z_g, and z_g = mu from `fle eval --latent mean` on the final checkpoint);
# joint captures per training episode over the first 100,000 steps and over the last 100,000
# (issue 28's windows); explore/action_std and explore/corr over training.
#
# Planned comparisons of the final evaluation (5 seeds each; Welch's t and Mann-Whitney U, both
# two-sided, Holm-corrected over these four), per N:
#   C1 coordinated FLE vs MADDPG (independent)   C2 coordinated FLE vs MADDPG broadcast + out_init
#   C3 coordinated FLE vs the paper's FLE        C4 MADDPG broadcast vs MADDPG (independent)
# Verdict: "the commander adds to shared noise" if C2 favours FLE with Holm p < 0.05 by both
# tests; "shared noise suffices" if C4 does and C2 does not; "neither learns at this budget" if no
# arm's final evaluation is above its first with p < 0.05 (Welch, one-sided). Issue 28's target,
# read out but not a test: the coordinated FLE above its first evaluation in 5 of 5 seeds with
# several joint captures per evaluation episode. The design becomes `fle`'s default only by
# issue 28's rule over every part, at the full budget.
#
# Added 2026-12-24, before any run of it, after the first four arms of N = 5 had started: a
# diagnosis of why the coordinated latent decorrelates (docs/exploration.md, "Why the shared push
# fades"; scripts/latent_decorrelation.py on single-seed N = 10 runs to 20,000 steps) found that the
# latent-usage term (mi_coef 1) grows an agent-specific reading of z_g in the decoder networks
# (their share of the perturbation: std 0.08 -> 0.32, correlation about 0, from 5,000 to 20,000
# steps), while without it the actions saturate (78% of pre-activations beyond |2| at 20,000) and
# the push shrinks; with the first author's pre-tanh penalty (preact_l2 1e-3) and no usage term
# the perturbations stayed wider than without the penalty and more correlated (0.46 at 20,000,
# against 0.10 for the coordinated design). One arm tests that design:
#   fle coordinated-2        mi_coef 0 + latent_skip 0.5 + latent_corr 0.85 + out_init 0.003 + preact_l2 1e-3
# Its comparisons, a second Holm family of two (Welch and Mann-Whitney, two-sided), per N:
#   C5 coordinated-2 vs MADDPG broadcast + out_init    C6 coordinated-2 vs the coordinated FLE
# Rule: coordinated-2 is the better design if C6 favours it by both tests after Holm; "the commander
# adds to shared noise" with this design if C5 does. The first family and its verdict stay as above.
recipe: text
steps: 500000
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 50000
replay_max_mb: 1024   # N = 10's full buffer (~0.6 GiB) stays in the checkpoint a stage resumes from

sweep:
  # N = 5
  - {env: [waterworld], agents: [5], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [5], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [5], algo: [maddpg, fle, ps_ddpg]}
  - {env: [waterworld], agents: [5], algo: [maddpg], ou_corr: [1.0]}
  - {env: [waterworld], agents: [5], algo: [fle], mi_coef: [0.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003], preact_l2: [0.001]}
  - {env: [waterworld], agents: [5], algo: [fle], mi_coef: [1.0]}
  # N = 10
  - {env: [waterworld], agents: [10], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [10], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [10], algo: [maddpg, fle, ps_ddpg]}
  - {env: [waterworld], agents: [10], algo: [maddpg], ou_corr: [1.0]}
  - {env: [waterworld], agents: [10], algo: [fle], mi_coef: [0.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003], preact_l2: [0.001]}
  - {env: [waterworld], agents: [10], algo: [fle], mi_coef: [1.0]}
  # N = 2
  - {env: [waterworld], agents: [2], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [2], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [2], algo: [maddpg, fle, ps_ddpg]}
  - {env: [waterworld], agents: [2], algo: [maddpg], ou_corr: [1.0]}
  - {env: [waterworld], agents: [2], algo: [fle], mi_coef: [0.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003], preact_l2: [0.001]}
  - {env: [waterworld], agents: [2], algo: [fle], mi_coef: [1.0]}
