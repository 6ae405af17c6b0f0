import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

# Tiny settings shared by the smoke and CLI tests: a run of a few hundred steps.
TINY = [
    "--set", "actor_hidden=[16]", "--set", "critic_hidden=[16]", "--set", "commander_hidden=[16]",
    "--set", "local_latent_hidden=[8]", "--set", "latent_dim=3", "--set", "local_latent_dim=3",
    "--set", "batch_size=16", "--set", "buffer_size=1000", "--set", "learning_starts=32",
    "--set", "n_envs=2", "--set", "update_every=2", "--set", "updates_per_round=1",
    "--set", "eval_every=0", "--set", "eval_episodes=1", "--set", "log_every=50",
    "--set", "checkpoint_every=100", "--no-progress",
]
