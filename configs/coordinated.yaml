# Issue 28's experiment: does a latent that coordinates from the first step let FLE learn where
# independent action noise never finds the reward? Waterworld with exact joint capture (paper env
# preset, n_coop = N), N = 5 first, then N = 10 and N = 2 (`--only agents=10`); Turnplate N = 10
# is configs/coordinated_turnplate.yaml.
#
#   fle sweep configs/coordinated.yaml --out runs/coordinated --workers 2 --only agents=5 --algos maddpg,fle
#   fle sweep configs/coordinated.yaml --out runs/coordinated --workers 2 --only agents=5
#   (then the same with --only agents=10 and --only agents=2)
#   fle report runs/coordinated --out results/coordinated --baseline maddpg
#   python scripts/coordinated_summary.py runs/coordinated --out results/coordinated
#
# The wall, measured before any run (`fle probe`, 16 episodes, seed 0; docs/exploration.md): at
# N = 5 a zero policy under independent OU makes 0 joint captures per episode, under OU broadcast
# to the team 22.8; the paper's FLE at initialisation moves the actions by a std of 0.046 with a
# cross-agent correlation of 0.007 and makes 0; the coordinated design below 0.42 and 1.00, 23.4.
#
# Arms, written before the runs (every arm algo_defaults: false, its settings named here):
#   maddpg                   independent OU per agent (the paper's baseline)
#   maddpg ou_corr=1         one OU process broadcast to the team
#   maddpg ou_corr=1 out_init=0.003   the same with the coordinated FLE's small tanh layer: shared
#                            noise without a commander, matched to the design at initialisation
#   ps_ddpg                  the project's PS-DDPG (shared actor, local critic)
#   fle                      FLE as the paper's text states it (cpu sizes, no authors' details)
#   fle mi_coef=1            FLE with `fle`'s own defaults (the latent-usage term)
#   fle coordinated          mi_coef 1 + latent_skip 0.5 + latent_corr 0.85 + out_init 0.003: z_g
#                            reaches every action through W_i z_g, all W_i starting equal; eps an
#                            AR(1) process with OU's lag-1 correlation (1 - theta); the authors'
#                            small tanh layer, so that the untrained policy leaves the push to z_g
#
# Metrics, fixed in advance: the final evaluation return (10 episodes; baselines without noise,
# FLE with sampled z_g, and z_g = mu from `fle eval --latent mean` on the final checkpoint);
# joint captures per training episode (train/captures) over the whole run and over its last
# 20,000 steps; explore/action_std and explore/corr over training.
#
# Planned comparisons of the final evaluation (5 seeds each; Welch's t and Mann-Whitney U, both
# two-sided, Holm-corrected over these four):
#   C1 coordinated FLE vs MADDPG (independent)   C2 coordinated FLE vs MADDPG broadcast + out_init
#   C3 coordinated FLE vs the paper's FLE        C4 MADDPG broadcast vs MADDPG (independent)
# Verdict: "the commander adds to shared noise" if C2 favours FLE with Holm p < 0.05 by both
# tests; "shared noise suffices" if C4 does and C2 does not; "neither learns at this budget" if no
# arm's final evaluation is above its first with p < 0.05 (Welch, one-sided). The coordinated
# design becomes `fle`'s default only by issue 28's rule over every part (Waterworld N = 2, 5, 10
# and Turnplate N = 10), not on one part.
#
#   budget       60,000 env steps per run (the issue aims for 500,000; this is what fits one
#                session of a 2-core machine for the N = 5 part's 35 runs: measured, a MADDPG run
#                of this file made ~260 env steps/s with two runs and other work on 2 cores)
#   learner      the `cpu` preset's, as in the pilot (configs/sweeps/pilot_2m.yaml)
algo_defaults: false
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  # N = 5 (the first part)
  # the arms of the planned comparisons C1-C4 first, so that a cut-off sweep still answers them
  # (`--algos maddpg,fle` leaves PS-DDPG, which shares the first point's folder, for last)
  - {env: [waterworld], agents: [5], steps: [60000], algo: [maddpg, fle, ps_ddpg]}
  - {env: [waterworld], agents: [5], steps: [60000], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [5], steps: [60000], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [5], steps: [60000], algo: [maddpg], ou_corr: [1.0]}
  # descriptive arms, outside the Holm family
  - {env: [waterworld], agents: [5], steps: [60000], algo: [fle], mi_coef: [1.0]}
  # N = 10
  - {env: [waterworld], agents: [10], steps: [60000], algo: [maddpg, fle, ps_ddpg]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [maddpg], ou_corr: [1.0]}
  - {env: [waterworld], agents: [10], steps: [60000], algo: [fle], mi_coef: [1.0]}
  # N = 2
  - {env: [waterworld], agents: [2], steps: [60000], algo: [maddpg, fle, ps_ddpg]}
  - {env: [waterworld], agents: [2], steps: [60000], algo: [maddpg], ou_corr: [1.0], out_init: [0.003]}
  - {env: [waterworld], agents: [2], steps: [60000], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003]}
  - {env: [waterworld], agents: [2], steps: [60000], algo: [maddpg], ou_corr: [1.0]}
  - {env: [waterworld], agents: [2], steps: [60000], algo: [fle], mi_coef: [1.0]}
