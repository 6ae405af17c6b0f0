# The paper's Table 1 ("Scalability Test"), transcribed for `fle report --paper-table`.
#
# Liu and Tan, "Feudal Latent Space Exploration for Coordinated Multi-agent Reinforcement
# Learning", Table 1: "Final reward is determined by training until convergence, and evaluating
# the average reward per episode in the final epoch", mean ± standard error. The paper does not
# give the number of runs behind Table 1 (its Figure 4 uses 50). Bold in the paper marks the
# best of each row; `best: true` records it.
#
# Columns of the paper -> this project's algorithms: PS-DDPG -> ps_ddpg, MADDPG -> maddpg,
# FLE -> fle, "FLE w/o sharing latent" -> fle_indep. PS-DDPG is the paper's text (one shared
# policy with the agent's index), not independent DDPG (iddpg): docs/design.md says why.

source: "Table 1 of the paper (Scalability Test), column 'Final Reward'"
metric: final reward (average reward per episode in the final epoch)
algos:
  ps_ddpg: PS-DDPG
  maddpg: MADDPG
  fle: FLE
  fle_indep: FLE w/o sharing latent
rows:
  - {env: waterworld, agents: 2, ref: "Table 1, Waterworld, 2 agents",
     ps_ddpg: [508.4, 88.9], maddpg: [3870.6, 176.2], fle: [3721.3, 187.4], fle_indep: [3694.3, 180.1], best: maddpg}
  - {env: waterworld, agents: 5, ref: "Table 1, Waterworld, 5 agents",
     ps_ddpg: [59.2, 11.5], maddpg: [2471.9, 114.1], fle: [3460.1, 205.3], fle_indep: [2671.4, 214.6], best: fle}
  - {env: waterworld, agents: 10, ref: "Table 1, Waterworld, 10 agents",
     ps_ddpg: [10.7, 8.4], maddpg: [300.2, 63.7], fle: [2883.7, 146.9], fle_indep: [564.7, 53.2], best: fle}
  - {env: multiwalker, agents: 2, ref: "Table 1, Multi-Walker, 2 agents",
     ps_ddpg: [0.9, 38.7], maddpg: [321.6, 56.6], fle: [635.4, 85.0], fle_indep: [370.9, 61.0], best: fle}
  - {env: multiwalker, agents: 3, ref: "Table 1, Multi-Walker, 3 agents",
     ps_ddpg: [-20.1, 10.6], maddpg: [-1.4, 13.2], fle: [705.9, 94.6], fle_indep: [28.4, 15.3], best: fle}
  - {env: multiwalker, agents: 4, ref: "Table 1, Multi-Walker, 4 agents",
     ps_ddpg: [-44.3, 14.3], maddpg: [-5.8, 16.7], fle: [321.0, 39.3], fle_indep: [9.6, 19.9], best: fle}
