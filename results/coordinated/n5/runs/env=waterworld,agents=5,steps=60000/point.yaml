recipe: text
eval_every: 10000
eval_episodes: 10
log_every: 2000
checkpoint_every: 25000
env: waterworld
agents: 5
steps: 60000
