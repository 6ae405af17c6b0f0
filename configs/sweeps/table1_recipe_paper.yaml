# Table 1 at the CPU budget with the paper's algorithms as the first author trained them (issue
# 27, item 3): configs/sweeps/table1.yaml's settings, budget and learner size, with `recipe:
# paper` (the authors' code where the paper's text is silent: preact_l2, others_actions,
# out_init, grad_clip, grad_clip_scope, reward_norm_mode, agents updated in turn, each with its
# own batch; docs/design.md) for MADDPG, FLE, FLE without a shared latent and independent DDPG
# (the authors' own decentralised option: their code has no parameter sharing, and PS-DDPG's one
# shared actor cannot be updated agent by agent): 6 settings x 4 arms x 5 seeds = 120 runs.
#
#   fle sweep configs/sweeps/table1_recipe_paper.yaml --out runs/table1 --workers 2 --only env=waterworld,agents=2,recipe=paper
#   (one setting per part, from the cheapest: Waterworld N = 2, Multi-Walker N = 2, 3, 4,
#   Waterworld N = 5, 10; the folders are recipe=paper points beside table1.yaml's in runs/table1)
#   fle report runs/table1 --out results/table1 --baseline maddpg --paper-table
#
# Planned comparisons, written before these runs: in each setting FLE against MADDPG (both with
# this recipe) on the final evaluation (10 episodes; FLE with sampled z_g, MADDPG without noise,
# the other modes reported beside), Welch's t and Mann-Whitney U, two-sided, Holm over the six
# settings. FLE without a shared latent and independent DDPG are descriptive. At table1.yaml's
# budget MADDPG itself learns none of these settings (results/pilot/README.md), so a null result
# here says "compared before learning", as there.

steps: 30000
eval_every: 5000
eval_episodes: 10
log_every: 1000
checkpoint_every: 10000

sweep:
  - {env: [waterworld], agents: [2], algo: [maddpg, fle, fle_indep, iddpg], recipe: [paper], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [2], algo: [maddpg, fle, fle_indep, iddpg], recipe: [paper], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [3], algo: [maddpg, fle, fle_indep, iddpg], recipe: [paper], seed: [0, 1, 2, 3, 4]}
  - {env: [multiwalker], agents: [4], algo: [maddpg, fle, fle_indep, iddpg], recipe: [paper], seed: [0, 1, 2, 3, 4]}
  - {env: [waterworld], agents: [5], algo: [maddpg, fle, fle_indep, iddpg], recipe: [paper], seed: [0, 1, 2, 3, 4]}
  - {env: [waterworld], agents: [10], algo: [maddpg, fle, fle_indep, iddpg], recipe: [paper], seed: [0, 1, 2, 3, 4]}
