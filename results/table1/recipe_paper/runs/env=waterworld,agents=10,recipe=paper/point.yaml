steps: 30000
eval_every: 5000
eval_episodes: 10
log_every: 1000
checkpoint_every: 10000
env: waterworld
agents: 10
recipe: paper
