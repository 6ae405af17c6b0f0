"""A PettingZoo ``ParallelEnv`` view of a batch-of-one :class:`~fle.envs.base.VecEnv`.

The vectorised environments are written once, batched; users and PettingZoo's API test see the
same dynamics through this view. It never auto-resets: after an episode ends the agents list
is empty until ``reset`` is called, as PettingZoo expects.
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from fle.envs.base import VecEnv


class VecEnvParallelView(ParallelEnv):
    metadata = {"render_modes": ["rgb_array"], "name": "fle_vec_view", "is_parallelizable": True}

    def __init__(self, make_vec, render_mode: str | None = None):
        """``make_vec(seed)`` builds the underlying batch-of-one env."""
        self._make_vec = make_vec
        self._vec: VecEnv = make_vec(None)
        if self._vec.n_envs != 1:
            raise ValueError("a ParallelEnv view needs a batch of one")
        self.render_mode = render_mode
        self.possible_agents = list(self._vec.agent_ids)
        self.agents: list[str] = []
        self._last_obs = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        v = self._vec
        return spaces.Box(v.obs_low, v.obs_high, (v.obs_dim,), np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return spaces.Box(-1.0, 1.0, (self._vec.act_dim,), np.float32)

    def _split(self, array):
        return {a: array[0, i] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed=None, options=None):
        obs = self._vec.reset(seed=seed)
        self.agents = list(self.possible_agents)
        self._last_obs = obs
        return self._split(obs.astype(np.float32)), {a: {} for a in self.agents}

    def step(self, actions):
        act = np.zeros((1, self._vec.n_agents, self._vec.act_dim), np.float32)
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                act[0, i] = np.clip(np.asarray(actions[a], np.float32), -1.0, 1.0)
        res = self._vec.step(act)
        done = bool(res.terminated[0] or res.truncated[0])
        obs = res.final_obs if done else res.obs
        self._last_obs = obs
        agents = list(self.agents)
        out_obs = {a: obs[0, i].astype(np.float32) for i, a in enumerate(self.possible_agents) if a in agents}
        rew = {a: float(res.reward[0, i]) for i, a in enumerate(self.possible_agents) if a in agents}
        term = {a: bool(res.terminated[0]) for a in agents}
        trunc = {a: bool(res.truncated[0]) for a in agents}
        infos = {a: {} for a in agents}
        if done:
            self.agents = []
        return out_obs, rew, term, trunc, infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._vec.render(0)

    def state(self):
        return np.concatenate(list(self._split(self._last_obs).values())) if self._last_obs is not None else None

    def close(self):
        self._vec.close()


def parallel_view_of(vec_cls):
    """The ``make_parallel`` of a registry entry whose batch is ``vec_cls(settings, n_agents,
    n_envs, seed)``: a view of a batch of one, so that the ParallelEnv and the trainer share one
    implementation of the dynamics."""
    return lambda settings, n_agents: VecEnvParallelView(lambda seed: vec_cls(settings, n_agents, 1, seed),
                                                         render_mode="rgb_array")
