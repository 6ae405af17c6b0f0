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
#   wall time     estimated, not yet measured: per run, from the rates of table1.yaml's header
#                 (env steps per CPU-second at 30,000 steps, evaluations included) times 1.5, the
#                 ratio measured on Waterworld N = 2 between those and the long runs' rates:
#                 Multi-Walker N = 2 ~40 min, N = 3 ~50 min, N = 4 ~55 min; Waterworld N = 5
#                 ~50 min, N = 10 ~2 h 10 min. Each part is 3 runs on 2 workers: two at once,
#                 then the third, so ~1 h 20 min to ~1 h 50 min a part, and ~4 h 20 min for
#                 Waterworld N = 10 (run it as two sessions: the second continues the first)
#   machine       a 2-core x86_64 VM, one torch thread per run
algo_defaults: false
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 50000

sweep:
  - {env: [multiwalker], agents: [2, 3, 4], steps: [2000000], algo: [maddpg], seed: [0, 1, 2]}
  - {env: [waterworld], agents: [5, 10], steps: [2000000], algo: [maddpg], seed: [0, 1, 2]}
