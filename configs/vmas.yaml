# Issue 29, item 4: FLE on VMAS's coordination tasks. Written before any of its runs; the wall
# and the package mass were measured first (results/vmas/README.md).
#
#   fle sweep configs/vmas.yaml --out runs/vmas --workers 2 --only env=vmas:transport,agents=4
#   (then agents=2 and agents=8, then --only env=vmas:wheel and --only env=vmas:give_way)
#   fle report runs/vmas --out results/vmas --baseline maddpg
#
# Tasks (settings named here; VMAS 1.5.2's scenario defaults otherwise):
#   transport N = 2, 4, 8   package_mass 15, max_steps 300: the heaviest package of the
#                 measurement at which VMAS's scripted team still delivers (N = 2: one pusher 12%,
#                 both 33%; N = 4: one 6%, all four 36%; N = 8: one 9%, all eight 78%; 64
#                 episodes of 300 steps, results/vmas/transport_mass.md). Pushing is additive, so
#                 no mass makes the whole team strictly necessary; this one makes a lone agent
#                 rarely succeed where the team often does.
#   wheel N = 4            max_steps 100 (BenchMARL's task horizon)
#   give_way N = 2         max_steps 100; its actions span VMAS's u_range, scaled by the adapter
#
# The wall, before training (scripts/exploration_wall.py --suite vmas): no scheme moves
# Transport's package at mass 50 or reaches Give Way's goals, and Wheel's return stays at its
# do-nothing level under every scheme; the rewards are dense and shaped, so a learning signal
# exists from step 0 whatever the exploration. Whether a shared latent helps is measured here.
#
# Arms, each recipe the text's (settings named):
#   maddpg               independent OU per agent (the paper's baseline)
#   maddpg ou_corr=1     one OU process broadcast to the team (shared noise, no commander)
#   fle                  FLE as the paper's text states it
#   fle mi_coef=1        FLE with `fle`'s own defaults (the latent-usage term)
#
# Metric, fixed in advance: the final evaluation return (20 episodes; the baselines without noise,
# FLE with z_g sampled), and each task's own success statistic where the adapter reports one.
# Planned comparisons per task (5 seeds each; Welch's t and Mann-Whitney U, two-sided, Holm over
# these four within the task):
#   V1 fle (text) vs maddpg         V2 fle mi_coef=1 vs maddpg
#   V3 maddpg ou_corr=1 vs maddpg   V4 fle mi_coef=1 vs maddpg ou_corr=1
# Verdict per task: "FLE's latent helps" if V1 or V2 favours FLE with Holm p < 0.05 by both tests
# and V4 does not favour shared noise; "shared noise suffices" if V3 does and V4 does not favour
# FLE; "no difference at this budget" otherwise; and "nothing learns" if no arm's final
# evaluation is above its first with p < 0.05 (Welch, one-sided).
#
#   budget   60,000 env steps per run (as issue 28's parts: what fits about an hour of a 2-core
#            machine per task's 20 runs; the speed is recorded with each part)
#   learner  the `cpu` preset's
#   size     5 tasks x 4 arms x 5 seeds = 100 runs
recipe: text
eval_every: 10000
eval_episodes: 20
log_every: 2000
checkpoint_every: 20000

sweep:
  - {env: [vmas:transport], agents: [4], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [maddpg, fle]}
  - {env: [vmas:transport], agents: [4], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [maddpg], ou_corr: [1.0]}
  - {env: [vmas:transport], agents: [4], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [fle], mi_coef: [1.0]}
  - {env: [vmas:transport], agents: [2], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [maddpg, fle]}
  - {env: [vmas:transport], agents: [2], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [maddpg], ou_corr: [1.0]}
  - {env: [vmas:transport], agents: [2], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [fle], mi_coef: [1.0]}
  - {env: [vmas:transport], agents: [8], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [maddpg, fle]}
  - {env: [vmas:transport], agents: [8], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [maddpg], ou_corr: [1.0]}
  - {env: [vmas:transport], agents: [8], steps: [60000], env.package_mass: [15], env.max_steps: [300], algo: [fle], mi_coef: [1.0]}
  - {env: [vmas:wheel], agents: [4], steps: [60000], algo: [maddpg, fle]}
  - {env: [vmas:wheel], agents: [4], steps: [60000], algo: [maddpg], ou_corr: [1.0]}
  - {env: [vmas:wheel], agents: [4], steps: [60000], algo: [fle], mi_coef: [1.0]}
  - {env: [vmas:give_way], agents: [2], steps: [60000], algo: [maddpg, fle]}
  - {env: [vmas:give_way], agents: [2], steps: [60000], algo: [maddpg], ou_corr: [1.0]}
  - {env: [vmas:give_way], agents: [2], steps: [60000], algo: [fle], mi_coef: [1.0]}
