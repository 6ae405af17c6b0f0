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
        """Everything needed to continue exactly where the batch is (positions, velocities,
        step counters, RNG states), as tensors and plain Python values for a checkpoint."""
        raise NotImplementedError(f"{type(self).__name__} cannot save its state")

    def load_state_dict(self, state: dict) -> None:
        raise NotImplementedError(f"{type(self).__name__} cannot restore its state")

    def render(self, index: int = 0) -> np.ndarray:
        """An ``[H, W, 3]`` uint8 frame of copy ``index``."""
        raise NotImplementedError(f"{type(self).__name__} does not render")

    def close(self) -> None:
        pass
