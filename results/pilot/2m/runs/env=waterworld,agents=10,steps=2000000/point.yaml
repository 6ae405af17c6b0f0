algo_defaults: false
eval_every: 25000
eval_episodes: 10
log_every: 5000
checkpoint_every: 50000
env: waterworld
agents: 10
steps: 2000000
