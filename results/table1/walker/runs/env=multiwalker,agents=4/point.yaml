recipe: text
steps: 30000
eval_every: 5000
eval_episodes: 10
log_every: 1000
checkpoint_every: 10000
env: multiwalker
agents: 4
