# Issue 12's study: what keeps FLE's latent alive? Two Cars (N = 2, 8), Turnplate (N = 5, 10)
# and the didactic Waterworld scene (2 agents, for `fle inspect heatmap`), 5 seeds, 18 arms:
#
#   fle sweep configs/latent_study.yaml --out runs/latent --workers 2
#   fle report runs/latent --out results/latent --baseline maddpg
#   fle inspect latent runs/latent/<point>/fle/s<seed>            # z spread etc. of one run
#   fle inspect heatmap runs/latent/<didactic point>/fle/s<seed>
#
# The budget is Figure 1's (configs/figure1.yaml: the same env steps, networks and rates) with
# 5x its gradient updates: 30,000 env steps, 5 updates every 32 env steps, 4,530 per run.
#
# Arms (each a grid point; folder names list the settings that differ from the base):
#   maddpg, fle                     the baseline and FLE as the paper states it
#   each of the authors' details    others_actions, preact_l2, out_init, per-agent clip at 1.0,
#     alone, on fle                 buffer reward norm, sequential updates (docs/design.md)
#   all the authors' details        on fle and on maddpg
#   mi, ar1, hold, share            our own: mi_coef 1, latent_corr 0.9, latent_hold 0 (episode),
#                                   share_local_latent, each alone on fle
#   combinations                    policy + mi + sequential (the issue's most promising hint),
#                                   + share, + ar1; all the authors' details + mi + share + ar1
#
# 18 arms x 5 settings x 5 seeds = 450 runs, ordered setting by setting (a sweep runs them in
# this order, so an interrupted sweep has whole settings done); the didactic scene comes third
# so that its heatmap is among the first results. Measured on a 2-core machine:
# a joint-update FLE run takes ~40 s on Two Cars N = 2 and ~55 s on Turnplate N = 5; a
# sequential one ~3.4x that on Turnplate N = 5 (docs/latent.md gives the wall times).

# FLE as the paper's text states it, without `fle`'s extensions (the `cpu` preset's own recipe,
# chosen by this study: docs/latent.md); an arm with them sets recipe: [fle].
recipe: text
steps: 30000
n_envs: 8
update_every: 4
updates_per_round: 5
batch_size: 128
buffer_size: 30000  # = steps: no transition is ever overwritten
learning_starts: 1000
actor_hidden: [64, 64]
critic_hidden: [64, 64]
commander_hidden: [64, 64]
actor_lr: 0.001
critic_lr: 0.001

eval_every: 5000
eval_episodes: 20
mode_samples: 200
log_every: 1000
checkpoint_every: 10000

