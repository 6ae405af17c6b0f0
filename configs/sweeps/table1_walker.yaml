# Table 1's Multi-Walker rows rerun with the first author's reward (issue 27, item 1): the
# `paper` env preset since it took the author's reward terms (forward_reward 10, each walker's
# own progress with its hull-angle penalty, the faller pays -100; docs/environments.md), and
# otherwise configs/sweeps/table1.yaml's first 120 runs' settings as they are: the four algorithms
# as the paper's text states them, the `cpu` size preset's learner, 30,000 env steps, an
# evaluation of 10 episodes every 5,000 steps, seeds 0-4: 3 settings x 4 arms x 5 seeds = 60 runs.
# The Multi-Walker runs committed under results/table1/runs were made before the preset took the
# author's reward (PettingZoo's reward), which is why these runs have their own folder.
#
#   fle sweep configs/sweeps/table1_walker.yaml --out runs/table1_walker --workers 2 --only env=multiwalker,agents=2
#   (then agents=3, 4)
#   fle report runs/table1_walker --out results/table1/walker --baseline maddpg --paper-table
#
# Planned comparisons, written before these runs: Table 1's own tests in each setting, FLE
# against PS-DDPG, against MADDPG and against FLE without a shared latent, on the final
# evaluation (FLE with sampled z_g, the baselines without noise; the other modes reported beside),
# Welch's t and Mann-Whitney U, two-sided, Holm over these 9 tests. Whether MADDPG walks is read
# as in configs/sweeps/pilot_walker.yaml: the mean `eval/course` at 30,000 steps of at least 0.1
# (the pilot's MADDPG did not reach it in 600,000 steps, so "no" is expected here); the task
# statistics `eval/course`, `eval/fell` and `eval/dropped` are reported for every arm.
#
#   wall time     estimated from table1.yaml's Multi-Walker rate (570, 455, 395 env steps per
#                 CPU-second at N = 2, 3, 4) and its evaluations: ~5,300 CPU-s, ~45 min on 2 workers
#   machine       a 2-core x86_64 VM, one torch thread per run
recipe: text
steps: 30000
eval_every: 5000
eval_episodes: 10
log_every: 1000
checkpoint_every: 10000

sweep:
  - {env: [multiwalker], agents: [2], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [3], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [4], algo: [fle, fle_indep, maddpg, ps_ddpg], seed: [0, 1, 2, 3, 4]}
