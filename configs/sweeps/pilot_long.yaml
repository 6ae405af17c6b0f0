# Issue 14's pilot, continued past 150,000 steps: MADDPG (the paper's baseline, as its text states
# it), seeds 0-2, on the two cheapest settings of Table 1, with Table 1's learner (the `cpu`
# preset) and a sparser evaluation (every 25,000 steps, 10 episodes), so that the evaluations do
# not cost more than the training: 2 settings x 1 algorithm x 3 seeds = 6 runs.
#
#   fle sweep configs/sweeps/pilot_long.yaml --out runs/pilot_long --workers 2
#   fle report runs/pilot_long --out results/pilot/long --onset maddpg
#
# The rule is the pilot's (docs/experiments.md, "The pilot"): the onset is the smallest
# evaluation step b whose return is above the first evaluation's (25,000 steps) with Welch's
# p < 0.05 over the 3 seeds. With 39 later evaluations on Waterworld (11 on Multi-Walker) some
# p < 0.05 can come by chance, so the report also counts how many evaluations pass.
#
#   env steps     Waterworld N = 2: 1,000,000 (1,000 episodes); Multi-Walker N = 2: 300,000
#   updates       one per 16 env steps after 1,000: ~62,000 and ~19,000
#   wall time     measured: 1,799 s on 2 workers, 483-919 s per Waterworld run, 275-819 s per
#                 Multi-Walker run (docs/experiments.md); estimated ~10 min each beforehand
#   machine       a 2-core x86_64 VM, one torch thread per run
recipe: text
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 100000

sweep:
  - {env: [waterworld], agents: [2], steps: [1000000], algo: [maddpg], seed: [0, 1, 2]}
  - {env: [multiwalker], agents: [2], steps: [300000], algo: [maddpg], seed: [0, 1, 2]}
