# Figure 4 of the paper at the paper's budget, for a GPU machine or a Ray cluster: Waterworld
# with 5 agents and Multi-Walker with 2 (their `paper` env presets), the four algorithms, 50
# seeds ("50 independent statistical runs were used to plot the results", Sec. 4.3):
# 2 settings x 4 algorithms x 50 seeds = 400 runs.
#
# The `paper` preset (Sec. 4.2; docs/design.md, "Presets"), with the budget of
# configs/sweeps/table1_paper.yaml, in env steps:
#
#   Waterworld N = 5    20,000,000 steps = 20,000 episodes of 1,000 steps (the first author's
#                       Waterworld configuration, as issue 14 reports it)
#   Multi-Walker N = 2  3,000,000 steps = 10,000 episodes of at most 300 steps (Figure 5's
#                       checkpoints reach 10k training episodes)
#   updates             one per env step after 10,000 steps
#   evaluation          every 200,000 steps (Waterworld) or 50,000 (Multi-Walker), 10 episodes:
#                       the curves' points
#   wall time           not measured on a GPU; on the 2-core development CPU a 2-walker
#                       run is ~8 days of FLE updates (docs/performance.md, items 3 and 8; a
#                       lower bound) and 5-agent Waterworld more: for accelerators
#                       (`fle bench train --items 8 --device cuda` times it on a GPU)
#   machine             a GPU machine or a Ray cluster (below)
#
#   ray start --head --num-cpus 16                   # on the head node
#   ray start --address HEAD_IP:6379 --num-cpus 16   # on every other node
#   fle sweep configs/sweeps/figure4_paper.yaml --out /shared/runs/figure4_paper --ray-address auto
#   fle report /shared/runs/figure4_paper --out results/figure4_paper --baseline maddpg
#
# `fle sweep` asks Ray for one CPU per run, not for a GPU, and each run takes `device: auto`
# (cuda:0 where its node has a GPU): give each node --num-cpus equal to the runs its GPU memory
# holds (docs/experiments.md, "A sweep on a Ray cluster").

preset: paper
# The paper as run (the `paper` preset's own recipe: the first author's code where the text is
# silent, none of `fle`'s extensions); said again here so that the spec reads alone.
recipe: paper
eval_episodes: 10

sweep:
  # PS-DDPG has one shared actor, so the preset's agent-by-agent updates (Algorithm 1's loop,
  # agent_updates: sequential) do not apply to it: it steps all agents at once (joint).
  - env: [waterworld]
    agents: [5]
    steps: [20000000]
    eval_every: [200000]
    checkpoint_every: [200000]
    algo: [fle, fle_indep, maddpg]
    seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24,
            25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49]
  - env: [waterworld]
    agents: [5]
    steps: [20000000]
    eval_every: [200000]
    checkpoint_every: [200000]
    agent_updates: [joint]
    algo: [ps_ddpg]
    seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24,
            25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49]
  - env: [multiwalker]
    agents: [2]
    steps: [3000000]
    eval_every: [50000]
    checkpoint_every: [50000]
    algo: [fle, fle_indep, maddpg]
    seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24,
            25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49]
  - env: [multiwalker]
    agents: [2]
    steps: [3000000]
    eval_every: [50000]
    checkpoint_every: [50000]
    agent_updates: [joint]
    algo: [ps_ddpg]
    seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24,
            25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49]
