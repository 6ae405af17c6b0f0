recipe: text
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 100000
env: multiwalker
agents: 2
steps: 600000
