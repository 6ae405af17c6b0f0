recipe: text
eval_every: 10000
eval_episodes: 20
log_every: 2000
checkpoint_every: 20000
env: vmas:give_way
agents: 2
steps: 60000
