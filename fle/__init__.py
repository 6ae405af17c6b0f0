"""Feudal Latent-space Exploration (FLE) for coordinated multi-agent RL, on MADDPG."""

from fle.envs.registry import make_env, make_vec_env

__all__ = ["make_env", "make_vec_env"]
__version__ = "0.1.0"
