"""The batched environment interface every algorithm trains on.

Shapes follow the project's one convention, ``[batch, n_agents, dim]``, where the batch axis of
an environment is its ``n_envs`` copies:

- observations ``[n_envs, n_agents, obs_dim]`` float32
- actions ``[n_envs, n_agents, act_dim]`` float32 in ``[-1, 1]``
- rewards ``[n_envs, n_agents]`` float32 (each agent its own, as the paper's local rewards)
- ``terminated`` / ``truncated`` ``[n_envs]`` bool: an episode ends for all agents at once

Finished environments are reset inside ``step``: the returned ``obs`` is then the first
observation of the next episode and ``final_obs`` holds the last observation of the finished
one (the critic needs it to bootstrap across a truncation, Eq. 7).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class StepResult:
    """What one batched step returns. Shapes as in the module docstring."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray
    episode_stats: dict[str, np.ndarray] = field(default_factory=dict)
    """Per-episode quantities worth logging (e.g. ``captures``), ``[n_envs]`` float, read only
    where ``terminated | truncated``; the trainer logs their mean as ``train/<name>``."""


class VecEnv:
    """A batch of ``n_envs`` copies of one multi-agent game, stepped with array operations.

    Subclasses set ``n_envs``, ``n_agents``, ``obs_dim``, ``act_dim`` and ``agent_ids`` and
    implement :meth:`reset` and :meth:`step`. ``render`` (an RGB frame of one copy) is optional.
    """

    n_envs: int
    n_agents: int
    obs_dim: int
    act_dim: int
    obs_low: float = -np.inf
    obs_high: float = np.inf
    episode_stat_names: tuple[str, ...] = ()
    """The keys this env puts in ``StepResult.episode_stats`` (fixed, so metrics.csv has fixed
    columns)."""

    @property
    def agent_ids(self) -> list[str]:
        return [f"agent_{i}" for i in range(self.n_agents)]

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every copy; ``seed`` makes the whole batch reproducible."""
        raise NotImplementedError

    def step(self, actions: np.ndarray) -> StepResult:
        raise NotImplementedError

    def state_dict(self) -> dict:
        """Everything needed to continue exactly where the batch is, for a checkpoint.

        The default suits an array-simulated env, whose whole state lives in its attributes:
        every NumPy array, scalar and NumPy generator (alone or in a list) is saved. An env that
        keeps state elsewhere (a foreign simulator) overrides this pair."""
        import torch

        out = {}
        for key, value in vars(self).items():
            if isinstance(value, np.ndarray):
                out[key] = torch.from_numpy(value.copy())
            elif isinstance(value, np.random.Generator):
                out[key] = {"generator": value.bit_generator.state}
            elif isinstance(value, list) and value and all(isinstance(g, np.random.Generator) for g in value):
                out[key] = {"generators": [g.bit_generator.state for g in value]}
            elif isinstance(value, (bool, int, float, np.integer, np.floating)):
                out[key] = value.item() if isinstance(value, np.generic) else value
        return out

    def load_state_dict(self, state: dict) -> None:
        for key, value in state.items():
            current = getattr(self, key)
            if isinstance(current, np.ndarray):
                if tuple(value.shape) != current.shape:
                    raise ValueError(f"env state '{key}' has shape {tuple(value.shape)}, expected {current.shape}")
                current[...] = value.numpy()
            elif isinstance(value, dict) and "generator" in value:
                current.bit_generator.state = value["generator"]
            elif isinstance(value, dict) and "generators" in value:
                for g, st in zip(current, value["generators"]):
                    g.bit_generator.state = st
            else:
                setattr(self, key, value)

    def render(self, index: int = 0) -> np.ndarray:
        """An ``[H, W, 3]`` uint8 frame of copy ``index``."""
        raise NotImplementedError(f"{type(self).__name__} does not render")

    def close(self) -> None:
        pass
