algo_defaults: true
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 100000
env: waterworld
agents: 2
steps: 775000
