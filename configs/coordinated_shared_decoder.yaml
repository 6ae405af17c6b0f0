# Issue 28: FLE with one decoder for the team at N = 10 (share_decoder). Written 2026-12-24, before
# any run of it, after the shared-actor test's first arm was read out.
#
# Why. At N = 10 the team parts within a few hundred updates as N separately updated policies drift
# apart (results/coordinated/README.md, "When the team parts"). One actor shared by the team with
# broadcast OU (PS-DDPG + out_init, configs/coordinated_shared_actor.yaml, A1) kept making joint
# captures over the last 20,000 steps in every seed, 0.90 ± 0.09 per training episode against
# 0.12 ± 0.12 for MADDPG with the same noise (Welch p 0.0009, Mann-Whitney p 0.0097). The FLE
# counterpart is one decoder for the team (`share_decoder`: pi_theta1, pi_theta2 and latent_skip's
# W shared, the agent's one-hot index in their input), everything else the coordinated FLE's
# (mi_coef 1, latent_skip 0.5, latent_corr 0.85, out_init 0.003). A single-seed trace of it
# (scripts/team_over_training.py, seed 0, --set share_decoder=true) drifted slower than the
# coordinated FLE with N decoders (act_gap 0.024 against 0.21 at 3,000 env steps; 7.0 joint
# captures per episode against 1.0) and faster than PS-DDPG (0.008, 12.1).
#
# The arm, 5 seeds: fle mi_coef=1 latent_skip=0.5 latent_corr=0.85 out_init=0.003 share_decoder=true,
# configs/coordinated_team.yaml's N = 10 setting (Waterworld, paper env preset, n_coop = 10,
# 60,000 env steps, its base settings). References, not run again: the coordinated FLE of
# results/coordinated/team_n10/ and PS-DDPG broadcast + out_init of
# results/coordinated/shared_actor_n10/ (configs/coordinated_shared_actor.yaml).
#
#   fle sweep configs/coordinated_shared_decoder.yaml --out runs/coordinated_shared_decoder --workers 2
#
# Metric, as the poison, saturation and shared-actor tests': joint captures per training episode
# over the last 20,000 steps. Comparisons, Welch's t and Mann-Whitney U, two-sided, Holm over these two:
#   B1 FLE one decoder vs the coordinated FLE      B2 FLE one decoder vs PS-DDPG broadcast + out_init
# Rule: "one decoder keeps FLE's team together" if B1 favours it by both tests after Holm; "the
# commander adds to a shared policy" if B2 favours it by both after Holm; "a shared policy
# suffices" if B1 does and B2 favours PS-DDPG by both; otherwise B2's direction is reported as what
# it is. Descriptive: the final evaluation (sampled z_g and z_g = mu), train/spread, and
# scripts/team_spread.py on the final checkpoints. No default changes from this spec.
recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000

sweep:
  - {env: [waterworld], agents: [10], steps: [60000], algo: [fle], mi_coef: [1.0], latent_skip: [0.5], latent_corr: [0.85], out_init: [0.003], share_decoder: [true]}
