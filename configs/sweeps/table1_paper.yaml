# Table 1 of the paper at the paper's budget, for a GPU machine or a Ray cluster: Waterworld
# with N = 2, 5 and 10 and Multi-Walker with N = 2, 3 and 4 (their `paper` env presets), the
# four algorithms, 5 seeds (the paper does not say how many runs Table 1 averages):
# 6 settings x 4 algorithms x 5 seeds = 120 runs.
#
# The `paper` preset (Sec. 4.2: actor [512, 128], critic and commander [1024, 512, 256], batch
# 1,000, replay 9e5, one update per env step as in Algorithm 1, and the first author's code
# where the text is silent; docs/design.md, "Presets"). Budget per run, in env steps (the
# trainer counts steps, not episodes):
#
#   Waterworld    20,000,000 steps = 20,000 episodes of 1,000 steps: the first author's
#                 Waterworld configuration trains 20,000 episodes (as issue 14 reports it;
#                 the paper's text gives no number)
#   Multi-Walker  3,000,000 steps = 10,000 episodes of at most 300 steps: Figure 5 shows
#                 checkpoints up to 10k training episodes; falls end episodes early, so the
#                 same steps hold more episodes than that
#   updates       one per env step after 10,000 steps: ~2e7 (Waterworld), ~3e6 (Multi-Walker)
#   evaluation    every 200,000 steps (Waterworld) or 50,000 (Multi-Walker), 10 episodes
#   wall time     not measured on a GPU. On the 2-core development CPU the paper preset's
#                 2-agent updates run at 0.57x (FLE) to 0.99x (PS-DDPG) the rate of a joint
#                 MADDPG update at the paper's sizes, 6.8 per second (docs/performance.md,
#                 items 3 and 8): one 2-agent Waterworld run is ~60 days of updates for FLE,
#                 a 2-walker run ~8 days (lower bounds), so this spec is for accelerators.
#                 When a GPU is available: `fle bench train --items 8 --device cuda`, and
#                 write the projected time of one run in docs/performance.md
#   machine       a GPU machine or a Ray cluster (below)
#
# On a Ray cluster (docs/experiments.md, "A sweep on a Ray cluster"): the same `fle` on every
# node, and --out on a file system every node sees at the same path.
#
#   ray start --head --num-cpus 16                   # on the head node
#   ray start --address HEAD_IP:6379 --num-cpus 16   # on every other node
#   fle sweep configs/sweeps/table1_paper.yaml --out /shared/runs/table1_paper --ray-address auto
#   fle report /shared/runs/table1_paper --out results/table1_paper --baseline maddpg --paper-table
#
# `fle sweep` asks Ray for one CPU per run, not for a GPU, and each run takes `device: auto`
# (cuda:0 where its node has a GPU): give each node --num-cpus equal to the runs its GPU memory
# holds. On one GPU machine: fle sweep configs/sweeps/table1_paper.yaml --out runs/table1_paper
# --workers K, K the runs that fit on the GPU at once.

preset: paper
# The paper as run (the `paper` preset's own recipe: the first author's code where the text is
# silent, none of `fle`'s extensions); said again here so that the spec reads alone.
recipe: paper
eval_episodes: 10

sweep:
  # PS-DDPG has one shared actor, so the preset's agent-by-agent updates (Algorithm 1's loop,
  # agent_updates: sequential) do not apply to it: it steps all agents at once (joint).
  - env: [waterworld]
    agents: [2, 5, 10]
    steps: [20000000]
    eval_every: [200000]
    checkpoint_every: [200000]
    algo: [fle, fle_indep, maddpg]
    seed: [0, 1, 2, 3, 4]
  - env: [waterworld]
    agents: [2, 5, 10]
    steps: [20000000]
    eval_every: [200000]
    checkpoint_every: [200000]
    agent_updates: [joint]
    algo: [ps_ddpg]
    seed: [0, 1, 2, 3, 4]
  - env: [multiwalker]
    agents: [2, 3, 4]
    steps: [3000000]
    eval_every: [50000]
    checkpoint_every: [50000]
    algo: [fle, fle_indep, maddpg]
    seed: [0, 1, 2, 3, 4]
  - env: [multiwalker]
    agents: [2, 3, 4]
    steps: [3000000]
    eval_every: [50000]
    checkpoint_every: [50000]
    agent_updates: [joint]
    algo: [ps_ddpg]
    seed: [0, 1, 2, 3, 4]
