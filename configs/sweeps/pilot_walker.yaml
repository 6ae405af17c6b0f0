# Issue 27, item 1: the Multi-Walker N = 2 pilot rerun with the first author's reward (the `paper`
# env preset since it took the author's reward terms: forward_reward 10, each walker's own
# progress, the faller pays; docs/environments.md). MADDPG as the paper's text states it, Table 1's
# learner (the `cpu` size preset), seeds 0-2, 600,000 steps (the old pilot's budget, reached there
# by a resume): 1 setting x 1 algorithm x 3 seeds = 3 runs.
#
#   fle sweep configs/sweeps/pilot_walker.yaml --out runs/pilot_walker --workers 2
#   fle report runs/pilot_walker --out results/pilot/walker --onset maddpg
#
# Fixed before the runs. The onset is the pilot's (docs/experiments.md, "The pilot"): the smallest
# evaluation step whose return is above the first evaluation's (25,000 steps) by Welch's one-sided
# p < 0.05 over the 3 seeds. The return's scale changed with the reward, so whether the team walks
# is read from the task statistic `eval/course` (the share of the course the package travelled,
# docs/environments.md): MADDPG "walks" if at 600,000 steps the mean `eval/course` is at least 0.1
# and above the first evaluation's by Welch's one-sided p < 0.05. Otherwise: "does not walk
# within 600,000 steps", with the numbers.
#
#   env steps     600,000 per run (2,000 episodes of 300 steps at most)
#   updates       one per 16 env steps after 1,000: ~37,000
#   wall time     estimated from the old pilot (275-819 s per 300,000 steps): 10-30 min per run
#   machine       a 2-core x86_64 VM, one torch thread per run
recipe: text
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 100000

sweep:
  - {env: [multiwalker], agents: [2], steps: [600000], algo: [maddpg], seed: [0, 1, 2]}
