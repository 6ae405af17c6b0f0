# Table 1 at the pilot's budget: the settings where the pilot (docs/experiments.md, "The pilot")
# found MADDPG's onset. So far that is one, Waterworld N = 2, whose onset is 775,000 steps
# (results/pilot/long/waterworld_2m/onset.md): the first comparison of the algorithms at a budget
# where the baseline has learned. Same learner as table1.yaml (the `cpu` preset), the pilot's
# sparser evaluation (every 25,000 steps, 10 episodes), 5 seeds:
# 1 setting x 6 arms x 5 seeds = 30 runs.
#
#   fle sweep configs/sweeps/table1_onset.yaml --out runs/table1_onset --workers 2
#   fle report runs/table1_onset --out results/table1_onset --baseline maddpg --paper-table
#
# The comparison, fixed before any of these runs: the final evaluation (775,000 steps), Welch's
# two-sided t-test over 5 seeds of FLE with `fle`'s defaults (the latent study's choice,
# mi_coef = 1) against MADDPG, PS-DDPG and FLE without a shared latent (with the same defaults),
# and the same three tests for FLE as the paper's text states it.
#
# The central comparison runs first, so that a sweep cut short has it whole (the second command
# skips the runs the first completed, and continues an interrupted one):
#
#   fle sweep configs/sweeps/table1_onset.yaml --out runs/table1_onset --workers 2 --algos maddpg,fle
#   fle sweep configs/sweeps/table1_onset.yaml --out runs/table1_onset --workers 2
#
#   env steps     775,000 per run (775 Waterworld episodes of 1,000 steps)
#   updates       ~48,000 per run (4 every 8 iterations of the 8 env copies, after 1,000 steps)
#   wall time     estimated from the pilot's MADDPG runs (1,000,000 steps in 483-919 s, two at a
#                 time on 2 cores; the four algorithms cost about the same at N = 2 in
#                 table1.yaml's runs): ~6-12 min a run, so ~2 h 30 min for the 30 on 2 workers;
#                 measured: 7,567 s (2 h 6 min) in the two parts, runs of 289-623 s (PS-DDPG the
#                 cheapest, FLE with the defaults the dearest; results/table1_onset/)
#   machine       a 2-core x86_64 VM, one torch thread per run
recipe: text
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 100000

sweep:
  - {env: [waterworld], agents: [2], steps: [775000], algo: [maddpg, fle, ps_ddpg, fle_indep], seed: [0, 1, 2, 3, 4]}
  # FLE and FLE without a shared latent with `fle`'s extensions, beside the paper's FLE above
  - {env: [waterworld], agents: [2], steps: [775000], algo: [fle, fle_indep], recipe: [fle], seed: [0, 1, 2, 3, 4]}
