recipe: text
steps: 30000
n_envs: 8
update_every: 4
updates_per_round: 5
batch_size: 128
buffer_size: 30000
learning_starts: 1000
actor_hidden:
- 64
- 64
critic_hidden:
- 64
- 64
commander_hidden:
- 64
- 64
actor_lr: 0.001
critic_lr: 0.001
eval_every: 5000
eval_episodes: 20
mode_samples: 200
log_every: 1000
checkpoint_every: 10000
env: turnplate
agents: 10
