# Issue 14's pilot to its ceiling of 2,000,000 env steps for the five settings without an onset
# so far (docs/experiments.md, "The pilot"): MADDPG as the paper's text states it, seeds 0-2,
# the `cpu` preset's learner and the long pilot's evaluation (every 25,000 steps, 10 episodes):
# 5 settings x 1 algorithm x 3 seeds = 15 runs. (Waterworld N = 2 has its onset, 775,000 steps,
# from pilot_long.yaml and its resumed runs.)
#
# Too long for one session of a 2-core machine, so it runs in parts, one setting at a time with
# `--only` (a part cut short is continued by the same command, from the runs' checkpoints):
#
#   fle sweep configs/sweeps/pilot_2m.yaml --out runs/pilot_2m --workers 2 --only env=multiwalker,agents=2
#   fle sweep configs/sweeps/pilot_2m.yaml --out runs/pilot_2m --workers 2 --only env=waterworld,agents=5
#   ... (env=multiwalker,agents=3; env=multiwalker,agents=4; env=waterworld,agents=10)
#   fle report runs/pilot_2m --out results/pilot/2m --onset maddpg
#
# The rule is the pilot's: the onset is the smallest evaluation step whose return is above the
# first evaluation's (25,000 steps) with Welch's p < 0.05 over the 3 seeds; with 79 evaluations a
# few p < 0.05 come by chance, so the report counts how many pass, and an onset is read as
# sustained only if the evaluations after it keep passing. A setting with none is reported as not
# learned within 2,000,000 steps, not tuned until it learns.
#
#   env steps     2,000,000 per run; updates ~125,000 (one per 16 env steps after 1,000)
#   wall time     measured on the first 50,000 steps of seed 0 of each setting (`fle train --algo
#                 maddpg --env E --agents N --seed 0 --steps 50000` with this file's settings
#                 above the grid, 2 at a time on 2 cores, evaluations included; the last row's
#                 wall_s; 2026-12-15, Intel Xeon VM): Multi-Walker N = 2
#                 38 s, N = 3 50 s, N = 4 69 s; Waterworld N = 5 39 s, N = 10 109 s. At those
#                 rates a 2M-step run takes 25, 33, 46, 26 and 73 min, and a part (3 runs on 2
#                 workers: two at once, then the third) about twice that: ~50 min to ~1 h 30 min,
#                 ~2 h 25 min for Waterworld N = 10. Multi-Walker's episodes, and so its
#                 evaluations, grow longer as walkers stop falling: the long pilot's 300,000-step
#                 Multi-Walker N = 2 runs took 275-819 s, 1.2-3.6x as long per step, so budget up to
#                 that much more for Multi-Walker
#   machine       a 2-core x86_64 VM, one torch thread per run
recipe: text
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 50000

sweep:
  - {env: [multiwalker], agents: [2, 3, 4], steps: [2000000], algo: [maddpg], seed: [0, 1, 2]}
  - {env: [waterworld], agents: [5, 10], steps: [2000000], algo: [maddpg], seed: [0, 1, 2]}