sweep:
  # ---- Two Cars, one pair ----
  # the baselines: MADDPG and FLE as the paper states it
  - {env: [two_cars], agents: [2], algo: [maddpg, fle]}
  # the authors' details, each alone on FLE
  - {env: [two_cars], agents: [2], algo: [fle], others_actions: [policy]}
  - {env: [two_cars], agents: [2], algo: [fle], preact_l2: [0.001]}
  - {env: [two_cars], agents: [2], algo: [fle], out_init: [0.003]}
  - {env: [two_cars], agents: [2], algo: [fle], grad_clip: [1.0], grad_clip_scope: [per_agent]}
  - {env: [two_cars], agents: [2], algo: [fle], reward_norm_mode: [buffer]}
  - {env: [two_cars], agents: [2], algo: [fle], agent_updates: [sequential]}
  # all of them, on FLE and on MADDPG (is a gain FLE's, or the details'?)
  - {env: [two_cars], agents: [2], algo: [maddpg, fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential]}
  # beyond the paper, each alone on FLE
  - {env: [two_cars], agents: [2], algo: [fle], mi_coef: [1.0]}
  - {env: [two_cars], agents: [2], algo: [fle], latent_corr: [0.9]}
  - {env: [two_cars], agents: [2], algo: [fle], latent_hold: [0]}
  - {env: [two_cars], agents: [2], algo: [fle], share_local_latent: [true]}
  # combinations: partners from their policies + the latent-usage term + agents in turn, alone, with a shared pi_theta1, with an AR(1) latent; last, everything at once
  - {env: [two_cars], agents: [2], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential]}
  - {env: [two_cars], agents: [2], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], share_local_latent: [true]}
  - {env: [two_cars], agents: [2], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], latent_corr: [0.9]}
  - {env: [two_cars], agents: [2], algo: [fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential], mi_coef: [1.0], share_local_latent: [true], latent_corr: [0.9]}
  # ---- Turnplate, 5 agents ----
  # the baselines: MADDPG and FLE as the paper states it
  - {env: [turnplate], agents: [5], algo: [maddpg, fle]}
  # the authors' details, each alone on FLE
  - {env: [turnplate], agents: [5], algo: [fle], others_actions: [policy]}
  - {env: [turnplate], agents: [5], algo: [fle], preact_l2: [0.001]}
  - {env: [turnplate], agents: [5], algo: [fle], out_init: [0.003]}
  - {env: [turnplate], agents: [5], algo: [fle], grad_clip: [1.0], grad_clip_scope: [per_agent]}
  - {env: [turnplate], agents: [5], algo: [fle], reward_norm_mode: [buffer]}
  - {env: [turnplate], agents: [5], algo: [fle], agent_updates: [sequential]}
  # all of them, on FLE and on MADDPG (is a gain FLE's, or the details'?)
  - {env: [turnplate], agents: [5], algo: [maddpg, fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential]}
  # beyond the paper, each alone on FLE
  - {env: [turnplate], agents: [5], algo: [fle], mi_coef: [1.0]}
  - {env: [turnplate], agents: [5], algo: [fle], latent_corr: [0.9]}
  - {env: [turnplate], agents: [5], algo: [fle], latent_hold: [0]}
  - {env: [turnplate], agents: [5], algo: [fle], share_local_latent: [true]}
  # combinations: partners from their policies + the latent-usage term + agents in turn, alone, with a shared pi_theta1, with an AR(1) latent; last, everything at once
  - {env: [turnplate], agents: [5], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential]}
  - {env: [turnplate], agents: [5], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], share_local_latent: [true]}
  - {env: [turnplate], agents: [5], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], latent_corr: [0.9]}
  - {env: [turnplate], agents: [5], algo: [fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential], mi_coef: [1.0], share_local_latent: [true], latent_corr: [0.9]}
  # ---- the didactic Waterworld scene ----
  # the baselines: MADDPG and FLE as the paper states it
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [maddpg, fle]}
  # the authors' details, each alone on FLE
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], others_actions: [policy]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], preact_l2: [0.001]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], out_init: [0.003]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], grad_clip: [1.0], grad_clip_scope: [per_agent]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], reward_norm_mode: [buffer]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], agent_updates: [sequential]}
  # all of them, on FLE and on MADDPG (is a gain FLE's, or the details'?)
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [maddpg, fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential]}
  # beyond the paper, each alone on FLE
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], mi_coef: [1.0]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], latent_corr: [0.9]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], latent_hold: [0]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], share_local_latent: [true]}
  # combinations: partners from their policies + the latent-usage term + agents in turn, alone, with a shared pi_theta1, with an AR(1) latent; last, everything at once
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], share_local_latent: [true]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], latent_corr: [0.9]}
  - {env: [waterworld], agents: [2], env_preset: [didactic], algo: [fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential], mi_coef: [1.0], share_local_latent: [true], latent_corr: [0.9]}
  # ---- Two Cars, four pairs ----
  # the baselines: MADDPG and FLE as the paper states it
  - {env: [two_cars], agents: [8], algo: [maddpg, fle]}
  # the authors' details, each alone on FLE
  - {env: [two_cars], agents: [8], algo: [fle], others_actions: [policy]}
  - {env: [two_cars], agents: [8], algo: [fle], preact_l2: [0.001]}
  - {env: [two_cars], agents: [8], algo: [fle], out_init: [0.003]}
  - {env: [two_cars], agents: [8], algo: [fle], grad_clip: [1.0], grad_clip_scope: [per_agent]}
  - {env: [two_cars], agents: [8], algo: [fle], reward_norm_mode: [buffer]}
  - {env: [two_cars], agents: [8], algo: [fle], agent_updates: [sequential]}
  # all of them, on FLE and on MADDPG (is a gain FLE's, or the details'?)
  - {env: [two_cars], agents: [8], algo: [maddpg, fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential]}
  # beyond the paper, each alone on FLE
  - {env: [two_cars], agents: [8], algo: [fle], mi_coef: [1.0]}
  - {env: [two_cars], agents: [8], algo: [fle], latent_corr: [0.9]}
  - {env: [two_cars], agents: [8], algo: [fle], latent_hold: [0]}
  - {env: [two_cars], agents: [8], algo: [fle], share_local_latent: [true]}
  # combinations: partners from their policies + the latent-usage term + agents in turn, alone, with a shared pi_theta1, with an AR(1) latent; last, everything at once
  - {env: [two_cars], agents: [8], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential]}
  - {env: [two_cars], agents: [8], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], share_local_latent: [true]}
  - {env: [two_cars], agents: [8], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], latent_corr: [0.9]}
  - {env: [two_cars], agents: [8], algo: [fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential], mi_coef: [1.0], share_local_latent: [true], latent_corr: [0.9]}
  # ---- Turnplate, 10 agents ----
  # the baselines: MADDPG and FLE as the paper states it
  - {env: [turnplate], agents: [10], algo: [maddpg, fle]}
  # the authors' details, each alone on FLE
  - {env: [turnplate], agents: [10], algo: [fle], others_actions: [policy]}
  - {env: [turnplate], agents: [10], algo: [fle], preact_l2: [0.001]}
  - {env: [turnplate], agents: [10], algo: [fle], out_init: [0.003]}
  - {env: [turnplate], agents: [10], algo: [fle], grad_clip: [1.0], grad_clip_scope: [per_agent]}
  - {env: [turnplate], agents: [10], algo: [fle], reward_norm_mode: [buffer]}
  - {env: [turnplate], agents: [10], algo: [fle], agent_updates: [sequential]}
  # all of them, on FLE and on MADDPG (is a gain FLE's, or the details'?)
  - {env: [turnplate], agents: [10], algo: [maddpg, fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential]}
  # beyond the paper, each alone on FLE
  - {env: [turnplate], agents: [10], algo: [fle], mi_coef: [1.0]}
  - {env: [turnplate], agents: [10], algo: [fle], latent_corr: [0.9]}
  - {env: [turnplate], agents: [10], algo: [fle], latent_hold: [0]}
  - {env: [turnplate], agents: [10], algo: [fle], share_local_latent: [true]}
  # combinations: partners from their policies + the latent-usage term + agents in turn, alone, with a shared pi_theta1, with an AR(1) latent; last, everything at once
  - {env: [turnplate], agents: [10], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential]}
  - {env: [turnplate], agents: [10], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], share_local_latent: [true]}
  - {env: [turnplate], agents: [10], algo: [fle], others_actions: [policy], mi_coef: [1.0], agent_updates: [sequential], latent_corr: [0.9]}
  - {env: [turnplate], agents: [10], algo: [fle], others_actions: [policy], preact_l2: [0.001], out_init: [0.003], grad_clip: [1.0], grad_clip_scope: [per_agent], reward_norm_mode: [buffer], agent_updates: [sequential], mi_coef: [1.0], share_local_latent: [true], latent_corr: [0.9]}
