"""What the Figure 1 games share: one random stream per copy, and rollouts of first episodes."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from fle.envs.base import VecEnv
from fle.envs.spec import EnvError


def spawn_env_rngs(seed: int | Sequence | None, n_envs: int) -> list[np.random.Generator]:
    """One Generator per copy: an int seed spawns ``n_envs`` children, a sequence gives each copy
    its own seed (int or SeedSequence).

    Each copy draws only from its own stream, so copy i of a batch seeded ``[s_0, ..., s_B-1]``
    behaves exactly like a batch of one seeded ``[s_i]``, and a copy's episodes do not depend on
    how many copies run beside it.
    """
    if seed is None or isinstance(seed, (int, np.integer)):
        sequences = np.random.SeedSequence(seed).spawn(n_envs)
    else:
        sequences = [s if isinstance(s, np.random.SeedSequence) else np.random.SeedSequence(s)
                     for s in seed]
        if len(sequences) != n_envs:
            raise EnvError(f"got {len(sequences)} per-copy seeds for {n_envs} copies")
    return [np.random.default_rng(s) for s in sequences]


def draw_uniform(rngs: list[np.random.Generator], which: np.ndarray, size: int) -> np.ndarray:
    """``[len(which), size]`` uniforms in [0, 1), row k from copy ``which[k]``'s own stream.

    The one loop over copies in these games: it runs only for copies that are starting an
    episode, and it is what keeps each copy's stream its own (see :func:`spawn_env_rngs`).
    """
    return np.array([rngs[i].random(size) for i in which]).reshape(len(which), size)


def first_episode_stats(env: VecEnv, policy_act: Callable[[np.ndarray], np.ndarray],
                        obs: np.ndarray, read: Callable | None = None) -> dict[str, np.ndarray]:
    """Run ``policy_act`` from ``obs`` until every copy has ended one episode; return the
    ``episode_stats`` of those first episodes, ``[n_envs]`` each, or what ``read(res)`` gives at
    their last step (arrays ``[n_envs, ...]``)."""
    stats: dict[str, np.ndarray] = {}
    ended = np.zeros(env.n_envs, bool)
    while not ended.all():
        res = env.step(np.asarray(policy_act(obs), np.float32))
        new = (res.terminated | res.truncated) & ~ended
        for name, value in (read(res) if read else res.episode_stats).items():
            stats.setdefault(name, np.zeros((env.n_envs, *np.shape(value)[1:])))[new] = value[new]
        ended |= new
        obs = res.obs  # copies that ended have auto-reset; their later steps are ignored
    return stats


class SeededGame(VecEnv):
    """A game whose copies each draw from their own stream (``self._rngs``), started by
    ``self._start(which)`` and observed by ``self._obs()``."""

    def reset(self, seed: int | Sequence | None = None) -> np.ndarray:
        """Reset every copy. A seed (int, or one per copy) reseeds the copies' streams; without
        one they continue, as in Gymnasium."""
        if seed is not None:
            self._rngs = spawn_env_rngs(seed, self.n_envs)
        self._start(np.arange(self.n_envs))
        return self._obs()

    def _autoreset(self, done: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(obs, final_obs)`` after a step: copies where ``done`` start a new episode, and
        ``final_obs`` keeps the last observation of the one they finished."""
        final_obs = self._obs()
        which = np.flatnonzero(done)
        if not which.size:
            return final_obs, final_obs
        self._start(which)
        return self._obs(), final_obs
